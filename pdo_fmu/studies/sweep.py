"""Mode dominance over the sampling ratio f₁, from the batch map (``pdo-fmu sweep``).

For every f₁ of a grid and every initial condition ("start"), the closed-form
map of eq. (13) runs long enough for several decay times 1/(1 − α) and the
steady-state amplitude of each mode is read as half its peak-to-peak over the
final window (docs/design.md §4). The loop state tells a sustained oscillation from a
latched (constant bits) or chattering (ζ-level) loop. The PDO can be bistable:
which mode wins may depend on the start, so a sweep over several starts marks
the f₁ where they disagree. The linear gain bands of the energy rule
(:mod:`pdo_fmu.physics.energy`, eq. (E4); (E6) with a finite pulse, per-mode αᵢ
with one γᵢ per mode) are returned for shading. The base parameters carry the
pulse width δ, the γᵢ and the comparator offset y₀ into every point.

:func:`offset_sweep` repeats the sweep with a comparator offset that is a given
fraction of each point's own sensed amplitude at y₀ = 0 (docs/model.md §10.3,
docs/findings/offset.md): how a few % shift the mode-dominance map and where
the loop latches.
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..core.limits import default_x0
from ..core.validation import check_int, check_real
from ..physics.energy import growth_indicator
from ..physics.params import PDOParams
from ..physics.pdo_map import MAX_STEPS, iterate_map_batch
from .analysis import STATES, loop_state
from .files import atomic_write

__all__ = ["SweepResult", "sweep", "run_sweep", "OffsetSweepResult", "offset_sweep",
           "run_offset_sweep", "STATES", "DEFAULT_STEPS", "DEFAULT_F1_MIN", "DEFAULT_F1_MAX",
           "DEFAULT_POINTS", "default_starts", "SWEEP_FILES", "OFFSET_SWEEP_FILES"]

#: samples per run: several decay times 1/(1−α) for f₁ ≳ 0.02 at γ = 0.005
DEFAULT_STEPS = 200_000
#: the f₁ grid of ``pdo-fmu sweep`` (inside the band 0 < f₁ < ½ of mode 1)
DEFAULT_F1_MIN, DEFAULT_F1_MAX, DEFAULT_POINTS = 0.001, 0.499, 500
#: the files :func:`run_sweep` and :func:`run_offset_sweep` write into their folder
SWEEP_FILES = ("sweep.csv", "sweep.npz", "sweep.png")
OFFSET_SWEEP_FILES = ("offset_sweep.png", "offset_sweep.json")


def default_starts(n_modes: int) -> list[tuple[float, ...]]:
    """The two default starts: at rest and the default start ``default_x0`` (1e−3, 0, …).

    The PDO can be bistable (the paper's f₁ = 0.024 case): from rest the
    quantiser's sgn(0) = +1 fires the first pulse, from (1e−3, 0, …) mode 1
    has a head start.
    """
    return [(0.0,) * n_modes, tuple(default_x0(n_modes))]


@dataclass(frozen=True)
class SweepResult:
    """Amplitudes per start, f₁ and mode.

    Attributes
    ----------
    f1 : ndarray, shape (P,)
    starts : list of tuple
        The initial modal positions x₀ of each start (velocities 0).
    amplitude : ndarray, shape (S, P, M)
        Half peak-to-peak of xᵢ over the final window.
    dominant : ndarray of int, shape (S, P)
        1-based dominant mode where the loop oscillates, 0 elsewhere (a latched
        or chattering loop has no dominant mode, docs/design.md §4).
    state : ndarray of int, shape (S, P)
        Index into :data:`STATES`.
    growth : ndarray, shape (P, M)
        σψᵢ(ξa)ψᵢ(ξs) sin(2πfᵢ(L+1)): mode i can grow where > 0 (energy rule).
    base : PDOParams
        The parameters shared by all points (f₁ and x₀ vary).
    n_steps, window : int
    """

    f1: NDArray[np.float64]
    starts: list[tuple[float, ...]]
    amplitude: NDArray[np.float64]
    dominant: NDArray[np.int64]
    state: NDArray[np.int64]
    growth: NDArray[np.float64]
    base: PDOParams
    n_steps: int
    window: int

    @property
    def agree(self) -> NDArray[np.bool_]:
        """Where every start ends with the same dominant mode and loop state, shape (P,)."""
        return np.all(self.dominant == self.dominant[0], axis=0) & np.all(
            self.state == self.state[0], axis=0)

    def to_csv(self, path: str | Path) -> Path:
        """One row per (start, f₁): amplitudes, ratio A₂/A₁, dominant mode, state, gains.

        The dominant mode is "-" where the loop does not oscillate.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        m = self.amplitude.shape[2]

        def write(fh: Any) -> None:
            w = csv.writer(fh)
            w.writerow(["start", "x0", "f1"] + [f"A{i + 1}" for i in range(m)]
                       + ["A2_over_A1", "dominant_mode", "loop_state", "starts_agree"]
                       + [f"growth{i + 1}" for i in range(m)])
            for s, x0 in enumerate(self.starts):
                for j, f in enumerate(self.f1):
                    a = self.amplitude[s, j]
                    ratio = a[1] / a[0] if m > 1 and a[0] > 0 else float("nan")
                    w.writerow([s + 1, ";".join(repr(v) for v in x0), repr(float(f)),
                                *(repr(float(v)) for v in a), repr(float(ratio)),
                                int(self.dominant[s, j]) or "-", STATES[self.state[s, j]],
                                int(self.agree[j]), *(repr(float(g)) for g in self.growth[j])])

        return atomic_write(path, write, mode="w", newline="")

    def to_npz(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        return atomic_write(path, lambda fh: np.savez(
            fh, f1=self.f1, starts=np.array(self.starts), amplitude=self.amplitude,
            dominant=self.dominant, state=self.state, growth=self.growth, agree=self.agree,
            states=np.array(STATES)))

    @property
    def decay_times(self) -> NDArray[np.float64]:
        """Decay times 1/(1 − α) covered by the run at each f₁, shape (P,).

        Fewer than ~5 means the amplitudes may not have settled (small f₁:
        Ts and so 1 − α ≈ γTs/2 are small); run more steps there.
        """
        ts = np.array([self.base.replace(f1=float(f)).Ts for f in self.f1])
        # the slowest-decaying mode (smallest γᵢ) sets the settling time
        return self.n_steps * -np.expm1(-0.5 * float(self.base.gamma_modes.min()) * ts)

    def summary(self) -> dict[str, object]:
        """Counts per loop state, then per dominant mode among the oscillating points.

        Both for the first start; ``dominant_counts_oscillating_first_start``
        sums to ``states_first_start["oscillating"]``.
        """
        oscillating = self.state[0] == STATES.index("oscillating")
        counts = {f"mode_{i + 1}": int(np.count_nonzero(oscillating & (self.dominant[0] == i + 1)))
                  for i in range(self.amplitude.shape[2])}
        return {
            "points": len(self.f1), "starts": [list(s) for s in self.starts],
            "n_steps": self.n_steps, "window": self.window,
            "states_first_start": {name: int(np.count_nonzero(self.state[0] == k))
                                   for k, name in enumerate(STATES)},
            "dominant_counts_oscillating_first_start": counts,
            "disagreeing_points": int(np.count_nonzero(~self.agree)),
            "disagreeing_f1": self.f1[~self.agree].tolist()[:50],
            "min_decay_times": float(self.decay_times.min()),
            "f1_with_fewer_than_5_decay_times": int(np.count_nonzero(self.decay_times < 5)),
        }


def sweep(
    f1: Sequence[float] | NDArray[np.float64],
    base: PDOParams,
    starts: Sequence[Sequence[float]],
    n_steps: int = DEFAULT_STEPS,
    *,
    window: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> SweepResult:
    """Run the map for every f₁ and start; amplitudes, dominant mode and loop state.

    Parameters
    ----------
    f1 : sequence of float
        Sample ratios of mode 1 (each > 0).
    base : PDOParams
        Everything else (M, γ, L, σ, F₀, ξs, ξa, b_pre); its f₁ and x₀ are replaced.
    starts : sequence of sequence of float
        Initial modal positions, one per start (M values each; velocities 0).
    n_steps : int
        Samples per run (default :data:`DEFAULT_STEPS`: several decay times
        1/(1−α) for f₁ ≳ 0.02 at γ = 0.005).
    window : int, optional
        Final window for the amplitudes (default: the last quarter).
    progress : callable, optional
        Called with the number of steps done (for a progress bar).
    """
    f1s = np.array([check_real("f1", f, 0.0, 1e6, lo_open=True) for f in f1])
    if f1s.size == 0:
        raise ValueError("f1 = [] is invalid: allowed at least one sample ratio")
    n = check_int("n_steps", n_steps, 1, MAX_STEPS)
    win = max(1, (n + 1) // 4) if window is None else check_int("window", window, 1, n + 1)
    if len(starts) == 0:
        raise ValueError("starts = [] is invalid: allowed at least one initial condition")
    params = [base.replace(f1=float(f), x0=list(x0), xdot0=[0.0] * base.n_modes)
              for x0 in starts for f in f1s]
    s, p, m = len(starts), f1s.size, base.n_modes
    amp, state, dominant = _classify(params, n, win, (s, p, m), progress)
    growth = np.array([growth_indicator(q) for q in params[:p]])
    return SweepResult(f1=f1s, starts=[tuple(float(v) for v in x0) for x0 in starts],
                       amplitude=amp, dominant=dominant, state=state, growth=growth,
                       base=base, n_steps=n, window=win)


def _classify(params: list[PDOParams], n: int, win: int, shape: tuple[int, ...],
              progress: Callable[[int], None] | None = None
              ) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.int64]]:
    """Amplitudes (shape + (M,)), loop-state codes and dominant modes of a batch run."""
    res = iterate_map_batch(params, n, window=win, bits_last=win, progress=progress)
    m = params[0].n_modes
    amp = res.amplitude.reshape(*shape[:-1], m)
    codes = {name: k for k, name in enumerate(STATES)}
    state = np.array([codes[loop_state(res.amplitude[k], params[k].zeta, res.bits_tail[:, k])]
                      for k in range(len(params))]).reshape(shape[:-1])
    # a dominant mode only where the loop oscillates (0 = none, docs/design.md §4)
    dominant = np.where(state == codes["oscillating"], np.argmax(amp, axis=-1) + 1, 0)
    return amp, state, dominant


@dataclass(frozen=True)
class OffsetSweepResult:
    """Mode dominance over f₁ for comparator offsets of given fractions of the amplitude.

    Attributes
    ----------
    f1 : ndarray, shape (P,)
    labels : list of str
        One per start: the given starts ("x0 = (…)"), then "running" — the limit
        cycle the first start reached with y₀ = 0, continued with the offset.
    fractions : ndarray, shape (F,)
        y₀ / Ā: the offset as a fraction of the sensed amplitude Ā at y₀ = 0.
    sensed_amplitude : ndarray, shape (P,)
        Ā = Σᵢ |ψᵢ(ξs)| Aᵢ of the first start's y₀ = 0 run (an upper bound of the
        half peak-to-peak of u(ξs)).
    rest_latch : ndarray, shape (P,)
        R of eq. (E8) (:func:`pdo_fmu.physics.energy.rest_latch_offset`): from rest
        the loop stays latched iff |y₀| > R.
    amplitude : ndarray, shape (F, S, P, M)
    dominant, state : ndarray of int, shape (F, S, P)
        As in :class:`SweepResult`.
    base : PDOParams
    n_steps, window : int
    """

    f1: NDArray[np.float64]
    labels: list[str]
    fractions: NDArray[np.float64]
    sensed_amplitude: NDArray[np.float64]
    rest_latch: NDArray[np.float64]
    amplitude: NDArray[np.float64]
    dominant: NDArray[np.int64]
    state: NDArray[np.int64]
    base: PDOParams
    n_steps: int
    window: int

    @property
    def offset(self) -> NDArray[np.float64]:
        """The offsets y₀ run, shape (F, P) (fraction × Ā)."""
        return self.fractions[:, None] * self.sensed_amplitude[None]

    def summary(self) -> dict[str, object]:
        """Per fraction and start: loop states, dominant modes, the points whose outcome
        differs from the smallest |fraction| (normally 0), and the f₁ where it latches."""
        ref = int(np.argmin(np.abs(self.fractions)))
        rows = []
        for k, frac in enumerate(self.fractions):
            for s, label in enumerate(self.labels):
                st, dom = self.state[k, s], self.dominant[k, s]
                changed = (st != self.state[ref, s]) | (dom != self.dominant[ref, s])
                rows.append({
                    "fraction": float(frac), "start": label,
                    "states": {name: int(np.count_nonzero(st == c))
                               for c, name in enumerate(STATES)},
                    "dominant": {f"mode_{i + 1}": int(np.count_nonzero(dom == i + 1))
                                 for i in range(self.amplitude.shape[-1])},
                    "changed_vs_reference": int(np.count_nonzero(changed)),
                    "latched_f1": self.f1[st == STATES.index("latched")].tolist()[:50],
                })
        return {"points": len(self.f1), "n_steps": self.n_steps, "window": self.window,
                "rows": rows}


def offset_sweep(
    f1: Sequence[float] | NDArray[np.float64],
    base: PDOParams,
    fractions: Sequence[float],
    starts: Sequence[Sequence[float]],
    n_steps: int = DEFAULT_STEPS,
    *,
    window: int | None = None,
) -> OffsetSweepResult:
    """The sweep of :func:`sweep` with an offset y₀ = fraction × the sensed amplitude at y₀ = 0.

    Every f₁ first runs with y₀ = 0 (``base.offset`` is replaced) from the first start;
    its sensed amplitude Ā = Σ|ψᵢ(ξs)|Aᵢ scales the offsets at that f₁, so "3 %" means
    3 % of that point's own oscillation. Each fraction then runs from every start and
    from the running oscillation (the y₀ = 0 final state of the first start), all in
    one batch.

    Parameters
    ----------
    f1, base, starts, n_steps, window
        As for :func:`sweep`.
    fractions : sequence of float
        Offsets as fractions of Ā (e.g. 0, 0.01, 0.03, 0.05; negative: below zero).
    """
    from ..physics.energy import rest_latch_offset

    fr = np.array([check_real("fraction", f, -1e6, 1e6) for f in fractions])
    if fr.size == 0:
        raise ValueError("fractions = [] is invalid: allowed at least one offset fraction")
    f1s = np.array([check_real("f1", f, 0.0, 1e6, lo_open=True) for f in f1])
    n = check_int("n_steps", n_steps, 1, MAX_STEPS)
    win = max(1, (n + 1) // 4) if window is None else check_int("window", window, 1, n + 1)
    if len(starts) == 0:
        raise ValueError("starts = [] is invalid: allowed at least one initial condition")
    zero = [base.replace(f1=float(f), x0=list(starts[0]), xdot0=[0.0] * base.n_modes,
                         offset=0.0) for f in f1s]
    res = iterate_map_batch(zero, n, window=win)
    sensed = res.amplitude @ np.abs(base.psi_s)  # (P,)
    running = []
    for j, p in enumerate(zero):  # the final map state as (x, ẋ) (docs/model.md §6)
        xdot = -(0.5 * p.gamma_modes * res.x[j] + p.omega_d * res.v[j])
        running.append((res.x[j].tolist(), xdot.tolist()))
    # per start s: the state at each f₁ (the given starts, then the running oscillation)
    begins = [[(list(x0), [0.0] * base.n_modes)] * f1s.size for x0 in starts] + [running]
    params = [base.replace(f1=float(f), x0=begin[j][0], xdot0=begin[j][1],
                           offset=float(frac * sensed[j]))
              for frac in fr for begin in begins for j, f in enumerate(f1s)]
    shape = (fr.size, len(begins), f1s.size, base.n_modes)
    amp, state, dominant = _classify(params, n, win, shape)
    labels = [f"x0 = ({', '.join(f'{v:g}' for v in x0)})" for x0 in starts] + [
        "running (the y0 = 0 limit cycle of the first start)"]
    reach = np.array([rest_latch_offset(p, n) for p in zero])
    return OffsetSweepResult(f1=f1s, labels=labels, fractions=fr, sensed_amplitude=sensed,
                             rest_latch=reach, amplitude=amp, dominant=dominant, state=state,
                             base=base, n_steps=n, window=win)


# --------------------------------------------------------------------------- runs
def run_sweep(params: PDOParams, out: str | Path, *, f1: Sequence[float] | NDArray[np.float64],
              starts: Sequence[Sequence[float]], n_steps: int = DEFAULT_STEPS,
              progress: Callable[[int], None] | None = None) -> dict[str, object]:
    """:func:`sweep`, written into ``out``: sweep.csv, sweep.npz, sweep.png (``pdo-fmu sweep``).

    Parameters
    ----------
    params : PDOParams
        The base loop (its f₁ and x₀ are replaced), as ``base`` of :func:`sweep`.
    out : path
        Output folder (created).
    f1, starts, n_steps, progress
        As for :func:`sweep`.

    Returns
    -------
    dict
        ``params``, ``seconds``, :meth:`SweepResult.summary` and the paths ``csv``, ``npz``
        and ``figure``.
    """
    from .figures import case_label, plot_sweep

    out = Path(out)
    t0 = time.perf_counter()
    result = sweep(f1, params, starts, n_steps, progress=progress)
    seconds = time.perf_counter() - t0
    csv_path = result.to_csv(out / SWEEP_FILES[0])
    npz_path = result.to_npz(out / SWEEP_FILES[1])
    png = plot_sweep(result, out / SWEEP_FILES[2],
                     f"{case_label(params, with_f1=False)}: {len(result.f1)} values of f₁, "
                     f"{result.n_steps} samples each (closed-form map)")
    return {"params": params.summary(), "seconds": seconds, **result.summary(),
            "csv": str(csv_path), "npz": str(npz_path), "figure": str(png)}


def run_offset_sweep(params: PDOParams, out: str | Path, *,
                     f1: Sequence[float] | NDArray[np.float64], fractions: Sequence[float],
                     starts: Sequence[Sequence[float]], n_steps: int = DEFAULT_STEPS
                     ) -> dict[str, object]:
    """:func:`offset_sweep`, written into ``out``: offset_sweep.png and offset_sweep.json.

    Parameters
    ----------
    params : PDOParams
        The base loop, as ``base`` of :func:`offset_sweep`.
    out : path
        Output folder (created).
    f1, fractions, starts, n_steps
        As for :func:`offset_sweep`.

    Returns
    -------
    dict
        What offset_sweep.json holds (the command that wrote it, ``params``, ``seconds``,
        :meth:`OffsetSweepResult.summary`, f₁, the sensed amplitudes, the rest-latch
        offsets, ``figure``), plus its path ``json``.
    """
    from .figures import case_label, plot_offset_sweep

    out = Path(out)
    t0 = time.perf_counter()
    result = offset_sweep(f1, params, fractions, starts, n_steps)
    seconds = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    png = plot_offset_sweep(result, out / OFFSET_SWEEP_FILES[0],
                            f"comparator offset y₀: {case_label(params, with_f1=False)}, "
                            f"{len(result.f1)} values of f₁, {result.n_steps} samples each")
    summary: dict[str, object] = {
        "command": "sweep", "study": "offset", "params": params.summary(),
        "seconds": seconds, **result.summary(), "f1": result.f1.tolist(),
        "sensed_amplitude": result.sensed_amplitude.tolist(),
        "rest_latch_offset": result.rest_latch.tolist(), "figure": str(png)}
    path = out / OFFSET_SWEEP_FILES[1]
    text = json.dumps(summary, indent=1)
    atomic_write(path, lambda fh: fh.write(text), mode="w")
    summary["json"] = str(path)
    return summary
