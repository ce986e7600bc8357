"""A do-nothing FMU with PulseController's variables: the floor of pythonfmu + fmpy."""

from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Integer, Real


class TrivialController(Fmi2Slave):
    description = "benchmark floor: the variables of PulseController, no logic"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = "PulseController"  # a stand-in: the master checks the model name
        self.values = {"Ts": 0.3, "F0": 1e-3, "y": 0.0, "impulse": 0.0, "L": 0, "sigma": 1,
                       "b_pre": 0, "b": 1}
        par = dict(causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                   initial=Fmi2Initial.exact)
        for name in ("Ts", "F0"):
            self._add(Real, name, par)
        for name in ("L", "sigma", "b_pre"):
            self._add(Integer, name, par)
        self._add(Real, "y", dict(causality=Fmi2Causality.input,
                                  variability=Fmi2Variability.continuous), start=0.0)
        self._add(Real, "impulse", dict(causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.exact))
        self._add(Integer, "b", dict(causality=Fmi2Causality.output,
                                     variability=Fmi2Variability.discrete,
                                     initial=Fmi2Initial.exact))

    def _add(self, kind, name, attrs, start=None):
        self.register_variable(kind(name, description=name, start=start, **attrs,
                                    getter=lambda: self.values[name],
                                    setter=lambda v: self.values.__setitem__(name, v)))

    def do_step(self, current_time, step_size):
        return True
