"""The bitstream's frequency counter, as stepped by the ``FrequencyCounter`` FMU.

Semantics (docs/design.md §3, docs/fmus.md): the input ``b`` is the PDO bitstream (the
controller's bit output); the counter takes it at every sampling instant τₙ = n·Ts, when
the step from τₙ begins (as the controller samples its ``y``), quantised as
sgn(b) with sgn(0) = +1 (docs/design.md §1). The bits are grouped in gates of N = ``gate``
samples, gate g holding b_(gN) … b_(gN+N−1); when the step that takes the last bit of a
gate begins, the estimator of ``estimator`` (:data:`~pdo_fmu.core.limits.ESTIMATORS`, the
functions of :mod:`pdo_fmu.core.readout` on the gate's bits and their carried state)
gives that gate's frequency f_osc in cycles per sample and whether it is valid, and the
outputs hold them until the next gate is complete: ``f_osc``, ``frequency`` = f_osc/Ts
(cycles per unit of the FMUs' time: Hz when it is in seconds), ``valid`` and ``gates``
(complete gates so far).

Communication steps may be Ts/k (k ≥ 1 integer); sampling instants are counted from the
step sizes with the controller's tolerance (:data:`~pdo_fmu.core.limits.STEP_TOLERANCE`),
and a step that would jump across an instant is refused.
"""

from __future__ import annotations

import math

import numpy as np

from . import readout
from .limits import check, check_Ts, next_phase, sampled_step_problem
from .validation import check_int, check_real

__all__ = ["FrequencyCounterModel", "GATES_MAX"]

#: The ``gates`` output saturates here (an FMI 2.0 Integer is 32-bit).
GATES_MAX = 2**31 - 1


class FrequencyCounterModel:
    """Gate-by-gate frequency estimate of the PDO bitstream (module docstring).

    Parameters
    ----------
    Ts : float
        Sampling period of the bitstream (0 < Ts ≤ 10⁶), as the controller's.
    gate : int
        Samples per gate N (:data:`~pdo_fmu.core.limits.LIMITS` ``["gate"]``).
    estimator : int
        0: sign-change counting (:func:`~pdo_fmu.core.readout.count_gate`); 1:
        demodulating (:func:`~pdo_fmu.core.readout.demod_gate`).

    Raises
    ------
    ValueError
        Naming the parameter, its value and the allowed range.
    """

    def __init__(self, Ts: float, gate: int, estimator: int) -> None:
        self.Ts = check_Ts(Ts)
        self.gate = int(check("gate", gate))
        self.estimator = int(check("estimator", estimator))
        self.b = 1  # input
        self.n = 0  # sampling instants passed (bits taken)
        self.phase = 0.0  # time since the last instant
        self.bits = np.zeros(self.gate, dtype=np.int8)  # the current gate's bits so far
        self.last_bit = 0  # counting: the previous gate's last bit (0: none)
        self.demod = readout.DemodState()
        self.f_osc = 0.0
        self.valid = 0
        self.gates = 0

    @property
    def frequency(self) -> float:
        """f_osc/Ts: cycles per unit of the time."""
        return self.f_osc / self.Ts

    def check_step(self, h: float) -> str | None:
        """Why a step of length h is not allowed now, or None if it is."""
        return sampled_step_problem(h, self.phase, self.Ts, self.n)

    def _take(self) -> None:
        """The bit of sampling instant n into the gate; the gate's estimate if it is its last."""
        k = self.n % self.gate
        self.bits[k] = 1 if self.b >= 0 else -1
        if k + 1 < self.gate:
            return
        if self.estimator == 0:
            changes, pairs, self.last_bit = readout.count_gate(self.bits, self.last_bit)
            f, valid = readout.count_frequency(changes, pairs), True
        else:
            f, valid, self.demod = readout.demod_gate(self.bits, self.demod)
        self.f_osc, self.valid = float(f), int(valid)
        self.gates = min(self.gates + 1, GATES_MAX)

    def step(self, h: float) -> None:
        """Advance by h (checked with :meth:`check_step` first)."""
        if self.phase == 0.0:
            self._take()
        self.phase = next_phase(self.phase, h, self.Ts)
        if self.phase == 0.0:  # h > 0: only the next instant gives 0
            self.n += 1

    def get_state(self) -> dict[str, object]:
        """The full dynamic state as plain JSON values (the bits of the gate so far)."""
        return {"b": self.b, "n": self.n, "phase": self.phase,
                "bits": self.bits[: self.n % self.gate].tolist(), "last_bit": self.last_bit,
                "demod": [self.demod.f_ref, self.demod.phase, self.demod.gates],
                "f_osc": self.f_osc, "valid": self.valid, "gates": self.gates}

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
        bits = list(state["bits"])  # type: ignore[call-overload]
        if len(bits) != n % self.gate or any(
                isinstance(x, bool) or x not in (-1, 1) for x in bits):
            raise ValueError(f"bits of length {len(bits)} are invalid: allowed the "
                             f"{n % self.gate} bits (-1 or +1) of the gate so far")
        last_bit = check_int("last_bit", state["last_bit"], -1, 1)
        f_ref, dphase, dgates = list(state["demod"])  # type: ignore[call-overload]
        f_ref = check_real("demod f_ref", f_ref, -1.0, 1.0)
        dphase = check_real("demod phase", dphase, -0.5, 0.5)
        dgates = check_int("demod gates", dgates, 0, n // self.gate)
        f_osc = check_real("f_osc", state["f_osc"], -1.0, 1.0)
        valid = check_int("valid", state["valid"], 0, 1)
        gates = check_int("gates", state["gates"], 0, min(n // self.gate, GATES_MAX))
        if not math.isfinite(f_osc):
            raise ValueError(f"f_osc = {f_osc!r} is invalid: allowed a finite number")
        self.b, self.n, self.phase, self.last_bit = b, n, phase, last_bit
        self.bits = np.zeros(self.gate, dtype=np.int8)
        self.bits[: len(bits)] = bits
        self.demod = readout.DemodState(f_ref, dphase, dgates)
        self.f_osc, self.valid, self.gates = f_osc, valid, gates
