"""Figures (matplotlib, no screen needed). Called on rank 0 only."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_radial_profile(profile, path, title="") -> str:
    """A, e and V against r, side by side; e on a log axis (it is singular at
    the centre in the halo regime)."""
    r = profile["r"]
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), constrained_layout=True)
    axes[0].plot(r, profile["A"], color="tab:red")
    axes[0].set_ylabel("F-actin density A")
    axes[1].semilogy(r, np.maximum(profile["e"], 1e-300), color="tab:green")
    axes[1].set_ylabel("strain measure e")
    axes[2].plot(r, profile["V"], color="tab:blue")
    axes[2].axhline(0.0, color="0.6", lw=0.8)
    axes[2].set_ylabel("radial velocity V (negative: inward)")
    for ax in axes:
        ax.set_xlabel("R (distance from centre / droplet radius)")
        ax.set_xlim(0, 1)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_triangle_field(coords, values, path, title="", label="A", vmin=None, vmax=None) -> str:
    """A P1 field on a triangle mesh (coords (n, 3, 2), values (n, 3), as from
    dolfinx_halo.evaluation.gather_triangles), Gouraud-shaded."""
    from matplotlib.tri import Triangulation

    tri = Triangulation(coords[:, :, 0].ravel(), coords[:, :, 1].ravel(),
                        np.arange(3 * len(coords)).reshape(-1, 3))
    xmin, ymin = coords.reshape(-1, 2).min(axis=0)
    xmax, ymax = coords.reshape(-1, 2).max(axis=0)
    fig, ax = plt.subplots(figsize=(5.2, 4.4 * (ymax - ymin) / (xmax - xmin) + 0.6), constrained_layout=True)
    image = ax.tripcolor(tri, values.ravel(), shading="gouraud", cmap="magma", vmin=vmin, vmax=vmax)
    fig.colorbar(image, ax=ax, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if title:
        ax.set_title(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


PHASE_COLOURS = {-2: "0.45", -1: "0.75", 0: "tab:blue", 1: "tab:red", 2: "tab:olive"}
PHASE_NAMES = {-2: "unresolved (a check failed)", -1: "not steady", 0: "centre", 1: "shell (halo)", 2: "edge"}


def plot_phase(columns, alphas, gammas, v0s, points, marked, d, path, curves=None, title="") -> str:
    """One panel per alpha: the location of the maximum of A coloured over the
    (Gamma, V0) grid (log axes), the exact alpha = 0 boundary V0 = Gamma/d, the
    paper's lines V0 = 3 Gamma and Gamma = 1, the traced boundary curves (``curves``:
    alpha -> [[(Gamma, V0), ...], ...]), the marked points, and a cross
    on each steady state that is linearly unstable (columns['stable'] == 0)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    cmap = ListedColormap([PHASE_COLOURS[k] for k in (-2, -1, 0, 1, 2)])
    norm = BoundaryNorm([-2.5, -1.5, -0.5, 0.5, 1.5, 2.5], cmap.N)
    fig, axes = plt.subplots(1, len(alphas), figsize=(4.6 * len(alphas), 4.4), constrained_layout=True,
                             squeeze=False)
    G_edges, V_edges = _log_edges(gammas), _log_edges(v0s)
    for ax, a in zip(axes[0], alphas):
        sel = columns["alpha"] == float(a)
        codes = np.full((len(v0s), len(gammas)), -1.0)
        for G, V, c in zip(columns["Gamma"][sel], columns["V0"][sel], columns["location"][sel]):
            codes[np.argmin(abs(np.asarray(v0s) - V)), np.argmin(abs(np.asarray(gammas) - G))] = c
        ax.pcolormesh(G_edges, V_edges, codes, cmap=cmap, norm=norm)
        unstable = sel & (columns.get("stable", np.full(sel.shape, np.nan)) == 0.0)
        if np.any(unstable):
            ax.plot(columns["Gamma"][unstable], columns["V0"][unstable], "kx", ms=4, mew=0.8,
                    label="linearly unstable steady state")
        g = np.array([G_edges[0], G_edges[-1]])
        ax.plot(g, g / d, "k-", lw=1.5, label=f"exact alpha=0: V0 = Gamma/{d}")
        ax.plot(g, 3 * g, "k:", lw=1.2, label="paper: V0 = 3 Gamma")
        ax.axvline(1.0, color="k", ls="--", lw=1.0, label="Gamma = 1")
        for line in (curves or {}).get(float(a), []):
            p = np.array(line)
            ax.plot(p[:, 0], p[:, 1], "-", color="white", lw=2.2, label="traced boundary (boundaries)")
        for label, pa, G, V in points:
            if float(pa) == float(a):
                ax.plot(G, V, "o", mfc="white", mec="k", ms=6)
                loc = marked.get(label, {}).get("location", "")
                ax.annotate(f"({label}) {loc}", (G, V), textcoords="offset points", xytext=(5, 4), fontsize=8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlim(G_edges[0], G_edges[-1])
        ax.set_ylim(V_edges[0], V_edges[-1])
        ax.set_xlabel("Gamma (disassembly / strain relaxation)")
        ax.set_ylabel("V0 (polymerisation speed)")
        ax.set_title(f"alpha = {a:g}")
    handles = [Patch(color=PHASE_COLOURS[k], label=PHASE_NAMES[k]) for k in (0, 1, 2, -1, -2)]
    seen = set()
    for ax in axes[0]:  # each line once, from whichever panel has it (crosses: only some panels)
        for h, label in zip(*ax.get_legend_handles_labels()):
            if label not in seen:
                seen.add(label)
                handles.append(h)
    axes[0][0].legend(handles=handles, loc="lower right", fontsize=7, framealpha=0.9)
    if title:
        fig.suptitle(f"Location of the maximum of A: {title}")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _log_edges(values):
    v = np.log(np.asarray(values, dtype=float))
    mid = (v[1:] + v[:-1]) / 2
    return np.exp(np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]]))


