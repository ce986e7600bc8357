"""Runs of our FMI 3.0 FMUs (docs/design.md §6) in other FMI importers.

fmusim is a program (run by :func:`run_fmusim3`); fmpy and ecos run in child
processes (tests/harness/isolated.py). Helpers of the FMI 2 runs are reused from
tests/cases/crosstool_cases.py (value_text, make_container, FMUSIM).
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from tests.cases.crosstool_cases import FMUSIM, value_text


def arrays(scalars: dict[str, float | int]) -> dict[str, float | int | tuple]:
    """FMI 2-style scalar names (``x0[1]``, ``x0[2]``) grouped into the FMI 3 array
    variables of the contract (``x0``: one variable, elements in order)."""
    out: dict[str, object] = {}
    for name, value in scalars.items():
        if name.endswith("]"):
            base, index = name[:-1].split("[")
            elems = out.setdefault(base, [])
            assert int(index) == len(elems) + 1, name  # elements come in order
            elems.append(value)
        else:
            out[name] = value
    return {k: tuple(v) if isinstance(v, list) else v for k, v in out.items()}


def start_text(value) -> str:
    """A start value as fmusim parses it: an array as its elements separated by blanks."""
    if isinstance(value, tuple | list):
        return " ".join(value_text(v) for v in value)
    return value_text(value)


def write_input3(path: Path, names: Sequence[str], ts: float, columns: Sequence[Sequence[float]],
                 *, clock: str | None = None, start_time: float = 0.0) -> Path:
    """The input CSV that hands the FMU ``columns[k][n]`` (the variable ``names[k]``)
    over the whole step [tₙ, tₙ₊₁), tₙ = start_time + n·Ts, and, with ``clock``, ticks
    that input clock at every tₙ with n ≥ 1.

    As crosstool_cases.write_held_input: every instant n ≥ 1 has two rows at the same
    time, the previous values then the new ones (a step change: fmusim interpolates
    continuous inputs linearly between rows, takes the later of two rows at an event,
    and a repeated time is an input event). The clock column is 0 in the first row of an
    instant and 1 in the second (FMIStaticInput.c applies an active clock only in Event
    Mode, after the step that ends at the event: the second row). Row 0 has the clock 0:
    fmusim never sets clocks in Initialization Mode nor in the Event Mode right after it
    (FMI3CSSimulation.c), so a tick at the start time cannot be given. Times are written
    as repr(start_time + n·Ts), the double fmusim computes for its n-th point.
    """
    header = ["time", *names, *([clock] if clock else [])]
    with open(path, "w") as fh:
        fh.write(",".join(header) + "\n")
        for n in range(len(columns[0])):
            t = repr(start_time + n * ts)
            if n:
                prev = [repr(float(c[n - 1])) for c in columns]
                fh.write(",".join([t, *prev, *(["0"] if clock else [])]) + "\n")
            now = [repr(float(c[n])) for c in columns]
            fh.write(",".join([t, *now, *([("1" if n else "0")] if clock else [])]) + "\n")
    return path


def run_fmusim3(fmu: str | Path, ts: float, n_samples: int, out_dir: str | Path, *,
                start_values: dict | None = None, outputs: Sequence[str] = (),
                input_file: Path | None = None, event_mode: bool = False,
                start_time: float = 0.0, fmusim: Path = FMUSIM) -> dict[str, np.ndarray]:
    """Run an FMI 3.0 ``fmu`` alone in fmusim (co-simulation), ``n_samples`` steps of Ts
    from ``start_time``; ``event_mode`` is fmusim's ``--event-mode-used``.

    fmusim records after initialisation and after each step; with Event Mode, after an
    input event it records a second row at the same time, after the event's
    fmi3UpdateDiscreteStates (FMI3CSSimulation.c). An array variable is one CSV cell of
    blank-separated elements (16 significant digits): it comes back as a 2-D array,
    one row per record.
    """
    out = Path(out_dir) / f"{Path(fmu).stem}_out3.csv"
    cmd = [str(fmusim), "--interface-type", "cs", "--output-interval", repr(ts),
           "--start-time", repr(start_time), "--stop-time",
           repr(start_time + n_samples * ts), "--output-file", str(out)]
    if event_mode:
        cmd.append("--event-mode-used")
    for name, value in (start_values or {}).items():
        cmd += ["--start-value", name, start_text(value)]
    for name in outputs:
        cmd += ["--output-variable", name]
    if input_file is not None:
        cmd += ["--input-file", str(input_file)]
    r = subprocess.run([*cmd, str(fmu)], capture_output=True, text=True, timeout=300)
    if r.returncode != 0 or not out.exists():
        raise RuntimeError(f"fmusim ended with status {r.returncode}\n{' '.join(cmd)}\n"
                           f"stdout:\n{r.stdout}\nstderr:\n{r.stderr}")
    with open(out, newline="") as fh:
        rows = list(csv.reader(fh))
    names = rows[0]
    result = {}
    for k, name in enumerate(names):
        cells = [row[k].split() for row in rows[1:]]
        values = np.array([[float(v) for v in cell] for cell in cells])
        result[name] = values[:, 0] if values.shape[1] == 1 and name not in _ARRAYS else values
    return result


#: the array variables of the FMUs (kept 2-D even for M = 1)
_ARRAYS = {"x", "xdot", "v", "x0", "xdot0", "u"}


# ----------------------------------------------------------------------------- fmpy
def held_signal(name: str, ts: float, values) -> np.ndarray:
    """The input of fmpy's simulate_fmu that holds ``values[n]`` over [τₙ, τₙ₊₁): the rows
    of crosstool_cases.write_held_input as a structured array (fmpy's Input, like
    fmusim, interpolates between rows and takes the later of two rows at an event)."""
    rows = []
    for n, value in enumerate(values):
        if n:
            rows.append((n * ts, float(values[n - 1])))
        rows.append((n * ts, float(value)))
    return np.array(rows, dtype=[("time", np.float64), (name, np.float64)])


def fmpy_alone(fmu: str, ts: float, n_samples: int, name: str, values, start_values: dict,
               outputs: list[str], use_event_mode: bool = False, clock: str | None = None):
    """One FMI 3.0 FMU alone in fmpy's simulate_fmu, ``name`` driven by ``values`` (held),
    one step per sampling instant. ``clock`` adds that input clock as an input column,
    1 at every instant after the start (as for fmusim). Returns the recorded columns
    (arrays as lists of rows), or ``{"error": text, "log": what fmpy printed}`` when
    fmpy raises (its default logger prints the FMU's log messages)."""
    import contextlib
    import io

    from fmpy import simulate_fmu

    signal = held_signal(name, ts, values)
    if clock is not None:
        ticks = np.r_[0.0, np.tile([0.0, 1.0], len(values) - 1)]
        with_clock = np.empty(len(signal), dtype=[*signal.dtype.descr, (clock, np.float64)])
        for field in signal.dtype.names:
            with_clock[field] = signal[field]
        with_clock[clock] = ticks
        signal = with_clock
    starts = {k: list(v) if isinstance(v, tuple) else v for k, v in start_values.items()}
    printed = io.StringIO()
    try:
        with contextlib.redirect_stdout(printed):
            res = simulate_fmu(fmu, stop_time=n_samples * ts, output_interval=ts,
                               input=signal, start_values=starts, output=outputs,
                               use_event_mode=use_event_mode)
    except Exception as exc:  # fmpy raises Exception (or KeyError) with the cause
        return {"error": f"{type(exc).__name__}: {exc}", "log": printed.getvalue()}
    return {k: res[k].tolist() for k in res.dtype.names}


# ----------------------------------------------------------------------------- ecos
def ecos_loop3(beam: str, ctrl: str, ts: float, n_samples: int, parameters: dict):
    """ecos (ecospy 0.7.2) runs the loop of the two plain FMI 3.0 FMUs, fixed step Ts.

    ecos imports FMI 3.0 co-simulation FMUs in Step Mode (eventModeUsed = false) and
    treats every variable as a scalar (one value per value reference), so the links
    ``beam::y -> controller::y`` and ``controller::impulse -> beam::impulse`` and the
    scalar parameters (``parameters``, named ``instance::variable``, one ParameterSet)
    are what it can carry; the array parameters x0, xdot0 keep the FMU's start values.
    Returns the beam's y and the controller's b after every step, and the bound
    parameters read back.
    """
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

    EcosLib.set_log_level("warn")
    structure = EcosSimulationStructure()
    structure.add_model("beam", beam)
    structure.add_model("controller", ctrl)
    structure.make_real_connection("beam::y", "controller::y")
    structure.make_real_connection("controller::impulse", "beam::impulse")
    structure.add_parameter_set("case", parameters)
    sim = EcosSimulation(structure=structure, step_size=ts)
    try:
        if not sim.init(parameter_set="case"):
            raise RuntimeError(f"ecos init failed: {EcosLib.get_last_error()}")
        y, b = [], []
        for n in range(n_samples + 1):
            if n:
                sim.step()
            y.append(sim.get_real("beam::y"))
            b.append(sim.get_integer("controller::b"))
        bound = {k: (sim.get_real(k) if isinstance(v, float) else sim.get_integer(k))
                 for k, v in parameters.items()}
        sim.terminate()
    finally:
        sim.free()
    return {"y": y, "b": b, "bound": bound}


# ------------------------------------------------------------------------ container
def make_container3(beam: str | Path, ctrl: str | Path, p, out_dir: str | Path,
                    links: Sequence[Sequence[str]] = ()) -> Path:
    """Both FMI 3.0 FMUs in an FMI 3.0 container of fmu-manipulation-toolbox.

    The description of crosstool_cases.make_container (links y -> y, impulse ->
    impulse; outputs y, b, impulse; step_size Ts; the default parallel schedule), with
    the case ``p`` as start values in the FMI 3 form: the array parameters x0, xdot0 as
    one blank-separated value each (fmucontainer checks the count against the array's
    size). ``links`` adds further links ``[from_fmu, from_port, to_fmu, to_port]``.
    """
    from fmu_manipulation_toolbox.assembly import Assembly

    from pdo_fmu.fmi.interface import beam_parameters, controller_parameters

    work = Path(out_dir)
    work.mkdir(parents=True, exist_ok=True)
    b, c = "ModalBeam.fmu", "PulseController.fmu"
    shutil.copy(beam, work / b)
    shutil.copy(ctrl, work / c)
    description = {
        "name": "PDO.fmu", "step_size": p.Ts, "auto_link": False, "auto_input": False,
        "auto_output": False, "fmu": [b, c],
        "link": [[b, "y", c, "y"], [c, "impulse", b, "impulse"], *map(list, links)],
        "output": [[b, "y", "y"], [c, "b", "b"], [c, "impulse", "impulse"]],
        "start": ([[b, k, value_text(v)] for k, v in beam_parameters(p).items() if "[" not in k]
                  + [[c, k, value_text(v)] for k, v in controller_parameters(p).items()]),
    }
    (work / "PDO.json").write_text(json.dumps(description, indent=1))
    Assembly("PDO.json", fmu_directory=work).make_fmu(fmi_version=3)
    return work / "PDO.fmu"


def ecos_clocked(fmu: str):
    """ecos on a clocked FMI 3.0 FMU alone (ecos log at debug level, printed); prints what
    init() returned. Ends the process the way ecospy 0.7.2 does (see the test)."""
    from ecospy import EcosLib, EcosSimulation, EcosSimulationStructure

    EcosLib.set_log_level("debug")
    structure = EcosSimulationStructure()
    structure.add_model("pdo", fmu)
    sim = EcosSimulation(structure=structure, step_size=0.1)
    print(f"ecos init returned {sim.init()}", flush=True)
    sim.free()
    return "ended"
