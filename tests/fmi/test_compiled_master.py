"""The compiled master (pdo_fmu.fmi.compiled, pdo_fmu/fmi/_master.c) against the fmpy master:
the same CoSimResult bit for bit (every recorded output, bits, impulses, the log) for every
backend — pythonfmu FMI 2.0, native FMI 2.0, native FMI 3.0 plain and clocked — over the
grid of the master tests (M = 1, 2, 3, 5; L = 0…3; σ = ±1; off-tip ξ; k = 1 and 4;
record_every; finite pulse, damping per mode, offset); the same refusals (the robustness
suite's bad parameters, a discarded step, a clock period other than Ts) with the same
exception, log and CLI output; the GIL released during the loop and Ctrl-C honoured.
docs/design.md §5 (the compiled master). Everything that loads FMUs runs in child
processes (tests/harness/isolated.py).
"""

import math
import os

import pytest

from tests.fmi.test_robustness import _limit_values
from tests.harness.isolated import run_isolated

BACKENDS = ["native2", "pythonfmu2", "native3", "native3-clocked"]
FMI2 = ["native2", "pythonfmu2"]

# (PDOParams keywords, N, k, record_every); the pythonfmu pair runs N / 5 (its Python)
CASES = {
    1: [(dict(n_modes=1, f1=0.19, x0=[1e-3]), 1000, 1, 1),
        (dict(n_modes=1, f1=0.36, L=1, sigma=-1, x0=[1e-3], b_pre=-1), 250, 4, 2),
        (dict(n_modes=1, pulse_width=0.4, offset=2e-4, L=2), 500, 1, 1)],
    2: [(dict(n_modes=2, f1=0.19), 1000, 1, 1),
        (dict(n_modes=2, f1=0.024, x0=[0.0, 0.0]), 250, 4, 1),
        (dict(n_modes=2, f1=0.36, L=1, sigma=-1, xi_s=0.8, xi_a=0.6, b_pre=1), 500, 1, 1),
        (dict(n_modes=2, pulse_width=0.9, gamma=(0.005, 0.02), offset=1e-3, L=1), 250, 4, 4),
        (dict(n_modes=2, pulse_width=0.5, f1=0.7, offset=-1e-3, L=2), 500, 1, 1),
        # every noise source on (docs/model.md §11): the FMUs draw, both masters the same
        (dict(n_modes=2, f1=0.19, kT=1e-8, comparator_noise=1e-5, pulse_noise=0.01, seed=7),
         500, 1, 1)],
    3: [(dict(n_modes=3, f1=0.11, xi_s=0.7, xi_a=0.45, x0=[1e-3, -2e-4, 1e-4]), 500, 1, 1),
        (dict(n_modes=3, f1=0.05, L=3, b_pre=1, xi_s=0.55, gamma=0.02), 250, 4, 4),
        (dict(n_modes=3, pulse_width=0.6, gamma=(0.005, 0.01, 0.03), offset=5e-5, f1=0.11,
              xi_s=0.7, xi_a=0.45, L=1, sigma=-1, b_pre=1, x0=(1e-3, -2e-4, 1e-4)),
         250, 4, 1),
        (dict(n_modes=3, f1=0.11, xi_s=0.7, kT=1e-8, comparator_noise=1e-5, seed=2026),
         250, 4, 1)],
    5: [(dict(n_modes=5, f1=0.27, L=3, sigma=-1, xi_s=0.9, xi_a=0.75, b_pre=-1,
              x0=[1e-3, 0, 0, 0, 0]), 250, 4, 1),
        (dict(n_modes=5, f1=0.19, L=1, xi_a=0.8), 500, 1, 1)],
}


@pytest.fixture(scope="session")
def pair(python_fmus, native_fmus, fmi3_fmus):
    """(beam, controller) paths by backend and M, built once per session."""

    def get(backend, n_modes=2):
        built = {"pythonfmu2": lambda: python_fmus(n_modes),
                 "native2": lambda: native_fmus(n_modes),
                 "native3": lambda: fmi3_fmus(n_modes, False),
                 "native3-clocked": lambda: fmi3_fmus(n_modes, True)}[backend]()
        return str(built.beam), str(built.controller)

    return get


