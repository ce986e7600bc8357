"""The FMI 3.0 loops of the master: plain (Step Mode only) and clocked (Event Mode at the ticks).

Run by :func:`pdo_fmu.fmi.master.cosimulate` for FMI 3.0 FMUs (``pdo-fmu build
--fmi 3 [--clocks]``) on two initialised instances; instances
(:class:`~pdo_fmu.fmi.instance.LoadedFMU`, fmpy's ``FMU3Slave``), recording
(:class:`~pdo_fmu.fmi.recording.Recording`) and log routing are those of the FMI 2.0
loop. ``x``, ``xdot`` and ``v`` are one FMI 3.0 array variable each: one
``fmi3GetFloat64`` call with the value references of
:data:`~pdo_fmu.fmi.recording.RECORDED` reads the whole record, in element order.

The calling sequences: plain, the FMI 2.0 sequence of docs/design.md §3 with the fmi3
calls; clocked, the ticks of docs/design.md §6 (the controller's interval is read with
``fmi3GetIntervalDecimal`` and must equal Ts; the points between ticks are recorded
after their step, ``impulse`` 0 and ``b`` held since the tick).
``fmi3UpdateDiscreteStates`` is repeated while an FMU reports
``discreteStatesNeedUpdate`` (at most :data:`MAX_EVENT_ITERATIONS` times); an FMU that
asks to terminate or returns early from a step ends the run with an error naming the
call and the communication point. In the hot loop the bound FMI 3.0 functions of fmpy
run on preallocated ctypes arrays; fmpy raises :class:`fmpy.fmi1.FMICallException`
above fmi3Warning.
"""

from __future__ import annotations

from collections.abc import Callable
from ctypes import c_bool, c_double, c_int32

import numpy as np

from ..core.interface import CLOCKS
from .instance import LoadedFMU, loop_error, vr_array
from .recording import RECORDED, Recording

__all__ = ["run_plain", "run_clocked", "fmi3_calls", "check_interval", "clock_vr",
           "MAX_EVENT_ITERATIONS"]

#: Most fmi3UpdateDiscreteStates calls per instance and tick (ours need one).
MAX_EVENT_ITERATIONS = 10

_LOOP_CALLS = ("fmi3GetFloat64", "fmi3SetFloat64", "fmi3GetInt32", "fmi3SetInt32", "fmi3DoStep",
               "fmi3SetClock", "fmi3UpdateDiscreteStates", "fmi3EnterStepMode",
               "fmi3EnterEventMode")


def fmi3_calls(fmu: LoadedFMU) -> tuple[dict[str, Callable[..., int]], object]:
    """The bound FMI 3.0 functions of an instance (fmpy's public ``FMU3Slave`` API) and its
    instance pointer, for hot loops with preallocated ctypes arrays (as
    :func:`pdo_fmu.fmi.loop2.fmi_calls` for FMI 2.0)."""
    return {name: getattr(fmu.fmu, name) for name in _LOOP_CALLS}, fmu.fmu.component


class _Flags:
    """Preallocated outputs of fmi3DoStep and fmi3UpdateDiscreteStates."""

    def __init__(self) -> None:
        self.event, self.terminate, self.early = (c_bool * 1)(), (c_bool * 1)(), (c_bool * 1)()
        self.last = (c_double * 1)()
        self.need, self.nominals, self.values, self.next_defined = (
            (c_bool * 1)(), (c_bool * 1)(), (c_bool * 1)(), (c_bool * 1)())
        self.next_time = (c_double * 1)()


def _clock_vr(fmu: LoadedFMU) -> int:
    """The value reference of the input clock of ``fmu`` (its ``md`` and ``path``)."""
    model = fmu.md.coSimulation.modelIdentifier
    name = CLOCKS[model].name
    clocks = {v.name: v.valueReference for v in fmu.md.modelVariables if v.type == "Clock"}
    if name not in clocks:
        raise ValueError(f"{fmu.path.name} is invalid for the clocked loop: allowed a "
                         f"{model} FMU with the input clock {name!r} (it has "
                         f"{sorted(clocks) or 'no clock'})")
    return clocks[name]


