"""pdo-fmu: a MEMS cantilever in a Pulsed Digital Oscillator, as a physics core,
the closed-form map of the paper (eqs. (13)–(16)) and FMI 2.0 co-simulation FMUs.

Layers, each importing only those before it: ``core`` (numpy only, bundled
into the FMUs) → ``physics`` → ``fmi`` → ``studies`` → ``cli``.
"""

from .core.modes import cantilever_roots, mode_shapes
from .physics.params import PDOParams
from .physics.pdo_map import BatchResult, MapTrajectory, iterate_map, iterate_map_batch
from .physics.units import PhysicalBeam

__version__ = "0.1.0"

__all__ = [
    "BatchResult",
    "MapTrajectory",
    "PDOParams",
    "PhysicalBeam",
    "cantilever_roots",
    "iterate_map",
    "iterate_map_batch",
    "mode_shapes",
]
