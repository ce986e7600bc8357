"""FMU build (pdo_fmu.fmi.build_pythonfmu): modelDescription, reproducibility, bundling, SSP."""

import re
import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy.validation import validate_fmu

from pdo_fmu import PDOParams
from tests.harness.isolated import run_isolated


def model_description(path):
    with zipfile.ZipFile(path) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


@pytest.mark.parametrize("which", ["beam", "controller"])
def test_fmpy_validate_reports_nothing(fmu_dirs, which):
    built = fmu_dirs(2)
    assert validate_fmu(str(getattr(built, which))) == []


def test_capabilities_and_variables(fmu_dirs):
    built = fmu_dirs(3)
    for path in (built.beam, built.controller):
        root = model_description(path)
        cs = root.find("CoSimulation").attrib
        for flag in ("canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate",
                     "canSerializeFMUstate"):
            assert cs[flag] == "true", flag
        assert cs["needsExecutionTool"] == "false"
        for sv in root.find("ModelVariables"):
            assert sv.get("description"), sv.get("name")
            assert sv.get("variability"), sv.get("name")
            if sv.find("Integer") is not None and sv.get("causality") == "output":
                assert sv.get("variability") == "discrete", sv.get("name")
    beam = model_description(built.beam)
    names = [sv.get("name") for sv in beam.find("ModelVariables")]
    for name in ["gamma[1]", "gamma[3]", "xi_s", "xi_a", "pulse_duration", "x0[3]",
                 "xdot0[1]", "impulse", "y", "u_tip", "x[1]", "xdot[3]", "v[2]", "energy",
                 "u[1]", "u[11]", "n_modes"]:
        assert name in names, name
    n_modes = beam.find("ModelVariables")[names.index("n_modes")]
    assert n_modes.get("causality") == "calculatedParameter"
    assert n_modes.find("Integer") is not None


def test_dependencies_declare_feedthrough(fmu_dirs):
    built = fmu_dirs(2)
    for path, fed in ((built.beam, {}), (built.controller, {"b": "y"})):
        root = model_description(path)
        names = [sv.get("name") for sv in root.find("ModelVariables")]
        outputs = root.find("ModelStructure/Outputs")
        assert len(outputs) == sum(
            sv.get("causality") == "output" for sv in root.find("ModelVariables"))
        for unknown in outputs:
            name = names[int(unknown.get("index")) - 1]
            if name in fed:
                assert unknown.get("dependencies") == str(names.index(fed[name]) + 1)
            else:
                assert unknown.get("dependencies") == "", name


def test_start_values_round_trip_doubles(fmu_dirs):
    root = model_description(fmu_dirs(2).controller)
    ts = next(sv for sv in root.find("ModelVariables") if sv.get("name") == "Ts")
    assert float(ts.find("Real").get("start")) == PDOParams(f1=0.19).Ts


def test_builds_are_byte_identical(tmp_path):
    from pdo_fmu.fmi.build_pythonfmu import build_fmus

    a = build_fmus(tmp_path / "a", 2)
    b = build_fmus(tmp_path / "b", 2)
    for x, y in ((a.beam, b.beam), (a.controller, b.controller), (a.ssp, b.ssp)):
        assert x.read_bytes() == y.read_bytes(), x.name


def test_module_names_differ_per_configuration(python_fmus):
    fmu_dirs = python_fmus  # pythonfmu only: a native FMU has no Python modules
    def slave_module(path):
        with zipfile.ZipFile(path) as z:
            return z.read("resources/slavemodule.txt").decode(), sorted(
                n for n in z.namelist() if n.startswith("resources/_pdo_core_"))

    m2, m3 = slave_module(fmu_dirs(2).beam), slave_module(fmu_dirs(3).beam)
    ctrl = slave_module(fmu_dirs(2).controller)
    assert len({m2[0], m3[0], ctrl[0]}) == 3
    assert "n_modes2" in m2[0] and "n_modes3" in m3[0]
    assert m2[1] == ctrl[1]  # the same core sources share one package name
    assert any(n.endswith("/beam.py") for n in m2[1])


def test_the_fmu_runs_without_pdo_fmu_installed(fmu_dirs):
    # the child process refuses `import pdo_fmu`; the FMU must use its bundled core
    y, x1, x2 = run_isolated("tests.cases.fmu_cases:bundled_beam_runs", str(fmu_dirs(2).beam),
                             block_pdo_fmu=True)
    assert x1 != 1e-3 and x2 != 0.0  # the kick and the free motion happened
    assert y == pytest.approx(2 * x1 - 2 * x2, rel=1e-12)  # y = Σ ψᵢ(1)xᵢ, ψᵢ(1) = ±2


def test_the_controller_runs_without_pdo_fmu_installed(fmu_dirs):
    rows = run_isolated("tests.cases.fmu_cases:bundled_controller_runs",
                        str(fmu_dirs(2).controller),
                        block_pdo_fmu=True)
    # J₀ = 0; then J₁ = −σF₀·b₀ = −1e−3 (b₀ = +1); b follows the sign of the input
    assert rows == [(0.0, 1), (-1e-3, -1), (1e-3, -1)]


