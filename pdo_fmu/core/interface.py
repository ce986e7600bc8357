"""The interface table of the FMUs: every variable, written once.

For each FMU (``ModalBeam``, ``PulseController`` and the read-out ``FrequencyCounter``)
the table lists every
variable's name, type, causality, variability, start value (for parameters and
inputs; outputs start at the value of the default model), unit, description,
limits (a key of :data:`pdo_fmu.core.limits.LIMITS`) and array shape (one per
mode, or one per profile point). Everything else is generated from it: the
pythonfmu registration of the slaves, the native FMUs' ``config.h``, the SSP
connectors and parameter bindings, the variable tables of docs/fmus.md and the CLI
defaults. The value reference of an expanded variable is its position in
:func:`expand` (the order of the table, arrays element by element).

The table lives in the core because the pythonfmu FMUs register their
variables from it at run time (it is bundled with the physics); the
generators that only run at build time are in :mod:`pdo_fmu.fmi.interface`.
Names, semantics and the calling sequence: docs/design.md §2–3.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .limits import (
    DEFAULTS,
    FMU_NOISE_LIMITS,
    INPUT_LIMITS,
    LIMITS,
    PROFILE_POINTS,
    Limit,
    default_Ts,
    default_x0,
    default_xdot0,
)

__all__ = ["Variable", "ScalarVariable", "MODELS", "TABLE", "expand", "DEFAULT_EXPERIMENT",
           "Clock", "CLOCKS", "parameter_starts", "feedthrough", "LOOP_MODELS"]

#: Model name → one-sentence description (the modelDescription's ``description``).
MODELS: dict[str, str] = {
    "ModalBeam": (
        "Clamped-free MEMS cantilever, M modal oscillators (eq. (6)) with delta-kick input: "
        "at the start of every doStep the input impulse J changes each modal velocity by "
        "psi_i(xi_a)*J, then the exact free motion follows (with pulse_duration d > 0: J "
        "starts a constant force J/d for the time d instead, integrated exactly over the "
        "following steps). Outputs are taken before the impulse of the communication point. "
        "Dimensionless units of eq. (3)."
    ),
    "PulseController": (
        "Pulsed Digital Oscillator controller: 1-bit quantiser b = sgn(y - offset) (sgn(0) = +1) "
        "and a "
        "delay line of L+1 samples; at sampling instant n the impulse output is "
        "J_n = -sigma*F0*b_(n-L-1) (J_0 = 0, bits before the start = b_pre), 0 between "
        "instants. Communication steps Ts/k. Dimensionless units of eq. (3)."
    ),
    "FrequencyCounter": (
        "Read-out of the PDO bitstream's frequency: the bit b is taken at every sampling "
        "instant n Ts (sgn(b), sgn(0) = +1); per gate of N samples the estimator gives "
        "f_osc in cycles per sample, held until the next gate is complete (valid = 1 from "
        "the first complete gate). Communication steps Ts/k. Dimensionless units of eq. (3)."
    ),
}


#: The DefaultExperiment of both FMUs: 100 sampling periods of the default loop, stepped
#: by Ts, so that each FMU alone runs in a tool with its defaults (e.g. fmpy's simulate_fmu,
#: which steps by stepSize; the controller refuses steps that jump across an instant).
DEFAULT_EXPERIMENT: dict[str, float] = {
    "startTime": 0.0, "stopTime": 100 * default_Ts(), "stepSize": default_Ts()}


@dataclass(frozen=True)
class Variable:
    """One row of the interface table (an array row stands for all its elements).

    ``start`` is a number for scalars, a function of M for per-mode arrays, and
    ``None`` where the start is the value of the default model (outputs) or
    fixed at build time (``n_modes``). ``description`` may contain ``{i}``
    (1-based element) and ``{xi}`` (profile point).
    """

    name: str
    type: str  #: "Real" or "Integer"
    causality: str  #: parameter, calculatedParameter, input, output
    variability: str  #: fixed, continuous, discrete
    description: str
    shape: str = "scalar"  #: "scalar", "modes" (M elements) or "profile" (11 points)
    start: float | int | Callable[[int], tuple[float, ...]] | None = None
    limit: str | None = None  #: key of LIMITS (parameters) or INPUT_LIMITS (inputs)
    unit: str = "1"
    depends_on: tuple[str, ...] = ()  #: inputs with direct feedthrough (outputs only)
    #: the description in the FMI 3.0 clocked variant, where the row is clocked and its
    #: semantics differ from the plain FMUs' (docs/design.md §6); None: the same
    clocked: str | None = None

    @property
    def allowed(self) -> Limit | None:
        """The allowed values of this row (``LIMITS[limit]``), checked at initialisation."""
        if not self.limit:
            return None
        if self.causality != "parameter":
            return INPUT_LIMITS[self.limit]
        return LIMITS[self.limit] if self.limit in LIMITS else FMU_NOISE_LIMITS[self.limit]

    @property
    def initial(self) -> str | None:
        """FMI 2.0 ``initial`` (exact for parameters and outputs, calculated for n_modes)."""
        if self.causality == "input":
            return None
        return "calculated" if self.causality == "calculatedParameter" else "exact"


@dataclass(frozen=True)
class ScalarVariable:
    """One FMI variable: a table row, or one element of an array row."""

    name: str  #: FMI name, ``x0[2]`` for element 2 of x0
    base: str  #: table row name, ``x0``
    index: int | None  #: 0-based element, None for scalars
    value_reference: int
    row: Variable
    description: str
    start: float | int | None



@dataclass(frozen=True)
class Clock:
    """The input clock of one model in the clocked FMI 3.0 variant (docs/design.md §6)."""

    name: str
    #: ``fixed``: time-based periodic, interval fixed at initialisation (a parameter);
    #: ``triggered``: activated by the importer (FMI 3.0 §2.2.9.1, table-overview-clocks)
    interval_variability: str
    #: the causality of the model's variables this clock clocks (all of them)
    clocked_causality: str
    description: str
    #: appended to the model description (MODELS) in the clocked variant
    model_note: str


#: The input clock of each model (clocked FMI 3.0 variant only): the modelDescription
#: (pdo_fmu.fmi.model_description3), config.h and the master's clocked loop take it from here.
CLOCKS: dict[str, Clock] = {
    "PulseController": Clock(
        "sample", "fixed", "output",
        "sampling clock: ticks at tau_n = n Ts (time-based periodic, interval = the "
        "parameter Ts, fixed at initialisation: read it with fmi3GetIntervalDecimal; shift 0)",
        "In this clocked FMI 3.0 variant, instead: the sampling instants are the ticks of the "
        "input clock sample; b and impulse are clocked by it (computed at the tick, readable "
        "in Event Mode, committed by fmi3UpdateDiscreteStates) and held between ticks."),
    "ModalBeam": Clock(
        "kick", "triggered", "input",
        "pulse clock: at a tick the impulse input J changes each modal velocity by "
        "psi_i(xi_a)*J (triggered by the importer at the controller's sampling instants)",
        "In this clocked FMI 3.0 variant, instead: the kick is a discrete state change in "
        "Event Mode at a tick of the input clock kick (committed by "
        "fmi3UpdateDiscreteStates); doStep only propagates."),
}

def _default_gamma(n_modes: int) -> tuple[float, ...]:
    """Default damping of every mode, γᵢ = DEFAULTS["gamma"] (eq. (3))."""
    return (float(DEFAULTS["gamma"]),) * n_modes


def _real(name: str, causality: str, description: str, **kw: object) -> Variable:
    variability = "fixed" if "arameter" in causality else "continuous"
    return Variable(name, "Real", causality, variability, description, **kw)  # type: ignore[arg-type]


_PARAM = "parameter"
_OUT = "output"

#: The interface of every FMU, in value-reference order.
TABLE: dict[str, tuple[Variable, ...]] = {
    "ModalBeam": (
        _real("gamma", _PARAM, "damping gamma_{i} of mode {i} (eq. (3)), below 2*Omega_1^2 "
              "(every mode under-damped)", shape="modes", start=_default_gamma, limit="gamma"),
        _real("xi_s", _PARAM, "sensing point xi_s on the beam (1 = tip)",
              start=DEFAULTS["xi_s"], limit="xi_s"),
        _real("xi_a", _PARAM, "actuation point xi_a on the beam (1 = tip)",
              start=DEFAULTS["xi_a"], limit="xi_a"),
        _real("x0", _PARAM, "initial position of mode {i} (at the start time, after the "
              "absent pulse there)", shape="modes", start=default_x0, limit="x0"),
        _real("xdot0", _PARAM, "initial velocity of mode {i}", shape="modes",
              start=default_xdot0, limit="xdot0"),
        _real("pulse_duration", _PARAM, "duration d of the force an impulse starts: J/d on "
              "[t, t + d) (0 = delta kick; the loop's pulse width delta*Ts, shorter than the "
              "time between impulses)", start=DEFAULTS["pulse_duration"],
              limit="pulse_duration"),
        Variable("n_modes", "Integer", "calculatedParameter", "fixed",
                 "number of beam modes M, fixed when the FMU was built"),
        _real("impulse", "input", "pulse impulse J applied at the start of the next doStep "
              "(velocity jump psi_i(xi_a)*J; 0 between sampling instants)", start=0.0,
              limit="impulse", clocked="pulse impulse J, applied at the next tick of the clock "
              "kick (velocity jump psi_i(xi_a)*J in Event Mode); doStep does not apply it"),
        _real("y", _OUT, "sensed deflection u(xi_s) = sum psi_i(xi_s) x_i"),
        _real("u_tip", _OUT, "tip deflection u(1)"),
        _real("x", _OUT, "modal position x_{i}", shape="modes"),
        _real("xdot", _OUT, "modal velocity dx_{i}/dtau before the impulse of this "
              "communication point", shape="modes"),
        _real("v", _OUT, "map velocity v_{i} of eq. (13) (-(rho x + xdot/Omega^2)/"
              "sqrt(1-rho^2)), before the impulse", shape="modes"),
        _real("energy", _OUT, "stored energy sum 1/2 (xdot_i^2 + Omega_i^4 x_i^2)"),
        _real("energy_injected", _OUT, "energy injected by all pulses so far (exact, "
              "psi_a J xdot + (psi_a J)^2/2 per mode and pulse)"),
        _real("energy_dissipated", _OUT, "energy dissipated by damping so far (closed-form "
              "gamma * integral of xdot^2)"),
        _real("u", _OUT, "beam deflection u(xi = {xi:.1f})", shape="profile"),
        # the noise (docs/model.md §11.4), last: the value references above stay those of
        # the noise-free FMUs
        _real("kT", _PARAM, "thermal energy kT of the force noise on every mode (units of "
              "energy: <xdot_i^2> = kT); the exact increment of each step (0 = none)",
              start=DEFAULTS["kT"], limit="kT"),
        Variable("seed", "Integer", _PARAM, "fixed", "seed of the thermal noise: the draw of "
                 "step m depends only on (seed, mode, m)", start=DEFAULTS["seed"],
                 limit="seed"),
    ),
    "PulseController": (
        _real("Ts", _PARAM, "sampling period Ts (time of eq. (3))", start=default_Ts(), limit="Ts"),
        Variable("L", "Integer", _PARAM, "fixed", "extra loop delay in samples (L+1 in total)",
                 start=DEFAULTS["L"], limit="L"),
        Variable("sigma", "Integer", _PARAM, "fixed", "loop sign sigma of eq. (8)",
                 start=DEFAULTS["sigma"], limit="sigma"),
        _real("F0", _PARAM, "pulse strength F0 of eq. (8) (impulse per pulse)",
              start=DEFAULTS["F0"], limit="F0"),
        Variable("b_pre", "Integer", _PARAM, "fixed", "bits before the start, b_-L ... b_-1 "
                 "(0 = no pulse)", start=DEFAULTS["b_pre"], limit="b_pre"),
        _real("offset", _PARAM, "comparator offset y0: b = sgn(y - y0)",
              start=DEFAULTS["offset"], limit="offset"),
        _real("y", "input", "sensed deflection u(xi_s), sampled at each sampling instant",
              start=0.0),
        _real("impulse", _OUT, "impulse J_n at a sampling instant, 0 at other "
              "communication points (no direct feedthrough)",
              clocked="impulse J_n = -sigma*F0*b_(n-L-1) of the last tick n of the clock sample "
              "(J_0 = 0), held between ticks"),
        Variable("b", "Integer", _OUT, "discrete", "bit sgn(y + e_n - offset) of the current input "
                 "(+1 for y + e_n >= offset; e_n the comparator noise of the last sampling "
                 "instant n, 0 without): the PDO bitstream", depends_on=("y",),
                 clocked="bit b_n = sgn(y + e_n - offset) sampled at the last tick n of the clock "
                 "sample (+1 for y >= offset; +1 before the first tick): the PDO bitstream, "
                 "held between ticks"),
        # the noise (docs/model.md §11.4), last (as the beam's)
        _real("comparator_noise", _PARAM, "standard deviation of the Gaussian noise e_n added "
              "to y before the comparator at sampling instant n (0 = none)",
              start=DEFAULTS["comparator_noise"], limit="comparator_noise"),
        _real("pulse_noise", _PARAM, "relative standard deviation of each pulse's strength: "
              "J_n = -sigma*F0*b_(n-L-1)*(1 + pulse_noise*g_n) (0 = none)",
              start=DEFAULTS["pulse_noise"], limit="pulse_noise"),
        Variable("seed", "Integer", _PARAM, "fixed", "seed of the comparator and pulse noise: "
                 "the draws of instant n depend only on (seed, source, n)",
                 start=DEFAULTS["seed"], limit="seed"),
    ),
    "FrequencyCounter": (
        _real("Ts", _PARAM, "sampling period Ts of the bitstream (the controller's; time of "
              "eq. (3))", start=default_Ts(), limit="Ts"),
        Variable("gate", "Integer", _PARAM, "fixed", "gate N in samples: one estimate per N "
                 "bits", start=DEFAULTS["gate"], limit="gate"),
        Variable("estimator", "Integer", _PARAM, "fixed", "estimator of each gate: 0 = "
                 "sign-change counting, 1 = demodulating (pdo_fmu.core.readout)",
                 start=DEFAULTS["estimator"], limit="estimator"),
        Variable("b", "Integer", "input", "discrete", "bit of the PDO bitstream (the "
                 "controller's b), taken at each sampling instant as sgn(b), sgn(0) = +1",
                 start=1, limit="b"),
        Variable("f_osc", "Real", _OUT, "discrete", "oscillation frequency of the last "
                 "complete gate in cycles per sample (0 before the first gate)"),
        Variable("frequency", "Real", _OUT, "discrete", "f_osc/Ts: cycles per unit of time "
                 "(Hz when the time is in seconds)"),
        Variable("valid", "Integer", _OUT, "discrete", "1 when f_osc is a valid estimate of "
                 "the last complete gate: 0 before the first, and where the demodulating "
                 "estimator lost the oscillation (it acquires again)"),
        Variable("gates", "Integer", _OUT, "discrete", "number of complete gates so far"),
    ),
}

#: The models of the closed loop (the CLI's loop options, PDOParams); the counter reads it.
LOOP_MODELS = ("ModalBeam", "PulseController")


def _size(row: Variable, n_modes: int) -> int | None:
    return {"scalar": None, "modes": n_modes, "profile": len(PROFILE_POINTS)}[row.shape]


def expand(model: str, n_modes: int = int(DEFAULTS["n_modes"])) -> list[ScalarVariable]:
    """The FMI variables of ``model`` for M = ``n_modes``, in value-reference order.

    Array rows expand element by element (``x0[1]`` … ``x0[M]``, 1-based as in
    eq. (6); the profile ``u[1]`` … ``u[11]`` at ξ = 0, 0.1, …, 1, eq. (4)); the
    value reference of a variable is its position (docs/design.md §2).

    Raises
    ------
    ValueError
        For an unknown model name.
    """
    if model not in TABLE:
        raise ValueError(f"model = {model!r} is invalid: allowed one of {', '.join(TABLE)}")
    out: list[ScalarVariable] = []
    for row in TABLE[model]:
        size = _size(row, n_modes)
        starts = row.start(n_modes) if callable(row.start) else None
        for k in range(1 if size is None else size):
            index = None if size is None else k
            name = row.name if index is None else f"{row.name}[{k + 1}]"
            xi = PROFILE_POINTS[k] if row.shape == "profile" else 0.0
            start = starts[k] if starts is not None else (
                None if callable(row.start) else row.start)
            text = row.description.format(i=k + 1, xi=xi)
            if row.allowed is not None:
                text += f"; allowed {row.allowed.describe(name)}"
            out.append(ScalarVariable(name, row.name, index, len(out), row, text, start))
    return out


def parameter_starts(model: str, n_modes: int = int(DEFAULTS["n_modes"])) -> dict[str, object]:
    """The table's start of every parameter of ``model`` (M = ``n_modes``) by row name,
    an array row as a list (0-based): the values its core model is built from by default
    (:func:`pdo_fmu.core.models.build_model`; the slaves' parameter store, the native
    FMUs' output starts).

    Raises
    ------
    ValueError
        For an unknown model name.
    """
    values: dict[str, object] = {}
    for var in expand(model, n_modes):
        if var.row.causality == "parameter":
            if var.index is None:
                values[var.base] = var.start
            else:
                values.setdefault(var.base, []).append(var.start)  # type: ignore[union-attr]
    return values


def feedthrough(model: str) -> dict[str, tuple[str, ...]]:
    """Output row → the inputs it depends on directly (``depends_on``), for the outputs
    that have any: the ModelStructure of both FMI 2.0 builds."""
    if model not in TABLE:
        raise ValueError(f"model = {model!r} is invalid: allowed one of {', '.join(TABLE)}")
    return {row.name: row.depends_on for row in TABLE[model]
            if row.causality == "output" and row.depends_on}
