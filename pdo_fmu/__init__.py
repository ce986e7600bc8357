"""pdo-fmu: a MEMS cantilever in a Pulsed Digital Oscillator, as a physics core,
the closed-form map of the paper (eqs. (13)–(16)) and FMI 2.0 and 3.0 co-simulation FMUs.

Layers, each importing only those before it: ``core`` (numpy only, bundled
into the FMUs) → ``physics`` → ``fmi`` → ``studies`` → ``cli``.

The names below are the public API. The physics is imported at once; the FMI
side and the studies (which pull in fmpy, pythonfmu or matplotlib when used)
are imported on first access (PEP 562), so ``import pdo_fmu`` stays light.
"""

from importlib import import_module

from ._version import __version__ as __version__  # written once, in _version.py
from .core.modes import cantilever_roots, mode_shapes
from .physics.params import PDOParams
from .physics.pdo_map import BatchResult, MapTrajectory, iterate_map, iterate_map_batch
from .physics.units import PhysicalBeam

#: Public name → module that defines it, imported on first access.
_LAZY = {
    "build_fmus": ".fmi.build_pythonfmu",
    "build_native_fmus": ".fmi.build_native",
    "write_ssp": ".fmi.ssp",
    "cosimulate": ".fmi.master",
    "CoSimResult": ".fmi.recording",
    "verify": ".fmi.verify",
    "steady_amplitude": ".studies.analysis",
    "dominant_mode": ".studies.analysis",
    "loop_state": ".studies.analysis",
    "sweep": ".studies.sweep",
    "spectrum": ".studies.bitstream",
}

__all__ = [
    "BatchResult",
    "MapTrajectory",
    "PDOParams",
    "PhysicalBeam",
    "cantilever_roots",
    "iterate_map",
    "iterate_map_batch",
    "mode_shapes",
    *_LAZY,
]


def __getattr__(name: str) -> object:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name], __name__), name)
    raise AttributeError(f"module 'pdo_fmu' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
