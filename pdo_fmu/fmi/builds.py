"""One entry for every FMU build: :func:`build`, used by the CLI and the studies.

The variants (docs/design.md §2, §6): ``backend="pythonfmu"`` (FMI 2.0, the Python core
itself, :mod:`pdo_fmu.fmi.build_pythonfmu`) or ``"native"`` (C, FMI 2.0 or 3.0, plain or
clocked, :mod:`pdo_fmu.fmi.build_native`); native FMUs for any of the platforms of
:mod:`pdo_fmu.fmi.platforms` (``platforms=``, docs/platforms.md), pythonfmu for the host's.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .packaging import BuiltFMUs, check_counter, check_fmi
from .platforms import host_platform, parse_platforms

__all__ = ["build", "BACKENDS"]

#: The FMU backends: the pythonfmu FMUs (FMI 2.0 only) and the native C FMUs.
BACKENDS = ("pythonfmu", "native")


def build(out: str | Path, n_modes: int = 2, backend: str = "pythonfmu", fmi: int = 2,
          clocks: bool = False, platforms: str | Sequence[str] | None = None,
          counter: bool = False) -> BuiltFMUs:
    """Build ``ModalBeam.fmu`` and ``PulseController.fmu`` (FMI 2.0: and ``PDO.ssp``) of one
    variant into ``out``.

    Parameters
    ----------
    out : str or Path
        Output folder (created if missing).
    n_modes : int
        Number of beam modes M fixed in the ModalBeam FMU (1 … 100).
    backend : str
        ``"pythonfmu"`` (FMI 2.0 only) or ``"native"`` (C).
    fmi : int
        FMI major version, 2 or 3 (3: native only).
    clocks : bool
        The clocked FMI 3.0 variant (``fmi=3`` only).
    platforms : str or sequence of str, optional
        The FMI 3.0 platform tuples every FMU gets a binary for (docs/platforms.md), or
        ``"all"``; a comma-separated string too (:func:`~pdo_fmu.fmi.platforms.
        parse_platforms`). Default (None): the host's only. Other platforms: native only
        (a pythonfmu FMU needs the host's Python).
    counter : bool
        Also ``FrequencyCounter.fmu``, the read-out of the bitstream's frequency (FMI 2.0:
        and ``PDOCounter.ssp``, beam → controller → counter); not with ``clocks``.

    Returns
    -------
    BuiltFMUs
        The paths (``ssp`` None for FMI 3.0).

    Raises
    ------
    ValueError
        For a bad ``backend``, ``fmi``, ``clocks``, ``platforms`` or ``n_modes``, naming it,
        its value and what is allowed.
    PrerequisiteError
        Without a C compiler (or, for pythonfmu, the Python headers), or without zig for a
        platform other than the host's.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend = {backend!r} is invalid: allowed 'pythonfmu' or 'native'")
    check_fmi(fmi, clocks)
    check_counter(counter, clocks)
    if fmi == 3 and backend == "pythonfmu":
        raise ValueError("backend = 'pythonfmu' with fmi = 3 is invalid: allowed 'native' with "
                         "fmi = 3 (FMI 3.0 FMUs are native only)")
    chosen = parse_platforms(platforms)
    host = host_platform()
    if backend == "pythonfmu" and chosen != (host,):
        raise ValueError(f"platforms = {platforms!r} is invalid with backend = 'pythonfmu': "
                         f"allowed only the host platform {host!r} (a pythonfmu FMU runs the "
                         "host's Python); other platforms need backend = 'native'")
    if backend == "native":
        from .build_native import build_native_fmus

        return build_native_fmus(out, n_modes, fmi=fmi, clocks=clocks, platforms=chosen,
                                 counter=counter)
    from .build_pythonfmu import build_fmus

    return build_fmus(out, n_modes, counter=counter)
