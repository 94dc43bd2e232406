"""Figures (matplotlib, no screen needed). Called on rank 0 only."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_radial_profile(profile, path, title=""):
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


def plot_triangle_field(coords, values, path, title="", label="A", vmin=None, vmax=None):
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
