"""``pdo-fmu build --platforms LIST``: what it refuses, and how (docs/platforms.md).

The builds for every platform and what their FMUs hold are tested in
tests/fmi/test_platforms.py (the session's ``platform_fmus``, built by this command).
"""

import subprocess
import sys

import pytest

ALLOWED = ("allowed a comma-separated list of x86_64-linux, aarch64-linux, x86_64-windows, "
           "x86_64-darwin, aarch64-darwin, or all")


def run(*args):
    return subprocess.run([sys.executable, "-m", "pdo_fmu.cli", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize(("flags", "platforms", "needle"), [
    (["--native"], "x86_64-linux,win64",
     f"argument --platforms: platforms = 'win64' is invalid: {ALLOWED}"),
    (["--fmi", "3"], "", f"argument --platforms: platforms = '' is invalid: {ALLOWED}"),
    (["--fmi", "3", "--clocks"], "x86_64-macos",
     f"argument --platforms: platforms = 'x86_64-macos' is invalid: {ALLOWED}"),
    ([], "all", "error: --platforms = 'x86_64-linux,aarch64-linux,x86_64-windows,"
                "x86_64-darwin,aarch64-darwin' is invalid without --native: allowed only this "
                "machine's x86_64-linux for the pythonfmu FMUs (they run the host's Python)"),
    (["--fmi", "2"], "x86_64-windows", "error: --platforms = 'x86_64-windows' is invalid "
                                       "without --native"),
])
def test_a_bad_platform_list_exits_2_naming_it_and_what_is_allowed(tmp_path, flags, platforms,
                                                                   needle):
    r = run("build", *flags, "--platforms", platforms, "--out", str(tmp_path / "out"))
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert needle in r.stderr
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr
    assert not (tmp_path / "out" / "ModalBeam.fmu").exists()  # refused before any build


def test_a_cross_build_without_zig_exits_2_saying_how_to_install_it(monkeypatch, capsys,
                                                                    tmp_path):
    import importlib.util
    import shutil

    from pdo_fmu.cli import run as run_here

    which, find_spec = shutil.which, importlib.util.find_spec  # gcc stays, zig goes
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name: None if name == "ziglang" else find_spec(name))
    monkeypatch.setattr(shutil, "which", lambda name: None if name == "zig" else which(name))
    status = run_here(["build", "--fmi", "3", "--platforms", "x86_64-linux,aarch64-linux",
                       "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert status == 2, err
    assert err.startswith("pdo-fmu build: error: zig = None: allowed the zig C compiler for "
                          "--platforms aarch64-linux (install the platforms extra, pip install "
                          "'pdo-fmu[platforms]'"), err
    assert "internal error" not in err and "Traceback" not in err
    assert not (tmp_path / "out" / "ModalBeam.fmu").exists()
