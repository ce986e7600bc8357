"""FrequencyCounter FMU (FMI 2.0 co-simulation, pythonfmu 0.7): the bitstream's frequency.

A thin slave over ``core.counter.FrequencyCounterModel``; its variables come from the
interface table (``core.interface``), the model is built and read through ``core.models``
(docs/design.md §2). ``pdo-fmu build --counter`` copies this file into the FMU under a
module name unique to the build configuration and rewrites the configuration lines below.
"""

import importlib

from pythonfmu.enums import Fmi2Status

# --- build configuration (rewritten by pdo_fmu.fmi.build_pythonfmu) ---
CORE = "pdo_fmu.core"
GUID = None
# --- end of build configuration ---

importlib.import_module(CORE).serve_from(__file__)  # FMUs freed before: docs/design.md §2
_interface = importlib.import_module(CORE + ".interface")
_slave = importlib.import_module(CORE + ".slave")


class FrequencyCounter(_slave.TableSlave):
    MODEL = "FrequencyCounter"
    GUID = GUID
    description = _interface.MODELS[MODEL]

    def apply_input(self, name, value):
        self.model.b = value  # taken at the next sampling instant (no direct feedthrough)

    def do_step(self, current_time, step_size):
        if self.step_problem(step_size) is not None:
            return False
        problem = self.model.check_step(step_size)
        if problem is not None:
            self.log(problem, Fmi2Status.error)
            return False
        self.model.step(step_size)
        self.time = current_time + step_size
        return True
