"""Shared fixtures: FMUs built once per test session."""

from __future__ import annotations

import pytest
from hypothesis import settings

# Deterministic property tests: the same examples on every run and machine (CI included).
settings.register_profile("pdo_fmu", derandomize=True, deadline=None)
settings.load_profile("pdo_fmu")


@pytest.fixture(scope="session")
def fmu_dirs(tmp_path_factory):
    """Build the FMUs for M = 1, 2, 3, 5 (lazily, once per session)."""
    from pdo_fmu.build import build_fmus

    cache: dict[int, object] = {}

    def get(n_modes: int):
        if n_modes not in cache:
            cache[n_modes] = build_fmus(tmp_path_factory.mktemp(f"fmu_m{n_modes}"), n_modes)
        return cache[n_modes]

    return get