clock_vr = _clock_vr  # the compiled master's too


def _check_interval(ctrl: LoadedFMU, vr_sample: object, ts: float) -> None:
    """The controller's clock period (fmi3GetIntervalDecimal) must be the Ts given."""
    interval, qualifier = (c_double * 1)(), (c_int32 * 1)()
    ctrl.fmu.getIntervalDecimal(vr_sample, interval, qualifier)
    check_interval(ctrl.path.name, ts, interval[0], qualifier[0])


def check_interval(fmu_name: str, ts: float, interval: float, qualifier: int) -> None:
    """Refuse a clock period (fmi3GetIntervalDecimal's ``interval`` and ``qualifier`` of the
    controller's clock, file ``fmu_name``) other than ``ts`` (both masters).

    Raises
    ------
    ValueError
        Naming Ts, the file and the interval it reports.
    """
    from fmpy.fmi3 import fmi3IntervalNotYetKnown

    if qualifier == fmi3IntervalNotYetKnown or interval != ts:
        known = "not yet known" if qualifier == fmi3IntervalNotYetKnown else repr(interval)
        raise ValueError(f"Ts = {ts!r} is invalid for {fmu_name}: allowed its clock "
                         f"period (fmi3GetIntervalDecimal of 'sample': {known})")


def _step_flags(flags: _Flags, call: str, model: str) -> None:
    from fmpy.fmi1 import FMICallException

    if flags.terminate[0] or flags.early[0]:
        what = "terminateSimulation" if flags.terminate[0] else "earlyReturn"
        raise FMICallException(function=f"{call} of {model} ({what} = true, not supported by "
                               "this master)", status=3)


def _stepper(bds: Callable[..., int], bc: object, cds: Callable[..., int], cc: object,
             h: float, fl: _Flags) -> Callable[[float], None]:
    """``step(t)``: fmi3DoStep of the beam, then of the controller, from t by h; an FMU
    that asks to terminate or returns early ends the run (:func:`_step_flags`)."""
    ev, term, early, last = fl.event, fl.terminate, fl.early, fl.last

    def step(t: float) -> None:
        bds(bc, t, h, True, ev, term, early, last)
        if term[0] or early[0]:
            _step_flags(fl, "fmi3DoStep", "ModalBeam")
        cds(cc, t, h, True, ev, term, early, last)
        if term[0] or early[0]:
            _step_flags(fl, "fmi3DoStep", "PulseController")

    return step


