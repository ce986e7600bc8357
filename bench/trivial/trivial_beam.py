"""A do-nothing FMU with ModalBeam's variables (M = 2): the floor of pythonfmu + fmpy.

The variables come from the interface table (pdo_fmu.core.interface, importable in the
benchmark's process), so the floor always has the real FMU's interface."""

from pythonfmu import Fmi2Slave
from trivial_common import register_table

M = 2


class TrivialBeam(Fmi2Slave):
    description = "benchmark floor: the variables of ModalBeam, no physics"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.modelName = "ModalBeam"  # a stand-in: the master checks the model name
        self.values = register_table(self, "ModalBeam", M)

    def do_step(self, current_time, step_size):
        return True
