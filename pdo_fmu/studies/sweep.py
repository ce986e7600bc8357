"""Mode dominance over the sampling ratio f₁, from the batch map (``pdo-fmu sweep``).

For every f₁ of a grid and every initial condition ("start"), the closed-form
map of eq. (13) runs long enough for several decay times 1/(1 − α) and the
steady-state amplitude of each mode is read as half its peak-to-peak over the
final window (docs/design.md §4). The loop state tells a sustained oscillation from a
latched (constant bits) or chattering (ζ-level) loop. The PDO can be bistable:
which mode wins may depend on the start, so a sweep over several starts marks
the f₁ where they disagree. The linear gain bands of the energy rule
(:mod:`pdo_fmu.physics.energy`, eq. (E4)) are returned for shading.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..core.limits import default_x0
from ..core.validation import check_int, check_real
from ..physics.energy import growth_indicator
from ..physics.params import PDOParams
from ..physics.pdo_map import iterate_map_batch
from .analysis import loop_state

__all__ = ["SweepResult", "sweep", "STATES", "DEFAULT_STEPS", "DEFAULT_F1_MIN", "DEFAULT_F1_MAX",
           "DEFAULT_POINTS", "default_starts"]

#: loop states, coded 0, 1, 2 in the arrays
STATES = ("oscillating", "latched", "chattering")
#: samples per run: several decay times 1/(1−α) for f₁ ≳ 0.02 at γ = 0.005
DEFAULT_STEPS = 200_000
#: the f₁ grid of ``pdo-fmu sweep`` (inside the band 0 < f₁ < ½ of mode 1)
DEFAULT_F1_MIN, DEFAULT_F1_MAX, DEFAULT_POINTS = 0.001, 0.499, 500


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
        with path.open("w", newline="") as fh:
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
        return path

    def to_npz(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, f1=self.f1, starts=np.array(self.starts), amplitude=self.amplitude,
                 dominant=self.dominant, state=self.state, growth=self.growth,
                 agree=self.agree, states=np.array(STATES))
        return path

    @property
    def decay_times(self) -> NDArray[np.float64]:
        """Decay times 1/(1 − α) covered by the run at each f₁, shape (P,).

        Fewer than ~5 means the amplitudes may not have settled (small f₁:
        Ts and so 1 − α ≈ γTs/2 are small); run more steps there.
        """
        ts = np.array([self.base.replace(f1=float(f)).Ts for f in self.f1])
        return self.n_steps * -np.expm1(-0.5 * self.base.gamma * ts)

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
    n = check_int("n_steps", n_steps, 1, 10**9)
    win = max(1, (n + 1) // 4) if window is None else check_int("window", window, 1, n + 1)
    if len(starts) == 0:
        raise ValueError("starts = [] is invalid: allowed at least one initial condition")
    params = [base.replace(f1=float(f), x0=list(x0), xdot0=[0.0] * base.n_modes)
              for x0 in starts for f in f1s]
    res = iterate_map_batch(params, n, window=win, bits_last=win, progress=progress)
    s, p, m = len(starts), f1s.size, base.n_modes
    amp = res.amplitude.reshape(s, p, m)
    codes = {name: k for k, name in enumerate(STATES)}
    state = np.array([codes[loop_state(res.amplitude[k], params[k].zeta, res.bits_tail[:, k])]
                      for k in range(len(params))]).reshape(s, p)
    # a dominant mode only where the loop oscillates (0 = none, docs/design.md §4)
    dominant = np.where(state == codes["oscillating"], np.argmax(amp, axis=2) + 1, 0)
    growth = np.array([growth_indicator(q) for q in params[:p]])
    return SweepResult(f1=f1s, starts=[tuple(float(v) for v in x0) for x0 in starts],
                       amplitude=amp, dominant=dominant, state=state, growth=growth,
                       base=base, n_steps=n, window=win)
