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
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert len(data) == 3001
    assert np.array_equal(data["b"], traj.bits)
    assert np.array_equal(data["x2"], traj.x[:, 1])  # %.17g round-trips doubles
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
        (["--steps", "-5"], "n_steps = -5 is invalid"),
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
