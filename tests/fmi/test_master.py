"""The fmpy master (pdo_fmu.fmi.master) and verification against the map (pdo_fmu.fmi.verify).

Everything that loads FMUs runs in child processes (tests/harness/isolated.py).
"""

import numpy as np
import pytest

from tests.harness.isolated import run_isolated

# The grid: M = 1, 2, 3, 5; L = 0, 1, 3; σ = ±1; off-tip ξs/ξa; b_pre = −1/0/1; k = 1, 4.
CASES = {
    1: [(dict(n_modes=1, f1=0.19, x0=[1e-3]), 10_000, 1),
        (dict(n_modes=1, f1=0.36, L=1, sigma=-1, x0=[1e-3], b_pre=-1), 10_000, 4)],
    2: [(dict(n_modes=2, f1=0.19), 10_000, 1),
        (dict(n_modes=2, f1=0.024, x0=[0.0, 0.0]), 10_000, 4),
        (dict(n_modes=2, f1=0.36, L=1, sigma=-1, xi_s=0.8, xi_a=0.6, b_pre=1), 10_000, 1)],
    3: [(dict(n_modes=3, f1=0.11, xi_s=0.7, xi_a=0.45, x0=[1e-3, -2e-4, 1e-4]), 10_000, 1),
        (dict(n_modes=3, f1=0.05, L=3, b_pre=1, xi_s=0.55, gamma=0.02), 10_000, 4)],
    5: [(dict(n_modes=5, f1=0.27, L=3, sigma=-1, xi_s=0.9, xi_a=0.75, b_pre=-1,
              x0=[1e-3, 0, 0, 0, 0]), 10_000, 1)],
}


@pytest.mark.slow
@pytest.mark.parametrize("n_modes", sorted(CASES))
def test_cosimulation_agrees_with_the_closed_form_map(fmu_dirs, n_modes):
    built = fmu_dirs(n_modes)
    results = run_isolated("tests.cases.fmu_cases:verify_cases", CASES[n_modes], str(built.beam),
                           str(built.controller))
    for (kwargs, _, k), r in zip(CASES[n_modes], results, strict=True):
        assert r["n_samples"] == 10_000 and r["substeps"] == k
        assert r["bit_mismatches"] == 0, kwargs
        assert r["impulse_mismatches"] == 0, kwargs
        assert r["max_rel_dx"] <= 1e-9 and r["max_rel_dv"] <= 1e-9, (kwargs, r)
        assert r["ok"]


@pytest.mark.parametrize("k", [1, 4])
def test_fmu_state_round_trips_reproduce_the_following_steps(fmu_dirs, backend, k):
    built = fmu_dirs(2)
    r = run_isolated("tests.cases.fmu_cases:state_round_trips",
                     str(built.beam), str(built.controller),
                     dict(f1=0.19, L=3, b_pre=1), k)
    assert r["first"] == r["again"]  # get/set state: bit for bit
    assert r["first"] == r["restored"]  # serialise/deserialise into fresh instances
    if backend == "pythonfmu":  # the delay line is in the (JSON) state
        assert len(r["state_json"]["model"]["delay"]) == 4
    assert len({row[0] for row in r["first"]}) == 2


def test_several_instances_in_one_process_stay_independent(fmu_dirs):
    built = fmu_dirs(2)
    loops = [dict(f1=0.19), dict(f1=0.36, L=1, sigma=-1, xi_s=0.8),
             dict(f1=0.024, x0=[0.0, 0.0], F0=5e-3)]
    mismatches = run_isolated("tests.cases.fmu_cases:several_instances", str(built.beam),
                              str(built.controller), loops, 2000)
    assert mismatches == [0, 0, 0]


@pytest.mark.slow
def test_long_run_keeps_memory_flat_and_energy_balanced(fmu_dirs, record_property):
    built = fmu_dirs(2)
    n = 1_000_000
    r = run_isolated("tests.cases.fmu_cases:long_run", str(built.beam), str(built.controller), n,
                     [100_000, 500_000, n])
    rss = r["rss_kb"]
    growth = rss[n] - rss[100_000]
    record_property("rss_kb", rss)
    print(f"RSS after 1e5 / 5e5 / 1e6 steps: {rss} kB (growth {growth} kB)")
    assert growth < 2048  # < 2 MB over 900,000 steps: nothing accumulates per step
    e0, inj0, dis0 = r["e0"]
    e1, inj1, dis1 = r["e1"]
    # E(t) − E(0) = injected − dissipated; the dissipation is the closed form of γ∫ẋ²
    balance = (e1 - e0) - ((inj1 - inj0) - (dis1 - dis0))
    assert abs(balance) <= 1e-9 * max(inj1, dis1)
    assert inj1 > 100 * r["peak_energy"]  # many times the stored energy went through


