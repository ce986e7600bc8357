"""Our FMUs in other tools: libcosim and fmpy's SSP runner on PDO.ssp, fmutool's checks.

Each run happens in a child process (tests/isolated.py). Expected bitstreams come
from our own fmpy master (pdo_fmu.fmi.master), itself verified against the map.
"""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from isolated import run_isolated

from pdo_fmu.fmi.ssp import write_ssp
from pdo_fmu.physics.params import paper_params

N = 2000
CASES = {"fig4": dict(f1=0.19, x0=[1e-3, 0.0]), "fig5": dict(f1=0.024, x0=[0.0, 0.0])}


@pytest.fixture(scope="module")
def ssps(fmu_dirs, tmp_path_factory):
    built = fmu_dirs(2)
    out = {}
    for name, kw in CASES.items():
        p = paper_params(kw["f1"], tuple(kw["x0"]))
        out[name] = (write_ssp(tmp_path_factory.mktemp(name) / "PDO.ssp", built.beam,
                               built.controller, p), p)
    return built, out


def reference(built, name):
    kw = CASES[name] | dict(n_modes=2, gamma=0.005, sigma=1, L=0)
    return np.array(run_isolated("crosstool_cases:master_bits", kw, N, str(built.beam),
                                 str(built.controller)))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_libcosim_runs_the_ssp_with_the_same_bitstream(ssps, name):
    built, cases = ssps
    ssp, p = cases[name]
    r = run_isolated("crosstool_cases:libcosim_bits", str(ssp), N, p.Ts)
    assert r["Ts_bound"] == p.Ts  # libcosim applied the SSP's ParameterBindings
    ref = reference(built, name)
    y_bits = np.where(np.array(r["y"]) >= 0.0, 1, -1)
    assert np.count_nonzero(y_bits != ref) == 0
    # the controller's own bit output, one step behind (libcosim transfers after steps)
    assert np.count_nonzero(np.array(r["b"])[1:] != ref[:-1]) == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_fmpy_simulate_ssp_gives_the_same_bitstream(ssps, name):
    built, cases = ssps
    ssp, p = cases[name]
    r = run_isolated("crosstool_cases:fmpy_ssp_bits", str(ssp), N)
    assert r["Ts_bound"] == p.Ts and r["n_params"] == 12
    ref = reference(built, name)
    # simulate_ssp records each row after stepping from it: b of row n is sgn(y_n)
    assert np.count_nonzero(np.array(r["b"])[:N + 1] != ref) == 0


def fmutool(path):
    exe = Path(sys.executable).with_name("fmutool")  # installed beside this interpreter
    return subprocess.run([str(exe) if exe.exists() else shutil.which("fmutool"), "-input",
                           str(path), "-check"], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("which", ["beam", "controller"])
def test_fmutool_finds_no_error(fmu_dirs, which):
    r = fmutool(getattr(fmu_dirs(2), which))
    text = r.stdout + r.stderr
    assert r.returncode == 0, text
    assert "No semantic error against the FMI-2 standard" in text
    assert "compliant with FMI-2.0" in text


def test_fmutool_would_catch_a_continuous_integer_output(fmu_dirs, tmp_path):
    # the check that fmpy misses: an Integer output declared continuous
    src = fmu_dirs(2).controller
    broken = tmp_path / "PulseController.fmu"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(broken, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                text = data.decode()
                assert 'name="b"' in text
                head, tail = text.split('name="b"', 1)
                tail = tail.replace('variability="discrete"', 'variability="continuous"', 1)
                data = (head + 'name="b"' + tail).encode()
            zout.writestr(info, data)
    r = fmutool(broken)
    text = r.stdout + r.stderr
    assert "No semantic error" not in text
    assert "Variable 'b': a Integer variable cannot be continuous" in text


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_fmpy_container_fmu_gives_the_same_bitstream(fmu_dirs, tmp_path, name):
    built = fmu_dirs(2)
    r = run_isolated("crosstool_cases:container_bits", str(built.beam), str(built.controller),
                     CASES[name], N, str(tmp_path))
    ref = reference(built, name)
    assert len(r["b"]) == N + 1
    assert np.count_nonzero(np.array(r["b"]) != ref) == 0
    assert np.count_nonzero(np.where(np.array(r["y"]) >= 0, 1, -1) != ref) == 0


def test_crosscheck_reference_files_replay_with_fmpy(tmp_path):
    from fmpy.util import read_csv

    from pdo_fmu.fmi.crosscheck import BEAM_REF, CONTROLLER_REF

    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "crosscheck", "--out",
                        str(tmp_path), "--steps", "600", "--json"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    import json

    folders = json.loads(r.stdout.strip().splitlines()[-1])
    for model, outputs in (("ModalBeam", BEAM_REF), ("PulseController", CONTROLLER_REF)):
        folder = Path(folders[model])
        for suffix in (".fmu", "_in.csv", "_ref.csv", "_ref.opt"):
            assert (folder / f"{model}{suffix}").is_file()
        assert (folder / "ReadMe.txt").read_text().startswith(model)
        ref = read_csv(folder / f"{model}_ref.csv")
        assert len(ref.dtype.names) <= 11  # time + at most 10 key variables
        got = run_isolated("crosstool_cases:replay_crosscheck", str(folder), model,
                           list(outputs))
        assert len(got["time"]) == len(ref) == 601
        for name in outputs:
            if name == "b":
                # b = sgn(y) feeds through directly; fmpy samples the outputs after each
                # step, before it applies the next input: its b of row n+1 is sgn(y_n)
                assert np.array_equal(np.array(got["b"])[1:], ref["b"][:-1])
                continue
            diff = np.max(np.abs(np.array(got[name]) - ref[name]))  # round-off only
            assert diff <= 1e-12 * np.max(np.abs(ref[name])), (model, name, diff)
