"""pdo-fmu sensor: the read-out of one loop, its JSON summary, figures and refusals."""

import json
import subprocess
import sys

import pytest

from pdo_fmu import PDOParams
from pdo_fmu.studies.readout import read_out


def run(*args):
    return subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "sensor", *args],
                          capture_output=True, text=True, timeout=300)


def test_sensor_json_is_the_last_line_with_the_read_out_of_the_api(tmp_path):
    r = run("--f1", "0.4123", "--steps", "100000", "--out", str(tmp_path),
            "--staircase", "0.4120,0.4126,13", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["locked"] == [7, 17] and s["f_osc"] == 7 / 17 and s["dominant_mode"] == 1
    assert s["responsivity"] == 0.0 and s["plateau"]["p"] == 7 and s["plateau"]["width"] > 0
    api = read_out(PDOParams(f1=0.4123), 100_000)
    assert s["f_osc_modal"] == api["f_osc_modal"] and s["f_osc_demod"] == api["f_osc_demod"]
    assert "adev" not in s  # no noise, no Allan deviation
    assert (tmp_path / "staircase.png").is_file()
    assert any(q["p"] == 7 and q["q"] == 17 for q in s["staircase"]["plateaus"])
    assert "locked at 7/17" in r.stdout


def test_sensor_si_run_reports_hz():
    r = run("--length", "200e-6", "--width", "20e-6", "--thickness", "2e-6", "--E", "169e9",
            "--density", "2330", "--Q", "1000", "--fs", "3.6e5", "--impulse", "1e-12",
            "--steps", "50000", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["f_osc_hz"] == pytest.approx(s["f_osc"] * 3.6e5, rel=1e-12)
    assert s["f_osc_modal_hz"] == pytest.approx(s["f_mode_hz"][0] + s["pulling_hz"], rel=1e-12)
    assert " Hz " in r.stdout


def test_sensor_with_noise_gives_the_allan_deviation_and_its_figure(tmp_path):
    r = run("--kT", "1e-4", "--seed", "3", "--steps", "100000", "--gate", "500",
            "--taus", "500,1000,2000", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    adev = s["adev"]
    assert adev["tau"] == [500, 1000, 2000]
    assert all(len(adev[k]) == 3 for k in ("bits", "modal", "count", "thermal"))
    assert (tmp_path / "allan.png").is_file()


def test_sensor_si_run_with_temperature_reports_seconds_and_the_smallest_mass():
    r = run("--length", "200e-6", "--width", "20e-6", "--thickness", "2e-6", "--E", "169e9",
            "--density", "2330", "--Q", "1000", "--fs", "3.6e5", "--impulse", "1e-12",
            "--temperature", "300", "--steps", "30000", "--gate", "1000", "--json")
    assert r.returncode == 0, r.stderr
    adev = json.loads(r.stdout.strip().splitlines()[-1])["adev"]
    assert adev["tau_s"][0] == pytest.approx(1000 / 3.6e5, rel=1e-12)
    assert len(adev["min_mass_kg"]) == len(adev["tau"]) and min(adev["min_mass_kg"]) > 0


@pytest.mark.parametrize(("args", "needle"), [
    (["--gate", "2"], "--gate = 2 is invalid"),
    (["--max-period", "0"], "--max-period = 0 is invalid"),
    (["--taus", "1500"], "--taus = 1500.0 is invalid: allowed multiples of --gate 1000"),
    (["--staircase", "0.4,0.3,10"], "--staircase F1MAX = 0.3 is invalid"),
    (["--staircase", "0.3,0.4"], "--staircase = [0.3, 0.4] is invalid"),
    (["--skip", "-1"], "--skip = -1 is invalid"),
    (["--kT", "-1"], "kT"),
])
def test_bad_read_out_options_exit_2_naming_them(args, needle):
    r = run("--steps", "5000", *args)
    assert r.returncode == 2 and needle in r.stderr, r.stderr


def test_sensor_help_lists_every_option():
    r = run("--help")
    assert r.returncode == 0
    for option in ("--gate", "--max-period", "--skip", "--taus", "--staircase", "--out",
                   "--json", "--f1", "--x0", "--steps", "--F0", "--length", "--Q", "--kT",
                   "--temperature", "--comparator-noise", "--pulse-noise", "--seed"):
        assert option in r.stdout, option


@pytest.mark.parametrize("args", [["--sigma", "-1"],  # σ = −1 damps both modes
                                  ["--offset", "0.5", "--gate", "16", "--skip", "0"]])
def test_a_latched_loop_reports_null_and_no_responsivity(args):
    r = run(*args, "--steps", "20000", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])  # strict JSON: no NaN
    assert (s["locked"], s["f_osc"], s["f_osc_demod"], s["responsivity"]) == ([0, 1], 0.0,
                                                                             None, None)
    assert "latched" in r.stdout


def test_the_open_loop_gives_the_modal_and_counting_deviations_and_says_why_not_the_bits():
    r = run("--F0", "0", "--kT", "1e-4", "--steps", "40000", "--json")
    assert r.returncode == 0, r.stderr
    adev = json.loads(r.stdout.strip().splitlines()[-1])["adev"]
    # the free beam's Brownian phase wanders a quarter turn within some 1000-sample gates
    assert adev["bits"] is None and adev["bits_invalid_gates"] > 0
    assert len(adev["modal"]) == len(adev["count"]) == len(adev["tau"]) > 0
    assert "try a shorter --gate" in r.stdout


def test_an_interrupted_sensor_says_so_once(tmp_path):
    from tests.cli.test_cli_usability import _interrupt

    out_dir = tmp_path / "out"
    status, out, err = _interrupt(["sensor", "--steps", "3e6", "--staircase", "0.1,0.4,3000",
                                   "--out", str(out_dir)], lambda tmp: out_dir.exists(),
                                  tmp_path)
    assert (status, err) == (130, "pdo-fmu sensor: interrupted\n"), (status, out, err)
