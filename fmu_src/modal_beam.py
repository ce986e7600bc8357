"""ModalBeam FMU (FMI 2.0 co-simulation, pythonfmu 0.7): the cantilever's modal beam.

A thin slave over ``core.beam.BeamModel``; its variables come from the
interface table (``core.interface``), the model is built and read through
``core.models`` (docs/design.md §2). ``pdo-fmu build``
copies this file into the FMU under a module name unique to the build
configuration and rewrites the configuration lines below, so that the FMU
imports its own bundled copy of the physics core.
"""

import importlib

from pythonfmu.enums import Fmi2Status

# --- build configuration (rewritten by pdo_fmu.fmi.build_pythonfmu) ---
N_MODES = 2
CORE = "pdo_fmu.core"
GUID = None
# --- end of build configuration ---

importlib.import_module(CORE).serve_from(__file__)  # FMUs freed before: docs/design.md §2
_interface = importlib.import_module(CORE + ".interface")
_slave = importlib.import_module(CORE + ".slave")


class ModalBeam(_slave.TableSlave):
    MODEL = "ModalBeam"
    N_MODES = N_MODES
    GUID = GUID
    description = _interface.MODELS[MODEL]

    def do_step(self, current_time, step_size):
        if self.step_problem(step_size) is not None:
            return False
        try:  # a refused pulse (overlap, not finite) leaves the model unchanged: Discard
            self.model.step(self.inputs["impulse"], step_size)
        except ValueError as err:
            self.log(str(err), Fmi2Status.error)
            return False
        self.time = current_time + step_size
        return True