def test_ssp_holds_the_loop_and_the_paper_case(fmu_dirs):
    built = fmu_dirs(2)
    with zipfile.ZipFile(built.ssp) as z:
        names = set(z.namelist())
        ssd = ET.fromstring(z.read("SystemStructure.ssd"))
        assert z.read("resources/ModalBeam.fmu") == built.beam.read_bytes()
    assert {"SystemStructure.ssd", "resources/ModalBeam.fmu",
            "resources/PulseController.fmu"} <= names
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}
    conns = {(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
              c.get("endConnector")) for c in ssd.iterfind(".//ssd:Connection", ns)}
    assert conns == {("beam", "y", "controller", "y"),
                     ("controller", "impulse", "beam", "impulse")}
    values = {p.get("name"): p[0].get("value") for p in ssd.iterfind(".//ssv:Parameter", ns)}
    p = PDOParams()
    assert float(values["Ts"]) == p.Ts and values["Ts"] == repr(p.Ts)
    assert values["sigma"] == "1" and float(values["gamma[1]"]) == 0.005
    assert float(values["gamma[2]"]) == 0.005 and float(values["offset"]) == 0.0
    assert ssd.find("ssd:DefaultExperiment", ns) is not None


# ------------------------------------------------ the compiler and the prerequisites of a build
INSTALL = "apt-get install gcc python3-dev"


def _fake_compilers(folder, *names):
    folder.mkdir(exist_ok=True)
    for name in names:
        script = folder / name
        script.write_text("#!/bin/sh\nexit 0\n")
        script.chmod(0o755)
    return folder


def test_the_compiler_is_cc_else_gcc_else_cc(monkeypatch, tmp_path):
    from pdo_fmu.fmi.packaging import find_compiler

    bin_dir = _fake_compilers(tmp_path / "bin", "gcc", "cc", "my-cc")
    monkeypatch.setenv("PATH", str(bin_dir))
    monkeypatch.delenv("CC", raising=False)
    assert find_compiler() == ["gcc"]
    (bin_dir / "gcc").unlink()
    assert find_compiler() == ["cc"]
    monkeypatch.setenv("CC", "  ")  # blank: as unset
    assert find_compiler() == ["cc"]
    monkeypatch.setenv("CC", "my-cc -m64")  # split like a shell word list
    assert find_compiler() == ["my-cc", "-m64"]


def test_a_missing_compiler_is_a_prerequisite_error_saying_what_to_install(monkeypatch,
                                                                          tmp_path):
    from pdo_fmu.fmi.builds import BACKENDS, build
    from pdo_fmu.fmi.packaging import PrerequisiteError, find_compiler

    monkeypatch.setenv("CC", "/nonexistent/bin/cc -O0")
    with pytest.raises(PrerequisiteError, match=r"^CC = '/nonexistent/bin/cc -O0' is invalid: "
                       r"allowed a C compiler command on PATH \('/nonexistent/bin/cc' is not "
                       rf"found\); install it, or unset CC .*{INSTALL}"):
        find_compiler()
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(_fake_compilers(tmp_path / "bin")))  # neither gcc nor cc
    with pytest.raises(PrerequisiteError, match=r"^C compiler = None \(CC is not set, neither "
                       rf"gcc nor cc is on PATH\): allowed a C compiler.*{INSTALL}"):
        find_compiler()
    assert issubclass(PrerequisiteError, RuntimeError)
    for backend in BACKENDS:  # refused before anything is built
        with pytest.raises(PrerequisiteError, match="C compiler = None"):
            build(tmp_path / backend, 2, backend=backend)
        assert not (tmp_path / backend).exists()


def test_a_missing_header_is_a_prerequisite_error_naming_it(monkeypatch, tmp_path):
    from pdo_fmu.fmi import build_pythonfmu
    from pdo_fmu.fmi.packaging import PrerequisiteError, compile_shared_library

    with pytest.raises(PrerequisiteError, match=r"^Python.h = None in .*include: allowed the "
                       r"headers for a test"):
        compile_shared_library([tmp_path / "a.c"], [tmp_path / "include"], tmp_path / "a.so",
                               headers={"Python.h": "the headers"}, what="a test")
    # the pythonfmu build checks this Python's headers before pythonfmu builds anything
    monkeypatch.setattr(build_pythonfmu, "_python_include", lambda: tmp_path / "include")
    with pytest.raises(PrerequisiteError, match=r"^Python.h = None in .*include: allowed the C "
                       r"headers of this Python \(install them, e.g. apt-get install "
                       r"python3-dev on Debian/Ubuntu\) for the pythonfmu FMUs' own binary"):
        build_pythonfmu.build_fmus(tmp_path / "out", 2)
    assert not (tmp_path / "out").exists()