def test_the_compiled_master_is_built_and_the_default():
    from pdo_fmu.fmi import compiled
    from pdo_fmu.fmi.master import check_master

    if not compiled.available():
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true: the compiled master must be built ({compiled.MASTER_INFO})")
        pytest.skip(compiled.MASTER_INFO)
    assert check_master(None) == "compiled" == compiled.DEFAULT_MASTER
    assert check_master("fmpy") == "fmpy"
    with pytest.raises(ValueError, match=r"master = 'ctypes' is invalid: allowed None, "
                                         r"'compiled', 'fmpy'"):
        check_master("ctypes")


@pytest.mark.parametrize("n_modes", sorted(CASES))
@pytest.mark.parametrize("backend", BACKENDS)
def test_the_compiled_master_gives_the_fmpy_masters_result_bit_for_bit(pair, backend, n_modes):
    cases = CASES[n_modes]
    if backend == "pythonfmu2":
        cases = [(kw, n // 5, k, every) for kw, n, k, every in cases]
    results = run_isolated("tests.cases.compiled_cases:compare", *pair(backend, n_modes),
                           cases)
    for (kwargs, n, k, every), r in zip(cases, results, strict=True):
        assert r["differs"] == [] and not r["messages_differ"], (kwargs, r)
        assert r["other"] == [True, True, True]
        assert r["rows"] == n * k // every + 1
        assert 0 < r["ones"] < r["rows"] and r["pulses"] > 0, (kwargs, r)  # a real loop


# The robustness suite's bad parameters (tests/fmi/test_robustness.py: every parameter row
# outside its limit), each refused at initialisation without a crash; a discarded step
# (the controller's Ts below the step, refused across its sampling instant)
INIT = [({name: value} if which == "beam" else {}, {name: value} if which == "ctrl" else {},
         2, 1) for which, name, _limit, value in _limit_values()]
STEP = [({}, {"Ts": 0.1}, 5, 1), ({}, {"Ts": 0.1}, 5, 4)]


@pytest.mark.parametrize("backend", BACKENDS)
def test_refusals_raise_and_log_as_in_the_fmpy_master(pair, backend):
    cases = INIT + STEP
    results = run_isolated("tests.cases.compiled_cases:refusals", *pair(backend), cases)
    for case, r in zip(cases, results, strict=True):
        assert r["compiled"] == r["fmpy"], case
        assert r["compiled"]["raised"] is not None, case  # every case is refused
        assert r["compiled"]["live"] == []  # freed after the error
    discarded = results[len(INIT)]["compiled"]
    if backend == "native3-clocked":  # the clocked master checks the clock period first
        assert discarded["raised"][0] == "ValueError"
        assert "allowed its clock period" in discarded["raised"][1]
    else:
        fn = "fmi2DoStep" if backend in FMI2 else "fmi3DoStep"
        assert discarded["raised"] == (
            "FMICallException", f"{fn} at communication point 0 (t = 0.0) failed with "
            "status 2 (discard).")
        if backend != "pythonfmu2":  # the native FMUs say why (pythonfmu's slave does not)
            assert any(s == 2 for s, _c, _t in discarded["log"])
    which, name, _limit, value = _limit_values()[0]  # the first: beam gamma[1] = nan
    assert (which, name) == ("beam", "gamma[1]") and math.isnan(value)
    first = results[0]["compiled"]
    assert first["raised"][0] == "FMICallException" and any(
        "gamma[1] = nan" in t for _s, _c, t in first["log"])


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_cli_prints_the_same_for_both_masters(pair, backend):
    folder = os.path.dirname(pair(backend)[0])
    fmi = ["--fmi", "2"] if backend in FMI2 else ["--fmi", "3"]
    if backend == "native3-clocked":
        fmi.append("--clocks")
    runs = {  # (argv tail, beam overrides, controller overrides): expected exit status
        "ok": ((["verify", "--steps", "300", "--substeps", "2", "--json"], {}, {}), 0),
        "bad parameter": ((["simulate", "--steps", "5"], {"xi_s": 1.5}, {}), 1),
        "discarded step": ((["simulate", "--steps", "5"], {}, {"Ts": 0.1}),
                           2 if backend == "native3-clocked" else 1),
    }
    for what, ((argv, bo, co), status) in runs.items():
        out = {m: run_isolated("tests.cases.compiled_cases:cli",
                               [*argv, "--fmu-dir", folder, *fmi, "--master", m], bo, co)
               for m in ("fmpy", "compiled")}
        assert out["compiled"] == out["fmpy"], what
        assert out["compiled"][0] == status, (what, out["compiled"])
        if status == 1:
            assert "FMU error" in out["compiled"][2] and "FMU log" in out["compiled"][2]


@pytest.mark.parametrize("backend", ["native2", "native3"])
def test_an_instantiation_refused_is_reported_as_by_fmpy(pair, backend, tmp_path):
    # a beam whose modelDescription carries another GUID / instantiation token: the binary
    # refuses to instantiate (fmpy: "Failed to instantiate ...") and logs why
    import re
    import shutil
    import zipfile

    beam, ctrl = pair(backend)
    shutil.copy(ctrl, tmp_path / "PulseController.fmu")
    with zipfile.ZipFile(beam) as src, zipfile.ZipFile(tmp_path / "ModalBeam.fmu", "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data, n = re.subn(rb'(guid|instantiationToken)="[^"]*"', rb'\1="{0-bad}"', data)
                assert n == 1
            dst.writestr(item, data)
    fmi = ["--fmi", "2" if backend in FMI2 else "3"]
    out = {m: run_isolated("tests.cases.compiled_cases:cli",
                           ["simulate", "--steps", "5", "--fmu-dir", str(tmp_path), *fmi,
                            "--master", m], {}, {}) for m in ("fmpy", "compiled")}
    assert out["compiled"] == out["fmpy"]
    status, _out, err = out["compiled"]
    assert status == 1 and "FMU error: Failed to instantiate" in err and "FMU log" in err, err


def test_without_the_extension_the_fmpy_master_runs(pair):
    r = run_isolated("tests.cases.compiled_cases:without_extension", *pair("native2"))
    assert r["default"] == "fmpy" and "is not built" in r["info"] and r["rows"] == 51
    assert r["raised"].startswith("master = 'compiled' is invalid here: allowed 'fmpy' (the "
                                  "compiled master pdo_fmu.fmi._master is not built")


def test_pythonfmu_fmus_run_in_threads_next_to_the_interpreter(pair):
    # the FMU's Python takes the GIL from C (PyGILState_Ensure) while the master has
    # released it: two runs at once in threads, each equal to the fmpy master's
    cases = [(dict(n_modes=2, f1=0.19, L=1), 150, 1, 1), (dict(n_modes=2, f1=0.36), 60, 4, 1)]
    assert run_isolated("tests.cases.compiled_cases:in_threads", *pair("pythonfmu2"),
                        cases) == [[], []]


def test_the_loop_releases_the_gil(pair):
    r = run_isolated("tests.cases.compiled_cases:gil_released", *pair("native2"), 5_000_000)
    assert r["rows"] == 2
    # the main thread kept running while the loop ran (a held GIL: one gap of the whole run)
    assert r["seconds"] > 0.2 and r["gap"] < min(0.5 * r["seconds"], 0.5), r


def test_ctrl_c_ends_a_long_compiled_run(pair):
    r = run_isolated("tests.cases.compiled_cases:interrupted", *pair("native2"))
    assert r["raised"] == "KeyboardInterrupt" and r["seconds"] < 10 and r["live"] == []
