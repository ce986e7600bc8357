"""The noise cases of tests/fmi/test_fmu_noise.py that load FMUs (run in a child process)."""

from __future__ import annotations


def run_cases(beam: str, controller: str, cases: list[tuple[dict, int, int]]):
    """cosimulate every (PDOParams kwargs, n_samples, k) in this (child) process."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.master import cosimulate

    return [cosimulate(PDOParams(**kw), n, beam, controller, substeps=k) for kw, n, k in cases]


def thermal_averages(beam: str, controller: str, kwargs: dict, seeds: list[int], n: int,
                     k: int, burn: int):
    """Time averages of Omega_i^4 x_i^2 and xdot_i^2 over samples burn … n of each seed."""
    import numpy as np

    from pdo_fmu import PDOParams
    from pdo_fmu.core.modes import cantilever_roots
    from pdo_fmu.fmi.master import cosimulate

    out = []
    for seed in seeds:
        p = PDOParams(seed=seed, **kwargs)
        co = cosimulate(p, n, beam, controller, substeps=k)
        s = co.samples()
        x, xdot = co.x[s][burn:], co.xdot[s][burn:]
        w4 = cantilever_roots(p.n_modes) ** 4
        out.append((np.mean(w4 * x**2, axis=0).tolist(), np.mean(xdot**2, axis=0).tolist()))
    return out


def _loop3(beam, ctrl, n, h, start, n_modes):
    """Step an initialised plain FMI 3.0 pair n times from step ``start``; record (b, J, y, x)."""
    bvr, cvr = beam.vr, ctrl.vr
    fb, fc = beam.fmu, ctrl.fmu
    rows = []
    for j in range(start, start + n):
        y = fb.getFloat64([bvr["y"]])
        fc.setFloat64([cvr["y"]], y)
        b = fc.getInt32([cvr["b"]])
        imp = fc.getFloat64([cvr["impulse"]])
        fb.setFloat64([bvr["impulse"]], imp)
        rows.append((b[0], imp[0], y[0], tuple(fb.getFloat64([bvr["x"]], nValues=n_modes))))
        fb.doStep(j * h, h)
        fc.doStep(j * h, h)
    return rows


def state_round_trips3(beam_path: str, ctrl_path: str, params_kwargs: dict, k: int):
    """fmi3Get/SetFMUState and (de)serialisation of a plain FMI 3.0 pair with noise: the
    following steps repeat exactly (as state_round_trips of tests/cases/fmu_cases.py for
    FMI 2.0)."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.instance import LoadedFMU
    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    p = PDOParams(**params_kwargs)
    h, m = p.Ts / k, p.n_modes
    start = 37 * k + 1  # between two sampling instants if k > 1
    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        beam.initialize(beam_parameters(p))
        ctrl.initialize(controller_parameters(p))
        _loop3(beam, ctrl, start, h, 0, m)
        sb, sc = beam.fmu.getFMUState(), ctrl.fmu.getFMUState()
        blob_b = beam.fmu.serializeFMUState(sb)
        blob_c = ctrl.fmu.serializeFMUState(sc)
        first = _loop3(beam, ctrl, 300, h, start, m)
        beam.fmu.setFMUState(sb)
        ctrl.fmu.setFMUState(sc)
        again = _loop3(beam, ctrl, 300, h, start, m)
        beam.fmu.freeFMUState(sb)
        ctrl.fmu.freeFMUState(sc)
    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        q = p.replace(kT=0.0, comparator_noise=0.0, pulse_noise=0.0, seed=0)
        beam.initialize(beam_parameters(q))
        ctrl.initialize(controller_parameters(q))
        beam.fmu.setFMUState(beam.fmu.deserializeFMUState(blob_b))
        ctrl.fmu.setFMUState(ctrl.fmu.deserializeFMUState(blob_c))
        restored = _loop3(beam, ctrl, 300, h, start, m)
    return {"first": first, "again": again, "restored": restored}


