"""Figures in the style of the paper's Figs. 4–5: limit cycles and the beam profile."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display needed

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from .modes import mode_shapes  # noqa: E402

__all__ = ["plot_limit_cycles_and_profile"]

_COLORS = ["tab:blue", "tab:red", "tab:green", "tab:purple"]


def plot_limit_cycles_and_profile(
    x: NDArray[np.float64],
    v: NDArray[np.float64],
    path: str | Path,
    title: str,
    tail: int = 4000,
) -> Path:
    """Save a figure like the paper's Figs. 4–5 and return its path.

    Parameters
    ----------
    x, v : ndarray, shape (N+1, M)
        Modal positions and map velocities (eq. (13)) per sample.
    path : str or Path
        PNG file to write.
    title : str
        Figure title (parameters of the case).
    tail : int
        Number of final samples drawn in the limit cycles.

    Notes
    -----
    (a) the limit cycles (xᵢ,ₙ, vᵢ,ₙ) of the first modes (up to three), each on
    its own axes, since mode 2 is often far smaller than mode 1; (b) the profile
    u(ξ) = Σ xᵢψᵢ(ξ) (eq. (4)) at the sample of largest tip deflection in the
    tail, with each modal contribution dashed and the sum solid.
    """
    n_modes = x.shape[1]
    shown = min(n_modes, 3)
    xs, vs = x[-tail:], v[-tail:]
    fig = plt.figure(figsize=(4.0 * (shown + 1.3), 4.2), layout="constrained")
    grid = fig.add_gridspec(1, shown + 1, width_ratios=[1] * shown + [1.5])
    for i in range(shown):
        ax = fig.add_subplot(grid[0, i])
        ax.plot(xs[:, i], vs[:, i], ".", ms=1.5, color=_COLORS[i % 4])
        ax.set_xlabel(rf"$x_{{{i + 1},n}}$")
        ax.set_ylabel(rf"$v_{{{i + 1},n}}$")
        ax.set_title(f"(a{i + 1}) limit cycle of mode {i + 1}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.ticklabel_format(style="sci", scilimits=(-2, 2))
        ax.grid(alpha=0.3)
    xi = np.linspace(0.0, 1.0, 201)
    psi = mode_shapes(xi, n_modes)
    tip = xs @ mode_shapes(1.0, n_modes)
    k = int(np.argmax(np.abs(tip)))
    ax = fig.add_subplot(grid[0, shown])
    ax.plot(xi, xs[k] @ psi, "k-", lw=2.5, label="beam u(ξ)")
    for i in range(n_modes):  # dashed on top, so that a mode close to the sum stays visible
        ax.plot(xi, xs[k, i] * psi[i], "--", lw=1.5, color=_COLORS[i % 4], zorder=3,
                label=f"mode {i + 1}")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("ξ (0 = clamp, 1 = tip)")
    ax.set_ylabel("u(ξ)")
    ax.set_title("(b) beam profile at the largest tip deflection")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
