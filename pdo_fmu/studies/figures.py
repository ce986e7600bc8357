"""Figures in the style of the paper's Figs. 4–5: limit cycles, the beam profile, sweeps.

Every quantity drawn is dimensionless (eq. (3): τ in units of the beam's time
scale, deflections and modal coordinates in the normalisation of eqs. (4)–(5)),
and the axes say so. The figures are built on :class:`matplotlib.figure.Figure`
objects rendered by the Agg canvas: no pyplot, no global backend switch, nothing
needs a display. PNGs are written without the "Software" metadata so that the
same data give the same file (docs/gallery, ``make gallery``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from numpy.typing import NDArray

from ..core.modes import mode_shapes
from .files import atomic_write

__all__ = ["plot_limit_cycles_and_profile", "plot_sweep", "plot_spectrum", "plot_tip_motion",
           "plot_offset_sweep", "animate_profile", "plot_staircase", "plot_allan", "case_label",
           "TAU_LABEL"]

_COLORS = ["tab:blue", "tab:red", "tab:green", "tab:purple"]
#: the time axis of every figure (eq. (3))
TAU_LABEL = "τ (dimensionless, eq. (3))"
_XI_LABEL = "ξ (0 = clamp, 1 = tip)"
_U_LABEL = "u(ξ) (dimensionless, eq. (4))"


def case_label(p, with_f1: bool = True) -> str:
    """The loop's parameters for a figure title: M, f₁, γ, L, σ, ξs, ξa (eq. (3) units).

    ``with_f1=False`` leaves f₁ out (a sweep varies it).
    """
    f1 = f"f₁ = {p.f1:.4g}, " if with_f1 else ""
    gamma = (f"γ = {p.gamma:g}" if isinstance(p.gamma, float)
             else "γᵢ = " + ", ".join(f"{g:g}" for g in p.gamma))
    extra = "".join(text for on, text in (
        (getattr(p, "pulse_width", 0.0) > 0.0, f", δ = {getattr(p, 'pulse_width', 0.0):g}"),
        (getattr(p, "offset", 0.0) != 0.0, f", y₀ = {getattr(p, 'offset', 0.0):g}")) if on)
    return (f"M = {p.n_modes}, {f1}{gamma}, L = {p.L}, σ = {p.sigma:+d}, "
            f"ξs = {p.xi_s:g}, ξa = {p.xi_a:g}{extra}")


def _figure(**kwargs: object) -> Figure:
    """A Figure on its own Agg canvas (independent of pyplot and of MPLBACKEND)."""
    fig = Figure(**kwargs)  # type: ignore[arg-type]
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | Path, dpi: int = 100) -> Path:
    """Write ``fig`` as a PNG (the folder must exist or is created) with fixed metadata.

    Atomic (:func:`pdo_fmu.studies.files.atomic_write`): a failed write (a full disk,
    Ctrl-C) leaves neither a partial PNG nor a temporary file.
    """
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(out, lambda fh: fig.savefig(fh, format="png", dpi=dpi,
                                             metadata={"Software": None}))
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
    fig = _figure(figsize=(3.4 * max(shown, n_instants) + 0.5, 7.4), layout="constrained")
    top = fig.add_gridspec(2, 1, height_ratios=[1.15, 1])
    row_a = top[0].subgridspec(1, shown)
    row_b = top[1].subgridspec(1, n_instants)
    for i in range(shown):
        ax = fig.add_subplot(row_a[0, i])
        ax.plot(xs[:, i], vs[:, i], ".", ms=1.5, color=_COLORS[i % 4])
        ax.set_xlabel(rf"$x_{{{i + 1},n}}$ (dimensionless)")
        ax.set_ylabel(rf"$v_{{{i + 1},n}}$ (dimensionless, eq. (13))")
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
        ax.set_xlabel(_XI_LABEL)
        if j == 0:
            ax.set_ylabel(_U_LABEL)
            ax.legend(loc="lower left", fontsize=8)
        ax.set_title(f"(b{j + 1}) profile at sample n = N−{len(xs) - 1 - k}", fontsize=10)
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def plot_sweep(result, path: str | Path, title: str) -> Path:
    """A₂/A₁ and the amplitudes over f₁, the loop states and the energy rule's gain bands.

    Shaded: where the linear gain of mode 1 (blue) or mode 2 (red) is positive,
    σψᵢ(ξa)ψᵢ(ξs) sin(2πfᵢ(L+1)) > 0 (eq. (E4) of pdo_fmu.physics.energy): only
    there can that mode grow. (a) the mode ratio, drawn only where the loop
    oscillates (a latched or chattering loop has no dominant mode,
    docs/design.md §4); grey ticks mark f₁ where the starts disagree
    (bistable). (b) the amplitudes of the first start and a strip with its loop
    state at every f₁. Legends sit outside the axes, so no data is covered.
    """
    from .analysis import STATES

    f1 = result.f1
    n_modes = result.amplitude.shape[2]
    fig = _figure(figsize=(12.5, 7.5), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for ax in (ax1, ax2):
        for i in range(min(n_modes, 2)):
            ax.fill_between(f1, 0, 1, where=result.growth[:, i] > 0, color=_COLORS[i],
                            alpha=0.10, step="mid", transform=ax.get_xaxis_transform(),
                            label=f"mode {i + 1} gain > 0 (energy rule)" if ax is ax1 else None)
        ax.grid(alpha=0.3, which="both")
    oscillating = result.state == STATES.index("oscillating")
    if n_modes > 1:
        styles = ["-", "--", ":", "-."]
        for s, x0 in enumerate(result.starts):
            a = result.amplitude[s]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(oscillating[s] & (a[:, 0] > 0), a[:, 1] / a[:, 0], np.nan)
            ax1.semilogy(f1, ratio, styles[s % 4], color="k" if s == 0 else f"C{s + 2}", lw=1.2,
                         label=f"start x0 = ({', '.join(f'{v:g}' for v in x0)})")
        ax1.axhline(1.0, color="0.3", lw=0.8)
        ax1.set_ylabel("A₂ / A₁ (oscillating points)")
        bad = ~result.agree
        if np.any(bad):
            ax1.plot(f1[bad], np.full(bad.sum(), 0.97), "|", color="0.35", ms=8,
                     transform=ax1.get_xaxis_transform(), label="starts disagree")
        ax1.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        ax1.set_title("(a) mode ratio where the loop oscillates; above 1: mode 2 dominates")
    for i in range(n_modes):
        ax2.semilogy(f1, result.amplitude[0, :, i], color=_COLORS[i % 4], lw=1.2,
                     label=f"A{i + 1}")
    for k, (name, marker, color) in enumerate((("oscillating", "s", "tab:green"),
                                                ("latched", "v", "0.2"),
                                                ("chattering", "x", "tab:orange"))):
        hit = result.state[0] == STATES.index(name)
        if np.any(hit):
            ax2.plot(f1[hit], np.full(hit.sum(), 0.025 + 0.035 * k), marker, color=color,
                     ms=3, ls="none", transform=ax2.get_xaxis_transform(),
                     label=f"loop {name} ({hit.sum()} of {len(f1)})")
    ax2.set_ylabel("amplitude (half peak-to-peak,\ndimensionless)")
    ax2.set_xlabel("f₁ (mode-1 cycles per sample)")
    ax2.set_title("(b) steady-state amplitudes and loop state, first start")
    ax2.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def plot_offset_sweep(result, path: str | Path, title: str) -> Path:
    """The comparator-offset sweep (:func:`pdo_fmu.studies.sweep.offset_sweep`).

    (a) from rest and (b) from the running y₀ = 0 oscillation: the outcome at each f₁
    (mode 1 or 2 dominant, latched, chattering) against the offset as a fraction of the
    sensed amplitude (log axis, fractions > 0), with the latch level R/Ā of eq. (E8)
    in (a) and the limit |q| = ½ of eq. (E9) in (b); (c) the amplitude of the dominant
    mode over its y₀ = 0 value against the fraction (median and range over the f₁ that
    still oscillate) with eq. (E9).
    """
    from matplotlib.colors import ListedColormap

    from ..physics.energy import offset_amplitude_factor
    from .analysis import STATES

    f1 = np.asarray(result.f1)
    keep = result.fractions > 0
    fr = result.fractions[keep]
    if fr.size == 0:  # the panels' log axis has nothing to show (offset_sweep.json has it)
        fig = _figure(figsize=(8.0, 3.0), layout="constrained")
        ax = fig.add_subplot(1, 1, 1)
        ax.set_axis_off()
        ax.text(0.5, 0.5, "no offset fraction > 0: nothing on the log axis of this figure\n"
                f"(fractions {', '.join(f'{v:g}' for v in result.fractions)}: their loop "
                "states are in offset_sweep.json)", ha="center", va="center")
        fig.suptitle(title)
        return _save(fig, path)
    # outcome codes: 0 mode 1, 1 mode 2, 2 higher mode, 3 latched, 4 chattering
    dom, state = result.dominant[keep], result.state[keep]
    code = np.where(state == STATES.index("latched"), 3,
                    np.where(state == STATES.index("chattering"), 4,
                             np.clip(dom - 1, 0, 2))).astype(float)
    cmap = ListedColormap(["tab:blue", "tab:red", "tab:green", "0.25", "tab:orange"])
    names = ["mode 1 dominates", "mode 2 dominates", "higher mode dominates", "latched",
             "chattering"]
    # cell edges: midpoints in log(fraction) and in f1
    lf = np.log(fr)
    ye = np.exp(np.concatenate([[lf[0] - 0.5 * (lf[1] - lf[0]) if lf.size > 1 else lf[0] - 0.5],
                                0.5 * (lf[1:] + lf[:-1]),
                                [lf[-1] + 0.5 * (lf[-1] - lf[-2]) if lf.size > 1
                                 else lf[-1] + 0.5]]))
    xe = np.concatenate([[f1[0] - 0.5 * (f1[1] - f1[0])], 0.5 * (f1[1:] + f1[:-1]),
                         [f1[-1] + 0.5 * (f1[-1] - f1[-2])]]) if f1.size > 1 else \
        np.array([f1[0] - 0.005, f1[0] + 0.005])
    fig = _figure(figsize=(12.5, 10.0), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1)
    rest, running = 0, len(result.labels) - 1
    for ax, s, label in ((ax1, rest, "(a) from " + result.labels[rest]),
                         (ax2, running, "(b) from the running oscillation")):
        ax.pcolormesh(xe, ye, code[:, s], cmap=cmap, vmin=-0.5, vmax=4.5, shading="flat")
        ax.set_yscale("log")
        ax.set_ylabel("offset y₀ / sensed amplitude")
        ax.set_xlabel("f₁ (mode-1 cycles per sample)")
        ax.set_title(label)
    with np.errstate(divide="ignore", invalid="ignore"):
        ax1.plot(f1, result.rest_latch / result.sensed_amplitude, "--", color="gold", lw=1.8,
                 label="latch level R/Ā from rest, eq. (E8): latched above")
    ax1.set_ylim(ye[0], ye[-1])
    ax2.axhline(0.5, color="gold", ls="--", lw=1.8, label="|q| = ½: no oscillation above, eq. (E9)")
    ax2.set_ylim(ye[0], ye[-1])
    for k, name in enumerate(names):
        if np.any(code == k):
            ax1.plot([], [], "s", color=cmap(k), ms=9, label=name)
    for ax in (ax1, ax2):
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    # (c) amplitude of the dominant mode relative to y₀ = 0, running start
    ref = int(np.argmin(np.abs(result.fractions)))
    a0 = result.amplitude[ref, running]  # (P, M)
    d0 = np.argmax(a0, axis=1)
    ratios = []
    for k in np.flatnonzero(keep):
        with np.errstate(divide="ignore", invalid="ignore"):  # a0 = 0 where y₀ = 0 latches
            a = (result.amplitude[k, running][np.arange(f1.size), d0]
                 / a0[np.arange(f1.size), d0])
        ok = (result.state[k, running] == STATES.index("oscillating")) & np.isfinite(a)
        ratios.append(a[ok] if np.any(ok) else np.array([np.nan]))
    med = [float(np.median(r)) for r in ratios]  # nan where nothing oscillates
    ax3.plot(fr, med, "ko", label="median over f₁ (oscillating points)")
    ax3.vlines(fr, [float(r.min()) for r in ratios], [float(r.max()) for r in ratios],
               color="k", lw=1, label="range over f₁")
    q = np.geomspace(max(fr.min(), 1e-4), 0.5, 200)
    ax3.plot(q, offset_amplitude_factor(q), "-", color="tab:purple",
             label="eq. (E9): √((1 + √(1 − 4q²))/2)")
    ax3.set_xscale("log")
    ax3.set_xlim(ye[0], ye[-1])
    ax3.set_xlabel("offset y₀ / sensed amplitude q")
    ax3.set_ylabel("A(y₀) / A(0), dominant mode")
    ax3.set_title("(c) amplitude of the running oscillation against the offset")
    ax3.grid(alpha=0.3, which="both")
    ax3.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def plot_spectrum(freq, power, mode_aliases, sample_ratios, path: str | Path,
                  title: str) -> Path:
    """Power spectral density of the bitstream, the modes' (aliased) frequencies marked.

    Each mode's alias (its sample ratio fᵢ folded into 0 … ½) is marked by a
    triangle in a row above the whole spectrum, never on a line itself.
    """
    freq, power = np.asarray(freq, dtype=float), np.asarray(power, dtype=float)
    fig = _figure(figsize=(10, 4.8), layout="constrained")
    ax = fig.add_subplot()
    lines = bool(np.any(power > 0))
    if lines:
        ax.semilogy(freq, power, color="k", lw=0.8)
    else:  # constant bits (a latched loop): nothing to draw on a log axis
        ax.set_yscale("log")
        ax.text(0.25, 1.0, "latched (constant bits): no spectrum line", ha="center",
                va="center")
    floor = power[power > 0].min() if lines else 0.1
    top = power.max() if lines else 1.0
    for i, (a, f) in enumerate(zip(mode_aliases, sample_ratios, strict=True)):
        ax.plot([a], [top * 8.0], "v", color=_COLORS[i % 4], ms=9,
                label=f"mode {i + 1}: f{i + 1} = {f:.4f} -> {a:.4f}")
    ax.set_ylim(floor, top * 40.0)
    ax.set_xlim(0, 0.5)
    ax.set_xlabel("frequency (cycles per sample)")
    ax.set_ylabel("power spectral density of the bits")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              title="sample ratio -> alias in 0..1/2")
    ax.set_title(title, fontsize=10)
    return _save(fig, path)


def plot_tip_motion(t, u_tip, impulse, path: str | Path, title: str) -> Path:
    """u_tip(τ) between and at the pulses (communication step Ts/k), pulses marked."""
    fig = _figure(figsize=(11, 4.2), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(t, u_tip, "-", color="tab:blue", lw=1.2, label="u_tip(τ)")
    for sign, marker, color in ((1, "^", "tab:green"), (-1, "v", "tab:red")):
        hit = np.sign(impulse) == sign
        ax.plot(t[hit], u_tip[hit], marker, color=color, ms=6, ls="none",
                label=f"pulse J {'>' if sign > 0 else '<'} 0")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_xlabel(TAU_LABEL)
    ax.set_ylabel("tip deflection u(1, τ)\n(dimensionless, eq. (4))")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.set_title(title)
    return _save(fig, path)


def animate_profile(t, x, path: str | Path, title: str, fps: int = 20,
                    progress: Callable[[int, int], None] | None = None) -> Path:
    """GIF of the beam profile u(ξ, τ) = Σ xᵢ(τ)ψᵢ(ξ) (eq. (4)), one frame per row of ``x``.

    The axes are drawn once; each frame restores that background and redraws
    only the line and the time label (blitting), ~1 ms a frame instead of a
    full constrained-layout draw (~100 ms).

    Parameters
    ----------
    t : ndarray, shape (F,)
        Dimensionless times τ of the frames.
    x : ndarray, shape (F, M)
        Modal positions at those times.
    path : str or Path
        GIF file to write.
    title : str
        Figure title.
    fps : int
        Frames per second of the GIF.
    progress : callable, optional
        Called as ``progress(done, total)`` after each frame (a progress bar).
    """
    from PIL import Image

    xi = np.linspace(0.0, 1.0, 101)
    psi = mode_shapes(xi, x.shape[1])
    u = np.asarray(x) @ psi
    lim = 1.1 * max(np.abs(u).max(), 1e-300)
    fig = _figure(figsize=(6, 3.6), dpi=100, layout="constrained")
    canvas = fig.canvas
    ax = fig.add_subplot()
    (line,) = ax.plot(xi, u[0], "k-", lw=2, animated=True)
    label = ax.text(0.02, 0.92, "", transform=ax.transAxes, animated=True)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel(_XI_LABEL)
    ax.set_ylabel(_U_LABEL)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=9)
    canvas.draw()  # layout once; the animated artists are left out of the background
    fig.set_layout_engine("none")
    background = canvas.copy_from_bbox(fig.bbox)
    frames = []
    for k in range(len(u)):
        canvas.restore_region(background)
        line.set_ydata(u[k])
        label.set_text(f"τ = {t[k]:.3f}")
        ax.draw_artist(line)
        ax.draw_artist(label)
        rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())
        if not frames:  # one palette for all frames, from the first (same colours throughout)
            frames.append(rgb.quantize(colors=64, method=Image.Quantize.MEDIANCUT))
        else:
            frames.append(rgb.quantize(palette=frames[0], dither=Image.Dither.NONE))
        if progress is not None:
            progress(k + 1, len(u))
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=round(1000 / fps),
                   loop=0, optimize=False)
    return out


def plot_staircase(result: dict, path: str | Path, title: str, label_widest: int = 8) -> Path:
    """The pulling and locking staircase over f₁ (studies.readout.staircase).

    (a) the pulling f_osc − fᵢ of the dominant mode's rotation number (folded rotation
    minus folded fᵢ), locked points marked; (b) the responsivity d f_osc/d f₁: about
    ν² ≈ 1 (mode 1) or 6.27 (mode 2) off the plateaus and 0 on them. The widest plateaus
    of short period (q ≤ 100, more than one grid point) are labelled p/q.
    """
    f1 = np.asarray(result["f1"], dtype=float)
    pull = np.asarray(result["pulling"], dtype=float)
    dom = np.asarray(result["dominant_mode"])
    locked = np.array([lk is not None and lk[0] != 0 for lk in result["locked"]])
    fig = _figure(figsize=(11, 7), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    for i in sorted(set(dom.tolist())):
        on = dom == i
        ax1.plot(f1[on], pull[on], ".", ms=2.5, color=_COLORS[(i - 1) % 4],
                 label=f"mode {i} dominant")
        ax2.plot(f1[on], np.asarray(result["responsivity"])[on], ".", ms=2.5,
                 color=_COLORS[(i - 1) % 4])
    if np.any(locked):
        ax1.plot(f1[locked], pull[locked], "o", mfc="none", ms=4, color="k", lw=0.5,
                 label="locked (bits periodic): f_osc = p/q")
    # label the plateaus wider than one grid step, of short periods (the others crowd)
    wide = [q for q in result["plateaus"] if q["points"] > 1 and q["q"] <= 100]
    for plateau in wide[:label_widest]:
        mid = 0.5 * (plateau["f1_min"] + plateau["f1_max"])
        k = int(np.argmin(np.abs(f1 - mid)))
        ax1.annotate(f"{plateau['p']}/{plateau['q']}", (f1[k], pull[k]), fontsize=7,
                     xytext=(0, 6), textcoords="offset points", ha="center")
    ax1.axhline(0.0, color="0.3", lw=0.8)
    ax1.set_ylabel("pulling: rotation number − fᵢ\n(cycles per sample)")
    ax1.set_title("(a) the bitstream's frequency against the dominant mode's")
    ax1.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax2.set_ylabel("responsivity d f_osc / d f₁")
    ax2.set_xlabel("f₁ (mode-1 cycles per sample)")
    ax2.set_title("(b) 0 on a plateau: the sensor does not respond there")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    return _save(fig, path)


def plot_allan(adev: dict, path: str | Path, title: str, ts: float | None = None) -> Path:
    """σ_y(τ) of the read-outs (studies.readout.allan), the thermal white-FM line beside.

    τ in samples, or in seconds when ``ts`` (the sampling period in s) is given.
    """
    tau = np.asarray(adev["tau"], dtype=float) * (1.0 if ts is None else ts)
    fig = _figure(figsize=(8.5, 5.5), layout="constrained")
    ax = fig.add_subplot()
    for key, style, label in (("modal", "o-", "modal phase (ideal read-out, map state)"),
                              ("bits", "s-", "demodulated bits"),
                              ("count", "^-", "sign-change count")):
        if adev.get(key) is not None:
            ax.loglog(tau, adev[key], style, ms=4, lw=1.2, label=label)
    if "thermal" in adev:
        ax.loglog(tau, adev["thermal"], "k--", lw=1.0,
                  label="thermal limit √(D/τ)/(2π f_osc) (model §12)")
    ax.set_xlabel("τ (s)" if ts is not None else "τ (samples)")
    ax.set_ylabel("overlapping Allan deviation σ_y(τ)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    return _save(fig, path)
