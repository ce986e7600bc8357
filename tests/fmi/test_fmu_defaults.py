"""Each FMU alone runs in fmpy's simulate_fmu with its defaults (issue #10, Deliver 6)."""

import pytest

from pdo_fmu.core.limits import default_Ts
from tests.harness.isolated import run_isolated


@pytest.mark.parametrize("model", ["beam", "controller"])
def test_each_fmu_runs_alone_to_its_stop_time(fmu_dirs, model):
    built = fmu_dirs(2)
    r = run_isolated("tests.cases.bundling_cases:simulate_with_defaults",
                     str(getattr(built, model)))
    # the default experiment: 100 sampling periods of the default loop, stepped by Ts
    assert r["step"] == default_Ts() and r["stop"] == pytest.approx(100 * default_Ts())
    assert r["last_time"] == pytest.approx(r["stop"], rel=1e-12)
    assert r["rows"] == 101


def test_a_step_off_the_grid_stops_simulate_fmu_with_the_sizes_that_work(fmu_dirs):
    # h = 0.3 does not divide Ts = 0.3395…: the second step would jump across τ₁. fmpy's
    # simulate_fmu then asks fmi2GetBooleanStatus(fmi2Terminated) and stops at the last
    # good time; the log says which steps work
    built = fmu_dirs(2)
    r = run_isolated("tests.cases.bundling_cases:simulate_off_grid", str(built.controller), 0.3)
    assert r["last_time"] == pytest.approx(0.3)
    text = " | ".join(r["messages"])
    assert "jumps across the next sampling instant" in text, text