def plot_family(profiles, panels, path, title="", styles=None, scales=None) -> str:
    """Profiles of several runs overlaid, one axis per (column, ylabel[, 'log'])
    of ``panels``, against R; ``styles`` maps a label to plot keywords. With
    ``scales`` (:meth:`dolfinx_halo.units.PhysicalParameters.scales`) a top
    axis gives R in micrometres and the title the time and velocity units."""
    styles = styles or {}
    fig, axes = plt.subplots(1, len(panels), figsize=(4.4 * len(panels), 3.8), constrained_layout=True,
                             squeeze=False)
    for ax, (column, ylabel, *scale) in zip(axes[0], panels):
        for label, profile in profiles.items():
            y = profile[column]
            if scale and scale[0] == "log":
                ax.semilogy(profile["r"], np.maximum(y, 1e-300), label=label, **styles.get(label, {}))
            else:
                ax.plot(profile["r"], y, label=label, **styles.get(label, {}))
        ax.set_xlabel("R (distance from centre / droplet radius)")
        ax.set_ylabel(ylabel)
        ax.set_xlim(0, 1)
        if scales:
            um = scales["length_m"] * 1e6
            top = ax.secondary_xaxis("top", functions=(lambda R: R * um, lambda x: x / um))
            top.set_xlabel("r (um)")
    axes[0][0].legend(fontsize=8)
    if scales:
        title = (f"{title}\n" if title else "") + (
            f"units: r0 = {scales['length_m'] * 1e6:g} um, 1/lambda = {scales['time_s']:g} s, "
            f"V = 1 is {scales['velocity_m_per_s'] * 1e9:g} nm/s, stress 1 is {scales['stress_Pa']:g} Pa")
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_boundaries(grid, lg, lv, curves, path, title="") -> str:
    """The coarse grid's classes (log axes) under the traced boundary curves, one line
    style per test function."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    names = {"centre": 0, "shell": 1, "edge": 2}
    codes = np.full((len(lv), len(lg)), -1.0)
    for (i, j), f in grid.items():
        codes[j, i] = names[f["class"]] if f else -1
    cmap = ListedColormap([PHASE_COLOURS[k] for k in (-1, 0, 1, 2)])
    norm = BoundaryNorm([-1.5, -0.5, 0.5, 1.5, 2.5], cmap.N)
    fig, ax = plt.subplots(figsize=(5.6, 4.6), constrained_layout=True)
    ax.pcolormesh(_log_edges(np.exp(lg)), _log_edges(np.exp(lv)), codes, cmap=cmap, norm=norm, alpha=0.6)
    styles = {"centre": "k-", "edge": "b-", "growth": "r--"}
    for test, c in curves:
        p = np.exp(np.asarray(c["points"]))
        ax.plot(p[:, 0], p[:, 1], styles.get(test, "r-"), lw=1.6, label=f"{test} test function = 0")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("Gamma (disassembly / strain relaxation)")
    ax.set_ylabel("V0 (polymerisation speed)")
    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=7, loc="lower right")
    ax.set_title(f"Phase boundaries: {title}" if title else "Phase boundaries", fontsize=9)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
