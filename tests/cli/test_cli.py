"""The pdo-fmu command line (pdo_fmu.cli), run as a separate process as a user would."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pdo_fmu.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_map_json_summary_is_the_last_line_and_matches_the_api(tmp_path):
    csv = tmp_path / "traj.csv"
    r = run("map", "--f1", "0.21", "--modes", "3", "--L", "1", "--xi-s", "0.8",
            "--x0", "1e-3,0,0", "--steps", "3000", "--csv", str(csv), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["params"]["n_modes"] == 3 and summary["params"]["L"] == 1
    assert set(summary) >= {"params", "amplitudes", "dominant_mode", "loop_state"}
    traj = iterate_map(PDOParams(n_modes=3, f1=0.21, L=1, xi_s=0.8), 3000)
    data = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    assert len(data) == 3001
    assert np.array_equal(data["b"], traj.bits)
    assert np.array_equal(data["x[2]"], traj.x[:, 1])  # %.17g round-trips doubles
    assert summary["bits_last_64"] == "".join("+" if b > 0 else "-" for b in traj.bits[-64:])


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--sigma", "0"], "sigma = 0 is invalid: allowed one of -1, +1"),
        (["--gamma", "nan"], "gamma = nan is invalid: allowed 0 <= gamma < 7.03"),
        (["--modes", "0"], "n_modes = 0 is invalid: allowed 1 <= n_modes <= 100"),
        (["--xi-a", "1.2"], "xi_a = 1.2 is invalid: allowed 0 < xi_a <= 1"),
        (["--x0", "1e-3"], "x0 = [0.001] has 1 elements: allowed exactly 2"),
        (["--b-pre", "3"], "b_pre = 3 is invalid: allowed one of -1, 0, +1"),
        (["--steps", "-5"], "--steps = -5 is invalid: allowed 1 <= --steps <= 1e+09"),
        (["--x0", "a,b"], "argument --x0: 'a,b' is not a comma-separated list"),
        (["--f1", "0.1", "--Ts", "1"], "not allowed with argument --f1"),
    ],
)
def test_bad_input_exits_2_naming_parameter_value_and_range(args, needle):
    r = run("map", *args)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_demo_reproduces_the_papers_claims_through_the_fmus(tmp_path):
    r = run("demo", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "summary.json").read_text())
    for name in ("fig4", "fig5"):
        png = tmp_path / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000
        ver = summary[name]["verification"]  # the co-simulation is the map's loop
        assert ver["ok"] and ver["bit_mismatches"] == 0 and ver["max_rel_dx"] <= 1e-9
    # the paper's qualitative claims, on the FMU co-simulation from rest:
    # Fig. 4 (f₁ = 0.19): mode 1 dominant, mode 2 visible in the profile
    fig4, fig5 = summary["fig4"], summary["fig5"]
    assert fig4["dominant_mode"] == 1 and fig4["loop_state"] == "oscillating"
    assert 0.01 < fig4["A2_over_A1"] < 0.2
    # Fig. 5 (f₁ = 0.024): mode 2 dominant, mode 1 "significantly smaller"
    assert fig5["dominant_mode"] == 2 and fig5["loop_state"] == "oscillating"
    assert fig5["A2_over_A1"] > 100
    # bistable: from x₀ = (1e−3, 0) the f₁ = 0.024 loop settles on mode 1 instead
    assert summary["fig5"]["from_x0_1e-3_map"]["dominant_mode"] == 1
    assert json.loads(r.stdout.strip().splitlines()[-1])["command"] == "demo"


def test_build_writes_both_fmus_and_the_ssp(tmp_path):
    r = run("build", "--modes", "3", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["n_modes"] == 3
    for name in ("ModalBeam.fmu", "PulseController.fmu", "PDO.ssp"):
        assert (tmp_path / name).stat().st_size > 1000


@pytest.mark.slow
def test_fmu_commands_exit_with_the_right_status_every_time(tmp_path):
    # pythonfmu 0.7 may abort a process at exit; the CLI ends FMU commands with os._exit
    assert run("build", "--out", str(tmp_path)).returncode == 0
    fmus = ["--fmu-dir", str(tmp_path)]
    for _ in range(5):
        r = run("simulate", "--steps", "300", *fmus)
        assert r.returncode == 0, r.stderr
    r = run("verify", "--steps", "2000", "--substeps", "4", "--json", *fmus)
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout.strip().splitlines()[-1])["verification"]
    assert result["ok"] and result["bit_mismatches"] == 0
    assert "AGREE" in r.stdout
    # a tolerance of 0 cannot be met by round-off-level deviations: disagreement, exit 1
    r = run("verify", "--steps", "500", "--tol", "0", *fmus)
    assert r.returncode == 1 and "DISAGREE" in r.stdout
    r = run("simulate", "--steps", "10", "--modes", "3", *fmus)
    assert r.returncode == 2 and "built with --modes 2" in r.stderr
    r = run("simulate", "--steps", "10", "--fmu-dir", str(tmp_path / "missing"))
    assert r.returncode == 2 and "ModalBeam.fmu" in r.stderr


def test_simulate_writes_csv_with_substeps(tmp_path):
    csv = tmp_path / "sim.csv"
    r = run("simulate", "--steps", "40", "--substeps", "4", "--csv", str(csv), "--json")
    assert r.returncode == 0, r.stderr
    data = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    assert len(data) == 161
    traj = iterate_map(PDOParams(), 40)
    assert np.array_equal(data["b"][::4], traj.bits)  # sampled bits = the map's
    assert np.count_nonzero(data["impulse"][1::4]) == 0  # no pulse between instants


def test_simulate_with_substeps_draws_the_motion_between_pulses(tmp_path):
    from PIL import Image

    png, gif = tmp_path / "tip.png", tmp_path / "beam.gif"
    r = run("simulate", "--steps", "60", "--substeps", "8", "--plot", str(png), "--gif",
            str(gif), "--plot-samples", "3")
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 10_000
    with Image.open(gif) as im:
        assert im.n_frames == 3 * 8 + 1  # one frame per communication point shown


# --- the CLI as a newcomer meets it -------------------------------------------------------

def _subparsers():
    from pdo_fmu.cli import build_parser

    parser = build_parser()
    return parser, parser.commands


def test_every_default_in_the_help_is_the_default_used():
    # "(default X)" in a help text must be what the option really defaults to; options whose
    # argparse default is None (γ, F0, f1: they clash with a physical beam) fall back to
    # PDOParams' defaults
    import re

    from pdo_fmu.core.limits import DEFAULTS

    _, commands = _subparsers()
    api = PDOParams()
    checked = 0
    for name, sub in commands.items():
        for action in sub._actions:
            text = action.help or ""
            if "%(" in text:  # what argparse prints
                text = text % dict(vars(action), prog=sub.prog)
            m = re.search(r"\(default ([^;),:=\s]+)", text)
            if not m or not action.option_strings:
                continue
            shown = m.group(1)
            value = action.default
            if value is None:
                value = getattr(api, action.dest)
            if isinstance(value, tuple):  # x0: "(default 0.001,0,0,...)" -> its first element
                value = value[0]
            try:
                assert float(shown) == float(value), (name, action.dest, shown, value)
            except ValueError:
                assert shown == str(value), (name, action.dest, shown, value)
            checked += 1
    assert checked > 40
    # the loop defaults are the ones of core/limits.py
    args = commands["map"].parse_args([])
    assert (args.modes, args.L, args.sigma, args.xi_s, args.xi_a, args.b_pre) == tuple(
        DEFAULTS[k] for k in ("n_modes", "L", "sigma", "xi_s", "xi_a", "b_pre"))
    help_map = " ".join(commands["map"].format_help().split())  # argparse wraps lines
    assert f"(default {DEFAULTS['gamma']})" in help_map
    assert f"(default {DEFAULTS['F0']})" in help_map and f"(default {DEFAULTS['f1']})" in help_map


@pytest.mark.parametrize(("command", "steps"), [("map", 10_000), ("sweep", 200_000),
                                                ("spectrum", 100_000), ("crosscheck", 2000)])
def test_steps_default_shown_is_the_one_used(command, steps):
    _, commands = _subparsers()
    sub = commands[command]
    assert sub.parse_args([]).steps == steps
    assert f"(default {steps})" in " ".join(sub.format_help().split())


@pytest.mark.parametrize(
    ("command", "option", "text", "value"),
    [("map", "--steps", "1e5", 100_000), ("sweep", "--points", "2e1", 20),
     ("spectrum", "--tail", "4.096e3", 4096), ("simulate", "--substeps", "4.0", 4),
     ("simulate", "--plot-samples", "1e1", 10), ("map", "--modes", "3e0", 3),
     ("build", "--modes", "3.", 3), ("crosscheck", "--steps", "2E3", 2000)],
)
def test_counts_accept_integer_valued_floats(command, option, text, value):
    _, commands = _subparsers()
    args = commands[command].parse_args([option, text])
    assert getattr(args, option.lstrip("-").replace("-", "_")) == value


@pytest.mark.parametrize("text", ["1.5", "abc", "inf", "nan"])
def test_a_count_that_is_not_whole_is_refused_naming_option_and_value(text, capsys):
    from pdo_fmu.cli import run

    with pytest.raises(SystemExit) as exc:
        run(["sweep", "--steps", text])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument --steps: {text!r} is invalid: allowed a whole number" in err


def test_sweep_refuses_f1_and_uses_x0_as_a_start(tmp_path):
    r = run("sweep", "--f1", "0.2", "--out", str(tmp_path))
    assert r.returncode == 2 and "--f1 = 0.2 is invalid with sweep" in r.stderr
    r = run("sweep", "--Ts", "0.3", "--out", str(tmp_path))
    assert r.returncode == 2 and "--Ts = 0.3 is invalid with sweep" in r.stderr
    r = run("sweep", "--xdot0", "0,1", "--out", str(tmp_path))
    assert r.returncode == 2 and "--xdot0 = '0,1' is invalid with sweep" in r.stderr
    common = ("sweep", "--points", "3", "--steps", "2e3", "--out", str(tmp_path), "--json")
    r = run(*common, "--x0", "0.01,0")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.strip().splitlines()[-1])["starts"] == [[0.01, 0.0]]
    r = run(*common, "--x0", "0.01,0", "--start", "0,0.02")
    assert json.loads(r.stdout.strip().splitlines()[-1])["starts"] == [[0.01, 0.0], [0.0, 0.02]]
    r = run(*common)  # the default starts: rest and default_x0
    assert json.loads(r.stdout.strip().splitlines()[-1])["starts"] == [[0.0, 0.0], [1e-3, 0.0]]


def test_no_arguments_lists_the_commands_and_version_prints_it():
    import pdo_fmu

    r = run()
    assert r.returncode == 0
    for name in ("map", "build", "simulate", "verify", "sweep", "spectrum", "demo"):
        assert f"\n    {name}" in r.stdout
    r = run("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"pdo-fmu {pdo_fmu.__version__}"


@pytest.mark.parametrize(
    ("args", "hint"),
    [(["simulat"], "did you mean 'simulate'?"), (["sweeep"], "did you mean 'sweep'?"),
     (["map", "--gama", "0.1"], "did you mean '--gamma'?"),
     (["sweep", "--f1min=0.1"], "did you mean '--f1-min'?"),
     (["spectrum", "--source", "fmo"], "did you mean 'fmu'?")],
)
def test_a_typo_gets_the_closest_command_or_option(args, hint):
    r = run(*args)
    assert r.returncode == 2 and hint in r.stderr and "Traceback" not in r.stderr


def test_unwritable_outputs_are_refused_before_the_work(tmp_path):
    afile = tmp_path / "a_file"
    afile.write_text("x")
    cases = [
        (["map", "--csv", "/proc/x.csv"], "--csv = '/proc/x.csv' is invalid"),
        (["sweep", "--out", "/proc/x"], "--out = '/proc/x' is invalid"),
        (["spectrum", "--out", str(afile)], f"--out = '{afile}' is invalid: allowed a folder"),
        (["map", "--csv", str(afile / "x.csv")], "is not a folder"),
        (["map", "--csv", str(tmp_path)], "allowed a file name; this is a folder"),
        (["simulate", "--gif", "/proc/b.gif"], "--gif = '/proc/b.gif' is invalid"),
        (["simulate", "--plot", str(tmp_path / "no" / "t.png")], "does not exist"),
    ]
    for args, needle in cases:
        r = run(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert needle in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
    # a missing parent folder of --csv is an error, not silently created
    r = run("map", "--steps", "10", "--csv", str(tmp_path / "new" / "t.csv"))
    assert r.returncode == 2 and "does not exist" in r.stderr
    assert not (tmp_path / "new").exists()


_PATCHED = """
import sys
import {module} as mod
def boom(*args, **kwargs):
    {body}
