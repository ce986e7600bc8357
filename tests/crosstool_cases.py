"""Runs of our FMUs in other FMI importers; the tests call these in child processes."""

from __future__ import annotations

import numpy as np


def libcosim_bits(ssp_path: str, n_samples: int, ts: float):
    """libcosim (libcosimpy) runs PDO.ssp, applying its ParameterBindings; returns
    sgn of the beam's y at every communication point and the controller's b.

    libcosim counts time in whole nanoseconds of the model's time unit, so its
    step is round(Ts·1e9)·1e−9, not Ts (the controller tolerates that, DESIGN §2).
    Its fixed-step algorithm transfers outputs to inputs after each step, so the
    controller's b output read after step n is the bit of its input at step n − 1.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    ex = CosimExecution.from_ssp_file(ssp_path, step_size=round(ts * 1e9))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    bvr = {v.name.decode(): v.reference for v in ex.slave_variables(idx["beam"])}
    cvr = {v.name.decode(): v.reference for v in ex.slave_variables(idx["controller"])}
    y, b = [], []
    for n in range(n_samples + 1):
        if n:
            ex.step(1)
        y.append(obs.last_real_values(idx["beam"], [bvr["y"]])[0])
        b.append(obs.last_integer_values(idx["controller"], [cvr["b"]])[0])
    ts = obs.last_real_values(idx["controller"], [cvr["Ts"]])[0]
    return {"y": y, "b": b, "Ts_bound": ts}


def fmpy_ssp_bits(ssp_path: str, n_samples: int):
    """fmpy's simulate_ssp runs PDO.ssp; the parameters are taken from the SSD's own
    ParameterBindings (simulate_ssp applies a ParameterSet with full names)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    ssd = read_ssd(ssp_path)
    params = ParameterSet(name="bound")
    for component in ssd.system.elements:
        for binding in component.parameterBindings:
            for pset in binding.parameterValues:
                for par in pset.parameters:
                    params.parameters.append(Parameter(name=f"{component.name}.{par.name}",
                                                       type=par.type, value=par.value))
    ts = float(next(p.value for p in params.parameters if p.name == "controller.Ts"))
    res = simulate_ssp(ssp_path, stop_time=(n_samples + 0.5) * ts, step_size=ts,
                       parameter_set=params)
    return {"y": res["beam.y"].tolist(), "b": res["controller.b"].tolist(),
            "n_params": len(params.parameters), "Ts_bound": ts}


def master_bits(kwargs: dict, n_samples: int, beam: str, ctrl: str):
    """Our own fmpy master, for comparison."""
    from pdo_fmu import PDOParams
    from pdo_fmu.master import cosimulate

    return cosimulate(PDOParams(**kwargs), n_samples, beam, ctrl).b.tolist()


def sign(values) -> np.ndarray:
    return np.where(np.asarray(values) >= 0.0, 1, -1)
