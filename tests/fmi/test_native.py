"""Native (C) FMUs (pdo_fmu.fmi.build_native): same interface and results as the pythonfmu
build, no Python in the host, and what build_native generates from the interface table
(config.h, modelDescription.xml, the sources it ships). The shared FMU tests (validate,
verification, state, several instances, libcosim/SSP) run for both backends through the
`backend` fixture; their robustness against an adversarial importer, with the FMI 3.0
builds', in tests/fmi/test_robustness.py.
"""
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from pdo_fmu.core.interface import expand
from pdo_fmu.core.limits import MAX_DELAY, PROFILE_POINTS, STEP_TOLERANCE, default_Ts
from pdo_fmu.core.modes import cantilever_roots
from tests.harness.isolated import run_isolated

HERE = Path(__file__).resolve().parent
NATIVE = HERE.parents[1] / "pdo_fmu" / "fmi" / "native"  # the vendored FMI 2.0 headers: include/

CASES = [(dict(f1=0.19), 1), (dict(n_modes=3, f1=0.27, L=2, sigma=-1, xi_s=0.9, xi_a=0.75,
                                   b_pre=-1), 4), (dict(f1=0.024, x0=[0.0, 0.0]), 1)]


def unzip(fmu: Path, into: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(into)
    return into


@pytest.mark.parametrize(("kwargs", "k"), CASES)
def test_both_backends_give_the_same_bits_and_states(python_fmus, native_fmus, kwargs, k):
    m = kwargs.get("n_modes", 2)
    py, nat = python_fmus(m), native_fmus(m)
    a, b = run_isolated("tests.cases.native_cases:cosim_both", str(py.beam), str(py.controller),
                        str(nat.beam), str(nat.controller), kwargs, 10_000, k)
    assert np.array_equal(a.b, b.b) and np.array_equal(a.impulse, b.impulse)
    for name in ("x", "xdot", "v", "energy"):
        ref = getattr(a, name)
        assert np.max(np.abs(getattr(b, name) - ref)) <= 1e-13 * np.max(np.abs(ref)), name


def test_same_interface_as_the_pythonfmu_build(python_fmus, native_fmus):
    for py, nat in ((python_fmus(2).beam, native_fmus(2).beam),
                    (python_fmus(2).controller, native_fmus(2).controller)):
        def variables(path):
            with zipfile.ZipFile(path) as z:
                xml = z.read("modelDescription.xml").decode()
            return re.findall(r'<ScalarVariable name="([^"]+)" valueReference="(\d+)"', xml), xml
        (vp, _), (vn, xml) = variables(py), variables(nat)
        assert vp == vn and len(vn) > 5
        assert 'needsExecutionTool="false"' in xml and '<File name="' in xml


def test_binaries_need_no_python_and_an_old_glibc(native_fmus, tmp_path):
    for fmu in (native_fmus(2).beam, native_fmus(2).controller):
        d = unzip(fmu, tmp_path / fmu.stem)
        so = next((d / "binaries" / "linux64").glob("*.so"))
        dyn = subprocess.run(["objdump", "-T", str(so)], capture_output=True, text=True,
                             check=True).stdout
        versions = {tuple(map(int, v.split("."))) for v in re.findall(r"GLIBC_([0-9.]+)", dyn)}
        assert max(versions) <= (2, 17), versions  # e.g. exp@GLIBC_2.29 is pinned to 2.2.5
        assert " Py" not in dyn and "python" not in subprocess.run(
            ["ldd", str(so)], capture_output=True, text=True).stdout


def test_native_builds_are_byte_identical(tmp_path):
    from pdo_fmu.fmi.build_native import build_native_fmus

    a, b = build_native_fmus(tmp_path / "a", 2), build_native_fmus(tmp_path / "b", 2)
    assert a.beam.read_bytes() == b.beam.read_bytes()
    assert a.controller.read_bytes() == b.controller.read_bytes()


@pytest.mark.slow
def test_rebuild_from_sources_with_fmpy_compile(native_fmus, python_fmus, tmp_path):
    from pdo_fmu import PDOParams

    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed: fmpy compile needs it")
    fmus = []
    for fmu in (native_fmus(2).beam, native_fmus(2).controller):
        copy = tmp_path / fmu.name  # the FMU without its binary: only sources/ remain
        with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(copy, "w") as dst:
            for info in src.infolist():
                if not info.filename.startswith("binaries/"):
                    dst.writestr(info, src.read(info))
        r = subprocess.run([sys_python(), "-m", "fmpy.cli", "compile", str(copy)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stdout + r.stderr
        with zipfile.ZipFile(copy) as z:
            assert f"binaries/linux64/{fmu.stem}.so" in z.namelist()  # rebuilt by fmpy
        fmus.append(str(copy))
    result = run_isolated("pdo_fmu.fmi.verify:verify", PDOParams(), 2000, *fmus)[0]
    assert result.ok and result.bit_mismatches == 0


def sys_python() -> str:
    import sys

    return sys.executable


@pytest.mark.slow
def test_a_c_host_without_python_matches_fmpy(native_fmus, tmp_path):
    from pdo_fmu import PDOParams

    built = native_fmus(2)
    host = tmp_path / "pdo_host"
    subprocess.run(["gcc", "-std=c99", "-O2", "-D_POSIX_C_SOURCE=199309L", "-Wall", "-Werror",
                    f"-I{NATIVE / 'include'}", "-o", str(host),
                    str(HERE.parent / "c_host" / "pdo_host.c"), "-ldl"], check=True)
    # the host assumes the value references of the M = 2 layout: check them
    with zipfile.ZipFile(built.beam) as z:
        assert 'name="y" valueReference="11"' in z.read("modelDescription.xml").decode()
    with zipfile.ZipFile(built.controller) as z:
        xml = z.read("modelDescription.xml").decode()
        for name, vr in (("y", 6), ("impulse", 7), ("b", 8)):
            assert f'name="{name}" valueReference="{vr}"' in xml
    beam_dir = unzip(built.beam, tmp_path / "beam")
    ctrl_dir = unzip(built.controller, tmp_path / "ctrl")
    n, ts = 1_000_000, PDOParams().Ts
    r = subprocess.run([str(host), str(beam_dir), str(ctrl_dir), str(n), repr(ts)],
                       capture_output=True, text=True, env={}, timeout=300)
    assert r.returncode == 0, r.stderr
    got = dict(line.split() for line in r.stdout.splitlines())
    ref = run_isolated("tests.cases.native_cases:lean_loop",
                       str(built.beam), str(built.controller), n, ts)
    assert int(got["ones"]) == ref["ones"] and int(got["hash"]) == ref["hash"]
    assert float.fromhex(got["x1"]) == float.fromhex(ref["x1"])
    assert float.fromhex(got["x2"]) == float.fromhex(ref["x2"])


# ------------------------- what build_native generates from the interface table
def _variables(path: Path) -> list[dict]:
    from xml.etree import ElementTree as ET

    with zipfile.ZipFile(path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    out = []
    for sv in root.find("ModelVariables"):
        typed = sv[0]
        out.append({"name": sv.get("name"), "vr": sv.get("valueReference"),
                    "causality": sv.get("causality"), "variability": sv.get("variability"),
                    "initial": sv.get("initial"), "description": sv.get("description"),
                    "type": typed.tag, "start": typed.get("start")})
    return out, root


@pytest.mark.parametrize("m", [1, 2, 3])
def test_native_interface_equals_the_pythonfmu_build(python_fmus, native_fmus, m):
    for py, nat in ((python_fmus(m).beam, native_fmus(m).beam),
                    (python_fmus(m).controller, native_fmus(m).controller)):
        (vp, rp), (vn, rn) = _variables(py), _variables(nat)
        assert vp == vn and len(vn) > 5
        for tag in ("CoSimulation", "ModelStructure", "LogCategories"):
            a, b = rp.find(tag), rn.find(tag)
            assert dict(a.attrib) == dict(b.attrib), tag
            assert [(e.tag, e.attrib) for e in a.iter() if e.tag not in ("SourceFiles", "File")] \
                == [(e.tag, e.attrib) for e in b.iter() if e.tag not in ("SourceFiles", "File")]


def test_the_native_fmus_pass_fmpy_validation(native_fmus):
    from fmpy.validation import validate_fmu

    for m in (1, 2):
        for fmu in (native_fmus(m).beam, native_fmus(m).controller):
            assert validate_fmu(str(fmu)) == [], fmu


def test_sources_and_source_files(native_fmus):
    for fmu, model_c in ((native_fmus(2).beam, "modal_beam.c"),
                         (native_fmus(2).controller, "pulse_controller.c")):
        with zipfile.ZipFile(fmu) as z:
            names = set(z.namelist())
            xml = z.read("modelDescription.xml").decode()
        files = re.findall(r'<File name="([^"]+)"', xml)
        # the FMI 2.0 API glue, the glue common to FMI 2.0 and 3.0, the version-independent
        # runtime, the portable math, the model
        assert files == ["fmi2_glue.c", "fmi2_runtime.c", "native_glue.c", "runtime.c",
                         "pdo_math.c", model_c]
        for name in (*files, "config.h", "fmi2_runtime.h", "native_glue.h", "runtime.h",
                     "model.h", "quantise.h", "pdo_math.h",
                     "fmi2Functions.h",
                     "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
            assert f"sources/{name}" in names, name
        assert "sources/pdo_fmi2.c" not in names


def _defines(text: str) -> dict[str, str]:
    return dict(re.findall(r"^#define (\w+) (\S+)", text, flags=re.MULTILINE))


@pytest.mark.parametrize("m", [1, 3])
def test_config_h_is_the_table(m):
    from pdo_fmu.fmi.build_native import config_header

    beam = config_header("ModalBeam", m, "g")
    d = _defines(beam)
    table = expand("ModalBeam", m)
    for var in table:  # value references: the position in the table, arrays by element 1
        if var.index in (None, 0):
            assert d[f"VR_{var.base.upper()}"] == f"{var.value_reference}u"
    assert d["N_MODES"] == str(m) and d["N_VARIABLES"] == str(len(table))
    omega = re.search(r"OMEGA\[N_MODES\] = \{([^}]*)\}", beam).group(1).split(", ")
    assert [float.fromhex(w) for w in omega] == [float(w) for w in cantilever_roots(m)]
    xi = re.search(r"PROFILE_XI\[N_PROFILE\] = \{([^}]*)\}", beam).group(1).split(", ")
    assert [float.fromhex(x) for x in xi] == [k / 10 for k in range(11)] == list(PROFILE_POINTS)
    assert float.fromhex(d["STEP_TOLERANCE"]) == STEP_TOLERANCE == 1e-6
    assert d["MAX_DELAY"] == str(MAX_DELAY) == "1000"
    assert float.fromhex(d["TS_DEFAULT"]) == default_Ts()
    assert '#define MODEL_GUID "g"' in beam
    # the controller's config.h does not depend on M
    assert config_header("PulseController", m, "g") == config_header("PulseController", 2, "g")
    # the parameter descriptors: gamma's upper bound is 2*Omega_1^2, open (eq. (14))
    row = re.search(r'\{"gamma\[1\]", 0u, TYPE_REAL, (\S+), 1, 1, 0, 1, (\S+), (\S+), 0,', beam)
    assert float.fromhex(row.group(1)) == 0.005 and float.fromhex(row.group(2)) == 0.0
    assert float.fromhex(row.group(3)) == 2.0 * float(cantilever_roots(1)[0]) ** 2