mod.{name} = boom
from pdo_fmu.cli import main
sys.exit(main({argv!r}))
"""


def _run_patched(module, name, body, argv, **env):
    """Run the CLI in a child process with ``module.name`` replaced by a function doing body."""
    import os

    code = _PATCHED.format(module=module, name=name, body=body, argv=argv)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, env={**os.environ, **env})


def test_an_unexpected_exception_is_an_internal_error_not_an_fmu_error(tmp_path):
    (tmp_path / "ModalBeam.fmu").write_bytes(b"")
    (tmp_path / "PulseController.fmu").write_bytes(b"")
    fmus = ["--fmu-dir", str(tmp_path)]
    for argv in (["map", "--steps", "10"], ["simulate", "--steps", "10", *fmus]):
        module = "pdo_fmu.physics.pdo_map" if argv[0] == "map" else "pdo_fmu.fmi.master"
        # map without --csv runs the batch map (it keeps only the tail of the run)
        name = "iterate_map_batch" if argv[0] == "map" else "cosimulate"
        r = _run_patched(module, name, "raise ZeroDivisionError('boom')", argv)
        assert r.returncode == 1, r.stderr
        assert "internal error" in r.stderr and "ZeroDivisionError: boom" in r.stderr
        assert "report it" in r.stderr and "PDO_FMU_DEBUG=1" in r.stderr
        assert "FMU error" not in r.stderr and "Traceback" not in r.stderr
        r = _run_patched(module, name, "raise ZeroDivisionError('boom')", argv,
                         PDO_FMU_DEBUG="1")
        assert r.returncode == 1 and "Traceback" in r.stderr and "internal error" in r.stderr


def test_fmu_call_and_load_failures_are_fmu_errors(tmp_path):
    (tmp_path / "ModalBeam.fmu").write_bytes(b"")
    (tmp_path / "PulseController.fmu").write_bytes(b"")
    argv = ["simulate", "--steps", "10", "--fmu-dir", str(tmp_path)]
    for body in ("raise __import__('fmpy.fmi1').fmi1.FMICallException('fmi2DoStep', 3)",
                 # an exception raised inside fmpy while it loads an FMU
                 "__import__('fmpy').read_model_description('/nonexistent/x.fmu')"):
        r = _run_patched("pdo_fmu.fmi.master", "cosimulate", body, argv)
        assert r.returncode == 1, r.stderr
        assert "FMU error" in r.stderr and "internal" not in r.stderr
        assert "Traceback" not in r.stderr


def test_a_quiet_loop_reports_its_state_and_no_dominant_mode():
    # σ = −1 at f₁ = 0.19: both modes have negative linear gain (energy rule), no oscillation
    r = run("map", "--sigma", "-1", "--steps", "6e4", "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["loop_state"] in ("latched", "chattering")
    assert summary["dominant_mode"] is None
    line = next(t for t in r.stdout.splitlines() if "amplitudes" in t)
    assert line.startswith(f"loop {summary['loop_state']};") and "dominant mode -" in line


def test_sweep_says_that_it_replaces_the_f1_of_a_physical_beam(tmp_path, capsys):
    from pdo_fmu.cli import run

    status = run(["sweep", "--length", "200e-6", "--width", "20e-6", "--thickness", "2e-6",
                  "--E", "169e9", "--density", "2330", "--Q", "1000", "--fs", "1e6",
                  "--impulse", "1e-12", "--points", "3", "--steps", "2000",
                  "--out", str(tmp_path)])
    assert status == 0
    assert "--fs = 1000000.0 Hz sets f1 =" in capsys.readouterr().err


def test_pulse_damping_offset_options_are_the_api(tmp_path):
    from pdo_fmu.cli import run

    out = tmp_path / "t.csv"
    assert run(["map", "--pulse-width", "0.3", "--offset", "2e-4", "--steps", "300",
                "--csv", str(out)]) == 0
    data = np.genfromtxt(out, delimiter=",", names=True, deletechars="")
    ref = iterate_map(PDOParams(pulse_width=0.3, offset=2e-4), 300)
    assert np.array_equal(data["b"], ref.bits) and np.array_equal(data["x[1]"], ref.x[:, 0])


@pytest.mark.parametrize(("args", "needle"), [
    (["--pulse-width", "1"], "pulse_width = 1.0 is invalid: allowed 0 <= pulse_width < 1"),
    (["--pulse-width", "-0.1"], "pulse_width = -0.1 is invalid"),
    (["--offset", "inf"], "offset = inf is invalid: allowed -1e+150 <= offset <= 1e+150"),
])
def test_pulse_damping_offset_bad_options_exit_2_naming_them(args, needle):
    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "map", *args],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and needle in r.stderr, r.stderr


def test_sweep_offset_fractions_runs_the_offset_study(tmp_path):
    from pdo_fmu.cli import run

    assert run(["sweep", "--offset-fractions", "0,0.01,0.6", "--f1-min", "0.12", "--f1-max",
                "0.36", "--points", "3", "--steps",
                "20000", "--start", "0,0", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "offset_sweep.json").read_text())
    assert (tmp_path / "offset_sweep.png").is_file()
    rows = {(r["fraction"], r["start"].split(" ")[0]): r["states"] for r in s["rows"]}
    assert rows[(0.0, "x0")]["oscillating"] == 3 and rows[(0.6, "running")]["latched"] == 3
    assert len(s["rest_latch_offset"]) == 3
    assert run(["sweep", "--offset-fractions", "0.1", "--offset", "1e-3", "--points", "2",
                "--out", str(tmp_path)]) == 2


@pytest.mark.parametrize(("args", "env", "needle"), [
    (["build"], {"CC": "/nonexistent/cc"}, "CC = '/nonexistent/cc' is invalid"),
    (["build", "--native"], {"CC": "", "PATH": ""}, "C compiler = None"),
    (["build", "--fmi", "3"], {"CC": "", "PATH": ""}, "C compiler = None"),
    (["simulate", "--steps", "10"], {"CC": "/nonexistent/cc"}, "CC = '/nonexistent/cc'"),
])
def test_a_missing_compiler_exits_2_saying_what_to_install(tmp_path, args, env, needle):
    import os

    if args[0] == "build":
        args = [*args, "--out", str(tmp_path / "out")]
    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", *args], capture_output=True,
                       text=True, timeout=300, env={**os.environ, **env})
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"pdo-fmu {args[0]}: error: {needle}"), r.stderr
    assert "apt-get install gcc python3-dev" in r.stderr
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out" / "ModalBeam.fmu").exists()
