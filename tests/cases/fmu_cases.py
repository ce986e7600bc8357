"""Functions that load FMUs; the tests run each in a child process (tests/harness/isolated.py)."""

from __future__ import annotations

import json
import os
import resource


def verify_cases(cases, beam, ctrl):
    """Verification dicts for a list of (PDOParams kwargs, n_samples, substeps)."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.verify import verify

    out = []
    for kwargs, n, k in cases:
        result, _ = verify(PDOParams(**kwargs), n, beam, ctrl, substeps=k)
        out.append(result.to_dict())
    return out


def _loop(beam, ctrl, n, h, start=0):
    """Step an initialised pair n times from step index ``start``; record (y, b, x…)."""
    bvr, cvr = beam.vr, ctrl.vr
    names = [v.name for v in beam.md.modelVariables if v.causality == "output"]
    vrs = [bvr[n_] for n_ in names]
    rows = []
    for j in range(start, start + n):
        y = beam.fmu.getReal([bvr["y"]])
        ctrl.fmu.setReal([cvr["y"]], y)
        b = ctrl.fmu.getInteger([cvr["b"]])
        imp = ctrl.fmu.getReal([cvr["impulse"]])
        beam.fmu.setReal([bvr["impulse"]], imp)
        rows.append((b[0], imp[0], tuple(beam.fmu.getReal(vrs))))
        beam.fmu.doStep(j * h, h)
        ctrl.fmu.doStep(j * h, h)
    return rows


def state_round_trips(beam_path, ctrl_path, params_kwargs, k):
    """get/set and serialise/deserialise FMU state: the following steps must repeat exactly."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.instance import LoadedFMU
    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    p = PDOParams(**params_kwargs)
    h = p.Ts / k
    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        beam.initialize(beam_parameters(p))
        ctrl.initialize(controller_parameters(p))
        _loop(beam, ctrl, 37 * k + 1, h)  # stop between two sampling instants if k > 1
        start = 37 * k + 1
        sb, sc = beam.fmu.getFMUstate(), ctrl.fmu.getFMUstate()
        blob_b = beam.fmu.serializeFMUstate(sb)
        blob_c = ctrl.fmu.serializeFMUstate(sc)
        first = _loop(beam, ctrl, 300, h, start)
        beam.fmu.setFMUstate(sb)
        ctrl.fmu.setFMUstate(sc)
        again = _loop(beam, ctrl, 300, h, start)
        beam.fmu.freeFMUstate(sb)
        ctrl.fmu.freeFMUstate(sc)
    # a fresh pair of instances, restored from the serialised bytes
    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        beam.initialize(beam_parameters(PDOParams(n_modes=p.n_modes)))
        ctrl.initialize(controller_parameters(PDOParams()))
        sb = beam.fmu.deSerializeFMUstate(blob_b)
        sc = ctrl.fmu.deSerializeFMUstate(blob_c)
        beam.fmu.setFMUstate(sb)
        ctrl.fmu.setFMUstate(sc)
        restored = _loop(beam, ctrl, 300, h, start)
    try:  # our pythonfmu states: a JSON header line, then JSON; the native runtime's: binary
        state_json = json.loads(blob_c.decode().partition("\n")[2])
    except (UnicodeDecodeError, json.JSONDecodeError):
        state_json = None
    return {"first": first, "again": again, "restored": restored, "state_json": state_json}


def several_instances(beam_path, ctrl_path, kwargs_list, n):
    """Several closed loops in one process, stepped interleaved; each vs its own map."""
    import numpy as np

    from pdo_fmu import PDOParams, iterate_map
    from pdo_fmu.fmi.instance import LoadedFMU
    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    params = [PDOParams(**kw) for kw in kwargs_list]
    loops = []
    for p in params:
        beam, ctrl = LoadedFMU(beam_path), LoadedFMU(ctrl_path)
        beam.initialize(beam_parameters(p))
        ctrl.initialize(controller_parameters(p))
        loops.append((p, beam, ctrl, []))
    for j in range(n + 1):
        for p, beam, ctrl, bits in loops:
            rows = _loop(beam, ctrl, 1, p.Ts, j)
            bits.append(rows[0][0])
    out = []
    for p, beam, ctrl, bits in loops:
        ref = iterate_map(p, n).bits
        out.append(int(np.count_nonzero(np.array(bits) != ref)))
        beam.close()
        ctrl.close()
    return out


