"""Runs of our FMUs in other FMI importers.

The in-process importers (libcosim, fmpy, ecos) run in child processes
(tests/harness/isolated.py); fmusim is a program of its own, run by :func:`run_fmusim`.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sysconfig
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
#: Where scripts/crosstools.sh (run by `make test`) builds the FMI reference importer.
FMUSIM = ROOT / "build" / "tools" / "fmusim"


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


# --------------------------------------------------------------------------- fmusim
def fmusim_env(pythonfmu: bool) -> dict[str, str]:
    """Environment for fmusim: a pythonfmu FMU needs the host to provide libpython.

    fmusim does not link libpython, and the binary of our pythonfmu FMUs does not
    either (docs/fmus.md, "Use in other tools"): LD_PRELOAD loads this interpreter's
    shared libpython (sysconfig LIBDIR/LDLIBRARY, the major.minor the FMUs were built
    with) and PYTHONPATH gives its site-packages (numpy; the FMUs bundle our core).
    Native FMUs need nothing.
    """
    env = dict(os.environ)
    if pythonfmu:
        import numpy

        env["LD_PRELOAD"] = os.path.join(sysconfig.get_config_var("LIBDIR"),
                                         sysconfig.get_config_var("LDLIBRARY"))
        env["PYTHONPATH"] = os.path.dirname(os.path.dirname(numpy.__file__))
    return env


def value_text(value: float | int) -> str:
    """A start value as fmusim/fmucontainer read it: repr of a float round-trips."""
    return repr(float(value)) if isinstance(value, float) else str(int(value))


def write_held_input(path: Path, name: str, ts: float, values) -> Path:
    """The input CSV (time, ``name``) that makes fmusim hand the FMU ``values[n]`` for
    the whole step [τₙ, τₙ₊₁), τₙ = n·Ts.

    fmusim (Reference-FMUs 0.0.39, FMIStaticInput.c) treats a continuous Real input
    as piecewise linear: before each doStep from t it takes the last row with
    time ≤ t (FMIApplyInput with afterEvent, so of two rows with the same time the
    second) and interpolates towards the next row. Each value is therefore written
    twice, at τₙ and again at τₙ₊₁, and the next value follows at the same τₙ₊₁:
    a step change, so the interpolation on [τₙ, τₙ₊₁) runs between two equal values
    and gives values[n] exactly. A repeated time is also an input event for fmusim,
    which then ends the step there — at τₙ₊₁, the regular point anyway. Times are
    written as repr(n·Ts), the same double fmusim computes for its n-th point
    (startTime + n·outputInterval), so the row lookup (exact comparisons) never
    falls on the wrong side of an instant. (With steps of Ts fmusim reads inputs
    only at the instants, where one row per instant would give values[n] too, but
    as a ramp towards values[n+1] in between: the held form is the zero-order hold
    the loop means, whatever fmusim samples.)
    """
    with open(path, "w") as fh:
        fh.write(f"time,{name}\n")
        for n, value in enumerate(values):
            t = repr(n * ts)
            if n:
                fh.write(f"{t},{float(values[n - 1])!r}\n")
            fh.write(f"{t},{float(value)!r}\n")
    return path


def run_fmusim(fmu: str | Path, ts: float, n_samples: int, out_dir: str | Path, *,
               start_values: dict[str, float | int] | None = None,
               outputs: list[str] | None = None, input_file: Path | None = None,
               pythonfmu: bool = False, fmusim: Path = FMUSIM) -> dict[str, np.ndarray]:
    """Run ``fmu`` alone in fmusim (co-simulation) for ``n_samples`` steps of Ts.

    ``--output-interval Ts`` is also the communication step: fmusim steps from
    each output point to the next (the FMUs accept only steps of Ts/k, and the
    repeated rows of :func:`write_held_input` are input events at the same
    instants). fmusim records the outputs after initialisation and after each
    step, so row n is at τₙ, before the FMU has seen the input of τₙ. Returns the
    recorded columns by name (fmusim writes %.16g, 16 significant digits).
    """
    out = Path(out_dir) / f"{Path(fmu).stem}_out.csv"
    cmd = [str(fmusim), "--interface-type", "cs", "--output-interval", repr(ts),
           "--stop-time", repr(n_samples * ts), "--output-file", str(out)]
    for name, value in (start_values or {}).items():
        cmd += ["--start-value", name, value_text(value)]
    for name in outputs or []:
        cmd += ["--output-variable", name]
    if input_file is not None:
        cmd += ["--input-file", str(input_file)]
    r = subprocess.run([*cmd, str(fmu)], env=fmusim_env(pythonfmu), capture_output=True,
                       text=True, timeout=300)
    if r.returncode != 0 or not out.exists():
        raise RuntimeError(f"fmusim ended with status {r.returncode}\n{' '.join(cmd)}\n"
                           f"stdout:\n{r.stdout}\nstderr:\n{r.stderr}")
    with open(out) as fh:
        names = [c.strip('"') for c in fh.readline().strip().split(",")]
    data = np.loadtxt(out, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(names)}


def make_container(beam: str | Path, ctrl: str | Path, p, out_dir: str | Path,
                   fmi_version: int = 2) -> Path:
    """Both FMUs in one container FMU of fmu-manipulation-toolbox (``fmucontainer``).

    The JSON description (the container README's format) names the two FMUs, the
    loop's two links, the container outputs y (beam), b and impulse (controller),
    and the case ``p`` as start values of the embedded FMUs' parameters; nothing
    else is exposed (``auto_*`` off). ``step_size`` = Ts: one container step per
    sampling instant. The default schedule (``sequential`` off: every embedded FMU
    steps from the values its inputs got after the previous step, like libcosim)
    gives eq. (13) exactly, because the controller's impulse has no direct
    feedthrough: the beam's step from τₙ gets Jₙ, the controller's step gets yₙ.
    (``sequential`` would hand the controller the beam's y of the end of the
    same step, the sample of τₙ₊₁ at τₙ — another loop.)
    ``fmi_version`` 3 gives an FMI 3.0 container of the same FMUs (``-fmi 3``).
    """
    from fmu_manipulation_toolbox.assembly import Assembly

    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    work = Path(out_dir)
    work.mkdir(parents=True, exist_ok=True)
    shutil.copy(beam, work / "ModalBeam.fmu")
    shutil.copy(ctrl, work / "PulseController.fmu")
    b, c = "ModalBeam.fmu", "PulseController.fmu"
    description = {
        "name": "PDO.fmu", "step_size": p.Ts, "auto_link": False, "auto_input": False,
        "auto_output": False, "fmu": [b, c],
        "link": [[b, "y", c, "y"], [c, "impulse", b, "impulse"]],
        "output": [[b, "y", "y"], [c, "b", "b"], [c, "impulse", "impulse"]],
        "start": ([[b, k, value_text(v)] for k, v in beam_parameters(p).items()]
                  + [[c, k, value_text(v)] for k, v in controller_parameters(p).items()]),
    }
    (work / "PDO.json").write_text(json.dumps(description, indent=1))
    Assembly("PDO.json", fmu_directory=work).make_fmu(fmi_version=fmi_version)
    return work / "PDO.fmu"


# ----------------------------------------------------------------------------- ecos
def ecos_version() -> str:
    """ecospy's library version (importing it loads libecosc, which needs libtbb12)."""
    from ecospy import EcosLib

    return str(EcosLib.version())


def ecos_bits(ssp_path: str, n_samples: int, ts: float, parameter_set: str | None):
    """ecos (ecospy) runs PDO.ssp with its fixed-step algorithm, step Ts.

    ecos applies the SSP ParameterSet named in ``init(parameter_set=…)`` and no
    other: PDO.ssp's bindings of both components carry the one name
    pdo_fmu.fmi.ssp.PARAMETER_SET. Returns sgn of the beam's y and the controller's
    b read after every step (variables named ``instance::variable``), and the
    parameters the FMUs report back.
    """
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    sim = EcosSimulation(ssp_path=ssp_path, step_size=ts)
    try:
        if not sim.init(parameter_set=parameter_set):
            raise RuntimeError(f"ecos init failed: {EcosLib.get_last_error()}")
        y, b = [], []
        for n in range(n_samples + 1):
            if n:
                sim.step()
            y.append(sim.get_real("beam::y"))
            b.append(sim.get_integer("controller::b"))
        bound = {"Ts": sim.get_real("controller::Ts"), "x0[1]": sim.get_real("beam::x0[1]"),
                 "b_pre": sim.get_integer("controller::b_pre")}
        sim.terminate()
    finally:
        sim.free()
    return {"y": y, "b": b, "bound": bound}


def ecos_fmu_bits(fmu_path: str, n_samples: int, ts: float):
    """ecos runs one FMU alone (``pdo::y`` after every step): an FMI 3.0 container here."""
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

    EcosLib.set_log_level("warn")
    structure = EcosSimulationStructure()
    structure.add_model("pdo", fmu_path)
    sim = EcosSimulation(structure=structure, step_size=ts)
    try:
        if not sim.init():
            raise RuntimeError(f"ecos init failed: {EcosLib.get_last_error()}")
        y = []
        for n in range(n_samples + 1):
            if n:
                sim.step()
            y.append(sim.get_real("pdo::y"))
        sim.terminate()
    finally:
        sim.free()
    return {"y": y}


# ------------------------------------------------------ the three-component system
#: the FrequencyCounter outputs the three-component runs record
COUNTER_OUTPUTS = ("f_osc", "valid", "gates")


def libcosim_counter(ssp_path: str, n_samples: int, ts: float):
    """libcosim runs PDOCounter.ssp (beam → controller → counter): after every step the
    controller's b and the counter's f_osc, valid and gates, and the counter's Ts and gate
    as bound by the SSP's ParameterBindings."""
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    ex = CosimExecution.from_ssp_file(ssp_path, step_size=round(ts * 1e9))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    idx = {s.name.decode(): s.index for s in ex.slave_infos()}
    cvr = {v.name.decode(): v.reference for v in ex.slave_variables(idx["controller"])}
    nvr = {v.name.decode(): v.reference for v in ex.slave_variables(idx["counter"])}
    out: dict[str, list] = {"b": [], "counter_b": [], "f_osc": [], "valid": [], "gates": []}
    for n in range(n_samples + 1):
        if n:
            ex.step(1)
        out["b"].append(obs.last_integer_values(idx["controller"], [cvr["b"]])[0])
        out["counter_b"].append(obs.last_integer_values(idx["counter"], [nvr["b"]])[0])
        out["f_osc"].append(obs.last_real_values(idx["counter"], [nvr["f_osc"]])[0])
        valid, gates = obs.last_integer_values(idx["counter"], [nvr["valid"], nvr["gates"]])
        out["valid"].append(valid)
        out["gates"].append(gates)
    out["bound"] = {"Ts": obs.last_real_values(idx["counter"], [nvr["Ts"]])[0],
                    "gate": obs.last_integer_values(idx["counter"], [nvr["gate"]])[0]}
    return out


def ecos_counter(ssp_path: str, n_samples: int, ts: float, parameter_set: str):
    """ecos runs PDOCounter.ssp with the named parameter set: after every step the
    controller's b, the counter's input b and its outputs, and its bound Ts and gate."""
    from ecospy import EcosLib, EcosSimulation

    EcosLib.set_log_level("warn")
    sim = EcosSimulation(ssp_path=ssp_path, step_size=ts)
    try:
        if not sim.init(parameter_set=parameter_set):
            raise RuntimeError(f"ecos init failed: {EcosLib.get_last_error()}")
        out: dict[str, list] = {"b": [], "counter_b": [], "f_osc": [], "valid": [],
                                "gates": []}
        for n in range(n_samples + 1):
            if n:
                sim.step()
            out["b"].append(sim.get_integer("controller::b"))
            out["counter_b"].append(sim.get_integer("counter::b"))
            out["f_osc"].append(sim.get_real("counter::f_osc"))
            out["valid"].append(sim.get_integer("counter::valid"))
            out["gates"].append(sim.get_integer("counter::gates"))
        out["bound"] = {"Ts": sim.get_real("counter::Ts"),
                        "gate": sim.get_integer("counter::gate")}
        sim.terminate()
    finally:
        sim.free()
    return out
