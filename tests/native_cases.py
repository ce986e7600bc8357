"""Child-process helpers for tests/test_native.py (they load FMUs)."""

from __future__ import annotations

import time


def lean_loop(beam_path: str, ctrl_path: str, n: int, ts: float):
    """The closed loop with fmpy, in the order of DESIGN §3, exchanging only y and the
    impulse (as tests/c_host/pdo_host.c does); returns the same summary as the C host."""
    from pdo_fmu.master import LoadedFMU

    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        beam.initialize({})
        ctrl.initialize({})
        bf, cf = beam.fmu, ctrl.fmu
        vy, vi = [beam.vr["y"]], [beam.vr["impulse"]]
        cy, ci, cb = [ctrl.vr["y"]], [ctrl.vr["impulse"]], [ctrl.vr["b"]]
        ones, h = 0, 1469598103934665603
        t0 = time.perf_counter()
        for j in range(n + 1):
            y = bf.getReal(vy)
            cf.setReal(cy, y)
            b = cf.getInteger(cb)[0]
            bf.setReal(vi, cf.getReal(ci))
            ones += b > 0
            h = ((h ^ (1 if b > 0 else 0)) * 1099511628211) % 2**64
            if j < n:
                bf.doStep(j * ts, ts)
                cf.doStep(j * ts, ts)
        us = (time.perf_counter() - t0) / n * 1e6
        x1, x2 = bf.getReal([beam.vr["x[1]"], beam.vr["x[2]"]])
    return {"ones": ones, "hash": h, "x1": x1.hex(), "x2": x2.hex(), "us_per_step": us}


def cosim_both(py_beam, py_ctrl, nat_beam, nat_ctrl, kwargs: dict, n: int, k: int):
    """The same loop through both backends with our master."""
    from pdo_fmu import PDOParams
    from pdo_fmu.master import cosimulate

    p = PDOParams(**kwargs)
    a = cosimulate(p, n, py_beam, py_ctrl, substeps=k)
    b = cosimulate(p, n, nat_beam, nat_ctrl, substeps=k)
    return a, b
