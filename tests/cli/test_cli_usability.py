"""The CLI as a newcomer meets it: the rough edges, each in a child process as a user runs it."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def run(*args, cwd=None, env=None, timeout=300):
    return subprocess.run([sys.executable, "-m", "pdo_fmu.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=timeout)


def test_no_arguments_lists_the_commands_and_exits_0():
    r = run()
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("usage: pdo-fmu") and "\n    study" in r.stdout


def test_demo_help_says_that_it_builds_the_fmus_afresh():
    text = " ".join(run("demo", "--help").stdout.split())
    assert "--fmu-dir FMU_DIR use the FMUs in this folder (default: build them afresh)" in text


@pytest.mark.parametrize(("args", "typo", "hint"), [
    (["map", "--step", "100"], "--step", "--steps"),
    (["sweep", "--point", "3"], "--point", "--points"),
    (["simulate", "--sub", "4"], "--sub", "--substeps"),
    (["study", "x.toml", "--out", "o", "--res"], "--res", "--resume")])
def test_an_abbreviated_option_is_not_taken_for_the_long_one(args, typo, hint):
    # argparse would read "--step 100" as "--steps 100": a typo must not run silently
    r = run(*args)
    assert r.returncode == 2, r.stdout
    assert f"unrecognized arguments: {typo}" in r.stderr
    assert f"did you mean '{hint}'?" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("command", ["map", "simulate", "verify", "sweep", "spectrum",
                                     "fidelity", "crosscheck"])
def test_a_run_of_no_steps_is_refused_naming_steps_and_its_range(command, tmp_path):
    # map used to report "loop latched" from the start alone
    out = ["--out", str(tmp_path)] if command in ("sweep", "spectrum", "fidelity",
                                                  "crosscheck") else []
    r = run(command, "--steps", "0", *out)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "--steps = 0 is invalid: allowed 1 <= --steps <= 1e+09" in r.stderr
    assert "latched" not in r.stdout and "Traceback" not in r.stderr


def test_a_spec_that_is_not_toml_is_named_with_where_the_parser_stopped(tmp_path):
    # it used to report the parser's message as SPEC's value: SPEC = "Expected ..." is invalid
    import re

    r = run("study", "README.md", "--out", str(tmp_path / "o"), cwd=ROOT)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert re.search(r"error: SPEC = 'README.md' is invalid: allowed a TOML file; this is not "
                     r"valid TOML at line \d+, column \d+: \w", r.stderr), r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text("[base]\nn_modes = 2\n[run\n")
    r = run("study", str(bad), "--out", str(tmp_path / "o"))
    assert r.returncode == 2
    assert (f"SPEC = '{bad}' is invalid: allowed a TOML file; this is not valid TOML at line "
            "3, column 5: Expected ']' at the end of a table declaration") in r.stderr
    bad.write_bytes(b"\xff\xfe[base]")
    r = run("study", str(bad), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "this is not UTF-8 text" in r.stderr


@pytest.mark.parametrize(("option", "name", "needle"), [
    ("--plot", "tip.jpg", ".png (a PNG figure); this one ends in '.jpg'"),
    ("--plot", "tip.txt", ".png (a PNG figure); this one ends in '.txt'"),
    ("--plot", "tip", ".png (a PNG figure); this one has no suffix"),
    ("--gif", "beam.png", ".gif (an animated GIF); this one ends in '.png'")])
def test_a_figure_in_a_format_not_written_is_refused_before_the_work(tmp_path, option, name,
                                                                    needle):
    # --plot out/tip.jpg used to fail after the whole run, with matplotlib's message
    path = tmp_path / name
    r = run("simulate", "--steps", "20", option, str(path))
    assert r.returncode == 2 and r.stdout == "", r.stdout  # no "FMUs: ..." report: no run
    assert f"error: {option} = '{path}' is invalid: allowed a file name ending in {needle}" in (
        r.stderr)
    assert not path.exists()


def _documented_si_maps() -> list[list[str]]:
    """The `pdo-fmu map --length ...` examples of README.md and docs/ (continued lines joined).

    An example whose comment mentions a warning demonstrates one and is left out.
    """
    import shlex

    found = []
    for doc in [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]:
        lines = iter(doc.read_text().splitlines())
        for line in lines:
            if not line.lstrip().startswith("pdo-fmu map ") or "--length" not in line:
                continue
            while line.rstrip().endswith("\\"):
                line = line.rstrip()[:-1] + " " + next(lines)
            command, _, comment = line.partition("#")
            if "warn" not in comment:
                found.append(shlex.split(command)[1:])
    return found


def test_the_documented_si_example_is_inside_the_models_validity():
    # the README's showcase used to print "warning: tip amplitude ... 3.21 of the length"
    examples = _documented_si_maps()
    assert examples, "no SI example (pdo-fmu map --length ...) found in README.md or docs/"
    for args in examples:
        r = run(*args)
        assert r.returncode == 0, (args, r.stderr)
        assert "warning:" not in r.stderr, (args, r.stderr)
        if "--json" in args:
            assert json.loads(r.stdout.strip().splitlines()[-1])["si"]["warnings"] == []


def test_the_tip_amplitude_warning_says_times_the_length():
    r = run("map", "--length", "200e-6", "--width", "20e-6", "--thickness", "2e-6", "--E",
            "169e9", "--density", "2330", "--Q", "1000", "--fs", "1e6", "--force", "1e-5",
            "--pulse-duration", "1e-7", "--steps", "200000")
    assert r.returncode == 0, r.stderr
    assert ("warning: tip amplitude 0.000642 m is 3.21 times the length 0.0002 m, above 0.05"
            in r.stderr), r.stderr


@pytest.mark.parametrize("extra", [[], ["--offset-fractions", "0,0.1"]])
def test_sweep_without_out_does_not_replace_a_previous_sweep(tmp_path, extra):
    # it used to overwrite out/sweep.* (or out/offset_sweep.*) silently
    common = ["sweep", "--points", "2", "--steps", "200", *extra]
    first = run(*common, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    files = sorted((tmp_path / "out").iterdir())
    stamps = [p.stat().st_mtime_ns for p in files]
    again = run(*common, "--x0", "0.02,0", cwd=tmp_path)
    assert again.returncode == 2 and again.stdout == ""
    names = ", ".join(f"out/{p.name}" for p in files)
    assert (f"error: --out = 'out' (the default) is invalid: it holds a previous "
            f"{'offset sweep' if extra else 'sweep'} (") in again.stderr
    assert all(f"out/{p.name}" in again.stderr for p in files), (names, again.stderr)
    assert "allowed --out DIR for this one, or --overwrite to replace it" in again.stderr
    assert [p.stat().st_mtime_ns for p in files] == stamps  # untouched
    for flags in (["--overwrite"], ["--out", "out"]):  # asked for: replaced
        r = run(*common, "--x0", "0.02,0", *flags, "--json", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout.strip().splitlines()[-1])["command"] == "sweep"


def test_the_map_csv_names_its_columns_as_the_fmu_variables(tmp_path):
    # one convention: the map CSV said x1, v1 where the co-simulation CSV says x[1], v[1]
    from pdo_fmu.core.interface import expand

    csv = tmp_path / "map.csv"
    assert run("map", "--modes", "3", "--steps", "20", "--csv", str(csv)).returncode == 0
    header = csv.read_text().splitlines()[0].split(",")
    assert header == ["t", "y", "b", "impulse", "x[1]", "x[2]", "x[3]", "v[1]", "v[2]", "v[3]"]
    fmi = {v.name for model in ("ModalBeam", "PulseController") for v in expand(model, 3)}
    assert set(header) - {"t"} <= fmi  # every column but the time is an FMU variable


SMALL_SPEC = """
[base]
n_modes = 2
f1 = 0.19
[vary.f1]
dist = "normal"
sd = 0.01
relative = true
[run]
samples = 4
seed = 3
steps = 2000
window = 500
chunk = 2
"""


def test_the_example_specs_ship_with_the_package_and_run_by_name(tmp_path):
    # examples/tolerance.toml was not in the wheel: `pdo-fmu study --example NAME` finds the
    # package's copy (package data pdo_fmu.examples, the checkout's examples/ folder)
    from pdo_fmu.studies.spec import example_specs, load_spec

    shipped = example_specs()
    assert set(shipped) == {p.stem for p in (ROOT / "examples").glob("*.toml")} >= {"tolerance"}
    for name, res in shipped.items():
        assert res.read_text() == (ROOT / "examples" / f"{name}.toml").read_text()
        load_spec(ROOT / "examples" / f"{name}.toml")  # valid
    assert "--example {tolerance}" in run("study", "--help").stdout
    # wired to run_study: a folder holding another study is refused, after saying where the
    # example is (to copy it)
    spec = tmp_path / "s.toml"
    spec.write_text(SMALL_SPEC)
    assert run("study", str(spec), "--out", str(tmp_path / "o"), "--workers", "0",
               "--no-progress").returncode == 0
    r = run("study", "--example", "tolerance", "--out", str(tmp_path / "o"), "--workers", "0")
    assert r.returncode == 2 and "or --resume to continue the one it holds" in r.stderr
    shown = Path(r.stdout.strip().removeprefix("example spec: "))
    assert shown.name == "tolerance.toml" and shown.read_text() == shipped["tolerance"].read_text()
    r = run("study", "--out", str(tmp_path / "p"))
    assert r.returncode == 2
    assert "SPEC.toml = None is invalid: allowed a study spec file, or --example NAME (one of " \
        "tolerance)" in r.stderr
    r = run("study", "--example", "tolerans", "--out", str(tmp_path / "p"))
    assert r.returncode == 2 and "did you mean 'tolerance'?" in r.stderr


@pytest.mark.slow
def test_a_failed_scheduler_run_leaves_a_folder_that_a_plain_rerun_accepts(tmp_path):
    # the failed run used to leave out/study.json: "allowed a folder without a study, or
    # --resume" for the plain rerun
    import os

    spec = tmp_path / "s.toml"
    spec.write_text(SMALL_SPEC)
    out = tmp_path / "out"
    env = {**os.environ, "DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "2s"}
    r = run("study", str(spec), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1",
            "--no-progress", env=env, timeout=120)
    assert r.returncode == 2 and "scheduler = 'tcp://127.0.0.1:1' is invalid" in r.stderr
    assert not (out / "study.json").exists() and not (out / "chunks").exists()
    r = run("study", str(spec), "--out", str(out), "--workers", "0", "--no-progress", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["n_samples"] == 4


def test_a_new_study_that_fails_is_undone_only_before_its_first_chunk(tmp_path, monkeypatch):
    # what has been computed stays for --resume; a study that failed before has nothing to keep
    from pdo_fmu.studies import study as study_module

    spec = tmp_path / "s.toml"
    spec.write_text(SMALL_SPEC)
    real = study_module.run_chunk
    calls = []

    def second_fails(study, k, fmus=None):
        calls.append(k)
        if len(calls) == 2:
            raise OSError("disk gone")
        return real(study, k, fmus)

    monkeypatch.setattr(study_module, "run_chunk", second_fails)
    with pytest.raises(OSError, match="disk gone"):
        study_module.run_study(spec, tmp_path / "half", workers=0, progress=False)
    assert (tmp_path / "half" / "study.json").exists()  # chunk 0 is there: resumable
    assert len(list((tmp_path / "half" / "chunks").glob("chunk_*.npz"))) == 1
    calls.clear()
    calls.append(-1)  # the next call is the second: fails at once, before any chunk
    with pytest.raises(OSError, match="disk gone"):
        study_module.run_study(spec, tmp_path / "none", workers=0, progress=False)
    assert not (tmp_path / "none").exists()  # created by this run, empty: removed


# --- Ctrl-C ---------------------------------------------------------------------------------
def _interrupt(args, ready, tmp_path, timeout=180):
    """Run the CLI in a session of its own, wait until ``ready()``, then send SIGINT to its
    process group (what Ctrl-C in a terminal does). Returns (status, stdout, stderr); the
    child's TMPDIR is ``tmp_path / "tmp"``."""
    import os
    import signal
    import time

    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = subprocess.Popen([sys.executable, "-m", "pdo_fmu.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env={**os.environ, "TMPDIR": str(tmp)})
    try:
        deadline = time.monotonic() + timeout
        while not ready(tmp):
            assert proc.poll() is None, ("ended before it was interrupted", proc.communicate())
            assert time.monotonic() < deadline, "never became ready"
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, out, err


def _building(tmp):
    return any(tmp.rglob("pdo_fmu_fmus_*"))  # the build's folder


def _cosimulating(tmp):
    import time

    built = [p for p in tmp.rglob("PulseController.fmu") if p.parent.name.startswith(
        "pdo_fmu_fmus_")]
    if built and not hasattr(_cosimulating, "since"):
        _cosimulating.since = time.monotonic()
    return built and time.monotonic() - _cosimulating.since > 2.0  # loaded, stepping


@pytest.mark.parametrize("ready", [_building, _cosimulating], ids=["build", "co-simulation"])
def test_an_interrupted_simulate_says_so_once_and_leaves_no_temporary_folder(tmp_path, ready):
    # it ended three ways: a KeyboardInterrupt traceback, an "FMU error" (the slave caught
    # it), or "internal error ... Directory not empty" with its build folder left behind
    if hasattr(_cosimulating, "since"):
        del _cosimulating.since
    status, out, err = _interrupt(["simulate", "--steps", "3e6"], ready, tmp_path)
    assert (status, err) == (130, "pdo-fmu simulate: interrupted\n"), (status, out, err)
    assert out == "" and list((tmp_path / "tmp").iterdir()) == []


def test_an_interrupted_sweep_says_so_once(tmp_path):
    out_dir = tmp_path / "out"
    status, out, err = _interrupt(["sweep", "--points", "400", "--steps", "2e6", "--out",
                                   str(out_dir)], lambda tmp: out_dir.exists(), tmp_path)
    assert (status, err) == (130, "pdo-fmu sweep: interrupted\n"), (status, out, err)
    assert not (out_dir / "sweep.csv").exists()


LONG_SPEC = SMALL_SPEC.replace("samples = 4", "samples = 12").replace(
    "steps = 2000", "steps = 2000000").replace("chunk = 2", "chunk = 1")


@pytest.mark.parametrize("workers", ["0", pytest.param("2", marks=pytest.mark.slow)])
def test_an_interrupted_study_says_how_to_resume_and_resumes(tmp_path, workers):
    # it printed a KeyboardInterrupt traceback (and with a local cluster one per worker)
    spec = tmp_path / "s.toml"
    spec.write_text(LONG_SPEC)
    out = tmp_path / "out"
    status, text, err = _interrupt(
        ["study", str(spec), "--out", str(out), "--workers", workers, "--no-progress"],
        lambda tmp: len(list(out.glob("chunks/chunk_*.npz"))) >= 2, tmp_path)
    assert (status, err) == (130, "pdo-fmu study: interrupted; resume with --resume\n"), (
        status, text, err)
    done = len(list(out.glob("chunks/chunk_*.npz")))
    assert 2 <= done < 12 and not list(out.glob("chunks/.*"))  # no temporary chunk file
    assert list((tmp_path / "tmp").iterdir()) == []
    r = run("study", str(spec), "--out", str(out), "--resume", "--workers", "0",
            "--no-progress", "--json", timeout=600)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["n_samples"] == 12 and s["run"]["chunks_resumed"] == done


_UNRAISABLE = """
import dataclasses, signal, sys, time, weakref
from pdo_fmu.cli import app

class Obj:
    pass

def work(args):
    obj = Obj()
    # Ctrl-C arriving inside a weakref callback (as in an import's module lock), where
    # Python can only print the exception and carry on
    ref = weakref.ref(obj, lambda _: signal.getsignal(signal.SIGINT)(signal.SIGINT, None))
    del obj
    for _ in range(200):
        time.sleep(0.01)
    print("ran to the end")
    return {}

app._BY_NAME["map"] = dataclasses.replace(app._BY_NAME["map"], run=work)
sys.exit(app.run(["map"]))
"""


def test_an_interrupt_that_python_could_only_print_still_stops_the_command():
    # seen as "Exception ignored in: <function _get_module_lock.<locals>.cb ...>
    # KeyboardInterrupt" on an interrupted sweep, which then ran on
    r = subprocess.run([sys.executable, "-c", _UNRAISABLE], capture_output=True, text=True,
                       timeout=60)
    assert (r.returncode, r.stdout, r.stderr) == (130, "", "pdo-fmu map: interrupted\n")
