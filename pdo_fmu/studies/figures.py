"""Figures in the style of the paper's Figs. 4–5: limit cycles and the beam profile."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display needed

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from ..core.modes import mode_shapes  # noqa: E402

__all__ = ["plot_limit_cycles_and_profile", "plot_sweep", "plot_spectrum", "plot_tip_motion",
           "animate_profile"]

_COLORS = ["tab:blue", "tab:red", "tab:green", "tab:purple"]


def _save(fig, path: str | Path) -> Path:  # noqa: ANN001 - a matplotlib Figure
    """Write ``fig`` as a PNG (creating the folder) and close it."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_limit_cycles_and_profile(
    x: NDArray[np.float64],
    v: NDArray[np.float64],
    path: str | Path,
    title: str,
    tail: int = 4000,
    n_instants: int = 4,
) -> Path:
    """Save a figure like the paper's Figs. 4–5 and return its path.

    Parameters
    ----------
    x, v : ndarray, shape (N+1, M)
        Modal positions and map velocities (eq. (13), post-pulse) per sample.
    path : str or Path
        PNG file to write.
    title : str
        Figure title (parameters of the case).
    tail : int
        Number of final samples drawn in the limit cycles.
    n_instants : int
        Number of instants shown in (b), spread over one period of the dominant
        mode at the end of the run.

    Notes
    -----
    Top row (a): the limit cycles (xᵢ,ₙ, vᵢ,ₙ) of the first modes (up to three),
    each on its own axes, since mode 2 is often far smaller than mode 1.
    Bottom row (b): the profile u(ξ) = Σ xᵢψᵢ(ξ) (eq. (4)) at ``n_instants``
    sampling instants, each modal contribution dashed and the sum solid, on a
    common scale.
    """
    n_modes = x.shape[1]
    shown = min(n_modes, 3)
    xs, vs = x[-tail:], v[-tail:]
    fig = plt.figure(figsize=(3.4 * max(shown, n_instants) + 0.5, 7.4), layout="constrained")
    top = fig.add_gridspec(2, 1, height_ratios=[1.15, 1])
    row_a = top[0].subgridspec(1, shown)
    row_b = top[1].subgridspec(1, n_instants)
    for i in range(shown):
        ax = fig.add_subplot(row_a[0, i])
        ax.plot(xs[:, i], vs[:, i], ".", ms=1.5, color=_COLORS[i % 4])
        ax.set_xlabel(rf"$x_{{{i + 1},n}}$")
        ax.set_ylabel(rf"$v_{{{i + 1},n}}$")
        amp = 0.5 * np.ptp(xs[:, i])
        ax.set_title(f"(a{i + 1}) limit cycle of mode {i + 1} (A{i + 1} = {amp:.3g})")
        ax.set_aspect("equal", adjustable="datalim")
        ax.ticklabel_format(style="sci", scilimits=(-2, 2))
        ax.grid(alpha=0.3)
    xi = np.linspace(0.0, 1.0, 201)
    psi = mode_shapes(xi, n_modes)
    amps = 0.5 * np.ptp(xs, axis=0)
    dom = int(np.argmax(amps))
    # one period of the dominant mode, in samples (its rotation per sample is ~ its angle step)
    angle = np.unwrap(np.arctan2(vs[:, dom], xs[:, dom]))
    step = abs(np.median(np.diff(angle[-200:]))) or np.pi / 2
    period = int(np.clip(round(2 * np.pi / step), n_instants, len(xs)))
    picks = len(xs) - 1 - np.linspace(0, period - 1, n_instants).round().astype(int)[::-1]
    u_all = xs[picks] @ psi
    lim = 1.1 * max(np.abs(u_all).max(), np.abs(xs[picks][:, :, None] * psi).max())
    for j, k in enumerate(picks):
        ax = fig.add_subplot(row_b[0, j])
        ax.plot(xi, xs[k] @ psi, "k-", lw=2.5, label="beam u(ξ)")
        for i in range(n_modes):  # dashed on top, so that a mode close to the sum stays visible
            ax.plot(xi, xs[k, i] * psi[i], "--", lw=1.5, color=_COLORS[i % 4], zorder=3,
                    label=f"mode {i + 1}")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_ylim(-lim, lim)
        ax.set_xlabel("ξ (0 = clamp, 1 = tip)")
        if j == 0:
            ax.set_ylabel("u(ξ)")
            ax.legend(loc="lower left", fontsize=8)
        ax.set_title(f"(b{j + 1}) profile at sample n = N−{len(xs) - 1 - k}", fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def plot_sweep(result, path: str | Path, title: str) -> Path:  # noqa: ANN001 - SweepResult
    """A₂/A₁ and the amplitudes over f₁ with the energy rule's gain bands shaded.

    Shaded: where the linear gain of mode 1 (blue) or mode 2 (red) is positive,
    σψᵢ(ξa)ψᵢ(ξs) sin(2πfᵢ(L+1)) > 0 (eq. (E4) of pdo_fmu.energy): only there can
    that mode grow. Grey ticks on top mark f₁ where the starts disagree (bistable).
    """
    f1 = result.f1
    n_modes = result.amplitude.shape[2]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(11, 7.5), sharex=True, layout="constrained")
    for ax in (ax1, ax2):
        for i in range(min(n_modes, 2)):
            ax.fill_between(f1, 0, 1, where=result.growth[:, i] > 0, color=_COLORS[i],
                            alpha=0.10, step="mid", transform=ax.get_xaxis_transform(),
                            label=f"mode {i + 1} gain > 0 (energy rule)" if ax is ax1 else None)
        ax.grid(alpha=0.3, which="both")
    if n_modes > 1:
        styles = ["-", "--", ":", "-."]
        for s, x0 in enumerate(result.starts):
            a = result.amplitude[s]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(a[:, 0] > 0, a[:, 1] / a[:, 0], np.nan)
            ax1.semilogy(f1, ratio, styles[s % 4], color="k" if s == 0 else f"C{s + 2}", lw=1.2,
                         label=f"start x0 = ({', '.join(f'{v:g}' for v in x0)})")
        ax1.axhline(1.0, color="0.3", lw=0.8)
        ax1.set_ylabel("A₂ / A₁")
        bad = ~result.agree
        if np.any(bad):
            ax1.plot(f1[bad], np.full(bad.sum(), 0.97), "|", color="0.35", ms=8,
                     transform=ax1.get_xaxis_transform(), label="starts disagree")
        ax1.legend(loc="lower right", fontsize=8)
        ax1.set_title("(a) mode ratio; above 1: mode 2 dominates")
    for i in range(n_modes):
        ax2.semilogy(f1, result.amplitude[0, :, i], color=_COLORS[i % 4], lw=1.2,
                     label=f"A{i + 1}")
    quiet = result.state[0] != 0
    if np.any(quiet):
        ax2.plot(f1[quiet], np.full(quiet.sum(), 0.03), "v", color="0.4", ms=3,
                 transform=ax2.get_xaxis_transform(), label="not oscillating")
    ax2.set_ylabel("amplitude (half peak-to-peak)")
    ax2.set_xlabel("f₁ (mode-1 cycles per sample)")
    ax2.set_title("(b) steady-state amplitudes, first start")
    ax2.legend(loc="lower right", fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def plot_spectrum(freq, power, mode_aliases, sample_ratios, path: str | Path, title: str) -> Path:  # noqa: ANN001
    """Power spectral density of the bitstream, the modes' (aliased) frequencies marked."""
    fig, ax = plt.subplots(figsize=(10, 4.8), layout="constrained")
    ax.semilogy(freq, power, color="k", lw=0.8)
    for i, (a, f) in enumerate(zip(mode_aliases, sample_ratios, strict=True)):
        ax.axvline(a, ls="--", color=_COLORS[i % 4], lw=1.2,
                   label=f"mode {i + 1}: f{i + 1} = {f:.4f} -> {a:.4f}")
    ax.set_xlim(0, 0.5)
    ax.set_xlabel("frequency (cycles per sample)")
    ax.set_ylabel("power spectral density of the bits")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper right", title="sample ratio -> alias in 0..1/2")
    ax.set_title(title)
    return _save(fig, path)


def plot_tip_motion(t, u_tip, impulse, path: str | Path, title: str) -> Path:  # noqa: ANN001
    """u_tip(τ) between and at the pulses (communication step Ts/k), pulses marked."""
    fig, ax = plt.subplots(figsize=(11, 4.2), layout="constrained")
    ax.plot(t, u_tip, "-", color="tab:blue", lw=1.2, label="u_tip(τ)")
    for sign, marker, color in ((1, "^", "tab:green"), (-1, "v", "tab:red")):
        hit = np.sign(impulse) == sign
        ax.plot(t[hit], u_tip[hit], marker, color=color, ms=6, ls="none",
                label=f"pulse J {'>' if sign > 0 else '<'} 0")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel("τ (dimensionless time)")
    ax.set_ylabel("tip deflection u(1, τ)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title)
    return _save(fig, path)


def animate_profile(t, x, path: str | Path, title: str, fps: int = 20) -> Path:  # noqa: ANN001
    """GIF of the beam profile u(ξ, τ) = Σ xᵢ(τ)ψᵢ(ξ) over the given frames."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    xi = np.linspace(0.0, 1.0, 101)
    psi = mode_shapes(xi, x.shape[1])
    u = x @ psi
    lim = 1.1 * max(np.abs(u).max(), 1e-300)
    fig, ax = plt.subplots(figsize=(6, 3.6), layout="constrained")
    (line,) = ax.plot(xi, u[0], "k-", lw=2)
    label = ax.text(0.02, 0.92, "", transform=ax.transAxes)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("ξ (0 = clamp, 1 = tip)")
    ax.set_ylabel("u(ξ)")
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)

    def frame(k: int):  # noqa: ANN202
        line.set_ydata(u[k])
        label.set_text(f"τ = {t[k]:.3f}")
        return line, label

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    FuncAnimation(fig, frame, frames=len(t), blit=True).save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return out
