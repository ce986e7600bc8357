"""Each FMU alone in fmpy's simulate_fmu: its defaults run, a refused step stops it."""

import pytest

from pdo_fmu.core.limits import default_Ts
from tests.harness.isolated import run_isolated


@pytest.mark.parametrize("model", ["beam", "controller"])
def test_each_fmu_runs_alone_to_its_stop_time(fmu_dirs, model):
    built = fmu_dirs(2)
    r = run_isolated("tests.cases.bundling_cases:simulate_with_defaults",
                     str(getattr(built, model)))
    # the default experiment: 100 sampling periods of the default loop, stepped by Ts
    assert r["start"] == 0.0 and r["step"] == default_Ts()
    assert r["stop"] == pytest.approx(100 * default_Ts(), rel=1e-15)
    assert r["last_time"] == pytest.approx(r["stop"], rel=1e-12)
    assert r["rows"] == 101
    assert not [m for m in r["messages"] if "refused" in m or "invalid" in m], r["messages"]


@pytest.mark.parametrize(("step", "rows"), [(0.3, 3), (0.1, 5)])
def test_a_step_off_the_grid_stops_simulate_fmu_with_the_sizes_that_work(fmu_dirs, backend,
                                                                         step, rows):
    # neither h divides Ts = 0.3395…: the step that would jump across τ₁ is discarded.
    # fmpy's simulate_fmu then asks fmi2GetBooleanStatus(fmi2Terminated) and stops at the
    # last good time; the log says which steps work
    built = fmu_dirs(2)
    r = run_isolated("tests.cases.bundling_cases:simulate_off_grid", str(built.controller),
                     step)
    ts = default_Ts()
    t = 0.0
    while t + step < ts:
        t += step  # (as simulate_fmu adds them up)
    assert r["last_time"] == pytest.approx(0.3, rel=1e-12)
    # t = 0, the good steps, and the stop sample simulate_fmu forces
    assert r["rows"] == rows
    (line,) = [m for m in r["messages"] if "jumps across the next sampling instant" in m]
    assert f"allowed h <= {ts - t!r}" in line, line
    if backend == "native":  # the native text names the step, its time and the sizes
        n = round(t / step) + 1
        assert f"fmi2DoStep refused step {n} from t = {t!r}" in line, line
        assert f"h = {ts!r}, {ts / 2!r}, {ts / 3!r}, ..." in line, line
