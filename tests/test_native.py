"""Native (C) FMUs (pdo_fmu.fmi.build_native): same interface and results as the pythonfmu
build, no Python in the host. The shared FMU tests (validate, verification, state, several
instances, bad inputs, libcosim/SSP) run for both backends through the `backend` fixture;
this file holds what is specific to the native build; tests/test_native_glue.py tests its
generic FMI 2.0 glue and what build_native generates from the interface table.
"""

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from isolated import run_isolated

HERE = Path(__file__).resolve().parent
NATIVE = HERE.parent / "pdo_fmu" / "fmi" / "native"  # the vendored FMI 2.0 headers: include/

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
    a, b = run_isolated("native_cases:cosim_both", str(py.beam), str(py.controller),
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
                    str(HERE / "c_host" / "pdo_host.c"), "-ldl"], check=True)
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
    ref = run_isolated("native_cases:lean_loop", str(built.beam), str(built.controller), n, ts)
    assert int(got["ones"]) == ref["ones"] and int(got["hash"]) == ref["hash"]
    assert float.fromhex(got["x1"]) == float.fromhex(ref["x1"])
    assert float.fromhex(got["x2"]) == float.fromhex(ref["x2"])