def long_run(beam_path, ctrl_path, n, checkpoints):
    """n closed-loop steps; RSS (kB) at the checkpoints; energy balance at the end."""
    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.instance import LoadedFMU
    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    def rss_kb():
        with open(f"/proc/{os.getpid()}/statm") as fh:
            return int(fh.read().split()[1]) * resource.getpagesize() // 1024

    p = PDOParams(f1=0.19)
    rss = {}
    with LoadedFMU(beam_path) as beam, LoadedFMU(ctrl_path) as ctrl:
        beam.initialize(beam_parameters(p))
        ctrl.initialize(controller_parameters(p))
        bvr, cvr = beam.vr, ctrl.vr
        vr_y, vr_i = [bvr["y"]], [bvr["impulse"]]
        vr_cy, vr_ci = [cvr["y"]], [cvr["impulse"]]
        e_vrs = [bvr["energy"], bvr["energy_injected"], bvr["energy_dissipated"]]
        e0 = beam.fmu.getReal(e_vrs)
        bf, cf, h = beam.fmu, ctrl.fmu, p.Ts
        peak_energy = 0.0
        for j in range(n):
            y = bf.getReal(vr_y)
            cf.setReal(vr_cy, y)
            bf.setReal(vr_i, cf.getReal(vr_ci))
            bf.doStep(j * h, h)
            cf.doStep(j * h, h)
            if (j + 1) in checkpoints:
                rss[j + 1] = rss_kb()
                peak_energy = max(peak_energy, bf.getReal(e_vrs)[0])
        e1 = beam.fmu.getReal(e_vrs)
    return {"rss_kb": rss, "e0": e0, "e1": e1, "peak_energy": peak_energy}


def _bare_instance(path, tmp, name):
    """An FMU instantiated with fmpy alone (no pdo_fmu), set up and in initialisation mode."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, tmp),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def bundled_controller_runs(ctrl_path):
    """Step the controller FMU with fmpy alone while `import pdo_fmu` is blocked."""
    import tempfile

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        fmu, vr = _bare_instance(ctrl_path, tmp, "c")
        fmu.setReal([vr["Ts"]], [1.0])
        fmu.exitInitializationMode()
        for n, y in enumerate([1.0, -1.0, -2.0]):
            fmu.setReal([vr["y"]], [y])
            out.append((fmu.getReal([vr["impulse"]])[0], fmu.getInteger([vr["b"]])[0]))
            fmu.doStep(float(n), 1.0)
        fmu.terminate()
        fmu.freeInstance()
    return out


def bundled_beam_runs(beam_path):
    """Step the beam FMU with fmpy alone while `import pdo_fmu` is blocked."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        fmu, vr = _bare_instance(beam_path, tmp, "b")
        fmu.exitInitializationMode()
        fmu.setReal([vr["impulse"]], [1e-3])
        fmu.doStep(0.0, 0.3)
        values = fmu.getReal([vr["y"], vr["x[1]"], vr["x[2]"]])
        fmu.terminate()
        fmu.freeInstance()
    return values


def error_then_run(beam_path, ctrl_path):
    """An error inside the master frees the instances and files; the next run works."""
    import tempfile as tf

    import numpy as np

    from pdo_fmu import PDOParams, iterate_map
    from pdo_fmu.fmi.master import cosimulate

    def extracted():
        return sorted(p for p in os.listdir(tf.gettempdir()) if p.startswith("pdo_fmu_"))

    before = extracted()
    try:
        cosimulate(PDOParams(n_modes=3), 10, beam_path, ctrl_path)
        raised = None
    except ValueError as err:
        raised = str(err)
    after = extracted()
    r = cosimulate(PDOParams(), 200, beam_path, ctrl_path)
    return {"raised": raised, "leaked": sorted(set(after) - set(before)),
            "mismatches": int(np.count_nonzero(r.b != iterate_map(PDOParams(), 200).bits))}


def load_free_cycles(beam_path, n):
    """n load/free cycles, each instance logging one message (a refused step before
    initialisation); what the per-instance logs of pdo_fmu.fmi.instance hold meanwhile
    and afterwards."""
    from fmpy.fmi1 import FMICallException

    from pdo_fmu.fmi import instance

    own, filed, live = [], [], []
    for _ in range(n):
        with instance.LoadedFMU(beam_path) as beam:
            try:
                beam.fmu.doStep(0.0, 0.1)
            except FMICallException:
                pass
            own.append(len(beam.messages()))
            filed.append(instance.fmu_messages(beam.instance_name) == beam.messages())
            live.append(instance.live_instances() == [beam.instance_name])
        kept = beam.messages()  # the closed instance still has its own log
    return {"own": own, "filed": filed, "live": live, "kept": kept,
            "live_after": instance.live_instances(), "all_after": len(instance.fmu_messages()),
            "bound": instance.RECENT_MESSAGES}


def cosim_with_controller_ts(beam_path, ctrl_path, ts):
    """cosimulate with the controller's Ts overridden (to provoke a refused step)."""
    from unittest import mock

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi import master

    p = PDOParams()
    ctrl_params = {**master.controller_parameters(p), "Ts": ts}
    with mock.patch.object(master, "controller_parameters", lambda _p: ctrl_params):
        return master.cosimulate(p, 10, beam_path, ctrl_path)


