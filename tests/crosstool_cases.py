"""Runs of our FMUs in other FMI importers; the tests call these in child processes."""

from __future__ import annotations

import numpy as np


def libcosim_bits(ssp_path: str, n_samples: int, ts: float):
    """libcosim (libcosimpy) runs PDO.ssp, applying its ParameterBindings; returns
    sgn of the beam's y at every communication point and the controller's b.

    libcosim counts time in whole nanoseconds of the model's time unit, so its
    step is round(Ts·1e9)·1e−9, not Ts (the controller tolerates that, docs/design.md §2).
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
    from pdo_fmu.fmi.master import cosimulate

    return cosimulate(PDOParams(**kwargs), n_samples, beam, ctrl).b.tolist()


def sign(values) -> np.ndarray:
    return np.where(np.asarray(values) >= 0.0, 1, -1)


def container_bits(beam_path: str, ctrl_path: str, params_kwargs: dict, n_samples: int,
                   out_dir: str):
    """Both FMUs inside an fmpy container FMU (fmpy.container_fmu), run by simulate_fmu.

    Seen in a probe (fmpy 0.3.32): connections between FMI 2 components must be typed
    Float64 (the container's own variables stay Real), value reference 0 is the
    container's time, outputs must not carry start values (string starts break the
    container's instantiation), and simulate_fmu steps by ``output_interval``, which
    must be a whole multiple of the container's fixedInternalStepSize (here Ts).
    Container parameters carry the case (Ts, x0[1], x0[2]) to the components.
    """
    import copy
    from pathlib import Path

    from fmpy import read_model_description, simulate_fmu
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import (
        CoSimulation,
        DefaultExperiment,
        ModelDescription,
        ModelVariable,
        Unknown,
    )

    from pdo_fmu import PDOParams

    p = PDOParams(**params_kwargs)
    mb, mc = read_model_description(beam_path), read_model_description(ctrl_path)
    beam = Component(name="beam", filename=Path(beam_path), modelDescription=mb)
    ctrl = Component(name="controller", filename=Path(ctrl_path), modelDescription=mc)
    vb = {v.name: v for v in mb.modelVariables}
    vc = {v.name: v for v in mc.modelVariables}

    def float64(v):
        w = copy.copy(v)
        w.type = "Float64"
        return w

    def parameter(name, value):
        return ModelVariable(name=name, type="Real", causality="parameter", variability="fixed",
                             initial="exact", start=repr(float(value)))

    time = ModelVariable(name="time", valueReference=0, type="Real", causality="independent",
                         variability="continuous")
    out_y = ModelVariable(name="y", type="Real", causality="output", variability="continuous")
    out_b = ModelVariable(name="b", type="Integer", causality="output", variability="discrete")
    pars = {"Ts": (parameter("Ts", p.Ts), ctrl, vc["Ts"]),
            "x0_1": (parameter("x0_1", p.x0[0]), beam, vb["x0[1]"]),
            "x0_2": (parameter("x0_2", p.x0[1]), beam, vb["x0[2]"])}
    md = ModelDescription(
        fmiVersion="2.0", modelName="PDO",
        instantiationToken="{6d1c2b4e-0000-4000-8000-5d0c0a1e0001}",
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=p.Ts,
                                  canHandleVariableCommunicationStepSize=True),
        modelVariables=[time, out_y, out_b, *(v for v, _, _ in pars.values())],
        defaultExperiment=DefaultExperiment(startTime="0", stopTime=repr(n_samples * p.Ts),
                                            stepSize=repr(p.Ts)))
    md.outputs = [Unknown(index=2, variable=out_y), Unknown(index=3, variable=out_b)]
    config = Configuration(
        parallelDoStep=False, modelDescription=md, components=[beam, ctrl],
        connections=[
            Connection(startElement=beam, startConnectors=[float64(vb["y"])], endElement=ctrl,
                       endConnectors=[float64(vc["y"])]),
            Connection(startElement=ctrl, startConnectors=[float64(vc["impulse"])],
                       endElement=beam, endConnectors=[float64(vb["impulse"])])],
        variableMappings={out_y: [(beam, vb["y"])], out_b: [(ctrl, vc["b"])],
                          **{v: [(comp, var)] for v, comp, var in pars.values()}})
    work = Path(out_dir)
    (work / "unzipped").mkdir(parents=True, exist_ok=True)
    fmu = work / "PDO_container.fmu"
    create_container_fmu(config, work / "unzipped", fmu)
    res = simulate_fmu(str(fmu), stop_time=n_samples * p.Ts, output_interval=p.Ts,
                       output=["y", "b"])
    return {"y": res["y"].tolist(), "b": res["b"].tolist(), "time": res["time"].tolist()}


def replay_crosscheck(folder: str, model: str, outputs: list[str]):
    """Run one FMU alone with fmpy from its _in.csv and the step of its _ref.opt."""
    from pathlib import Path

    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    folder = Path(folder)
    opt = dict(line.split(",") for line in (folder / f"{model}_ref.opt").read_text().split())
    res = simulate_fmu(str(folder / f"{model}.fmu"), start_time=float(opt["StartTime"]),
                       stop_time=float(opt["StopTime"]), output_interval=float(opt["StepSize"]),
                       input=read_csv(folder / f"{model}_in.csv"), output=outputs)
    return {name: res[name].tolist() for name in ["time", *outputs]}
