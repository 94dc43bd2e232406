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
