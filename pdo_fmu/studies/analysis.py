"""Reading trajectories: steady-state amplitudes, the dominant mode, the loop's state.

The conventions (amplitude, loop state, dominant mode) are docs/design.md §4.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.validation import check_real

__all__ = ["steady_amplitude", "dominant_mode", "loop_state", "bit_string", "STATES"]

#: The loop states of :func:`loop_state`, coded 0, 1, 2 in the arrays of sweeps and studies.
STATES = ("oscillating", "latched", "chattering")
LoopState = Literal["oscillating", "latched", "chattering"]  # one of STATES

#: An oscillation is sustained above this many pulse increments |ζ|: a limit cycle is
#: ≫ |ζ| by (E3), a mode the pulses do not sustain stays at the ζ level (model §7).
SUSTAINED_FACTOR = 10.0


def steady_amplitude(x: ArrayLike, tail: float = 0.25) -> NDArray[np.float64]:
    """Half peak-to-peak of each column of ``x`` over the last fraction ``tail`` of rows.

    Parameters
    ----------
    x : array_like, shape (N, M)
        Modal positions per sample.
    tail : float
        Fraction of the run to use, 0 < tail ≤ 1 (at least one sample).

    Returns
    -------
    ndarray, shape (M,)
    """
    frac = check_real("tail", tail, 0.0, 1.0, lo_open=True)
    x = np.atleast_2d(np.asarray(x, dtype=float))
    k = max(1, int(round(frac * x.shape[0])))
    return 0.5 * np.ptp(x[-k:], axis=0)


def dominant_mode(amplitudes: ArrayLike, state: str | None = None) -> int | None:
    """1-based index of the mode with the largest amplitude (ties: the lower mode).

    Parameters
    ----------
    amplitudes : array_like, shape (M,)
        Steady-state amplitudes (:func:`steady_amplitude`, docs/design.md §4).
    state : str, optional
        The loop state (:func:`loop_state`): ``None`` for any state but
        ``"oscillating"`` (docs/design.md §4); without it, the largest amplitude.

    Returns
    -------
    int or None
    """
    if state is not None and state != "oscillating":
        return None
    return int(np.argmax(np.asarray(amplitudes, dtype=float))) + 1


def loop_state(amplitudes: ArrayLike, zeta: ArrayLike, bits: ArrayLike) -> LoopState:
    """Whether the loop oscillates, is latched (constant bits) or chatters at the ζ level.

    Parameters
    ----------
    amplitudes : array_like, shape (M,)
        Steady-state amplitudes (:func:`steady_amplitude`).
    zeta : array_like, shape (M,)
        Pulse increments ζᵢ of eq. (14).
    bits : array_like
        The bits over the same final window.
    """
    b = np.asarray(bits)
    if b.size and np.all(b == b.flat[0]):
        return "latched"
    amp, scale = np.asarray(amplitudes, dtype=float), np.abs(np.asarray(zeta, dtype=float))
    # ζ = 0 (the open loop, F₀ = 0): any motion exceeds the pulse level
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(scale > 0.0, amp / np.where(scale > 0.0, scale, 1.0),
                         np.where(amp > 0.0, np.inf, 0.0))
    return "oscillating" if np.max(ratio) > SUSTAINED_FACTOR else "chattering"


def bit_string(bits: ArrayLike) -> str:
    """The bitstream as text, '+' for +1, '-' for −1, '0' for 0."""
    return "".join({1: "+", -1: "-", 0: "0"}[int(b)] for b in np.asarray(bits).ravel())
