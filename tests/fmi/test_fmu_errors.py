"""Bad input to the FMUs: an error status, a log message naming parameter, value and
allowed range, and a host process that survives with later calls still safe.

Each case runs in its own child process (tests/isolated.py): a crash is a failure
of that case, not a dead test run. fmpy raises for statuses above fmi2Warning.
Both backends answer alike (docs/design.md §2): a refused set or initialisation
is fmi2Error (3) — in the pythonfmu FMUs our binary (fmi2_python.c) turns the
slave's ValueError into fmi2Error, where pythonfmu 0.7's gave fmi2Fatal — a
call out of order (doStep before initialisation) is refused by the FMI 2.0
state machine with fmi2Error, and a refused step is fmi2Discard (2).
"""

import math

import pytest

from tests.harness.isolated import run_isolated

NAN, INF = math.nan, math.inf

# (target, action, call expected to fail, status, text the log must contain)
CASES = {
    "gamma_nan": ("beam", ("param", "gamma[1]", NAN), "init", 3,
                 "gamma[1] = nan is invalid: allowed 0 <= gamma[1] < 7.03"),
    "gamma_negative": ("beam", ("param", "gamma[2]", -0.1), "init", 3,
                      "gamma[2] = -0.1 is invalid: allowed 0 <= gamma[2]"),
    "gamma_overdamped": ("beam", ("param", "gamma[1]", 8.0), "init", 3,
                        "gamma[1] = 8.0 is invalid: allowed 0 <= gamma[1] < 7.03"),
    "xi_s_zero": ("beam", ("param", "xi_s", 0.0), "init", 3,
                 "xi_s = 0.0 is invalid: allowed 0 < xi_s <= 1"),
    "xi_a_beyond_tip": ("beam", ("param", "xi_a", 1.5), "init", 3,
                       "xi_a = 1.5 is invalid: allowed 0 < xi_a <= 1"),
    "x0_infinite": ("beam", ("param", "x0[2]", INF), "init", 3, "x0[2] = inf is invalid"),
    "Ts_zero": ("ctrl", ("param", "Ts", 0.0), "init", 3, "Ts = 0.0 is invalid: allowed 0 < Ts"),
    "Ts_nan": ("ctrl", ("param", "Ts", NAN), "init", 3, "Ts = nan is invalid: allowed 0 < Ts"),
    "L_negative": ("ctrl", ("param", "L", -1), "init", 3,
                  "L = -1 is invalid: allowed 0 <= L <= 1000"),
    "sigma_zero": ("ctrl", ("param", "sigma", 0), "init", 3,
                  "sigma = 0 is invalid: allowed one of -1, +1"),
    "F0_wrong_sign": ("ctrl", ("param", "F0", -1e-3), "init", 3,
                     "F0 = -0.001 is invalid: allowed 0 < F0"),
    "b_pre_two": ("ctrl", ("param", "b_pre", 2), "init", 3,
                 "b_pre = 2 is invalid: allowed one of -1, 0, +1"),
    "L_set_as_real": ("ctrl", ("setReal_on_integer", "L"), "set", 3,
                     "L = 1.0 set with fmi2SetReal is refused: L (value reference 1) is of "
                     "type Integer, allowed only with fmi2SetInteger"),
    "gamma_after_init": ("beam", ("after_init", "gamma[1]", 0.3), "set", 3,
                        "gamma[1] = 0.3 is refused: gamma[1] is a fixed parameter"),
    "L_after_init": ("ctrl", ("after_init", "L", 2), "set", 3,
                    "L = 2 is refused: L is a fixed parameter"),
    "impulse_nan": ("beam", ("input", "impulse", NAN), "set", 3,
                   "impulse = nan is invalid: allowed a finite real number"),
    "y_infinite": ("ctrl", ("input", "y", INF), "set", 3,
                  "y = inf is invalid: allowed a finite real number"),
    "impulse_too_large": ("beam", ("input", "impulse", 1e101), "set", 3,
                          "impulse = 1e+101 is invalid: allowed -1e+100 <= impulse <= 1e+100"),
    "step_size_huge": ("beam", ("step", [(0.0, 1.7e308)]), "doStep", 2,
                       "communication step size h = 1.7e+308 is invalid: allowed 0 < h <= 1e+06"),
    "step_before_init": ("beam", ("step_before_init",), "doStep", 3,
                        "the instance is not initialised"),
    "step_across_sample": ("ctrl", ("step", [(0.0, 0.6), (0.6, 0.6)]), "doStep", 2,
                          "jumps across the next sampling instant: allowed h <= 0.4"),
    "step_size_zero": ("beam", ("step", [(0.0, 0.0)]), "doStep", 2,
                      "communication step size h = 0.0 is invalid: allowed 0 < h"),
    "step_size_negative": ("ctrl", ("step", [(0.0, -0.5)]), "doStep", 2, "h = -0.5 is invalid"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_gives_an_error_status_and_a_clear_message(fmu_dirs, backend, name):
    target, action, call, status, text = CASES[name]
    built = fmu_dirs(2)
    report = run_isolated("tests.cases.fmu_cases:bad_input", (target, action), str(built.beam),
                          str(built.controller))
    assert report["survived"]
    statuses = dict(report["errors"][:-2])
    assert statuses[call] == status, report["errors"]
    messages = " | ".join(m[2] for m in report["messages"])
    assert text in messages, messages
    # afterwards getReal still answers; after an error doStep keeps returning an error
    # status (state Error), after a refused (discarded) step a valid step may proceed
    later_step, later_get = report["errors"][-2:]
    assert later_step[0] == "later doStep"
    if status >= 3:
        assert later_step[1] is not None and later_step[1] >= 2
    assert later_get == ("later getReal", None)



def test_a_start_without_finite_energy_is_refused_at_initialisation(fmu_dirs, backend):
    # M = 40: Omega_40^2 ~ 1.54e4, so x0[40] = 1e150 (inside |x0| <= 1e150) makes the potential
    # term (Omega_40^2 x0)^2 of the energy overflow; every output would follow it to inf
    from pdo_fmu.core.modes import cantilever_roots

    w2 = float(cantilever_roots(40)[39]) ** 2
    assert math.isinf((w2 * 1e150) * (w2 * 1e150))
    built = fmu_dirs(40)
    report = run_isolated("tests.cases.fmu_cases:bad_input", ("beam", ("param", "x0[40]", 1e150)),
                          str(built.beam), str(built.controller))
    assert dict(report["errors"][:-2])["init"] == 3
    text = " | ".join(m[2] for m in report["messages"])
    assert "initialisation refused: the modal state has no finite energy (energy = inf" in text
