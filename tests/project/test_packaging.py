"""The project's own build: quiet, and the wheel holds what an installed pdo-fmu needs.

A wheel is built from the checkout as pip builds one for a user (an isolated build
environment with the setuptools of pyproject.toml), then its file list is read.
"""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONWARNINGS"}
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet",
                        "--wheel-dir", str(out), str(ROOT)],
                       capture_output=True, text=True, env=env, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    (path,) = out.glob("pdo_fmu-*.whl")
    return path, r.stdout + r.stderr


@pytest.mark.slow
def test_the_build_prints_no_warning_of_its_own(wheel):
    # pip's own notices about this machine's package indexes ("Location ... is ignored")
    # are not the project's; setuptools' warnings about its configuration are
    _, log = wheel
    lines = [line for line in log.splitlines() if "Location" not in line]
    assert not [line for line in lines if "Warning" in line or "warning" in line], lines


@pytest.mark.slow
def test_the_wheel_holds_the_sources_the_examples_and_the_kernel(wheel):
    path, _ = wheel
    names = set(zipfile.ZipFile(path).namelist())
    native = ROOT / "pdo_fmu" / "fmi" / "native"
    wanted = {f"pdo_fmu/fmi/native/{p.relative_to(native).as_posix()}"
              for p in native.rglob("*") if p.is_file() and p.suffix in (".c", ".h", ".txt", ".md")}
    wanted |= {f"pdo_fmu/examples/{p.name}" for p in (ROOT / "examples").glob("*.toml")}
    wanted |= {"pdo_fmu/fmu_sources/slave.py", "pdo_fmu/_version.py", "pdo_fmu/cli/__init__.py",
               "pdo_fmu/cli/__main__.py", "pdo_fmu/cli/app.py", "pdo_fmu/cli/commands/fmus.py",
               "pdo_fmu/core/noise.h"}
    assert wanted - names == set()
    assert any(n.startswith("pdo_fmu/physics/_kernel") and n.endswith(".so") for n in names)
    assert not any(n.startswith("tests/") for n in names)


@pytest.mark.slow
def test_the_wheel_describes_what_the_package_is(wheel):
    # `pip show` used to say "... FMI 2.0 co-simulation FMUs" only
    import email

    path, _ = wheel
    with zipfile.ZipFile(path) as z:
        (meta,) = [n for n in z.namelist() if n.endswith(".dist-info/METADATA")]
        summary = email.message_from_bytes(z.read(meta))["Summary"]
    assert "FMI 2.0 and 3.0" in summary and "native C" in summary and "studies" in summary
