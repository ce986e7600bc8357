"""Shared fixtures: FMUs built once per test session."""

from __future__ import annotations

import gc
import inspect
import sys

import pytest
from hypothesis import settings

# Deterministic property tests: the same examples on every run and machine (CI included).
settings.register_profile("pdo_fmu", derandomize=True, deadline=None)
settings.load_profile("pdo_fmu")

_USES_RUMOCA: dict[str, bool] = {}


@pytest.fixture(autouse=True)
def _free_rumoca_models_on_this_thread(request):
    """rumoca's models may be freed only on the thread that made them (PyO3 ``unsendable``).
    One kept alive by a reference cycle (a ``pytest.raises`` traceback) would be freed by
    whichever thread runs the cyclic GC next -- the docs-site test's HTTP server thread, which
    then fails. So after a test of a module that uses rumoca, collect on the main thread."""
    yield
    module = getattr(request.node, "module", None)
    if module is None or "rumoca" not in sys.modules:
        return
    if module.__name__ not in _USES_RUMOCA:
        try:
            _USES_RUMOCA[module.__name__] = "rumoca" in inspect.getsource(module)
        except (OSError, TypeError):
            _USES_RUMOCA[module.__name__] = True
    if _USES_RUMOCA[module.__name__]:
        gc.collect()


def _builder(tmp_path_factory, native: bool):
    from pdo_fmu.fmi.build_native import build_native_fmus
    from pdo_fmu.fmi.build_pythonfmu import build_fmus

    build = build_native_fmus if native else build_fmus
    cache: dict[int, object] = {}

    def get(n_modes: int):
        if n_modes not in cache:
            tag = "native" if native else "py"
            cache[n_modes] = build(tmp_path_factory.mktemp(f"fmu_{tag}_m{n_modes}"), n_modes)
        return cache[n_modes]

    return get


@pytest.fixture(scope="session")
def python_fmus(tmp_path_factory):
    """pythonfmu builds for M = 1, 2, 3, 5 (lazily, once per session)."""
    return _builder(tmp_path_factory, native=False)


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory):
    """Native (C) builds, same interface (lazily, once per session)."""
    return _builder(tmp_path_factory, native=True)


@pytest.fixture(scope="session", params=["pythonfmu", "native"])
def backend(request):
    """The FMU backend a test runs with: every FMU test runs for both."""
    return request.param


@pytest.fixture(scope="session")
def fmu_dirs(backend, python_fmus, native_fmus):
    """FMUs of the current backend, by number of modes."""
    return native_fmus if backend == "native" else python_fmus


@pytest.fixture(scope="session")
def fmi3_fmus(tmp_path_factory):
    """Native FMI 3.0 builds by (M, clocked) (lazily, once per session)."""
    from pdo_fmu.fmi.build_native import build_native_fmus

    cache: dict[tuple[int, bool], object] = {}

    def get(n_modes: int, clocks: bool = False):
        if (n_modes, clocks) not in cache:
            tag = "clocked" if clocks else "plain"
            cache[n_modes, clocks] = build_native_fmus(
                tmp_path_factory.mktemp(f"fmu3_{tag}_m{n_modes}"), n_modes, fmi=3, clocks=clocks)
        return cache[n_modes, clocks]

    return get


#: The native variants of ``pdo-fmu build`` (``VARIANTS`` of tests/cases/platform_cases.py):
#: their flags.
PLATFORM_VARIANTS = {"fmi2": ("--native",), "fmi3": ("--fmi", "3"),
                     "fmi3-clocked": ("--fmi", "3", "--clocks")}


@pytest.fixture(scope="session")
def platform_fmus(tmp_path_factory):
    """variant -> (folder, JSON summary): the native FMUs (M = 2) with the binaries of every
    platform, built as a user does, ``pdo-fmu build <variant> --platforms all`` (lazily, once
    per variant and session). Without zig: skipped (a failure under CI=true)."""
    import json
    import subprocess
    import sys

    from pdo_fmu.fmi.packaging import PrerequisiteError
    from pdo_fmu.fmi.platforms import zig_command

    cache: dict[str, tuple] = {}

    def get(variant: str):
        if variant not in cache:
            try:
                zig_command()
            except PrerequisiteError as err:
                _unavailable(str(err))
            out = tmp_path_factory.mktemp(f"platforms_{variant}")
            r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "build",
                                *PLATFORM_VARIANTS[variant], "--platforms", "all", "--modes",
                                "2", "--out", str(out), "--json"], capture_output=True,
                               text=True, timeout=1800)
            assert r.returncode == 0, r.stdout + r.stderr
            cache[variant] = (out, json.loads(r.stdout.strip().splitlines()[-1]))
        return cache[variant]

    return get


# ------------------------------------------------------ the other importers of the cross-tool tests
def _unavailable(reason: str):
    """Under CI=true a missing tool is a failure (`make test` installs them), else a skip."""
    import os

    if os.environ.get("CI") == "true":
        pytest.fail(f"{reason} (CI=true: scripts/crosstools.sh, run by `make test`, "
                    "provides it)")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def fmusim():
    """The fmusim executable (build/tools/fmusim, or $FMUSIM)."""
    import os
    from pathlib import Path

    from tests.cases import crosstool_cases

    exe = Path(os.environ.get("FMUSIM", crosstool_cases.FMUSIM))
    if not os.access(exe, os.X_OK):
        _unavailable(f"fmusim not found at {exe} (run scripts/crosstools.sh)")
    return exe


@pytest.fixture(scope="session")
def ecospy():
    """ecospy's version, imported in a child process (it needs Debian's libtbb12)."""
    from tests.harness.isolated import ChildFailed, run_isolated

    try:
        return run_isolated("tests.cases.crosstool_cases:ecos_version", timeout=120)
    except ChildFailed as exc:
        _unavailable(f"ecospy cannot be imported (pip install ecospy; libtbb12): {exc}")