def crosscheck_noise(beam: str, controller: str, out: str, kwargs: dict, n: int):
    """write_crosscheck of a noisy loop: the ReadMe texts and the controller's reference bits."""
    import numpy as np

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.crosscheck import write_crosscheck

    folders = write_crosscheck(out, beam, controller, n, PDOParams(**kwargs))
    ref = np.genfromtxt(folders["PulseController"] / "PulseController_ref.csv", delimiter=",",
                        names=True)
    return {model: (folder / "ReadMe.txt").read_text() for model, folder in folders.items()}, [
        int(b) for b in ref["b"]]


def _ticks3(beam, ctrl, n_ticks, h, k, start, n_modes):
    """The clocked FMI 3.0 loop (docs/design.md §6) for n_ticks ticks from tick ``start``,
    both instances in Event Mode at a tick; record (b, J, y, x) at each tick."""
    from pdo_fmu.core.interface import CLOCKS

    bvr, cvr = beam.vr, ctrl.vr
    fb, fc = beam.fmu, ctrl.fmu
    clock = {fmu: next(v.valueReference for v in fmu_.md.modelVariables
                       if v.name == CLOCKS[fmu_.md.coSimulation.modelIdentifier].name)
             for fmu, fmu_ in ((fb, beam), (fc, ctrl))}
    rows = []
    for n in range(start, start + n_ticks):
        y = fb.getFloat64([bvr["y"]])
        fc.setFloat64([cvr["y"]], y)
        fc.setClock([clock[fc]], [True])
        fc.updateDiscreteStates()
        b, imp = fc.getInt32([cvr["b"]]), fc.getFloat64([cvr["impulse"]])
        fb.setFloat64([bvr["impulse"]], imp)
        fb.setClock([clock[fb]], [True])
        fb.updateDiscreteStates()
        rows.append((b[0], imp[0], y[0], tuple(fb.getFloat64([bvr["x"]], nValues=n_modes))))
        fb.enterStepMode()
        fc.enterStepMode()
        for s in range(k):
            t = (n * k + s) * h
            fb.doStep(t, h)
            fc.doStep(t, h)
        fb.enterEventMode()
        fc.enterEventMode()
    return rows


def state_round_trips3_clocked(beam_path: str, ctrl_path: str, params_kwargs: dict, k: int):
    """As :func:`state_round_trips3` for the clocked FMI 3.0 pair, the states taken in Event
    Mode at a tick (before its clocks are activated)."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.instance import LoadedFMU
    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    p = PDOParams(**params_kwargs)
    h, m, start = p.Ts / k, p.n_modes, 37
    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        beam.initialize(beam_parameters(p))
        ctrl.initialize(controller_parameters(p))
        _ticks3(beam, ctrl, start, h, k, 0, m)
        sb, sc = beam.fmu.getFMUState(), ctrl.fmu.getFMUState()
        blob_b = beam.fmu.serializeFMUState(sb)
        blob_c = ctrl.fmu.serializeFMUState(sc)
        first = _ticks3(beam, ctrl, 200, h, k, start, m)
        beam.fmu.setFMUState(sb)
        ctrl.fmu.setFMUState(sc)
        again = _ticks3(beam, ctrl, 200, h, k, start, m)
        beam.fmu.freeFMUState(sb)
        ctrl.fmu.freeFMUState(sc)
    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        q = p.replace(kT=0.0, comparator_noise=0.0, pulse_noise=0.0, seed=0)
        beam.initialize(beam_parameters(q))
        ctrl.initialize(controller_parameters(q))
        beam.fmu.setFMUState(beam.fmu.deserializeFMUState(blob_b))
        ctrl.fmu.setFMUState(ctrl.fmu.deserializeFMUState(blob_c))
        restored = _ticks3(beam, ctrl, 200, h, k, start, m)
    return {"first": first, "again": again, "restored": restored}
