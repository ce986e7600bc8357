"""A do-nothing FMU with ModalBeam's variables (M = 2): the floor of pythonfmu + fmpy."""

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real

M = 2


class TrivialBeam(Fmi2Slave):
    description = "benchmark floor: the variables of ModalBeam, no physics"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = "ModalBeam"  # a stand-in: the master checks the model name
        self.values = {}
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                   initial=Fmi2Initial.exact)
        out = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                   initial=Fmi2Initial.exact)
        names = (["gamma", "xi_s", "xi_a"] + [f"x0[{i + 1}]" for i in range(M)]
                 + [f"xdot0[{i + 1}]" for i in range(M)])
        for name in names:
            self._add(name, par)
        self.register_variable(Integer("n_modes", description="modes",
                                       causality=Fmi2Causality.calculatedParameter,
                                       variability=Fmi2Variability.fixed,
                                       initial=Fmi2Initial.calculated, getter=lambda: M))
        self._add("impulse", dict(causality=Fmi2Causality.input,
                                  variability=Fmi2Variability.continuous), start=0.0)
        outs = (["y", "u_tip"] + [f"{v}[{i + 1}]" for v in ("x", "xdot", "v") for i in range(M)]
                + ["energy", "energy_injected", "energy_dissipated"]
                + [f"u[{k + 1}]" for k in range(11)])
        for name in outs:
            self._add(name, out)

    def _add(self, name, kind, start=None):
        self.values[name] = 0.0
        self.register_variable(Real(name, description=name, start=start, **kind,
                                    getter=lambda: self.values[name],
                                    setter=lambda v: self.values.__setitem__(name, v)))

    def do_step(self, current_time, step_size):
        return True
