"""Every default and every limit of the PDO loop, written once (docs/model.md).

The Python API (:class:`~pdo_fmu.physics.params.PDOParams`), the beam and
controller cores, the FMU interface table (:mod:`pdo_fmu.core.interface`), the
native FMUs' generated ``config.h``, the CLI and the Modelica package all take
their defaults and ranges from here; tests check that they agree.

Each ``check_*`` function raises :class:`ValueError` naming the parameter, its
value and the allowed range (:mod:`pdo_fmu.core.validation`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .modes import MAX_MODES, cantilever_roots
from .noise import SEED_MAX
from .readout import MIN_GATE
from .validation import check_choice, check_int, check_real, range_text

__all__ = [
    "DEFAULTS", "Limit", "LIMITS", "INPUT_LIMITS", "MAX_MODES", "MAX_DELAY", "TS_MAX", "F0_MAX",
    "STATE_LIMIT", "IMPULSE_LIMIT", "STEP_MAX", "DEFAULT_F1", "PROFILE_POINTS", "STEP_TOLERANCE",
    "sampled_step_problem", "next_phase",
    "gamma_limit",
    "default_Ts", "default_x0", "default_xdot0", "check", "check_gamma", "check_position",
    "check_Ts", "check_L", "check_sigma", "check_F0", "check_b_pre",
    "MAP_LIMITS", "KT_MAX", "PULSE_NOISE_MAX", "SEED_MAX", "check_map", "check_seed",
    "GATE_MAX", "ESTIMATORS", "FMU_NOISE_LIMITS", "FMU_SEED_MAX",
]

#: Largest extra loop delay L accepted.
MAX_DELAY = 1000
#: Largest sampling period accepted (so f₁ ≤ ω_d,₁·10⁶/(2π) ≈ 5.6·10⁵).
TS_MAX = 1e6
#: Largest pulse strength accepted (keeps F₀² and the energy finite).
F0_MAX = 1e100
#: Largest magnitude of an initial modal position or velocity.
STATE_LIMIT = 1e150
#: Largest magnitude of the beam's input impulse J (the controller's |J| = F₀ ≤ F0_MAX):
#: every velocity jump ψᵢ(ξa)J, its energy (ψᵢJ)²/2 and the tallies stay finite.
IMPULSE_LIMIT = F0_MAX
#: Largest communication step h (as the largest sampling period): the exact propagation
#: and its dissipation integral (∝ h for γ = 0) stay finite.
STEP_MAX = TS_MAX
#: Sample ratio of the paper's Fig. 4, used when neither f1 nor Ts is given.
DEFAULT_F1 = 0.19
#: ξ of the profile outputs u[1] … u[11] of the ModalBeam FMU.
PROFILE_POINTS = tuple(k / 10 for k in range(11))
#: Relative tolerance on Ts when counting sampling instants from step sizes
#: (engines such as libcosim step in whole nanoseconds).
STEP_TOLERANCE = 1e-6


def sampled_step_problem(h: float, phase: float, Ts: float, n: int) -> str | None:
    """Why a communication step h, at ``phase`` after sampling instant ``n``, is not allowed
    for a model that acts at the sampling instants (controller, counter), or None: a step
    may not jump across the next instant (docs/design.md §3)."""
    if not (h > 0.0) or h != h:
        return f"step size h = {h!r} is invalid: allowed 0 < h <= Ts = {Ts!r}"
    if phase + h > Ts * (1.0 + STEP_TOLERANCE):
        return (f"step size h = {h!r} from t = {phase!r} after sampling instant {n} jumps "
                f"across the next sampling instant: allowed h <= {Ts - phase!r} "
                f"(communication steps Ts/k, Ts = {Ts!r})")
    return None


def next_phase(phase: float, h: float, Ts: float) -> float:
    """The time since the last sampling instant after a step h (allowed by
    :func:`sampled_step_problem`): 0.0 when the step ends on the next instant, within
    :data:`STEP_TOLERANCE` (engines such as libcosim step in whole nanoseconds)."""
    phase = phase + h
    return 0.0 if abs(phase - Ts) <= STEP_TOLERANCE * Ts else phase
#: Largest thermal energy kT (in the units of the energy, docs/model.md §11): the stationary
#: amplitudes √(kT)/Ωᵢ² and the energy stay far from overflow.
KT_MAX = 1e100
#: Largest relative standard deviation of the pulse amplitude (docs/model.md §11.3).
PULSE_NOISE_MAX = 1.0
#: Largest gate of the FrequencyCounter FMU, in samples: the native FMU holds the bits of a
#: gate in its state (docs/fmus.md, FrequencyCounter).
GATE_MAX = 10**6
#: The estimators of the FrequencyCounter FMU by its parameter ``estimator``
#: (:mod:`pdo_fmu.core.readout`: count_gate, demod_gate).
ESTIMATORS = {0: "sign-change counting", 1: "demodulating"}

#: Scalar defaults of the loop (dimensionless, eq. (3)); x0/xdot0 per mode below.
#: ``pulse_width`` δ is the pulse's duration as a fraction of Ts (0: the paper's kick),
#: ``pulse_duration`` the same as a time (δ·Ts, the beam FMU's parameter), ``offset`` the
#: comparator offset y₀ (bₙ = sgn(u(ξs, τₙ) − y₀)); ``gamma`` is also the default of every
#: mode's own damping γᵢ.
DEFAULTS: dict[str, float | int] = {
    "n_modes": 2,
    "gamma": 0.005,
    "f1": DEFAULT_F1,
    "L": 0,
    "sigma": 1,
    "F0": 1e-3,
    "xi_s": 1.0,
    "xi_a": 1.0,
    "b_pre": 0,
    "pulse_width": 0.0,
    "offset": 0.0,
    "pulse_duration": 0.0,
    # noise (docs/model.md §11): none by default, so the map runs today's operations
    "kT": 0.0,
    "comparator_noise": 0.0,
    "pulse_noise": 0.0,
    "seed": 0,
    # the FrequencyCounter FMU: one estimate per gate of this many samples, by counting
    "gate": 1000,
    "estimator": 0,
}


def gamma_limit() -> float:
    """Largest damping (exclusive) with every mode under-damped: 2Ω₁² ≈ 7.032 (eq. (14))."""
    return 2.0 * float(cantilever_roots(1)[0] ** 2)


def omega_d1(gamma: float) -> float:
    """Damped angular frequency of mode 1, ω_d,₁ = Ω₁²√(1 − ρ₁²) (eq. (14))."""
    w2 = float(cantilever_roots(1)[0] ** 2)
    a = 0.5 * gamma
    return math.sqrt((w2 - a) * (w2 + a))


def default_Ts() -> float:
    """Ts = 2π f₁/ω_d,₁ (eq. (14), τ of eq. (3)) for the default f₁ and γ (Fig. 4's case)."""
    return 2.0 * math.pi * DEFAULT_F1 / omega_d1(float(DEFAULTS["gamma"]))


def default_x0(n_modes: int) -> tuple[float, ...]:
    """Default modal start positions xᵢ(τ₀) of eq. (6), (1e−3, 0, …): mode 1 slightly deflected."""
    return (1e-3,) + (0.0,) * (n_modes - 1)


def default_xdot0(n_modes: int) -> tuple[float, ...]:
    """Default modal start velocities ẋᵢ(τ₀) of eq. (6): at rest."""
    return (0.0,) * n_modes


@dataclass(frozen=True)
class Limit:
    """The allowed values of one parameter: a real/integer range or a set of choices."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[int, ...] | None = None
    integer: bool = False

    def describe(self, name: str) -> str:
        """The allowed values as the error messages give them (``0 < xi_s <= 1``)."""
        if self.choices is not None:
            return "one of " + ", ".join(f"{c:+d}" if c else "0" for c in self.choices)
        return range_text(name, self.lo, self.hi, self.lo_open, self.hi_open)

    def check(self, name: str, value: object) -> float | int:
        """``value`` checked against this limit (ValueError naming name, value and range)."""
        if self.choices is not None:
            return check_choice(name, value, self.choices)
        if self.integer:
            return check_int(name, value, self.lo, self.hi)  # type: ignore[arg-type]
        return check_real(name, value, self.lo, self.hi, lo_open=self.lo_open,
                          hi_open=self.hi_open)


#: The allowed range of every checked parameter (per-mode ones apply to each element).
LIMITS: dict[str, Limit] = {
    "n_modes": Limit(1, MAX_MODES, integer=True),
    "gamma": Limit(0.0, gamma_limit(), hi_open=True),
    "Ts": Limit(0.0, TS_MAX, lo_open=True),
    "L": Limit(0, MAX_DELAY, integer=True),
    "sigma": Limit(choices=(-1, 1)),
    "F0": Limit(0.0, F0_MAX, lo_open=True),
    "xi_s": Limit(0.0, 1.0, lo_open=True),
    "xi_a": Limit(0.0, 1.0, lo_open=True),
    "b_pre": Limit(choices=(-1, 0, 1)),
    "x0": Limit(-STATE_LIMIT, STATE_LIMIT),
    "xdot0": Limit(-STATE_LIMIT, STATE_LIMIT),
    "pulse_width": Limit(0.0, 1.0, hi_open=True),
    "pulse_duration": Limit(0.0, STEP_MAX),
    "offset": Limit(-STATE_LIMIT, STATE_LIMIT),
    "gate": Limit(MIN_GATE, GATE_MAX, integer=True),
    "estimator": Limit(choices=tuple(ESTIMATORS)),
}


#: The map's ranges where the FMUs' and the Modelica package's differ or are absent: the
#: noise of docs/model.md §11 (the FMUs': :data:`FMU_NOISE_LIMITS`, Modelica has none) and
#: the open loop F₀ = 0 (``LIMITS["F0"]``, 0 < F₀, stays the FMUs' and Modelica's). ``seed``
#: is 0 … 2⁶⁴ − 1 (:func:`check_seed`). tests/project/test_defaults.py checks that every key
#: of LIMITS has its Modelica assert.
MAP_LIMITS: dict[str, Limit] = {
    "F0": Limit(0.0, F0_MAX),
    "kT": Limit(0.0, KT_MAX),
    "comparator_noise": Limit(0.0, STATE_LIMIT),
    "pulse_noise": Limit(0.0, PULSE_NOISE_MAX),
    "seed": Limit(0, SEED_MAX, integer=True),
}


#: Largest seed of the FMUs: an FMI 2.0 Integer is 32-bit signed, and FMI 3.0 takes the same
#: row as Int32 (docs/design.md §2), so the FMUs reproduce the map's seeds 0 … 2³¹ − 1.
FMU_SEED_MAX = 2**31 - 1
#: The noise parameters of the FMUs (docs/model.md §11.4): the map's ranges, the seed 0 …
#: FMU_SEED_MAX. Not in LIMITS: the Modelica blocks have no noise (docs/model.md §11.4).
FMU_NOISE_LIMITS: dict[str, Limit] = {
    "kT": MAP_LIMITS["kT"],
    "comparator_noise": MAP_LIMITS["comparator_noise"],
    "pulse_noise": MAP_LIMITS["pulse_noise"],
    "seed": Limit(0, FMU_SEED_MAX, integer=True),
}


#: The allowed values of the FMUs' inputs that are limited beyond being finite, and of the
#: communication step h (refused at the set call and at doStep).
INPUT_LIMITS: dict[str, Limit] = {
    "impulse": Limit(-IMPULSE_LIMIT, IMPULSE_LIMIT),
    "h": Limit(0.0, STEP_MAX, lo_open=True),
    # the FrequencyCounter's bit input (the controller's b is -1 or +1; 0 counts as +1)
    "b": Limit(-1, 1, integer=True),
}


def check(name: str, value: object) -> float | int:
    """``value`` checked against ``LIMITS[name]``."""
    return LIMITS[name].check(name, value)


def check_gamma(value: object) -> float:
    """γ of eq. (3) with 0 ≤ γ < 2Ω₁² (every mode under-damped, ρᵢ < 1 of eq. (14))."""
    return float(check("gamma", value))


def check_position(name: str, value: object) -> float:
    """A sensing or actuation point 0 < ξ ≤ 1 along the beam (eqs. (10)–(12); 1 = tip)."""
    return float(LIMITS["xi_s"].check(name, value))


def check_Ts(value: object) -> float:
    """Sampling period 0 < Ts ≤ 10⁶ in the time τ of eq. (3)."""
    return float(check("Ts", value))


def check_L(value: object) -> int:
    """Extra loop delay 0 ≤ L ≤ MAX_DELAY in samples (the pulse at τₙ uses b₍ₙ₋L₋₁₎, eq. (8))."""
    return int(check("L", value))


def check_sigma(value: object) -> int:
    """Loop sign σ ∈ {−1, +1} of eq. (8)."""
    return int(check("sigma", value))


def check_F0(value: object) -> float:
    """Pulse strength 0 < F₀ ≤ 10¹⁰⁰ of eq. (8) (impulse per pulse, eq. (3) units)."""
    return float(check("F0", value))


def check_b_pre(value: object) -> int:
    """Pre-history bit b_pre ∈ {−1, 0, +1}: the bits b₋L … b₋₁ of eq. (8) (0 = no pulse)."""
    return int(check("b_pre", value))


def check_map(name: str, value: object) -> float | int:
    """``value`` checked against ``MAP_LIMITS[name]`` (the seed: :func:`check_seed`)."""
    if name == "seed":
        return check_seed(value)
    return MAP_LIMITS[name].check(name, value)


def check_seed(value: object, name: str = "seed") -> int:
    """A noise seed: an integer 0 ≤ seed ≤ 2⁶⁴ − 1, numpy's too (docs/model.md §11.1)."""
    try:
        return check_int(name, value, 0, SEED_MAX)
    except ValueError:
        raise ValueError(f"{name} = {value!r} is invalid: allowed 0 <= {name} <= {SEED_MAX} "
                         "(an integer, 2**64 - 1)") from None
