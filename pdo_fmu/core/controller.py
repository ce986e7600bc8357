"""The PDO controller: 1-bit quantiser and delay line, as stepped by ``PulseController``.

Semantics (docs/design.md §1–2): at a sampling instant τₙ the controller outputs the
impulse Jₙ = −σF₀b₍ₙ₋L₋₁₎ (J₀ = 0: the initial state is post-pulse; the bits
before the start are ``b_pre``) and, when the step from τₙ begins, samples
bₙ = sgn(y − y₀) with sgn(0) = +1 into its delay line of L + 1 bits (y₀ the
comparator offset ``offset``, docs/model.md §10.3; y₀ = 0 compares y itself, no subtraction).
Between sampling instants the impulse output is 0. The bit output b = sgn(y − y₀)
of the current input is for monitoring (direct feedthrough); the impulse does not depend on y at the
same instant, so the closed loop has no algebraic loop.

Noise (docs/model.md §11.3, §11.4): at sampling instant n the comparator sees
y + eₙ, eₙ = ``comparator_noise``·N(n) (stream 1), and the pulse is
Jₙ = −σF₀b₍ₙ₋L₋₁₎(1 + ``pulse_noise``·N(n)) (stream 2), the map's draws of sample n under
``seed`` (:func:`pdo_fmu.core.noise.normals`); the counter is the instant's index n,
already part of the state. Between instants the bit output uses eₙ of the last instant.

Communication steps may be Ts/k (k ≥ 1 integer). Sampling instants are counted
from the accumulated step sizes with a relative tolerance of 1e−6·Ts (engines
such as libcosim step in whole nanoseconds); a step that would jump across an
instant is refused.
"""

from __future__ import annotations

from collections import deque

from .limits import (
    FMU_NOISE_LIMITS,
    STEP_TOLERANCE,
    check,
    check_b_pre,
    check_F0,
    check_L,
    check_sigma,
    check_Ts,
    next_phase,
    sampled_step_problem,
)
from .noise import STREAM_COMPARATOR, STREAM_PULSE, normals
from .validation import check_int, check_real

__all__ = ["PulseControllerModel", "STEP_TOLERANCE", "quantise"]



def quantise(y: float) -> int:
    """sgn(y) with sgn(0) = +1 (eq. (10), docs/design.md §1); −0.0 counts as 0."""
    return 1 if y >= 0.0 else -1


class PulseControllerModel:
    """Quantiser + delay line of the PDO loop (Fig. 1 of the paper).

    Parameters
    ----------
    Ts : float
        Sampling period (0 < Ts ≤ 10⁶).
    L : int
        Extra delay samples (0 … 1000).
    sigma : int
        Loop sign ±1.
    F0 : float
        Pulse strength (> 0).
    b_pre : int
        Bits before the start, −1, 0 or 1.
    offset : float
        Comparator offset y₀, |y₀| ≤ 10¹⁵⁰: bₙ = sgn(y − y₀).
    comparator_noise, pulse_noise : float
        Standard deviation of the comparator noise, relative standard deviation of the
        pulse strength (0: none; docs/model.md §11.3).
    seed : int
        Seed of both, 0 … 2³¹ − 1 (docs/model.md §11.1).

    Raises
    ------
    ValueError
        Naming the parameter, its value and the allowed range.
    """

    def __init__(self, Ts: float, L: int, sigma: int, F0: float, b_pre: int,
                 offset: float = 0.0, comparator_noise: float = 0.0,
                 pulse_noise: float = 0.0, seed: int = 0) -> None:
        self.Ts = check_Ts(Ts)
        self.comparator_noise = float(
            FMU_NOISE_LIMITS["comparator_noise"].check("comparator_noise", comparator_noise))
        self.pulse_noise = float(FMU_NOISE_LIMITS["pulse_noise"].check("pulse_noise",
                                                                       pulse_noise))
        self.seed = int(FMU_NOISE_LIMITS["seed"].check("seed", seed))
        self.offset = float(check("offset", offset))
        self.L = check_L(L)
        self.sigma = check_sigma(sigma)
        self.F0 = check_F0(F0)
        self.b_pre = check_b_pre(b_pre)
        # b_{n-L-1} … b_{n-1}, oldest first; appending drops the oldest
        self.delay = deque([self.b_pre] * (self.L + 1), maxlen=self.L + 1)
        self.n = 0  # index of the last sampling instant reached
        self.phase = 0.0  # time since that instant
        self.y = 0.0

    @property
    def at_sample(self) -> bool:
        """Whether the current communication point is a sampling instant."""
        return self.phase == 0.0

    @property
    def impulse(self) -> float:
        """Jₙ at a sampling instant (0 at τ₀ and between instants)."""
        if not self.at_sample or self.n == 0:
            return 0.0
        if self.pulse_noise > 0.0:  # the map's amplitude b(1 + η g_n), then −σF₀ times it
            a = self.delay[0] * (1.0 + self.pulse_noise * self._normal(STREAM_PULSE))
            return -self.sigma * self.F0 * a
        return -self.sigma * self.F0 * self.delay[0]

    def _normal(self, stream: int) -> float:
        """The normal of the current instant n in ``stream`` (docs/model.md §11.1)."""
        return float(normals(self.seed, stream, [self.n])[0])

    def sensed(self) -> float:
        """y + eₙ, the comparator's input (y without comparator noise)."""
        if self.comparator_noise > 0.0:
            return self.y + self.comparator_noise * self._normal(STREAM_COMPARATOR)
        return self.y

    def bit(self) -> int:
        """sgn(y + eₙ − y₀) of the current input (y₀ = 0: no subtraction)."""
        y = self.sensed()
        if self.offset == 0.0:
            return quantise(y)
        return quantise(y - self.offset)

    @property
    def b(self) -> int:
        """sgn(y − y₀) of the current input (monitoring output)."""
        return self.bit()

    def check_step(self, h: float) -> str | None:
        """Why a step of length h is not allowed now, or None if it is."""
        return sampled_step_problem(h, self.phase, self.Ts, self.n)

    def step(self, h: float) -> None:
        """Advance by h (checked with :meth:`check_step` first)."""
        if self.phase == 0.0:  # at a sampling instant: sample b_n
            offset = self.offset  # inlined bit(): this is on every sampling instant
            y = self.sensed() if self.comparator_noise > 0.0 else self.y
            self.delay.append(quantise(y if offset == 0.0 else y - offset))
        self.phase = next_phase(self.phase, h, self.Ts)
        if self.phase == 0.0:  # h > 0: only the next instant gives 0
            self.n += 1

    def get_state(self) -> dict[str, object]:
        """The full dynamic state (delay line, counters, input) as plain JSON values."""
        return {"delay": list(self.delay), "n": self.n, "phase": self.phase, "y": self.y}

    def set_state(self, state: dict[str, object]) -> None:
        """Restore a state from :meth:`get_state`; every field is checked before any is set.

        Raises
        ------
        ValueError
            Naming the field, its value and what is allowed; the state is unchanged.
        """
        delay = list(state["delay"])  # type: ignore[call-overload]
        if len(delay) != self.L + 1 or any(
                isinstance(b, bool) or b not in (-1, 0, 1) for b in delay):
            raise ValueError(f"delay = {delay!r} is invalid: allowed {self.L + 1} bits in -1, 0, 1")
        n = check_int("n", state["n"], 0, None)
        phase = check_real("phase", state["phase"], 0.0, self.Ts, hi_open=True)
        y = check_real("y", state["y"])
        self.delay = deque((int(b) for b in delay), maxlen=self.L + 1)
        self.n, self.phase, self.y = n, phase, y
