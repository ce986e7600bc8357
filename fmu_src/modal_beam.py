"""ModalBeam FMU (FMI 2.0 co-simulation, pythonfmu 0.7): the cantilever's modal beam.

A thin adapter over ``pdo_fmu.beam.BeamModel``; the interface is DESIGN.md §2.
``pdo-fmu build`` copies this file into the FMU under a module name unique to
the build configuration and rewrites the two configuration lines below, so
that the FMU imports its own bundled copy of the physics core.
"""

import importlib

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

# --- build configuration (rewritten by pdo_fmu.build) ---
N_MODES = 2
CORE = "pdo_fmu"
GUID = None
# --- end of build configuration ---

_beam = importlib.import_module(CORE + ".beam")
_support = importlib.import_module(CORE + ".fmu_support")

# pythonfmu 0.7 drops its references to a slave after a Python exception but keeps
# using them: every instance stays referenced here for the life of the process.
_LIVE = []

_PARAMETERS = {
    "gamma": "damping gamma of eq. (3), 0 <= gamma < 2*Omega_1^2 (dimensionless)",
    "xi_s": "sensing point xi_s on the beam, 0 < xi_s <= 1 (1 = tip; dimensionless)",
    "xi_a": "actuation point xi_a on the beam, 0 < xi_a <= 1 (1 = tip; dimensionless)",
}


class ModalBeam(Fmi2Slave):
    author = "pdo-fmu"
    description = (
        "Clamped-free MEMS cantilever, M modal oscillators (eq. (6)) with delta-kick input: "
        "at the start of every doStep the input impulse J changes each modal velocity by "
        "psi_i(xi_a)*J, then the exact free motion follows. Outputs are taken before the "
        "impulse of the communication point. Dimensionless units of eq. (3)."
    )

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _LIVE.append(self)
        if GUID is not None:
            self.guid = GUID
        self.modelName = "ModalBeam"
        self.params = _support.ParameterStore(
            {"gamma": 0.005, "xi_s": 1.0, "xi_a": 1.0,
             "x0": [1e-3] + [0.0] * (N_MODES - 1), "xdot0": [0.0] * N_MODES},
            self._build, lambda msg: self.log(msg, Fmi2Status.error),
        )
        self.impulse = 0.0
        self.model = self._build(self.params.values)
        self.time = 0.0
        self._register()

    # ------------------------------------------------------------ interface
    def _build(self, v):
        return _beam.BeamModel(N_MODES, v["gamma"], v["xi_s"], v["xi_a"], v["x0"], v["xdot0"])

    def _register(self):
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                   initial=Fmi2Initial.exact)
        out = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                   initial=Fmi2Initial.exact)
        p = self.params
        for name, text in _PARAMETERS.items():
            self.register_variable(Real(name, description=text, **par,
                                        getter=p.getter(name), setter=p.setter(name)))
        for i in range(N_MODES):
            self.register_variable(Real(
                f"x0[{i + 1}]", description=f"initial position of mode {i + 1} (at the start "
                "time, after the absent pulse there)", **par,
                getter=p.getter("x0", i), setter=p.setter("x0", i)))
        for i in range(N_MODES):
            self.register_variable(Real(
                f"xdot0[{i + 1}]", description=f"initial velocity of mode {i + 1}", **par,
                getter=p.getter("xdot0", i), setter=p.setter("xdot0", i)))
        self.register_variable(Integer(
            "n_modes", description="number of beam modes M, fixed when the FMU was built",
            causality=Fmi2Causality.calculatedParameter, variability=Fmi2Variability.fixed,
            initial=Fmi2Initial.calculated, getter=lambda: N_MODES))
        self.register_variable(Real(
            "impulse", description="pulse impulse J applied at the start of the next doStep "
            "(velocity jump psi_i(xi_a)*J; 0 between sampling instants)",
            causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
            start=0.0, getter=lambda: self.impulse, setter=self._set_impulse))
        self.register_variable(Real("y", description="sensed deflection u(xi_s) = sum "
                                    "psi_i(xi_s) x_i", **out, getter=lambda: self.model.y))
        self.register_variable(Real("u_tip", description="tip deflection u(1)", **out,
                                    getter=lambda: self.model.u_tip))
        for i in range(N_MODES):
            self.register_variable(Real(f"x[{i + 1}]", description=f"modal position x_{i + 1}",
                                        **out, getter=lambda i=i: self.model.x[i]))
        for i in range(N_MODES):
            self.register_variable(Real(
                f"xdot[{i + 1}]", description=f"modal velocity dx_{i + 1}/dtau before the "
                "impulse of this communication point", **out,
                getter=lambda i=i: self.model.xdot[i]))
        for i in range(N_MODES):
            self.register_variable(Real(
                f"v[{i + 1}]", description=f"map velocity v_{i + 1} of eq. (13) "
                "(-(rho x + xdot/Omega^2)/sqrt(1-rho^2)), before the impulse", **out,
                getter=lambda i=i: self.model.v(i)))
        self.register_variable(Real(
            "energy", description="stored energy sum 1/2 (xdot_i^2 + Omega_i^4 x_i^2)", **out,
            getter=lambda: self.model.energy))
        self.register_variable(Real(
            "energy_injected", description="energy injected by all pulses so far (exact, "
            "psi_a J xdot + (psi_a J)^2/2 per mode and pulse)", **out,
            getter=lambda: self.model.energy_injected))
        self.register_variable(Real(
            "energy_dissipated", description="energy dissipated by damping so far (closed-form "
            "gamma * integral of xdot^2)", **out, getter=lambda: self.model.energy_dissipated))
        for k, xi in enumerate(_beam.PROFILE_POINTS):
            self.register_variable(Real(
                f"u[{k + 1}]", description=f"beam deflection u(xi = {xi:.1f})", **out,
                getter=lambda k=k: self.model.deflection_at(self.model.psi_profile[k])))

    def _set_impulse(self, value):
        self.impulse = self.params.check_input("impulse", value)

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
        return _support.finish_model_description(root, starts, feedthrough={})

    # ------------------------------------------------------------ lifecycle
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.time = float(start_time)

    def exit_initialization_mode(self):
        self.model = self.params.freeze()

    def do_step(self, current_time, step_size):
        problem = self.params.step_problem(step_size)
        if problem is not None:
            self.log(problem, Fmi2Status.error)
            return False
        self.model.step(self.impulse, step_size)
        self.time = current_time + step_size
        return True

    # ---------------------------------------------------------------- state
    def _get_fmu_state(self):
        return {"params": self.params.get_state(), "model": self.model.get_state(),
                "impulse": self.impulse, "time": self.time}

    def _set_fmu_state(self, state):
        self.params.set_state(state["params"])
        self.model = self._build(self.params.values)
        self.model.set_state(state["model"])
        self.impulse = float(state["impulse"])
        self.time = float(state["time"])

