"""The FMI 2.0 closed loop of the master (:func:`pdo_fmu.fmi.master.cosimulate`).

Each communication point tⱼ (docs/design.md §3): read beam ``y`` (on a recorded
point, with the other beam outputs in the same fmi2GetReal call); set controller
``y``; read controller ``b`` and ``impulse``; set beam ``impulse``; with the optional
third FMU, the FrequencyCounter: set its ``b`` (on a recorded point, read its outputs);
doStep the beam, the controller (and the counter) by h = Ts/k. The last point is
recorded without a step.

fmpy API: only fmpy's public ``FMU2Slave`` interface is used — the high-level
methods (``instantiate``, ``setupExperiment``, ``getInteger``, ``doStep``, …)
and, in the hot loop, the bound FMI 2.0 functions ``fmi2GetReal(component, vr,
nvr, value)`` etc. with preallocated ctypes arrays. Those check every returned
status and raise :class:`fmpy.fmi1.FMICallException` above fmi2Warning; the loop
adds the communication point to the error.
"""

from __future__ import annotations

from collections.abc import Callable
from ctypes import c_double, c_int

import numpy as np

from .instance import LoadedFMU, loop_error, vr_array
from .recording import Recording

__all__ = ["run", "fmi_calls"]

# The FMI 2.0 functions the loop calls.
_LOOP_CALLS = ("fmi2GetReal", "fmi2SetReal", "fmi2GetInteger", "fmi2SetInteger", "fmi2DoStep")


def fmi_calls(fmu: LoadedFMU) -> tuple[dict[str, Callable[..., int]], object]:
    """The bound FMI 2.0 functions of an instance (fmpy's public ``FMU2Slave`` API) and its
    component pointer, for hot loops with preallocated ctypes arrays.

    ``f["fmi2GetReal"](component, vr, nvr, values)`` calls the FMU's function;
    fmpy checks its status and raises :class:`fmpy.fmi1.FMICallException` above
    fmi2Warning, else returns it (fmpy's list-based ``getReal`` etc. allocate on
    every call, these do not).
    """
    return {name: getattr(fmu.fmu, name) for name in _LOOP_CALLS}, fmu.fmu.component


def run(rec: Recording, beam: LoadedFMU, ctrl: LoadedFMU,
        counter: LoadedFMU | None = None) -> None:
    """The FMI 2.0 loop (module docstring) of two initialised instances, and the optional
    counter fed by the controller's ``b``, recorded into ``rec``.

    Raises
    ------
    fmpy.fmi1.FMICallException
        When an FMU call fails, naming the communication point.
    """
    from fmpy.fmi1 import FMICallException

    every, h, total = rec.every, rec.h, rec.total
    rec_imp, rec_b, rec_all, names = rec.impulse, rec.b, rec.rows, rec.names
    n_names = len(names)
    bvr, cvr = beam.vr, ctrl.vr
    # fmpy's bound FMI functions on preallocated ctypes arrays (its list-based getters
    # allocate on every call); fmpy checks every status and raises FMICallException.
    (bf, bc), (cf, cc) = fmi_calls(beam), fmi_calls(ctrl)
    bgr, bsr, bds = bf["fmi2GetReal"], bf["fmi2SetReal"], bf["fmi2DoStep"]
    cgr, csr, cgi, cds = (cf["fmi2GetReal"], cf["fmi2SetReal"], cf["fmi2GetInteger"],
                          cf["fmi2DoStep"])
    vr_y, vr_imp = vr_array(bvr["y"]), vr_array(bvr["impulse"])
    vr_cy, vr_cimp, vr_b = vr_array(cvr["y"]), vr_array(cvr["impulse"]), vr_array(cvr["b"])
    vr_rec = vr_array(*(bvr[n] for n in names))  # y first: one call reads y and the record
    vals = (c_double * n_names)()
    vals_np = np.ctypeslib.as_array(vals)
    y, imp, bit = (c_double * 1)(), (c_double * 1)(), (c_int * 1)()
    with_counter = counter is not None
    if counter is not None:
        (nf, nc) = fmi_calls(counter)
        ngr, nsi, ngi, nds = (nf["fmi2GetReal"], nf["fmi2SetInteger"], nf["fmi2GetInteger"],
                              nf["fmi2DoStep"])
        nvr = counter.vr
        vr_nb = vr_array(nvr["b"])
        vr_nreal = vr_array(nvr["f_osc"], nvr["frequency"])
        vr_nint = vr_array(nvr["valid"], nvr["gates"])
        nreal, nint = (c_double * 2)(), (c_int * 2)()
        rec_nreal, rec_nint = rec.counter_real, rec.counter_int
    row = 0
    j = 0
    try:
        for j in range(total + 1):
            if j % every == 0:
                bgr(bc, vr_rec, n_names, vals)
                csr(cc, vr_cy, 1, vals)  # vals[0] is y
                cgi(cc, vr_b, 1, bit)
                cgr(cc, vr_cimp, 1, imp)
                bsr(bc, vr_imp, 1, imp)
                rec_all[row] = vals_np
                rec_b[row] = bit[0]
                rec_imp[row] = imp[0]
                if with_counter:
                    nsi(nc, vr_nb, 1, bit)
                    ngr(nc, vr_nreal, 2, nreal)
                    ngi(nc, vr_nint, 2, nint)
                    rec_nreal[row] = nreal  # type: ignore[index]
                    rec_nint[row] = nint  # type: ignore[index]
                row += 1
            else:
                bgr(bc, vr_y, 1, y)
                csr(cc, vr_cy, 1, y)
                cgi(cc, vr_b, 1, bit)
                cgr(cc, vr_cimp, 1, imp)
                bsr(bc, vr_imp, 1, imp)
                if with_counter:
                    nsi(nc, vr_nb, 1, bit)
            if j < total:
                t = j * h
                bds(bc, t, h, 1)
                cds(cc, t, h, 1)
                if with_counter:
                    nds(nc, t, h, 1)
    except FMICallException as err:  # say where in the loop it failed
        raise loop_error(err, j, h) from err