def run_plain(rec: Recording, beam: LoadedFMU, ctrl: LoadedFMU,
              counter: LoadedFMU | None = None) -> None:
    """The plain loop (module docstring) of two initialised instances, and the optional
    counter fed by the controller's ``b`` (as :func:`pdo_fmu.fmi.loop2.run`), recorded into
    ``rec``.

    Raises
    ------
    fmpy.fmi1.FMICallException
        When an FMU call fails, an FMU asks to terminate or returns early, naming the call
        and the communication point.
    """
    from fmpy.fmi1 import FMICallException

    every, h, total, names = rec.every, rec.h, rec.total, rec.names
    rows, rec_b, rec_imp = rec.rows, rec.b, rec.impulse
    n_names = len(names)
    bvr, cvr = beam.vr, ctrl.vr
    (bf, bc), (cf, cc) = fmi3_calls(beam), fmi3_calls(ctrl)
    bgf, bsf, bds = bf["fmi3GetFloat64"], bf["fmi3SetFloat64"], bf["fmi3DoStep"]
    cgf, csf, cgi, cds = (cf["fmi3GetFloat64"], cf["fmi3SetFloat64"], cf["fmi3GetInt32"],
                          cf["fmi3DoStep"])
    vr_y, vr_imp = vr_array(bvr["y"]), vr_array(bvr["impulse"])
    vr_cy, vr_cimp, vr_b = vr_array(cvr["y"]), vr_array(cvr["impulse"]), vr_array(cvr["b"])
    vr_rec = vr_array(*(bvr[n] for n in RECORDED))  # y first: one call for y and record
    n_rec_vr = len(RECORDED)
    vals = (c_double * n_names)()
    vals_np = np.ctypeslib.as_array(vals)
    y, imp, bit = (c_double * 1)(), (c_double * 1)(), (c_int32 * 1)()
    fl = _Flags()
    step_pair = _stepper(bds, bc, cds, cc, h, fl)
    with_counter = counter is not None
    if counter is not None:
        nf, nc = fmi3_calls(counter)
        ngf, nsi, ngi, nds = (nf["fmi3GetFloat64"], nf["fmi3SetInt32"], nf["fmi3GetInt32"],
                              nf["fmi3DoStep"])
        nvr = counter.vr
        vr_nb = vr_array(nvr["b"])
        vr_nreal = vr_array(nvr["f_osc"], nvr["frequency"])
        vr_nint = vr_array(nvr["valid"], nvr["gates"])
        nreal, nint = (c_double * 2)(), (c_int32 * 2)()
        rec_nreal, rec_nint = rec.counter_real, rec.counter_int
        ev, term, early, last = fl.event, fl.terminate, fl.early, fl.last
    row = 0
    j = 0
    try:
        for j in range(total + 1):
            if j % every == 0:
                bgf(bc, vr_rec, n_rec_vr, vals, n_names)
                csf(cc, vr_cy, 1, vals, 1)  # vals[0] is y
                cgi(cc, vr_b, 1, bit, 1)
                cgf(cc, vr_cimp, 1, imp, 1)
                bsf(bc, vr_imp, 1, imp, 1)
                rows[row] = vals_np
                rec_b[row] = bit[0]
                rec_imp[row] = imp[0]
                if with_counter:
                    nsi(nc, vr_nb, 1, bit, 1)
                    ngf(nc, vr_nreal, 2, nreal, 2)
                    ngi(nc, vr_nint, 2, nint, 2)
                    rec_nreal[row] = nreal  # type: ignore[index]
                    rec_nint[row] = nint  # type: ignore[index]
                row += 1
            else:
                bgf(bc, vr_y, 1, y, 1)
                csf(cc, vr_cy, 1, y, 1)
                cgi(cc, vr_b, 1, bit, 1)
                cgf(cc, vr_cimp, 1, imp, 1)
                bsf(bc, vr_imp, 1, imp, 1)
                if with_counter:
                    nsi(nc, vr_nb, 1, bit, 1)
            if j < total:
                step_pair(j * h)
                if with_counter:
                    nds(nc, j * h, h, True, ev, term, early, last)
                    if term[0] or early[0]:
                        _step_flags(fl, "fmi3DoStep", "FrequencyCounter")
    except FMICallException as err:  # say where in the loop it failed
        raise loop_error(err, j, h) from err