def crosscheck_and_replay(out, beam_path, ctrl_path, n, params_kwargs):
    """write_crosscheck for the given loop, then each FMU run alone with fmpy from its
    _in.csv, the step of its _ref.opt and the parameter values its ReadMe lists."""
    import re
    from pathlib import Path

    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    from pdo_fmu import PDOParams
    from pdo_fmu.fmi.crosscheck import write_crosscheck

    folders = write_crosscheck(out, beam_path, ctrl_path, n, PDOParams(**params_kwargs))
    out_ = {}
    for model, folder in folders.items():
        folder = Path(folder)
        readme = (folder / "ReadMe.txt").read_text()
        listed = re.search(r"before initialisation: (.*); the others", readme)
        starts = {}
        for item in (listed.group(1).split(", ") if listed else []):
            name, value = item.split(" = ")
            starts[name] = int(value) if re.fullmatch(r"-?\d+", value) else float(value)
        opt = dict(line.split(",") for line in (folder / f"{model}_ref.opt").read_text().split())
        ref = read_csv(folder / f"{model}_ref.csv")
        outputs = [n_ for n_ in ref.dtype.names if n_ != "time"]
        res = simulate_fmu(str(folder / f"{model}.fmu"), start_time=float(opt["StartTime"]),
                           stop_time=float(opt["StopTime"]),
                           output_interval=float(opt["StepSize"]),
                           input=read_csv(folder / f"{model}_in.csv"), output=outputs,
                           start_values=starts)
        out_[model] = {"readme": readme, "starts": starts, "ref_names": list(ref.dtype.names),
                       "ref": {k: ref[k].tolist() for k in ref.dtype.names},
                       "got": {k: res[k].tolist() for k in ["time", *outputs]}}
    return out_


# ------------------------------------------------ tests/fmi/test_pythonfmu_glue.py (our binary)
def glue_module_once(unzipped_a: str, unzipped_b: str, model: str, guid: str):
    """Instances of one FMU from two unpack folders, the first deleted before the second is
    used: the slave module is executed once (sys.modules), both instances step."""
    import shutil
    import sys
    from pathlib import Path

    from tests.harness.raw_fmu import RawFMU

    a = RawFMU(unzipped_a, Path(unzipped_a, "resources").as_uri())
    ca = a.new(b"a")
    module = Path(unzipped_a, "resources", "slavemodule.txt").read_text().strip()
    first = sys.modules[module]
    shutil.rmtree(unzipped_a)
    b = RawFMU(unzipped_b, Path(unzipped_b, "resources").as_uri())
    cb = b.new(b"b")
    status = a.initialise(ca) | b.initialise(cb)
    status |= a.lib.fmi2DoStep(ca, 0.0, 1e-3, 1) | b.lib.fmi2DoStep(cb, 0.0, 1e-3, 1)
    same = sys.modules[module] is first
    in_path = [p for p in sys.path if "resources" in p]
    a.lib.fmi2FreeInstance(ca)
    b.lib.fmi2FreeInstance(cb)
    return {"made": bool(ca) and bool(cb), "status": status, "same_module": same,
            "sys_path": in_path, "lines": a.lines + b.lines}


def glue_forwarded_messages(unzipped: str, n: int):
    """Our pythonfmu binary: ``n`` messages the slave logs itself (pythonfmu's
    Fmi2Slave.log, on the slave object of this process), forwarded after a valid
    fmi2GetReal, to a logger that calls fmi2GetReal on the same instance at the first
    message (which forwards the queue again). Returns the messages, the status and value of
    the call from inside the callback, and what works afterwards."""
    import gc

    from pythonfmu import Fmi2Slave
    from pythonfmu.enums import Fmi2Status

    from tests.harness.raw_fmu import LINES, RawFMU

    raw = RawFMU(unzipped)
    got: list[tuple] = []
    comp: list[int] = []
    messages: list[str] = []

    def logger(message):
        messages.append(message)
        if comp and not got:  # the first message only (and never recursively)
            got.append(("inside",))
            st, values = raw.get(comp[0], ["impulse"])
            got.append(("Get", st, values[0]))

    raw.set_logger(logger)
    c = raw.new(b"forwarding")
    out: dict[str, object] = {"initialise": raw.initialise(c)}
    comp.append(c)
    slaves = [o for o in gc.get_objects() if isinstance(o, Fmi2Slave)]
    for k in range(n):
        slaves[0].log(f"message {k + 1} of the slave", Fmi2Status.error)
    out["trigger"] = raw.get(c, ["impulse"])[0]
    comp.clear()
    out["got"], out["messages"] = got, messages
    out["reset"] = raw.reset(c)
    out["after"] = raw.initialise(c) | raw.step(c, 0.0, 1e-3)
    raw.free(c)
    out["after free"] = raw.step(c, 0.0, 1e-3)
    raw.set_logger(LINES.append)
    return out