def test_master_refuses_a_mode_count_the_fmu_was_not_built_for(fmu_dirs):
    from pdo_fmu import PDOParams

    built = fmu_dirs(2)
    with pytest.raises(Exception, match=r"n_modes = 3 is invalid for ModalBeam.fmu"):
        run_isolated("pdo_fmu.fmi.master:cosimulate", PDOParams(n_modes=3), 10, str(built.beam),
                     str(built.controller))


def test_cosim_result_csv_round_trips(fmu_dirs, tmp_path):
    from pdo_fmu import PDOParams

    built = fmu_dirs(2)
    r = run_isolated("pdo_fmu.fmi.master:cosimulate", PDOParams(), 50, str(built.beam),
                     str(built.controller), kwargs={"substeps": 2})
    path = r.to_csv(tmp_path / "c.csv")
    data = np.genfromtxt(path, delimiter=",", names=True, deletechars="")
    assert len(data) == 101 and np.array_equal(data["x[1]"], r.x[:, 0])
    assert np.array_equal(data["b"], r.b)


def test_an_error_frees_instances_and_files_and_the_next_run_works(fmu_dirs):
    built = fmu_dirs(2)
    r = run_isolated("tests.cases.fmu_cases:error_then_run", str(built.beam), str(built.controller))
    assert "n_modes = 3 is invalid" in r["raised"]
    assert r["leaked"] == []
    assert r["mismatches"] == 0


def test_record_every_keeps_the_sampling_rows(fmu_dirs):
    from pdo_fmu import PDOParams, iterate_map

    built = fmu_dirs(2)
    r = run_isolated("pdo_fmu.fmi.master:cosimulate", PDOParams(), 60, str(built.beam),
                     str(built.controller), kwargs={"substeps": 4, "record_every": 2})
    assert len(r.t) == 121 and np.array_equal(r.b[r.samples()], iterate_map(PDOParams(), 60).bits)
    odd = run_isolated("pdo_fmu.fmi.master:cosimulate", PDOParams(), 10, str(built.beam),
                       str(built.controller), kwargs={"substeps": 4, "record_every": 3})
    with pytest.raises(ValueError, match="record_every = 3 is invalid for sample rows"):
        odd.samples()


def test_a_thousand_load_free_cycles_leave_the_log_registry_empty(fmu_dirs):
    built = fmu_dirs(2)
    r = run_isolated("tests.cases.fmu_cases:load_free_cycles", str(built.beam), 1000)
    assert r["own"] == [1] * 1000  # each live instance has its own log, filed by its name
    assert all(r["filed"]) and all(r["live"])
    assert "not initialised" in r["kept"][0][2]  # and keeps it after it was freed
    assert r["live_after"] == []  # nothing registered once the instances are freed
    assert r["all_after"] == r["bound"] < 1000  # freed instances' messages: a bounded list


@pytest.mark.parametrize("swap", ["both", "beam", "controller"])
def test_swapped_fmu_files_are_refused_naming_the_file_and_the_model(fmu_dirs, swap):
    from pdo_fmu import PDOParams

    built = fmu_dirs(2)
    beam, ctrl = str(built.beam), str(built.controller)
    if swap == "both":
        beam, ctrl = ctrl, beam
        expected = (rf"beam_fmu = '{beam}' is invalid: allowed a ModalBeam FMU "
                    r"\(it is a PulseController FMU\)")
    elif swap == "beam":
        beam = ctrl
        expected = "beam_fmu = .* allowed a ModalBeam FMU .it is a PulseController FMU."
    else:
        ctrl = beam
        expected = (rf"controller_fmu = '{ctrl}' is invalid: allowed a PulseController FMU "
                    r"\(it is a ModalBeam FMU\)")
    with pytest.raises(Exception, match=expected):
        run_isolated("pdo_fmu.fmi.master:cosimulate", PDOParams(), 10, beam, ctrl)


def test_a_file_that_is_not_an_fmu_is_refused(tmp_path):
    from pdo_fmu.fmi.instance import LoadedFMU

    bad = tmp_path / "ModalBeam.fmu"
    bad.write_text("not a zip")
    with pytest.raises(ValueError, match=r"beam_fmu = '.*ModalBeam.fmu' is invalid: allowed an "
                                         r"FMU file"):
        LoadedFMU(bad, model="ModalBeam", argument="beam_fmu")


def test_a_failing_fmi_call_in_the_loop_names_the_communication_point(fmu_dirs):
    built = fmu_dirs(2)
    # Ts of the controller below the beam's step: the controller refuses the step
    # that jumps across its next sampling instant (fmi2Discard), at the first doStep
    with pytest.raises(Exception, match=r"fmi2DoStep at communication point 0 \(t = 0.0\) "
                                        r"failed with status 2"):
        run_isolated("tests.cases.fmu_cases:cosim_with_controller_ts", str(built.beam),
                     str(built.controller), 0.1)