def test_compile_shared_library_runs_the_compiler_with_the_flags_and_refuses_warnings(
        monkeypatch, tmp_path):
    import ctypes
    import shutil

    from pdo_fmu.fmi.packaging import CFLAGS, compile_shared_library

    log = tmp_path / "calls.txt"
    wrapper = tmp_path / "wrapped-cc"  # a CC that records its arguments, then runs gcc
    wrapper.write_text(f'#!/bin/sh\necho "$@" >> {log}\nexec {shutil.which("gcc")} "$@"\n')
    wrapper.chmod(0o755)
    monkeypatch.setenv("CC", str(wrapper))
    (tmp_path / "inc").mkdir()
    (tmp_path / "inc" / "answer.h").write_text("#define ANSWER 42\n")
    src = tmp_path / "a.c"
    src.write_text('#include "answer.h"\n__attribute__((visibility("default"))) int answer(void)'
                   " { return ANSWER; }\n")
    lib = compile_shared_library([src], [tmp_path / "inc"], tmp_path / "a.so",
                                 flags=["-DUNUSED=1"], what="a test")
    assert ctypes.CDLL(str(lib)).answer() == 42
    assert log.read_text().split() == [*CFLAGS, "-Wall", "-Wextra", "-DUNUSED=1",
                                       f"-I{tmp_path / 'inc'}", "-o", str(lib), str(src), "-lm"]
    src.write_text("int answer(void) { int unused; return 1; }\n")  # -Wall warns
    with pytest.raises(RuntimeError, match=rf"(?s)^{re.escape(str(wrapper))} failed \(or "
                       r"warned\) for a test:\n.*unused variable"):
        compile_shared_library([src], [], tmp_path / "b.so", what="a test")


# ------------------------------------------------------------------ builds.build: the one entry
@pytest.mark.parametrize(("kwargs", "message"), [
    ({"platforms": ["win64"]}, "platforms = 'win64' is invalid: allowed a comma-separated "
                               "list of x86_64-linux, aarch64-linux, x86_64-windows, "
                               "x86_64-darwin, aarch64-darwin, or all"),
    ({"backend": "native", "platforms": "all,x86_64-win"}, "platforms = 'x86_64-win' is "
                                                           "invalid: allowed a comma-separated"),
    ({"platforms": []}, "platforms = [] is invalid"),
    ({"platforms": ["x86_64-linux", "aarch64-linux"]}, "platforms = ['x86_64-linux', "
                                                       "'aarch64-linux'] is invalid with "
                                                       "backend = 'pythonfmu': allowed only "
                                                       "the host platform 'x86_64-linux'"),
    ({"backend": "c"}, "backend = 'c' is invalid: allowed 'pythonfmu' or 'native'"),
    ({"fmi": 3}, "backend = 'pythonfmu' with fmi = 3 is invalid: allowed 'native' with fmi = 3"),
    ({"backend": "native", "fmi": 4}, "fmi = 4 is invalid: allowed 2 or 3"),
    ({"backend": "native", "clocks": True}, "clocks = True with fmi = 2 is invalid"),
    ({"backend": "native", "n_modes": 0}, "n_modes = 0 is invalid: allowed 1 <= n_modes"),
])
def test_build_refuses_a_bad_variant_naming_it_before_building(tmp_path, kwargs, message):
    from pdo_fmu.fmi.builds import build

    with pytest.raises(ValueError, match=re.escape(message)):
        build(tmp_path / "out", **kwargs)
    assert not (tmp_path / "out").exists()


def test_build_for_the_host_platform_is_the_default_build(tmp_path):
    from pdo_fmu.fmi.builds import build

    a = build(tmp_path / "a", 1, backend="native", fmi=3, platforms=["x86_64-linux"])
    b = build(tmp_path / "b", 1, backend="native", fmi=3)
    c = build(tmp_path / "c", 1, backend="native", fmi=3, platforms="x86_64-linux")
    assert a.ssp is None and a.n_modes == 1
    assert a.beam.read_bytes() == b.beam.read_bytes() == c.beam.read_bytes()
    assert a.controller.read_bytes() == b.controller.read_bytes()
    with zipfile.ZipFile(b.beam) as z:
        assert [n for n in z.namelist() if n.startswith("binaries/")] == [
            "binaries/x86_64-linux/ModalBeam.so"]


def test_a_cross_build_without_zig_says_how_to_install_it(monkeypatch, tmp_path):
    import importlib.util
    import shutil

    from pdo_fmu.fmi.builds import build
    from pdo_fmu.fmi.packaging import PrerequisiteError

    which, find_spec = shutil.which, importlib.util.find_spec  # gcc stays, zig goes
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name: None if name == "ziglang" else find_spec(name))
    monkeypatch.setattr(shutil, "which", lambda name: None if name == "zig" else which(name))
    with pytest.raises(PrerequisiteError, match=r"^zig = None: allowed the zig C compiler for "
                       r"--platforms x86_64-windows \(install the platforms extra, pip install "
                       r"'pdo-fmu\[platforms\]'"):
        build(tmp_path / "out", 2, backend="native", platforms="x86_64-linux,x86_64-windows")
    assert not (tmp_path / "out").exists()
