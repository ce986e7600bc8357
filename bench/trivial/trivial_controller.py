"""A do-nothing FMU with PulseController's variables: the floor of pythonfmu + fmpy.

The variables come from the interface table (pdo_fmu.core.interface, importable in the
benchmark's process), so the floor always has the real FMU's interface."""

from pythonfmu import Fmi2Slave
from trivial_common import register_table


class TrivialController(Fmi2Slave):
    description = "benchmark floor: the variables of PulseController, no logic"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = "PulseController"  # a stand-in: the master checks the model name
        self.values = register_table(self, "PulseController", 2)

    def do_step(self, current_time, step_size):
        return True
