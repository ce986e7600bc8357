"""The co-simulation master: ModalBeam + PulseController in a closed loop, on fmpy or compiled.

:func:`cosimulate` loads the pair, checks it and dispatches — nothing else: both files'
FMI version and variant (:func:`check_pair`, from their modelDescription), then, for
``master="compiled"`` (the default where it is built), :func:`pdo_fmu.fmi.compiled.run`
(the same calls in the same order from C, docs/design.md §5), else with fmpy the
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
from . import compiled, loop2, loop3
from .instance import FMUVariant, LoadedFMU, check_n_modes, fmu_variant
from .interface import beam_parameters, controller_parameters
from .recording import CoSimResult, Recording

__all__ = ["cosimulate", "check_pair", "check_master"]


def check_pair(beam_fmu: str | Path, controller_fmu: str | Path) -> FMUVariant:
    """The common variant of the two FMU files (:func:`fmu_variant`).

    Raises
    ------
    ValueError
        If a file is wrong (as :class:`LoadedFMU`) or the two differ in FMI version or
        variant (naming both files and what each is).
    """
    # from the files read once in a reuse block of the compiled master (the same check)
    variant = compiled.described_variant if compiled.reusing() else fmu_variant
    vb = variant(beam_fmu, model="ModalBeam", argument="beam_fmu")
    vc = variant(controller_fmu, model="PulseController", argument="controller_fmu")
    if vb != vc:
        raise ValueError(
            f"beam_fmu = {str(beam_fmu)!r} ({vb}) and controller_fmu = "
            f"{str(controller_fmu)!r} ({vc}) are invalid together: allowed two FMUs of the "
            "same FMI version and variant (one pdo-fmu build)")
    return vb


def check_master(master: str | None) -> str:
    """The master to run: ``master``, or for None :data:`~pdo_fmu.fmi.compiled.DEFAULT_MASTER`
    ("compiled" where the extension is built and passes its check, else "fmpy").

    Raises
    ------
    ValueError
        For a name other than "compiled" or "fmpy", or "compiled" where it is not built.
    """
    if master is None:
        return compiled.DEFAULT_MASTER
    if master not in compiled.MASTERS:
        raise ValueError(f"master = {master!r} is invalid: allowed None, 'compiled', 'fmpy'")
    if master == "compiled" and not compiled.available():
        raise ValueError(f"master = 'compiled' is invalid here: allowed 'fmpy' "
                         f"({compiled.MASTER_INFO})")
    return master


def cosimulate(
    params: PDOParams,
    n_samples: int,
    beam_fmu: str | Path,
    controller_fmu: str | Path,
    *,
    substeps: int = 1,
    record_every: int = 1,
    master: str | None = None,
) -> CoSimResult:
    """Run the closed loop over ``n_samples`` sampling periods.

    The FMI version (2.0, or 3.0 plain or clocked) is read from both files and picks the
    loop: :func:`pdo_fmu.fmi.loop2.run`, :func:`pdo_fmu.fmi.loop3.run_plain` or
    :func:`pdo_fmu.fmi.loop3.run_clocked` (module docstring), run by fmpy or, the same
    calls in the same order, by the compiled master (the same result, bit for bit).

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
    master : {None, "compiled", "fmpy"}
        Who runs the loop (:func:`check_master`; None: compiled where it is built).

    Raises
    ------
    ValueError
        For bad arguments, an FMU/parameter mismatch or FMUs of different FMI versions
        or variants.
    fmpy.fmi1.FMICallException
        When an FMU call returns an error status (the log says why).
    pdo_fmu.fmi.compiled.FMULoadError
        When the compiled master cannot load or instantiate a binary (fmpy's texts).
    """
    runner = check_master(master)
    rec = Recording(params, n_samples, substeps, record_every, by_output=runner == "compiled")
    variant = check_pair(beam_fmu, controller_fmu)
    if runner == "compiled":
        return compiled.run(rec, variant, beam_fmu, controller_fmu, beam_parameters(params),
                            controller_parameters(params))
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
