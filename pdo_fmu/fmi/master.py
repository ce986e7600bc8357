"""The co-simulation master on fmpy: ModalBeam + PulseController in a closed loop.

:func:`cosimulate` loads the pair, checks it and dispatches — nothing else: both files'
FMI version and variant (:func:`check_pair`, from their modelDescription), the
instances (:class:`~pdo_fmu.fmi.instance.LoadedFMU`), M of the beam
(:func:`~pdo_fmu.fmi.instance.check_n_modes`), the parameters
(:func:`~pdo_fmu.fmi.interface.parameter_values`), then the loop of the variant —
:func:`pdo_fmu.fmi.loop2.run` (FMI 2.0), :func:`pdo_fmu.fmi.loop3.run_plain` or
:func:`~pdo_fmu.fmi.loop3.run_clocked` (FMI 3.0) — recorded into a
:class:`~pdo_fmu.fmi.recording.Recording`. The calling sequences: docs/design.md §3, §6.
"""

from __future__ import annotations

from pathlib import Path

from ..physics.params import PDOParams
from . import loop2, loop3
from .instance import FMUVariant, LoadedFMU, check_n_modes, fmu_variant
from .interface import beam_parameters, controller_parameters
from .recording import CoSimResult, Recording

__all__ = ["cosimulate", "check_pair"]


def check_pair(beam_fmu: str | Path, controller_fmu: str | Path) -> FMUVariant:
    """The common variant of the two FMU files (:func:`fmu_variant`).

    Raises
    ------
    ValueError
        If a file is wrong (as :class:`LoadedFMU`) or the two differ in FMI version or
        variant (naming both files and what each is).
    """
    vb = fmu_variant(beam_fmu, model="ModalBeam", argument="beam_fmu")
    vc = fmu_variant(controller_fmu, model="PulseController", argument="controller_fmu")
    if vb != vc:
        raise ValueError(
            f"beam_fmu = {str(beam_fmu)!r} ({vb}) and controller_fmu = "
            f"{str(controller_fmu)!r} ({vc}) are invalid together: allowed two FMUs of the "
            "same FMI version and variant (one pdo-fmu build)")
    return vb


def cosimulate(
    params: PDOParams,
    n_samples: int,
    beam_fmu: str | Path,
    controller_fmu: str | Path,
    *,
    substeps: int = 1,
    record_every: int = 1,
) -> CoSimResult:
    """Run the closed loop over ``n_samples`` sampling periods with fmpy.

    The FMI version (2.0, or 3.0 plain or clocked) is read from both files and picks the
    loop (module docstring).

    Parameters
    ----------
    params : PDOParams
        The loop; its ``n_modes`` must equal the beam FMU's ``n_modes``.
    n_samples : int
        Number of sampling periods N (N·k communication steps).
    beam_fmu, controller_fmu : path
        The FMUs built by ``pdo-fmu build``.
    substeps : int
        k ≥ 1: communication step h = Ts/k, to record the motion between pulses.
    record_every : int
        Keep every r-th communication point (1 = all; for long runs).

    Raises
    ------
    ValueError
        For bad arguments, an FMU/parameter mismatch or FMUs of different FMI versions
        or variants.
    fmpy.fmi1.FMICallException
        When an FMU call returns an error status (the log says why).
    """
    rec = Recording(params, n_samples, substeps, record_every)
    variant = check_pair(beam_fmu, controller_fmu)
    if variant.fmi_version == "2.0":
        loop = loop2.run
    else:
        loop = loop3.run_clocked if variant.clocked else loop3.run_plain
    with LoadedFMU(beam_fmu, model="ModalBeam", argument="beam_fmu") as beam, \
            LoadedFMU(controller_fmu, model="PulseController", argument="controller_fmu") as ctrl:
        check_n_modes(beam, params.n_modes)
        beam.initialize(beam_parameters(params))
        ctrl.initialize(controller_parameters(params))
        loop(rec, beam, ctrl)
        messages = [(inst.instance_name, *msg) for inst in (beam, ctrl) for msg in inst.messages()]
    return rec.result(messages)
