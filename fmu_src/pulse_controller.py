"""PulseController FMU (FMI 2.0 co-simulation, pythonfmu 0.7): quantiser + delay line.

A thin adapter over ``pdo_fmu.controller.PulseControllerModel``; the interface
is DESIGN.md §2. ``pdo-fmu build`` copies this file into the FMU under a module
name unique to the build configuration and rewrites the configuration line below.
"""

import importlib

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

# --- build configuration (rewritten by pdo_fmu.build) ---
CORE = "pdo_fmu"
GUID = None
# --- end of build configuration ---

_controller = importlib.import_module(CORE + ".controller")
_params = importlib.import_module(CORE + ".params")
_support = importlib.import_module(CORE + ".fmu_support")

# pythonfmu 0.7 drops its references to a slave after a Python exception but keeps
# using them: every instance stays referenced here for the life of the process.
_LIVE = []


class PulseController(Fmi2Slave):
    author = "pdo-fmu"
    description = (
        "Pulsed Digital Oscillator controller: 1-bit quantiser b = sgn(y) (sgn(0) = +1) and a "
        "delay line of L+1 samples; at sampling instant n the impulse output is "
        "J_n = -sigma*F0*b_(n-L-1) (J_0 = 0, bits before the start = b_pre), 0 between "
        "instants. Communication steps Ts/k. Dimensionless units of eq. (3)."
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _LIVE.append(self)
        if GUID is not None:
            self.guid = GUID
        self.modelName = "PulseController"
        self.params = _support.ParameterStore(
            {"Ts": _params.PDOParams().Ts, "L": 0, "sigma": 1, "F0": 1e-3, "b_pre": 0},
            self._build, lambda msg: self.log(msg, Fmi2Status.error),
        )
        self.model = self._build(self.params.values)
        self._register()

    def _build(self, v):
        return _controller.PulseControllerModel(v["Ts"], v["L"], v["sigma"], v["F0"], v["b_pre"])

    def _register(self):
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                   initial=Fmi2Initial.exact)
        p = self.params
        self.register_variable(Real(
            "Ts", description="sampling period Ts (dimensionless time of eq. (3)), "
            "0 < Ts <= 1e6", **par, getter=p.getter("Ts"), setter=p.setter("Ts")))
        self.register_variable(Integer(
            "L", description="extra loop delay in samples, 0 <= L <= 1000 (L+1 in total)",
            **par, getter=p.getter("L"), setter=p.setter("L")))
        self.register_variable(Integer(
            "sigma", description="loop sign sigma of eq. (8), -1 or +1", **par,
            getter=p.getter("sigma"), setter=p.setter("sigma")))
        self.register_variable(Real(
            "F0", description="pulse strength F0 of eq. (8) (impulse per pulse), 0 < F0", **par,
            getter=p.getter("F0"), setter=p.setter("F0")))
        self.register_variable(Integer(
            "b_pre", description="bits before the start, b_-L ... b_-1: -1, 0 (no pulse) or 1",
            **par, getter=p.getter("b_pre"), setter=p.setter("b_pre")))
        self.register_variable(Real(
            "y", description="sensed deflection u(xi_s), sampled at each sampling instant",
            causality=Fmi2Causality.input, variability=Fmi2Variability.continuous, start=0.0,
            getter=lambda: self.model.y, setter=self._set_y))
        self.register_variable(Real(
            "impulse", description="impulse J_n at a sampling instant, 0 at other "
            "communication points (no direct feedthrough)", causality=Fmi2Causality.output,
            variability=Fmi2Variability.continuous, initial=Fmi2Initial.exact,
            getter=lambda: self.model.impulse))
        self.register_variable(Integer(
            "b", description="bit sgn(y) of the current input (+1 for y >= 0): the PDO "
            "bitstream", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete,
            initial=Fmi2Initial.exact, getter=lambda: self.model.b))

    def _set_y(self, value):
        self.model.y = self.params.check_input("y", value)

    def set_real(self, vrs, values):
        self.params.check_types(self.vars, vrs, values, Real, "fmi2SetReal")
        super().set_real(vrs, values)

    def set_integer(self, vrs, values):
        self.params.check_types(self.vars, vrs, values, Integer, "fmi2SetInteger")
        super().set_integer(vrs, values)

    def to_xml(self, model_options=None):
        root = super().to_xml(model_options or {})
        starts = {v.name: float(v.getter()) for v in self.vars.values() if isinstance(v, Real)
                  and v.start is not None}
        return _support.finish_model_description(root, starts, feedthrough={"b": ["y"]})

    def exit_initialization_mode(self):
        y = self.model.y
        self.model = self.params.freeze()
        self.model.y = y

    def do_step(self, current_time, step_size):
        problem = self.params.step_problem(step_size) or self.model.check_step(step_size)
        if problem is not None:
            self.log(problem, Fmi2Status.error)
            return False
        self.model.step(step_size)
        return True

    def _get_fmu_state(self):
        return {"params": self.params.get_state(), "model": self.model.get_state()}

    def _set_fmu_state(self, state):
        self.params.set_state(state["params"])
        self.model = self._build(self.params.values)
        self.model.set_state(state["model"])
