"""A pythonfmu FMU state with one field overwritten is refused, logged, and changes nothing.

Our pythonfmu FMUs serialise a one-line JSON header (format, version, model, M,
GUID hash, size) and then the JSON of the slave's ``_get_fmu_state``
(fmu_src/slave.py): a host (or a file on disk) can hand back any bytes. The
refusal is fmi2Error with the slave's message (our binary,
pdo_fmu/fmi/native/fmi2_python.c; pythonfmu 0.7's answered fmi2Fatal). The
native FMUs' binary states are covered by tests/test_native_adversarial.py.
"""

import math

import pytest

from tests.harness.isolated import run_isolated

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
    # a new gamma and a missing field: refused whole (it was half applied: gamma read 0.5)
    "initialized_missing": ("beam", [["params", "values", "gamma"], ["params", "initialized"]],
                            [0.5, "<delete>"], "'initialized'"),
    "initialized_text": ("beam", ["params", "initialized"], "yes", "allowed a bool"),
    # the header: bytes of another model, build or format, or cut short, are refused whole
    "header_model": ("beam", ["header", "model"], "PulseController", "not a state of this"),
    "header_guid": ("ctrl", ["header", "guid"], "0" * 16, "not a state of this"),
    "header_version": ("beam", ["header", "version"], 1, "not a state of this"),
    "header_size": ("ctrl", ["header", "size"], 3, "not a state of this"),
    "header_modes": ("beam", ["header", "n_modes"], 3, "not a state of this"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_tampered_state_is_refused_and_changes_nothing(python_fmus, name):
    target, path, value, text = CASES[name]
    built = python_fmus(2)
    r = run_isolated("tests.cases.fmu_cases:tampered_state", str(built.beam), str(built.controller),
                     target, path, value)
    assert r["status"] == 3  # fmi2Error: our binary's answer to the slave's ValueError
    assert r["after"] == r["before"]
    # nothing changed: every Real reads as in an instance that was never handed the state
    untouched = run_isolated("tests.cases.fmu_cases:reals_after_steps", str(built.beam),
                             str(built.controller), target)
    assert r["reals_after"] == untouched
    refused = [m for m in r["messages"] if "refused" in m]
    assert refused and text in refused[0], r["messages"]


def test_a_beam_state_is_refused_by_a_controller(fmu_dirs, backend):
    built = fmu_dirs(2)
    r = run_isolated("tests.cases.fmu_cases:state_into_other_model",
                     str(built.beam), str(built.controller))
    assert r["status"] == 3 and r["ts_after"] == r["ts_before"]
    text = " | ".join(r["messages"])
    assert "refused" in text and "PulseController" in text, text
