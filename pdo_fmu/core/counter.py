"""The bitstream's frequency counter, as stepped by the ``FrequencyCounter`` FMU.

Semantics (docs/design.md §3, docs/fmus.md): the input ``b`` is the PDO bitstream (the
controller's bit output); the counter takes it at every sampling instant τₙ = n·Ts, when
the step from τₙ begins (as the controller samples its ``y``), quantised as
sgn(b) with sgn(0) = +1 (docs/design.md §1). The bits are grouped in gates of N = ``gate``
samples, gate g holding b_(gN) … b_(gN+N−1); when the step that takes the last bit of a
gate begins, the estimator of ``estimator`` (:data:`~pdo_fmu.core.limits.ESTIMATORS`)
gives that gate's frequency f_osc in cycles per sample, and the outputs hold it until the
next gate is complete: ``f_osc``, ``frequency`` = f_osc/Ts (cycles per unit of the FMUs'
time: Hz when it is in seconds), ``valid`` (1 once a gate is complete and its estimate
defined) and ``gates`` (complete gates so far).

Communication steps may be Ts/k (k ≥ 1 integer); sampling instants are counted from the
step sizes with the controller's tolerance (:data:`~pdo_fmu.core.limits.STEP_TOLERANCE`),
and a step that would jump across an instant is refused.
"""

from __future__ import annotations

from .limits import STEP_TOLERANCE, check, check_Ts
from .validation import check_int, check_real

__all__ = ["FrequencyCounterModel", "GateEstimator", "estimator_for"]


class GateEstimator:
    """Streaming sign-change counting over one gate (docs/fmus.md, FrequencyCounter).

    f_osc = (sign changes b_n ≠ b_(n−1) with both bits in the stream, n in the gate) /
    (2 · pairs), pairs the number of such n (N, or N − 1 in the first gate).
    """

    def __init__(self) -> None:
        self.changes = 0
        self.pairs = 0

    def add(self, prev: int, bit: int) -> None:
        """One bit ``bit`` after ``prev`` (0: none before it)."""
        if prev != 0:
            self.pairs += 1
            self.changes += prev != bit

    def estimate(self) -> float | None:
        """f_osc of the gate (None if it has no pair of bits)."""
        return self.changes / (2 * self.pairs) if self.pairs else None

    def reset(self) -> None:
        self.changes = self.pairs = 0

    def get_state(self) -> list[int]:
        return [self.changes, self.pairs]

    def set_state(self, values: list[int], gate: int) -> None:
        pairs = check_int("pairs", values[1], 0, gate)
        changes = check_int("changes", values[0], 0, pairs)
        self.changes, self.pairs = changes, pairs


def estimator_for(estimator: int) -> GateEstimator:
    """The streaming estimator of ``estimator`` (a key of ESTIMATORS)."""
    check("estimator", estimator)
    return GateEstimator()


class FrequencyCounterModel:
    """Gate-by-gate frequency estimate of the PDO bitstream (module docstring).

    Parameters
    ----------
    Ts : float
        Sampling period of the bitstream (0 < Ts ≤ 10⁶), as the controller's.
    gate : int
        Samples per gate N (2 … 10⁹).
    estimator : int
        0: sign-change counting; 1: demodulating (:data:`~pdo_fmu.core.limits.ESTIMATORS`).

    Raises
    ------
    ValueError
        Naming the parameter, its value and the allowed range.
    """

    def __init__(self, Ts: float, gate: int, estimator: int) -> None:
        self.Ts = check_Ts(Ts)
        self.gate = int(check("gate", gate))
        self.estimator = int(check("estimator", estimator))
        self.est = estimator_for(self.estimator)
        self.b = 1  # input
        self.n = 0  # sampling instants passed (bits taken)
        self.phase = 0.0  # time since the last instant
        self.prev = 0  # the last bit taken (0: none yet)
        self.f_osc = 0.0
        self.valid = 0
        self.gates = 0

    @property
    def frequency(self) -> float:
        """f_osc/Ts: cycles per unit of the time (0 while no gate is valid)."""
        return self.f_osc / self.Ts

    def check_step(self, h: float) -> str | None:
        """Why a step of length h is not allowed now, or None if it is."""
        if not (h > 0.0) or h != h:
            return f"step size h = {h!r} is invalid: allowed 0 < h <= Ts = {self.Ts!r}"
        if self.phase + h > self.Ts * (1.0 + STEP_TOLERANCE):
            return (
                f"step size h = {h!r} from t = {self.phase!r} after sampling instant "
                f"{self.n} jumps across the next sampling instant: allowed h <= "
                f"{self.Ts - self.phase!r} (communication steps Ts/k, Ts = {self.Ts!r})"
            )
        return None

    def _take(self) -> None:
        """The bit of sampling instant n into the gate; the gate's estimate if it is its last."""
        bit = 1 if self.b >= 0 else -1
        self.est.add(self.prev, bit)
        self.prev = bit
        if (self.n + 1) % self.gate == 0:  # the gate's last bit
            f = self.est.estimate()
            self.valid = int(f is not None)
            self.f_osc = 0.0 if f is None else f
            self.gates += 1
            self.est.reset()

    def step(self, h: float) -> None:
        """Advance by h (checked with :meth:`check_step` first)."""
        if self.phase == 0.0:
            self._take()
        phase = self.phase + h
        if abs(phase - self.Ts) <= STEP_TOLERANCE * self.Ts:
            self.n += 1
            self.phase = 0.0
        else:
            self.phase = phase

    def get_state(self) -> dict[str, object]:
        """The full dynamic state as plain JSON values."""
        return {"b": self.b, "n": self.n, "phase": self.phase, "prev": self.prev,
                "f_osc": self.f_osc, "valid": self.valid, "gates": self.gates,
                "estimator": self.est.get_state()}

    def set_state(self, state: dict[str, object]) -> None:
        """Restore a state from :meth:`get_state`; every field is checked before any is set.

        Raises
        ------
        ValueError
            Naming the field, its value and what is allowed; the state is unchanged.
        """
        b = check_int("b", state["b"], -1, 1)
        n = check_int("n", state["n"], 0, 2**53)
        phase = check_real("phase", state["phase"], 0.0, self.Ts, hi_open=True)
        prev = check_int("prev", state["prev"], -1, 1)
        f_osc = check_real("f_osc", state["f_osc"], 0.0, 1.0)
        valid = check_int("valid", state["valid"], 0, 1)
        gates = check_int("gates", state["gates"], 0, n // self.gate + 1)
        est = estimator_for(self.estimator)
        est.set_state(list(state["estimator"]), self.gate)  # type: ignore[call-overload]
        self.b, self.n, self.phase, self.prev = b, n, phase, prev
        self.f_osc, self.valid, self.gates, self.est = f_osc, valid, gates, est