def run_clocked(rec: Recording, beam: LoadedFMU, ctrl: LoadedFMU) -> None:
    """The clocked loop (module docstring) of two initialised instances, recorded into
    ``rec``.

    Raises
    ------
    ValueError
        If an FMU lacks its input clock, or the controller's clock period is not Ts.
    fmpy.fmi1.FMICallException
        As :func:`run_plain`.
    """
    from fmpy.fmi1 import FMICallException

    every, h, k, n_ticks, names = rec.every, rec.h, rec.k, rec.n, rec.names
    rows, rec_b, rec_imp = rec.rows, rec.b, rec.impulse
    n_names = len(names)
    bvr, cvr = beam.vr, ctrl.vr
    vr_sample, vr_kick = vr_array(_clock_vr(ctrl)), vr_array(_clock_vr(beam))
    _check_interval(ctrl, vr_sample, rec.params.Ts)
    (bf, bc), (cf, cc) = fmi3_calls(beam), fmi3_calls(ctrl)
    bgf, bsf, bds = bf["fmi3GetFloat64"], bf["fmi3SetFloat64"], bf["fmi3DoStep"]
    bsc, bud = bf["fmi3SetClock"], bf["fmi3UpdateDiscreteStates"]
    bstep, bevent = bf["fmi3EnterStepMode"], bf["fmi3EnterEventMode"]
    cgf, csf, cgi, cds = (cf["fmi3GetFloat64"], cf["fmi3SetFloat64"], cf["fmi3GetInt32"],
                          cf["fmi3DoStep"])
    csc, cud = cf["fmi3SetClock"], cf["fmi3UpdateDiscreteStates"]
    cstep, cevent = cf["fmi3EnterStepMode"], cf["fmi3EnterEventMode"]
    vr_y, vr_imp = vr_array(bvr["y"]), vr_array(bvr["impulse"])
    vr_cy, vr_cimp, vr_b = vr_array(cvr["y"]), vr_array(cvr["impulse"]), vr_array(cvr["b"])
    vr_rec = vr_array(*(bvr[n] for n in RECORDED))
    n_rec_vr = len(RECORDED)
    vals = (c_double * n_names)()
    vals_np = np.ctypeslib.as_array(vals)
    y, imp, bit = (c_double * 1)(), (c_double * 1)(), (c_int32 * 1)()
    active = (c_bool * 1)(True)
    fl = _Flags()
    step_pair = _stepper(bds, bc, cds, cc, h, fl)
    term = fl.terminate
    upd_args = (fl.need, fl.terminate, fl.nominals, fl.values, fl.next_defined, fl.next_time)
    need = fl.need

    def update(call: Callable[..., int], inst: object, model: str) -> None:
        for _ in range(MAX_EVENT_ITERATIONS):
            call(inst, *upd_args)
            if term[0]:
                _step_flags(fl, "fmi3UpdateDiscreteStates", model)
            if not need[0]:
                return
        raise FMICallException(function=f"fmi3UpdateDiscreteStates of {model} "
                               f"(discreteStatesNeedUpdate still true after "
                               f"{MAX_EVENT_ITERATIONS} calls)", status=3)

    row = 0
    j = 0
    try:
        for n in range(n_ticks + 1):
            j = n * k
            # Event Mode at the tick τₙ: beam outputs before the kick
            recorded = j % every == 0
            if recorded:
                bgf(bc, vr_rec, n_rec_vr, vals, n_names)
                csf(cc, vr_cy, 1, vals, 1)  # vals[0] is y
            else:
                bgf(bc, vr_y, 1, y, 1)
                csf(cc, vr_cy, 1, y, 1)
            csc(cc, vr_sample, 1, active)
            update(cud, cc, "PulseController")
            cgi(cc, vr_b, 1, bit, 1)
            cgf(cc, vr_cimp, 1, imp, 1)
            bsf(bc, vr_imp, 1, imp, 1)
            bsc(bc, vr_kick, 1, active)
            update(bud, bc, "ModalBeam")
            if recorded:
                rows[row] = vals_np
                rec_b[row] = bit[0]
                rec_imp[row] = imp[0]
                row += 1
            if n == n_ticks:
                break
            bstep(bc)
            cstep(cc)
            for s in range(k):
                step_pair(j * h)
                j += 1
                if s < k - 1 and j % every == 0:  # between ticks: no impulse, b held
                    bgf(bc, vr_rec, n_rec_vr, vals, n_names)
                    rows[row] = vals_np
                    rec_b[row] = bit[0]
                    rec_imp[row] = 0.0
                    row += 1
            bevent(bc)
            cevent(cc)
    except FMICallException as err:  # say where in the loop it failed
        raise loop_error(err, j, h) from err
