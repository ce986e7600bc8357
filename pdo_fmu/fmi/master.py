"""The co-simulation master: ModalBeam + PulseController in a closed loop, on fmpy or
compiled (and the optional read-out FrequencyCounter fed by the controller's bit, on fmpy).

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

from collections.abc import Mapping
from contextlib import ExitStack
from pathlib import Path

from ..physics.params import PDOParams
from . import compiled, loop2, loop3
from .instance import FMUVariant, LoadedFMU, check_n_modes, fmu_variant
from .interface import beam_parameters, controller_parameters, parameter_values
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
    counter_fmu: str | Path | None = None,
    counter_values: Mapping[str, float | int] | None = None,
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
    counter_fmu : path, optional
        A FrequencyCounter FMU of the same build (``pdo-fmu build --counter``): the third
        FMU of the calling sequence (docs/design.md §3), fed by the controller's ``b``; its
        outputs are recorded in :attr:`CoSimResult.counter`. Not in the clocked variant.
    counter_values : mapping, optional
        Its parameters by name besides ``Ts`` (which is ``params.Ts``), e.g.
        ``{"gate": 100, "estimator": 0}``; default the table's starts.
    master : {None, "compiled", "fmpy"}
        Who runs the loop (:func:`check_master`; None: compiled where it is built, fmpy
        with a counter — the compiled master runs the pair only).

    Raises
    ------
    ValueError
        For bad arguments, an FMU/parameter mismatch, FMUs of different FMI versions
        or variants, or a counter with the clocked variant or with ``Ts`` in
        ``counter_values``.
    fmpy.fmi1.FMICallException
        When an FMU call returns an error status (the log says why).
    pdo_fmu.fmi.compiled.FMULoadError
        When the compiled master cannot load or instantiate a binary (fmpy's texts).
    """
    runner = check_master(master)
    if counter_fmu is not None:
        if master == "compiled":
            raise ValueError("master = 'compiled' is invalid with counter_fmu: allowed None or "
                             "'fmpy' (the compiled master runs the pair only, design §5)")
        runner = "fmpy"
    rec = Recording(params, n_samples, substeps, record_every, counter=counter_fmu is not None,
                    by_output=runner == "compiled")
    variant = check_pair(beam_fmu, controller_fmu)
    counter_params = None
    if counter_fmu is not None:
        counter_params = _counter_parameters(params, counter_values)
        vn = fmu_variant(counter_fmu, model="FrequencyCounter", argument="counter_fmu")
        if vn != variant or variant.clocked:
            raise ValueError(
                f"counter_fmu = {str(counter_fmu)!r} ({vn}) is invalid with the pair "
                f"({variant}): allowed a FrequencyCounter of the same FMI version, FMI 2.0 or "
                "plain FMI 3.0 (the counter has no clock)")
    if runner == "compiled":
        return compiled.run(rec, variant, beam_fmu, controller_fmu, beam_parameters(params),
                            controller_parameters(params))
    if variant.fmi_version == "2.0":
        loop = loop2.run
    else:
        loop = loop3.run_clocked if variant.clocked else loop3.run_plain
    with ExitStack() as stack:
        beam = stack.enter_context(LoadedFMU(beam_fmu, model="ModalBeam", argument="beam_fmu"))
        ctrl = stack.enter_context(LoadedFMU(controller_fmu, model="PulseController",
                                             argument="controller_fmu"))
        cnt = None if counter_fmu is None else stack.enter_context(
            LoadedFMU(counter_fmu, model="FrequencyCounter", argument="counter_fmu"))
        check_n_modes(beam, params.n_modes)
        beam.initialize(beam_parameters(params))
        ctrl.initialize(controller_parameters(params))
        if cnt is None:
            loop(rec, beam, ctrl)
            instances = (beam, ctrl)
        else:
            cnt.initialize(counter_params)  # type: ignore[arg-type]
            loop(rec, beam, ctrl, cnt)  # type: ignore[call-arg]
            instances = (beam, ctrl, cnt)
        messages = [(inst.instance_name, *msg) for inst in instances for msg in inst.messages()]
    return rec.result(messages)


def _counter_parameters(params: PDOParams,
                        values: Mapping[str, float | int] | None) -> dict[str, float | int]:
    """The FrequencyCounter's parameters: Ts of the loop, the rest from ``values`` or the
    table's starts (:func:`~pdo_fmu.fmi.interface.parameter_values`)."""
    out = parameter_values("FrequencyCounter", params)
    for name, value in (values or {}).items():
        if name not in out or name == "Ts":
            allowed = ", ".join(n for n in out if n != "Ts")
            raise ValueError(f"counter_values[{name!r}] = {value!r} is invalid: allowed the "
                             f"counter's parameters {allowed} (Ts is the loop's)")
        out[name] = value
    return out
