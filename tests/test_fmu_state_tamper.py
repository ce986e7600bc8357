"""A pythonfmu FMU state with one field overwritten is refused, logged, and changes nothing.

pythonfmu's serialised state is the JSON of the slave's ``_get_fmu_state``: a
host (or a file on disk) can hand back any JSON. The refusal is fmi2Error with
the slave's message (our binary, pdo_fmu/fmi/native/fmi2_python.c; pythonfmu 0.7's
answered fmi2Fatal). The native FMUs' binary states are covered by
tests/test_native_glue.py.
"""

import math

import pytest
from isolated import run_isolated

CASES = {
    "gamma_nan": ("beam", ["params", "values", "gamma"], math.nan, "gamma = nan is invalid"),
    "x_nan": ("beam", ["model", "x"], [math.nan, 0.0], "x[1] = nan is invalid"),
    "x_short": ("beam", ["model", "x"], [0.0], "has 1 elements: allowed exactly 2"),
    "impulse_huge": ("beam", ["inputs", "impulse"], 1e308,
                     "impulse = 1e+308 is invalid: allowed -1e+100 <= impulse <= 1e+100"),
    "time_inf": ("beam", ["time"], math.inf, "not those of this FMU"),
    "L_huge": ("ctrl", ["params", "values", "L"], 2_000_000_000, "L = 2000000000 is invalid"),
    "sigma_seven": ("ctrl", ["params", "values", "sigma"], 7, "sigma = 7 is invalid"),
    "delay_bit_seven": ("ctrl", ["model", "delay"], [7], "bits in -1, 0, 1"),
    "delay_too_long": ("ctrl", ["model", "delay"], [1] * 5, "allowed 1 bits"),
    "phase_nan": ("ctrl", ["model", "phase"], math.nan, "phase = nan is invalid"),
    "count_negative": ("ctrl", ["model", "n"], -1, "n = -1 is invalid"),
    "y_inf": ("ctrl", ["model", "y"], math.inf, "y = inf is invalid"),
    "unknown_field": ("ctrl", ["params", "values", "Ts2"], 1.0, "not those of this FMU"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_tampered_state_is_refused_and_changes_nothing(python_fmus, name):
    target, path, value, text = CASES[name]
    built = python_fmus(2)
    r = run_isolated("fmu_cases:tampered_state", str(built.beam), str(built.controller),
                     target, path, value)
    assert r["status"] == 3  # fmi2Error: our binary's answer to the slave's ValueError
    assert r["after"] == r["before"]
    refused = [m for m in r["messages"] if m.startswith("fmi2SetFMUstate refused")]
    assert refused and text in refused[0], r["messages"]


def test_a_beam_state_is_refused_by_a_controller(fmu_dirs, backend):
    built = fmu_dirs(2)
    r = run_isolated("fmu_cases:state_into_other_model", str(built.beam), str(built.controller))
    assert r["status"] == 3 and r["ts_after"] == r["ts_before"]
    text = " | ".join(r["messages"])
    assert "refused" in text and "PulseController" in text, text
