"""pdo-fmu: a MEMS cantilever in a Pulsed Digital Oscillator, as a physics core,
the closed-form map of the paper (eqs. (13)–(16)) and FMI 2.0 co-simulation FMUs.

Modules flow one way: ``modes``/``oscillator`` (physics) → ``params`` →
``pdo_map``/``energy`` → CLI.
"""

from .modes import cantilever_roots, mode_shapes
from .params import PDOParams
from .pdo_map import BatchResult, MapTrajectory, iterate_map, iterate_map_batch

__all__ = [
    "BatchResult",
    "MapTrajectory",
    "PDOParams",
    "cantilever_roots",
    "iterate_map",
    "iterate_map_batch",
    "mode_shapes",
]

__version__ = "0.1.0"
