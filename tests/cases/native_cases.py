"""Child-process helpers for tests/fmi/test_native.py (they load FMUs)."""

from __future__ import annotations

import time


def lean_loop(beam_path: str, ctrl_path: str, n: int, ts: float):
    """The closed loop with fmpy, in the order of docs/design.md §3, exchanging only y, b and the
    impulse (as tests/c_host/pdo_host.c does), on fmpy's bound FMI functions with
    preallocated arrays; returns the C host's summary."""
    from ctypes import c_double, c_int

    from pdo_fmu.fmi.instance import LoadedFMU, vr_array
    from pdo_fmu.fmi.loop2 import fmi_calls

    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        beam.initialize({})
        ctrl.initialize({})
        (bf, bc), (cf, cc) = fmi_calls(beam), fmi_calls(ctrl)
        bgr, bsr, bds = bf["fmi2GetReal"], bf["fmi2SetReal"], bf["fmi2DoStep"]
        cgr, csr, cgi, cds = cf["fmi2GetReal"], cf["fmi2SetReal"], cf["fmi2GetInteger"], cf[
            "fmi2DoStep"]
        vy, vi = vr_array(beam.vr["y"]), vr_array(beam.vr["impulse"])
        cy, ci, cb = vr_array(ctrl.vr["y"]), vr_array(ctrl.vr["impulse"]), vr_array(ctrl.vr["b"])
        y, imp, bit = (c_double * 1)(), (c_double * 1)(), (c_int * 1)()
        ones, h = 0, 1469598103934665603
        t0 = time.perf_counter()
        for j in range(n + 1):
            st = (bgr(bc, vy, 1, y) | csr(cc, cy, 1, y) | cgi(cc, cb, 1, bit)
                  | cgr(cc, ci, 1, imp) | bsr(bc, vi, 1, imp))
            up = bit[0] > 0
            ones += up
            h = ((h ^ up) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
            if j < n:
                t = j * ts
                st |= bds(bc, t, ts, 1) | cds(cc, t, ts, 1)
            if st > 1:
                raise RuntimeError(f"an FMI call failed at step {j} (status {st})")
        us = (time.perf_counter() - t0) / n * 1e6
        x1, x2 = beam.fmu.getReal([beam.vr["x[1]"], beam.vr["x[2]"]])
    return {"ones": int(ones), "hash": h, "x1": x1.hex(), "x2": x2.hex(), "us_per_step": us}


def cosim_both(py_beam, py_ctrl, nat_beam, nat_ctrl, kwargs: dict, n: int, k: int):
    """The same loop through both backends with our master."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.master import cosimulate

    p = PDOParams(**kwargs)
    a = cosimulate(p, n, py_beam, py_ctrl, substeps=k)
    b = cosimulate(p, n, nat_beam, nat_ctrl, substeps=k)
    return a, b
