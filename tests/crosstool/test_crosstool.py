"""Our FMUs in other tools: libcosim, fmpy's SSP runner and ecos on PDO.ssp, fmutool's
checks, and fmusim (the FMI reference importer) with each FMU alone and with the loop
in a container FMU of fmu-manipulation-toolbox.

In-process importers run in a child process (tests/harness/isolated.py); fmusim is a program
(built by scripts/crosstools.sh, which `make test` runs). Expected bitstreams come
from our own fmpy master (pdo_fmu.fmi.master), itself verified against the map; the
FMUs alone are compared with the map directly. Under CI=true a missing fmusim or
ecospy fails these tests; elsewhere they are skipped with the reason.
"""

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pdo_fmu import PDOParams
from pdo_fmu.fmi.interface import beam_parameters, controller_parameters
from pdo_fmu.fmi.ssp import PARAMETER_SET, write_ssp
from pdo_fmu.physics.params import paper_params
from pdo_fmu.physics.pdo_map import iterate_map
from tests.cases import crosstool_cases as cc
from tests.harness.isolated import run_isolated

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
    return np.array(run_isolated("tests.cases.crosstool_cases:master_bits", kw, N, str(built.beam),
                                 str(built.controller)))


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_libcosim_runs_the_ssp_with_the_same_bitstream(ssps, name):
    built, cases = ssps
    ssp, p = cases[name]
    r = run_isolated("tests.cases.crosstool_cases:libcosim_bits", str(ssp), N, p.Ts)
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
    r = run_isolated("tests.cases.crosstool_cases:fmpy_ssp_bits", str(ssp), N)
    # 20 parameters for M = 2: gamma[1..2], xi_s, xi_a, x0[1..2], xdot0[1..2], pulse_duration,
    # kT, seed; Ts, L, sigma, F0, b_pre, offset, comparator_noise, pulse_noise, seed
    assert r["Ts_bound"] == p.Ts and r["n_params"] == 20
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
    r = run_isolated("tests.cases.crosstool_cases:container_bits",
                     str(built.beam), str(built.controller),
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
        got = run_isolated("tests.cases.crosstool_cases:replay_crosscheck", str(folder), model,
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


# ------------------------------------------------------------- fmusim and ecos (FMI 2)
# the fixtures fmusim and ecospy are in tests/conftest.py (shared with the other cross-tool file)


#: An FMU-alone case away from every FMU default (so ignored start values show):
#: off-tip sensing and actuation, L = 1, σ = −1, a b_pre, both modes moving at the start.
ALONE = dict(n_modes=2, gamma=0.01, f1=0.11, L=1, sigma=-1, F0=2e-3, xi_s=0.8, xi_a=0.9,
             x0=[1e-3, -2e-4], xdot0=[0.0, 1e-3], b_pre=-1)
N_ALONE = 2000


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_fmusim_runs_the_beam_alone_like_the_map(fmusim, fmu_dirs, backend, tmp_path):
    p = PDOParams(**ALONE)
    traj = iterate_map(p, N_ALONE)
    # the impulse J_n of the map applied at tau_n, held over [tau_n, tau_n+1)
    inp = cc.write_held_input(tmp_path / "impulse.csv", "impulse", p.Ts, traj.impulse)
    m = p.n_modes
    names = ["y", *(f"{v}[{i + 1}]" for v in ("x", "xdot", "v") for i in range(m))]
    out = cc.run_fmusim(fmu_dirs(m).beam, p.Ts, N_ALONE, tmp_path, input_file=inp,
                        start_values=beam_parameters(p), outputs=names,
                        pythonfmu=backend == "pythonfmu", fmusim=fmusim)
    # one row per instant (fmusim prints 16 significant digits)
    assert np.allclose(out["time"], np.arange(N_ALONE + 1) * p.Ts, rtol=1e-15, atol=0.0)
    x = np.column_stack([out[f"x[{i + 1}]"] for i in range(m)])
    xdot = np.column_stack([out[f"xdot[{i + 1}]"] for i in range(m)])
    v = np.column_stack([out[f"v[{i + 1}]"] for i in range(m)])
    # rows are taken before the kick of their instant (docs/design.md §3): the map's
    # post-pulse v_n less the pulse; xdot from v by the definition of the map
    # velocity, v = -(rho x + xdot/Omega^2)/sqrt(1 - rho^2) (eq. (13), docs/design.md §1)
    v_pre = traj.v_pre()
    xdot_map = -p.Omega**2 * (np.sqrt(1.0 - p.rho**2) * v_pre + p.rho * traj.x)
    assert _rel(x, traj.x) <= 1e-12
    assert _rel(v, v_pre) <= 1e-12
    assert _rel(xdot, xdot_map) <= 1e-12
    assert np.count_nonzero(np.where(out["y"] >= 0.0, 1, -1) != traj.bits) == 0
    assert len(set(traj.bits[:200].tolist())) == 2 and np.count_nonzero(traj.impulse) > 1000


def test_fmusim_runs_the_controller_alone_like_the_map(fmusim, fmu_dirs, backend, tmp_path):
    p = PDOParams(**ALONE)
    traj = iterate_map(p, N_ALONE)
    inp = cc.write_held_input(tmp_path / "y.csv", "y", p.Ts, traj.y)
    out = cc.run_fmusim(fmu_dirs(p.n_modes).controller, p.Ts, N_ALONE, tmp_path,
                        input_file=inp, start_values=controller_parameters(p),
                        outputs=["impulse", "b"], pythonfmu=backend == "pythonfmu",
                        fmusim=fmusim)
    # impulse of row n: J_n = -sigma F0 b_(n-L-1), what the beam gets at tau_n (exact)
    assert np.array_equal(out["impulse"], traj.impulse)
    # b = sgn(y) feeds through directly; fmusim records after each step, before the next
    # input: row 0 (after initialisation) has b_0, row n + 1 the b_n of the step from tau_n
    assert out["b"][0] == traj.bits[0]
    assert np.array_equal(out["b"][1:], traj.bits[:-1])


@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("name", sorted(CASES))
def test_fmusim_runs_the_loop_in_a_container_fmu(fmusim, fmu_dirs, backend, tmp_path, name,
                                                  fmi_version):
    built = fmu_dirs(2)
    p = paper_params(CASES[name]["f1"], tuple(CASES[name]["x0"]))
    fmu = cc.make_container(built.beam, built.controller, p, tmp_path / "container",
                            fmi_version=fmi_version)
    out = cc.run_fmusim(fmu, p.Ts, N, tmp_path, outputs=["y", "b", "impulse"],
                        pythonfmu=backend == "pythonfmu", fmusim=fmusim)
    ref = reference(built, name)
    assert len(out["y"]) == N + 1
    assert np.count_nonzero(np.where(out["y"] >= 0.0, 1, -1) != ref) == 0
    # the container transfers values after its embedded steps (like libcosim): the b it
    # reports at tau_(n+1) is the controller's bit of tau_n
    assert np.count_nonzero(out["b"][1:] != ref[:-1]) == 0
    assert out["impulse"][0] == 0.0 and np.all(np.abs(out["impulse"][1:]) == p.F0)


@pytest.mark.parametrize("name", sorted(CASES))
def test_ecos_runs_the_ssp_with_the_same_bitstream(ecospy, ssps, name):
    built, cases = ssps
    ssp, p = cases[name]
    r = run_isolated("tests.cases.crosstool_cases:ecos_bits", str(ssp), N, p.Ts, PARAMETER_SET)
    # the one named set bound both FMUs' parameters (fig5's Ts and x0 are not the
    # FMUs' defaults)
    assert r["bound"] == {"Ts": p.Ts, "x0[1]": p.x0[0], "b_pre": p.b_pre}
    ref = reference(built, name)
    assert np.count_nonzero(np.where(np.array(r["y"]) >= 0.0, 1, -1) != ref) == 0
    # ecos sets the connected inputs after each step before b is read: no lag
    assert np.count_nonzero(np.array(r["b"]) != ref) == 0


def test_ecos_applies_only_the_named_parameter_set(ecospy, ssps):
    # without the name ecos leaves every parameter at the FMU's start value
    _, cases = ssps
    ssp, p = cases["fig5"]
    r = run_isolated("tests.cases.crosstool_cases:ecos_bits", str(ssp), 0, p.Ts, None)
    assert r["bound"]["Ts"] != p.Ts


def test_ecos_runs_an_fmi3_container_of_the_loop(ecospy, native_fmus, tmp_path):
    # evidence for the FMI 3 work: ecos imports FMI 3.0 co-simulation FMUs (step mode)
    built = native_fmus(2)
    p = paper_params(CASES["fig5"]["f1"], tuple(CASES["fig5"]["x0"]))
    fmu = cc.make_container(built.beam, built.controller, p, tmp_path, fmi_version=3)
    r = run_isolated("tests.cases.crosstool_cases:ecos_fmu_bits", str(fmu), 500, p.Ts)
    ref = iterate_map(p, 500).bits
    assert np.count_nonzero(np.where(np.array(r["y"]) >= 0.0, 1, -1) != ref) == 0


# ------------------------------------------ the three-component SSP (PDOCounter.ssp)
N_COUNTER, GATE = 600, 50


@pytest.fixture(scope="module")
def counter_ssp(backend, tmp_path_factory):
    """PDOCounter.ssp of the backend's FMUs (fig4, gate 50) and the reference bits."""
    from pdo_fmu.fmi.builds import build

    built = build(tmp_path_factory.mktemp(f"counter_{backend}"), 2, backend=backend,
                  counter=True)
    p = paper_params(CASES["fig4"]["f1"], tuple(CASES["fig4"]["x0"]))
    ssp = write_ssp(built.ssp_counter.parent / "fig4_counter.ssp", built.beam, built.controller,
                    p, counter=built.counter, counter_values={"gate": GATE})
    kw = CASES["fig4"] | dict(n_modes=2, gamma=0.005, sigma=1, L=0)
    ref = np.array(run_isolated("tests.cases.crosstool_cases:master_bits", kw, N_COUNTER,
                                str(built.beam), str(built.controller)))
    return ssp, p, ref


def check_counter_run(r, p, ref, shift):
    """Both tools pass values on after each step (Jacobi), so the counter takes the
    reference bitstream one sample late (bits 1, ref_0, ref_1, ...); its outputs after the
    step that takes a gate's last bit are pdo_fmu.core.readout's estimates of those bits,
    observed ``shift`` steps later (libcosim's last-value observer: 1; ecos: 0), and so is
    its input b (``shift`` + 1 samples behind the reference)."""
    from pdo_fmu.core import readout

    assert r["bound"] == {"Ts": p.Ts, "gate": GATE}  # the counter's own bindings applied
    late = 1 + shift
    assert np.array_equal(np.array(r["counter_b"])[late:], ref[:N_COUNTER + 1 - late])
    taken = np.concatenate([[1], ref[:N_COUNTER - 1]])
    ends = np.arange(1, N_COUNTER // GATE) * GATE + shift
    want = readout.count_run(taken, GATE)[:len(ends)]
    assert np.array_equal(np.array(r["f_osc"])[ends], want)
    assert np.array_equal(np.array(r["gates"])[ends], np.arange(1, len(ends) + 1))
    assert all(np.array(r["valid"])[ends] == 1) and not any(r["gates"][:GATE])


def test_libcosim_runs_the_counter_ssp(counter_ssp):
    ssp, p, ref = counter_ssp
    r = run_isolated("tests.cases.crosstool_cases:libcosim_counter", str(ssp), N_COUNTER, p.Ts)
    assert np.array_equal(np.array(r["b"])[1:], ref[:-1])  # the pair as in PDO.ssp
    check_counter_run(r, p, ref, shift=1)


def test_ecos_runs_the_counter_ssp(ecospy, counter_ssp):
    ssp, p, ref = counter_ssp
    r = run_isolated("tests.cases.crosstool_cases:ecos_counter", str(ssp), N_COUNTER, p.Ts,
                     PARAMETER_SET)
    assert np.array_equal(np.array(r["b"]), ref)  # the pair as in PDO.ssp: no lag
    check_counter_run(r, p, ref, shift=0)
