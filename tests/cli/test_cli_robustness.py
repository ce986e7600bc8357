"""Allowed input never ends in an internal error; Ctrl-C and memory on long runs.

The explicit cases are the values a hostile tester found (each an internal error
before); the property-based test draws every command's options from the registry
(:data:`pdo_fmu.cli.app.COMMANDS`, so a new command is covered without a change here),
with values at and beyond the ends of their ranges, and runs the command in this
process: the only acceptable endings are 0, a clear error (exit 2), or a disagreement
(exit 1) that is not an internal error.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from pdo_fmu.cli import run
from pdo_fmu.cli.app import COMMANDS, build_parser
from pdo_fmu.cli.options import count, floats, per_mode

ROOT = Path(__file__).resolve().parents[2]
SI = ["--width", "20e-6", "--thickness", "2e-6", "--density", "2330", "--Q", "1000",
      "--impulse", "1e-13", "--steps", "100"]


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    status = run(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


# --------------------------------------------------------------------------- the findings
@pytest.mark.parametrize("extreme, named", [
    (["--length", "1e-300", "--E", "169e9", "--fs", "1e6"], "length = 1e-300 is invalid"),
    (["--length", "200e-6", "--E", "1e-320", "--fs", "1e6"], "youngs_modulus = 1e-320 is "
                                                              "invalid"),
    (["--length", "200e-6", "--E", "169e9", "--fs", "1e-320"], "sampling_frequency = 1e-320 "
                                                                "Hz is invalid"),
    (["--length", "200e-6", "--E", "1e-30", "--thickness", "1e-30", "--fs", "1e6",
      "--impulse", "1e30"], "impulse = 1e+30 N*s is invalid"),  # F0 ~ 3.5e108 > 1e100
], ids=["length", "E", "fs", "impulse"])
def test_extreme_si_values_are_refused_naming_the_parameter(capsys, extreme, named):
    # before: ZeroDivisionError / OverflowError, an internal error
    status, _, err = cli(capsys, "map", *SI, *extreme)
    assert status == 2 and named in err and "allowed" in err, err
    assert "internal error" not in err


def test_the_si_bounds_are_where_the_message_says(capsys):
    # the fs the message allows runs; a little below it is refused (Ts = 1/(fs*T) <= 1e6)
    status, _, err = cli(capsys, "map", *SI, "--length", "200e-6", "--E", "169e9", "--fs",
                         "1e-3")
    lowest = float(err.split("allowed fs >= ")[1].split(" Hz")[0])
    assert status == 2 and cli(capsys, "map", *SI, "--length", "200e-6", "--E", "169e9",
                               "--fs", repr(lowest * 1.001))[0] == 0
    assert cli(capsys, "map", *SI, "--length", "200e-6", "--E", "169e9", "--fs",
               repr(lowest * 0.99))[0] == 2


@pytest.mark.parametrize("fractions", ["0", "-1", "0,-0.5"])
def test_offset_sweep_without_a_positive_fraction(capsys, tmp_path, fractions):
    # before: IndexError in the figure (its log axis shows the fractions > 0 only)
    status, out, err = cli(capsys, "sweep", f"--offset-fractions={fractions}", "--points",
                           "3", "--steps", "2000", "--out", str(tmp_path), "--json")
    assert status == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    assert [r["fraction"] for r in s["rows"]][::2] == [float(f) for f in fractions.split(",")]
    assert (tmp_path / "offset_sweep.png").stat().st_size > 0


@pytest.mark.parametrize("value", ["inf", "nan", "-inf", "1e400"])
def test_fidelity_map_modes_that_are_not_whole_numbers(capsys, value):
    # before: OverflowError (int(inf)), an internal error
    status, _, err = cli(capsys, "fidelity", "--map-modes", f"1,{value}", "--steps", "100")
    assert status == 2 and "--map-modes = " in err and "allowed whole numbers" in err, err


def test_the_spectrum_of_a_latched_loop_has_no_line(capsys, tmp_path):
    # before: five "peaks" at 0.5 ... 0.496 of zero power and matplotlib warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        status, out, err = cli(capsys, "spectrum", "--offset", "0.5", "--steps", "3000",
                               "--tail", "1000", "--out", str(tmp_path), "--json")
    assert status == 0 and err == "", err
    s = json.loads(out.strip().splitlines()[-1])
    assert s["latched"] is True and s["peak_frequencies"] == [] and s["period"] == 1
    assert "latched: no spectrum line" in out and "strongest peaks" not in out
    # an oscillating loop still has its peaks (the mode-1 alias among them)
    status, out, _ = cli(capsys, "spectrum", "--steps", "20000", "--tail", "8192", "--out",
                         str(tmp_path), "--json")
    s = json.loads(out.strip().splitlines()[-1])
    assert not s["latched"] and len(s["peak_frequencies"]) == 5
    assert min(abs(f - 0.19) for f in s["peak_frequencies"]) < 2e-3


def test_map_csv_above_the_memory_bound_is_refused_naming_steps(capsys, tmp_path):
    from pdo_fmu.cli.commands.loop import CSV_RECORD_BYTES, csv_bytes_per_sample

    most = CSV_RECORD_BYTES // csv_bytes_per_sample(20) - 1
    status, _, err = cli(capsys, "map", "--steps", "1e8", "--modes", "20", "--csv",
                         str(tmp_path / "t.csv"))
    assert status == 2, err
    assert "--steps = 100000000 is invalid with --csv and --modes 20" in err, err
    assert f"allowed --steps <= {most} (the run records" in err and "2 GiB" in err
    assert not (tmp_path / "t.csv").exists()
    # the bound is where it says: one step fewer than the limit is not refused for memory
    assert csv_bytes_per_sample(20) * (most + 1) <= CSV_RECORD_BYTES


@pytest.mark.parametrize("argv, bound", [
    (["simulate", "--steps", "1e9"], 2**31 // 194 - 1),
    (["verify", "--steps", "1e8", "--modes", "3"], 2**31 // 315 - 1),
    (["spectrum", "--source", "fmu", "--steps", "1e9"], 2**31 // 194 - 1),
], ids=["simulate", "verify", "spectrum fmu"])
def test_co_simulations_above_the_memory_bound_are_refused_before_any_build(capsys, argv,
                                                                            bound, no_fmus):
    # before: the FMUs were built, then "MemoryError: Unable to allocate 82.0 GiB"; the
    # bytes: 2 x (8 x 11 outputs + 9) a sample for M = 2 (the record and the result's
    # arrays), verify adds the map's 8 x (2M + 3) + 1
    status, _, err = cli(capsys, *argv)
    assert status == 2 and f"allowed --steps <= {bound} (the run records" in err, err
    assert "reached the FMU build" not in err


def _run_then_interrupt(args: list[str], after: float, limit_kib: int | None = None):
    """The CLI in a session of its own (under ``ulimit -v``), SIGINT after ``after`` s."""
    command = [sys.executable, "-m", "pdo_fmu.cli", *args]
    if limit_kib is not None:
        command = ["bash", "-c", f"ulimit -v {limit_kib}; exec {' '.join(command)}"]
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    try:
        time.sleep(after)
        ended = proc.poll() is not None
        if not ended:
            os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    return ended, proc.returncode, out, err


@pytest.mark.parametrize("args", [["--steps", "1e9"], ["--steps", "1e8", "--modes", "20"]],
                         ids=["1e9 steps", "1e8 steps, 20 modes"])
def test_map_of_the_longest_runs_stays_in_little_memory_and_stops_on_ctrl_c(args):
    # before: 30 GiB asked for at once, a MemoryError (here: under a 3 GiB address-space
    # limit, at once). Now the map keeps only the final quarter of its bits: it runs, and
    # Ctrl-C stops it with one line
    ended, status, out, err = _run_then_interrupt(["map", *args], after=6.0,
                                                  limit_kib=3 * 2**20)
    assert "MemoryError" not in err and "internal error" not in err, err
    if ended:  # a fast machine: done within the limit
        assert status == 0 and "loop oscillating" in out, (status, err)
    else:
        assert (status, err) == (130, "pdo-fmu map: interrupted\n"), (status, err)


def test_ctrl_c_while_the_cli_imports_its_modules_is_one_line(tmp_path):
    # before: a KeyboardInterrupt traceback (the handler came with the command modules)
    code = ("import signal, sys, os, importlib\n"
            "import pdo_fmu.cli as cli\n"
            "real = importlib.import_module\n"
            "os.kill(os.getpid(), 0)\n"
            "sys.modules.pop('pdo_fmu.cli.app', None)\n"
            "import builtins\n"
            "orig = builtins.__import__\n"
            "def imp(name, *a, **k):\n"
            "    if name == 'app' or name.endswith('cli.app'):\n"
            "        os.kill(os.getpid(), signal.SIGINT)\n"
            "    return orig(name, *a, **k)\n"
            "builtins.__import__ = imp\n"
            "sys.exit(cli.main(['sweep', '--points', '3']))\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                       text=True, timeout=120)
    assert (r.returncode, r.stderr) == (130, "pdo-fmu sweep: interrupted\n"), r.stderr


# --------------------------------------------------------------------------- property-based
#: values at, inside and beyond the ends of the ranges (the CLI must refuse what it does
#: not allow, never fail on it)
FLOATS = [0.0, -0.0, 5e-324, 1e-320, 1e-300, 1e-12, 1e-3, 0.19, 0.5, 0.999, 1.0, 2.0, 3.5,
          1e6, 1e300, math.inf, -math.inf, math.nan, -1.0, -1e-3]
COUNTS = [-1, 0, 1, 2, 3, 17]
#: options whose values are kept small (the run's length) or fixed (the file system)
SMALL = {"--steps": [1, 2, 17, 300], "--points": [1, 2, 3], "--tail": [16, 100, 300],
         "--plot-samples": [1, 2], "--galerkin-modes": [-1, 0, 3, 12], "--elements": [0, 2, 8],
         "--modes": [0, 1, 2, 3, 5]}
SKIPPED = {"-h", "--help", "--version", "--gif", "--fmu-dir", "--scheduler", "--workers",
           "--example", "--no-progress"}

TINY_SPEC = """[base]
n_modes = 2
f1 = 0.19
[vary.f1]
dist = "uniform"
half_width = 0.01
[run]
samples = 2
seed = 1
steps = 200
window = 50
"""


class ReachedFMUs(ValueError):
    """Raised by the patched FMU build: the options were all accepted up to the FMUs."""


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    return build_parser().commands  # type: ignore[attr-defined]


def _option_values(action: argparse.Action, tmp: Path) -> st.SearchStrategy | None:
    """What ``action`` is drawn from (None: not drawn)."""
    name = action.option_strings[0] if action.option_strings else action.dest
    if name in SKIPPED or isinstance(action, argparse._HelpAction):
        return None
    if action.nargs == 0:  # a flag
        return st.just([name])
    if action.choices is not None:
        return st.sampled_from(sorted(action.choices, key=str)).map(lambda c: [f"{name}={c}"])
    if name == "--out":
        return st.just([f"{name}={tmp / 'out'}"])
    if name in ("--csv", "--plot"):
        return st.just([f"{name}={tmp / ('t.csv' if name == '--csv' else 't.png')}"])
    if name in SMALL:
        return st.sampled_from(SMALL[name]).map(lambda v: [f"{name}={v}"])
    if action.type is count:
        return st.sampled_from(COUNTS).map(lambda v: [f"{name}={v}"])
    if action.type is float:
        return st.sampled_from(FLOATS).map(lambda v: [f"{name}={v!r}"])
    if action.type in (floats, per_mode):
        return st.lists(st.sampled_from(FLOATS), min_size=1, max_size=3).map(
            lambda vs: [f"{name}={','.join(repr(v) for v in vs)}"])
    if getattr(action.type, "__name__", "") == "platform_list":
        return st.sampled_from(["all", "x86_64-linux", "nowhere"]).map(lambda v: [f"{name}={v}"])
    return None  # anything else (a free string) is not drawn


@pytest.fixture
def no_fmus(monkeypatch):
    """FMU builds stop the command (each would take seconds): the options are all checked
    before any FMU is built; the co-simulation has its own tests."""
    from pdo_fmu.fmi import builds

    def stop(*args, **kwargs):
        raise ReachedFMUs("reached the FMU build")

    monkeypatch.setattr(builds, "build", stop)


#: examples per command (a study example writes a small study: figures and all)
EXAMPLES = {"study": 3}
#: a physical beam: its inputs, what they replace, the values they are drawn from
SI_NEEDED = ("--length", "--width", "--thickness", "--E", "--density", "--fs", "--Q",
             "--impulse")
SI_CLASH = ("--gamma", "--f1", "--Ts", "--F0", "--c", "--Q", "--impulse", "--force",
            "--pulse-duration", "--length", "--width", "--thickness", "--E", "--density",
            "--fs")
SI_VALUES = [5e-324, 1e-320, 1e-300, 1e-30, 1e-13, 2e-6, 2e-4, 0.5, 1.0, 1000.0, 2330.0,
             1e6, 169e9, 1e30, 1e300]
#: options drawn in every example (left out, their defaults make a long run)
ALWAYS = ("steps", "points", "tail", "galerkin_modes", "elements")


@pytest.mark.parametrize("name", [c.name for c in COMMANDS])
def test_no_allowed_option_value_ends_in_an_internal_error(name, tmp_path_factory, no_fmus,
                                                           capsys):
    parser = _subparsers()[name]
    tmp = tmp_path_factory.mktemp(f"fuzz_{name}")

    @settings(max_examples=EXAMPLES.get(name, 10),
              phases=[Phase.explicit, Phase.reuse, Phase.generate],
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
    @given(data=st.data())
    def check(data: st.DataObject) -> None:
        argv = [name]
        for action in parser._actions:
            if not action.option_strings:  # the study's SPEC.toml
                if action.dest == "spec":
                    spec = tmp / "s.toml"
                    spec.write_text(TINY_SPEC)
                    argv.append(str(spec))
                continue
            values = _option_values(action, tmp)
            if values is not None and (action.dest in ALWAYS
                                       or data.draw(st.booleans(), label=action.dest)):
                argv += data.draw(values, label=action.option_strings[0])
        if "--length" in parser._option_string_actions and data.draw(st.booleans(),
                                                                    label="physical beam"):
            # every input of a physical beam at once (a random subset rarely has them all)
            argv = [a for a in argv if a.split("=")[0] not in SI_CLASH]
            for option in SI_NEEDED:
                argv.append(f"{option}={data.draw(st.sampled_from(SI_VALUES), label=option)!r}")
        if name == "study":
            argv += ["--workers", "0", "--no-progress"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # model-validity warnings of extreme beams
            try:
                status = run(argv)
            except SystemExit as exit_:  # argparse refused a value (its usage line, exit 2)
                status = exit_.code
        err = capsys.readouterr().err
        assert "internal error" not in err, (argv, err)
        assert status in (0, 1, 2, 130), (argv, status, err)
        if name == "study":  # the next example's study starts afresh
            import shutil

            shutil.rmtree(tmp / "out", ignore_errors=True)

    check()
