"""The FMI 3.0 options of the command line: build/simulate/verify --fmi 3 [--clocks].

Run as a separate process as a user would (tests/cli/test_cli.py style).
"""

import json
import subprocess
import sys
import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pdo_fmu.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def _last_json(r):
    return json.loads(r.stdout.strip().splitlines()[-1])


def _description(fmu):
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """FMI 3.0 folders built by the CLI: plain and clocked (M = 2)."""
    out = {}
    for name, extra in (("plain", []), ("clocked", ["--clocks"])):
        folder = tmp_path_factory.mktemp(f"cli_fmi3_{name}")
        r = run("build", "--fmi", "3", *extra, "--out", str(folder), "--json")
        assert r.returncode == 0, r.stderr
        out[name] = (folder, _last_json(r))
    return out


@pytest.mark.parametrize("variant", ["plain", "clocked"])
def test_build_fmi3_writes_native_fmi3_fmus_of_the_variant(built, variant):
    folder, summary = built[variant]
    assert summary["fmi"] == 3 and summary["native"] is True
    assert summary["clocks"] is (variant == "clocked")
    for name in ("ModalBeam", "PulseController"):
        root = _description(folder / f"{name}.fmu")
        assert root.get("fmiVersion").startswith("3.")
        cs = root.find("CoSimulation")
        assert cs.get("hasEventMode", "false") == ("true" if variant == "clocked" else "false")
        clocks = root.findall("ModelVariables/Clock")
        assert len(clocks) == (1 if variant == "clocked" else 0)


def test_fmi2_stays_the_default_of_build(tmp_path):
    r = run("build", "--native", "--out", str(tmp_path), "--json")
    assert r.returncode == 0, r.stderr
    summary = _last_json(r)
    assert summary["fmi"] == 2 and summary["clocks"] is False
    assert _description(tmp_path / "ModalBeam.fmu").get("fmiVersion") == "2.0"


@pytest.mark.parametrize(
    ("command", "args", "needle"),
    [
        ("build", ["--clocks"], "--clocks is invalid with --fmi 2: allowed only with --fmi 3"),
        ("build", ["--fmi", "2", "--clocks"], "--clocks is invalid with --fmi 2"),
        ("build", ["--fmi", "4"], "argument --fmi: invalid choice: 4 (choose from 2, 3)"),
        ("simulate", ["--clocks"], "--clocks is invalid without --fmi: allowed only with "
                                   "--fmi 3"),
        ("verify", ["--fmi", "2", "--clocks"], "--clocks is invalid with --fmi 2"),
        ("verify", ["--fmi", "1"], "argument --fmi: invalid choice: 1"),
    ],
)
def test_bad_fmi_options_exit_2_naming_the_option_and_what_is_allowed(tmp_path, command, args,
                                                                     needle):
    r = run(command, *args, "--steps" if command != "build" else "--out",
            "10" if command != "build" else str(tmp_path))
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "ModalBeam.fmu").exists()  # refused before anything is built


@pytest.mark.parametrize("variant", ["plain", "clocked"])
def test_verify_fmi3_with_the_folder_agrees_with_the_map(built, variant):
    folder, _ = built[variant]
    flags = ["--fmi", "3"] + (["--clocks"] if variant == "clocked" else [])
    r = run("verify", *flags, "--fmu-dir", str(folder), "--steps", "300", "--substeps", "4",
            "--L", "2", "--sigma", "-1", "--json")
    assert r.returncode == 0, r.stderr
    summary = _last_json(r)
    assert summary["fmi"] == "3.0" and summary["clocks"] is (variant == "clocked")
    ver = summary["verification"]
    assert ver["ok"] and ver["bit_mismatches"] == 0 and ver["max_rel_dx"] <= 1e-12
    assert "AGREE" in r.stdout and f"FMUs: FMI 3.0 ({variant})" in r.stdout
    # without --fmi the folder's own variant is used
    r = run("verify", "--fmu-dir", str(folder), "--steps", "100", "--json")
    assert r.returncode == 0, r.stderr
    assert _last_json(r)["clocks"] is (variant == "clocked")


@pytest.mark.parametrize("clocks", [False, True])
def test_simulate_fmi3_builds_the_requested_variant_and_writes_the_same_csv(tmp_path, clocks):
    csv = tmp_path / "sim.csv"
    flags = ["--fmi", "3"] + (["--clocks"] if clocks else [])
    r = run("simulate", *flags, "--steps", "40", "--substeps", "4", "--csv", str(csv), "--json")
    assert r.returncode == 0, r.stderr
    summary = _last_json(r)
    assert summary["fmi"] == "3.0" and summary["clocks"] is clocks
    data = np.genfromtxt(csv, delimiter=",", names=True, deletechars="")
    assert len(data) == 161
    traj = iterate_map(PDOParams(), 40)
    assert np.array_equal(data["b"][::4], traj.bits)  # sampled bits = the map's
    assert np.count_nonzero(data["impulse"][1::4]) == 0  # no pulse between instants
    assert np.max(np.abs(data["x[1]"][::4] - traj.x[:, 0])) <= 1e-12 * np.max(np.abs(traj.x))


@pytest.mark.parametrize(
    ("folder", "flags", "needle"),
    [
        ("plain", ["--fmi", "3", "--clocks"],
         "is invalid with --fmi 3 --clocks: allowed a folder of FMI 3.0 (clocked) FMUs "
         "(pdo-fmu build --fmi 3 --clocks --out DIR); its FMUs are FMI 3.0 (plain)"),
        ("clocked", ["--fmi", "3"],
         "is invalid with --fmi 3: allowed a folder of FMI 3.0 (plain) FMUs (pdo-fmu build "
         "--fmi 3 --out DIR); its FMUs are FMI 3.0 (clocked)"),
        ("clocked", ["--fmi", "2"],
         "is invalid with --fmi 2: allowed a folder of FMI 2.0 FMUs (pdo-fmu build --fmi 2 "
         "--out DIR); its FMUs are FMI 3.0 (clocked)"),
    ],
)
def test_a_folder_of_another_variant_is_refused(built, folder, flags, needle):
    path, _ = built[folder]
    for command in ("simulate", "verify"):
        r = run(command, *flags, "--fmu-dir", str(path), "--steps", "10")
        assert r.returncode == 2, r.stderr
        assert f"--fmu-dir = '{path}' {needle}" in r.stderr
        assert "Traceback" not in r.stderr


def test_a_folder_mixing_versions_is_refused_naming_both_files(built, tmp_path):
    plain, _ = built["plain"]
    assert run("build", "--native", "--out", str(tmp_path)).returncode == 0
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "ModalBeam.fmu").write_bytes((tmp_path / "ModalBeam.fmu").read_bytes())
    (mixed / "PulseController.fmu").write_bytes((plain / "PulseController.fmu").read_bytes())
    r = run("simulate", "--fmu-dir", str(mixed), "--steps", "10")
    assert r.returncode == 2
    assert (f"beam_fmu = '{mixed / 'ModalBeam.fmu'}' (FMI 2.0) and controller_fmu = "
            f"'{mixed / 'PulseController.fmu'}' (FMI 3.0 (plain)) are invalid together"
            in r.stderr)


def test_help_says_what_each_variant_is_for():
    for command in ("build", "simulate", "verify"):
        r = run(command, "--help")
        text = " ".join(r.stdout.split())
        assert "--fmi {2,3}" in text and "native C only" in text
        assert "plain Step Mode with the FMI 2.0 semantics" in text
        assert "importers with FMI 3 clocks" in text
