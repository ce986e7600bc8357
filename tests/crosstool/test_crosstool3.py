"""Our FMI 3.0 FMUs (docs/design.md §6, `pdo-fmu build --fmi 3 [--clocks]`) in other importers:
fmpy's validation and simulate_fmu, fmusim (the FMI reference importer) with each FMU
alone, and the closed loop in an FMI 3.0 container of fmu-manipulation-toolbox run by
fmusim and in ecos.

The FMUs alone are compared with the closed-form map (pdo_fmu.physics.pdo_map, eq. (13)),
the loops with our own master (pdo_fmu.fmi.master, verified against the map in
tests/fmi/test_master3.py) and the map. Under CI=true a missing fmusim or ecospy fails these
tests; elsewhere they are skipped with the reason. The FMI 2 runs are
tests/crosstool/test_crosstool.py.
"""


import numpy as np
import pytest
from fmpy.validation import validate_fmu

from pdo_fmu import PDOParams
from pdo_fmu.fmi.interface import beam_parameters, controller_parameters
from pdo_fmu.physics.pdo_map import iterate_map
from tests.cases import crosstool3_cases as c3
from tests.cases import crosstool_cases as cc
from tests.harness.isolated import ChildFailed, run_isolated

N = 2000


# the fixtures fmusim and ecospy are in tests/conftest.py (shared with the other cross-tool file)


def alone(n_modes: int) -> PDOParams:
    """The FMU-alone case of tests/crosstool/test_crosstool.py (off-tip, L = 1, sigma = -1, b_pre,
    every mode moving at the start), for M modes: away from every FMU default, so that
    an ignored start value shows."""
    x0 = [1e-3, -2e-4, 5e-5, -1e-5, 2e-6][:n_modes]
    xdot0 = [0.0, 1e-3, -2e-4, 3e-5, -4e-6][:n_modes]
    return PDOParams(n_modes=n_modes, gamma=0.01, f1=0.11, L=1, sigma=-1, F0=2e-3, xi_s=0.8,
                     xi_a=0.9, x0=x0, xdot0=xdot0, b_pre=-1)


#: Loop cases with the FMUs' default x0 (1e-3, 0): ecos sets scalars only and the container
#: cannot set the array x0 (its size is the structural parameter n_modes), so the loop
#: cases differ from the defaults in scalars only. fig4: every FMU default (the paper's
#: Fig. 4 case); scalars: every scalar parameter moved (L = 2, sigma = -1, off-tip, b_pre;
#: the offset stays 0: the tests compare sgn(y) with the bits). gamma is an array over the
#: modes (docs/model.md §10.2), like x0: it keeps its default 0.005 here (so does the case's map).
LOOP = {"fig4": {}, "scalars": dict(f1=0.3, L=2, sigma=-1, F0=2e-3, xi_s=0.8, xi_a=0.9,
                                    b_pre=-1)}


def _rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


def _v_of(p, x, xdot):
    """The map velocity of a state (x, ẋ) (eq. (13), docs/design.md §1):
    v = -(rho x + xdot/Omega^2)/sqrt(1 - rho^2). (This direction divides by Omega^2; ẋ
    from the map's v would multiply the map's round-off by Omega_i^2, ~200 for mode 5.)"""
    return -(p.rho * np.asarray(x) + np.asarray(xdot) / p.Omega**2) / np.sqrt(1.0 - p.rho**2)


def _free(p: PDOParams, n: int):
    """The beam never kicked: the map with a pulse far below every state's last digit."""
    kw = {f: getattr(p, f) for f in ("n_modes", "gamma", "f1", "L", "sigma", "xi_s", "xi_a",
                                     "x0", "xdot0", "b_pre")}
    return iterate_map(PDOParams(**kw, F0=1e-300), n)


# ------------------------------------------------------------------- 1. fmpy validation
@pytest.mark.parametrize("n_modes", [1, 5])
@pytest.mark.parametrize("clocks", [False, True])
def test_fmpy_validates_the_built_fmi3_fmus(fmi3_fmus, n_modes, clocks):
    # M = 2 of the built FMUs (and the XML of M = 1, 2, 5) is in test_model_description3.py
    built = fmi3_fmus(n_modes, clocks)
    for fmu in (built.beam, built.controller):
        assert validate_fmu(str(fmu)) == [], fmu


# --------------------------------------------------------------- 2. fmpy simulate_fmu
def test_fmpy_simulate_fmu_runs_the_plain_beam_alone_like_the_map(fmi3_fmus):
    p = alone(2)
    traj = iterate_map(p, N)
    r = run_isolated("tests.cases.crosstool3_cases:fmpy_alone", str(fmi3_fmus(2).beam), p.Ts, N,
                     "impulse", traj.impulse, c3.arrays(beam_parameters(p)),
                     ["y", "x", "xdot", "v"])
    assert "error" not in r, r
    assert np.allclose(r["time"], traj.t, rtol=1e-15, atol=0.0)
    # rows after each step, before the kick of their instant (docs/design.md §3)
    v_pre = traj.v_pre()
    assert _rel(r["x"], traj.x) <= 1e-12
    assert _rel(r["v"], v_pre) <= 1e-12
    assert _rel(_v_of(p, r["x"], r["xdot"]), v_pre) <= 1e-12
    assert np.count_nonzero(cc.sign(r["y"]) != traj.bits) == 0
    assert len(set(traj.bits[:200].tolist())) == 2 and np.count_nonzero(traj.impulse) > 1000


def test_fmpy_simulate_fmu_runs_the_plain_controller_alone_like_the_map(fmi3_fmus):
    p = alone(2)
    traj = iterate_map(p, N)
    r = run_isolated("tests.cases.crosstool3_cases:fmpy_alone",
                     str(fmi3_fmus(2).controller), p.Ts, N,
                     "y", traj.y, controller_parameters(p), ["impulse", "b"])
    assert "error" not in r, r
    assert np.array_equal(r["impulse"], traj.impulse)
    # b = sgn(y) feeds through; fmpy records after each step, before the next input
    assert r["b"][0] == traj.bits[0]
    assert np.array_equal(r["b"][1:], traj.bits[:-1])


def test_fmpy_simulate_fmu_does_not_tick_the_clocked_fmus(fmi3_fmus):
    p = alone(2)
    traj = iterate_map(p, N)
    built = fmi3_fmus(2, True)
    beam = (str(built.beam), p.Ts, N, "impulse", traj.impulse, c3.arrays(beam_parameters(p)),
            ["y", "x", "v"])
    # without use_event_mode fmpy instantiates with eventModeUsed = false: refused, by name
    r = run_isolated("tests.cases.crosstool3_cases:fmpy_alone", *beam)
    assert "Failed to instantiate FMU" in r["error"]
    assert "eventModeUsed = false is invalid for the clocked ModalBeam" in r["log"]
    # with it, fmpy runs Event Mode at input events but has no setter for a Clock input:
    # a clock column is refused ...
    r = run_isolated("tests.cases.crosstool3_cases:fmpy_alone", *beam,
                     kwargs=dict(use_event_mode=True, clock="kick"))
    assert r["error"] == "KeyError: 'Clock'"
    # ... and without one no clock ever ticks: the beam is never kicked (free decay) ...
    r = run_isolated("tests.cases.crosstool3_cases:fmpy_alone",
                     *beam, kwargs=dict(use_event_mode=True))
    assert "error" not in r, r
    x = np.array(r["x"])
    assert len(x) == 2 * N + 1  # a second row after each input event (Event Mode)
    free = _free(p, N)
    assert _rel(x[0::2], free.x) <= 1e-12
    assert _rel(x[0::2], traj.x) > 0.1
    # ... and the controller never samples: impulse 0 and b at its value before a tick
    r = run_isolated("tests.cases.crosstool3_cases:fmpy_alone", str(built.controller), p.Ts, N, "y",
                     traj.y, controller_parameters(p), ["impulse", "b"],
                     kwargs=dict(use_event_mode=True))
    assert set(r["impulse"]) == {0.0} and set(r["b"]) == {1}


# ------------------------------------------------------------------- 3. fmusim, alone
@pytest.mark.parametrize("n_modes", [1, 2, 5])
@pytest.mark.parametrize("clocks", [False, True])
def test_fmusim_runs_the_beam_alone_like_the_map(fmusim, fmi3_fmus, tmp_path, n_modes, clocks):
    p = alone(n_modes)
    traj = iterate_map(p, N)
    # J_n held over [tau_n, tau_n+1); clocked: the kick clock ticks at every tau_n, n >= 1
    # (J_0 = 0: the tick at t = 0 that fmusim cannot give would change nothing)
    inp = c3.write_input3(tmp_path / "impulse.csv", ["impulse"], p.Ts, [traj.impulse],
                          clock="kick" if clocks else None)
    out = c3.run_fmusim3(fmi3_fmus(n_modes, clocks).beam, p.Ts, N, tmp_path,
                         start_values=c3.arrays(beam_parameters(p)),
                         outputs=["y", "x", "xdot", "v"], input_file=inp, event_mode=clocks,
                         fmusim=fmusim)
    v_pre = traj.v_pre()
    if clocks:
        # after initialisation, then two rows per instant: after the step (before the
        # kick) and after the Event Mode of the tick (fmi3UpdateDiscreteStates: kicked)
        assert len(out["time"]) == 2 * N + 1
        pre = np.r_[0, np.arange(1, 2 * N + 1, 2)]
        post = np.arange(2, 2 * N + 1, 2)
        assert np.array_equal(out["time"][post], out["time"][post - 1])
        assert _rel(out["x"][post], traj.x[1:]) <= 1e-12
        assert _rel(out["v"][post], traj.v[1:]) <= 1e-12  # the map's post-pulse state
        assert _rel(_v_of(p, out["x"][post], out["xdot"][post]), traj.v[1:]) <= 1e-12
        out = {k: v[pre] for k, v in out.items()}
    assert np.allclose(out["time"], traj.t, rtol=1e-15, atol=0.0)
    assert _rel(out["x"], traj.x) <= 1e-12
    assert _rel(out["v"], v_pre) <= 1e-12
    assert _rel(_v_of(p, out["x"], out["xdot"]), v_pre) <= 1e-12
    assert np.count_nonzero(cc.sign(out["y"]) != traj.bits) == 0
    assert len(set(traj.bits[:200].tolist())) == 2 and np.count_nonzero(traj.impulse) > 1000


def test_fmusim_runs_the_plain_controller_alone_like_the_map(fmusim, fmi3_fmus, tmp_path):
    p = alone(2)
    traj = iterate_map(p, N)
    inp = c3.write_input3(tmp_path / "y.csv", ["y"], p.Ts, [traj.y])
    out = c3.run_fmusim3(fmi3_fmus(2).controller, p.Ts, N, tmp_path,
                         start_values=controller_parameters(p), outputs=["impulse", "b"],
                         input_file=inp, fmusim=fmusim)
    assert np.array_equal(out["impulse"], traj.impulse)
    # b = sgn(y) feeds through; fmusim records after each step, before the next input
    assert out["b"][0] == traj.bits[0]
    assert np.array_equal(out["b"][1:], traj.bits[:-1])


def _clocked_controller(fmusim, fmu, p, traj, tmp_path, start_time):
    """The clocked controller alone in fmusim, `sample` ticking at every input instant after
    the start; returns the rows after each tick's Event Mode (the clocked outputs of the
    tick) and their times."""
    n = len(traj.y) - 1
    y = traj.y if start_time == 0.0 else np.r_[traj.y[0], traj.y]
    steps = n if start_time == 0.0 else n + 1
    inp = c3.write_input3(tmp_path / "y.csv", ["y"], p.Ts, [y], clock="sample",
                          start_time=start_time)
    out = c3.run_fmusim3(fmu, p.Ts, steps, tmp_path, start_values=controller_parameters(p),
                         outputs=["impulse", "b"], input_file=inp, event_mode=True,
                         start_time=start_time, fmusim=fmusim)
    assert len(out["time"]) == 2 * steps + 1
    post = np.arange(2, 2 * steps + 1, 2)
    return {k: v[post] for k, v in out.items()}


def test_fmusim_runs_the_clocked_controller_from_one_period_before_like_the_map(
        fmusim, fmi3_fmus, tmp_path):
    # fmusim cannot tick a clock at its start time; started at -Ts (one step without a
    # tick; the controller counts ticks, not time) its ticks fall on 0, Ts, 2Ts, ...
    p = alone(2)
    traj = iterate_map(p, N)
    out = _clocked_controller(fmusim, fmi3_fmus(2, True).controller, p, traj, tmp_path,
                              start_time=-p.Ts)
    assert np.allclose(out["time"], traj.t, rtol=0.0, atol=1e-12)
    # the tick of tau_n: J_n = -sigma F0 b_(n-L-1) and b_n, both exact, no lag (b is
    # clocked: the bit of the tick, not a feedthrough of the current input)
    assert np.array_equal(out["impulse"], traj.impulse)
    assert np.array_equal(out["b"], traj.bits)


def test_fmusim_started_at_zero_misses_the_clocked_controllers_first_sample(
        fmusim, fmi3_fmus, tmp_path):
    # the limitation, exactly: from t = 0 the first tick is at Ts, so b_0 never enters
    # the delay line; the ticks give b_n (n >= 1) and J_n for n >= L + 2, but at
    # tau_1 .. tau_(L+1) the line is one bit short: 0 at tau_1, then -sigma F0 b_pre
    p = alone(2)
    traj = iterate_map(p, N)
    out = _clocked_controller(fmusim, fmi3_fmus(2, True).controller, p, traj, tmp_path,
                              start_time=0.0)
    assert np.allclose(out["time"], traj.t[1:], rtol=1e-15, atol=0.0)
    assert np.array_equal(out["b"], traj.bits[1:])
    late = p.L + 1
    expected = np.r_[0.0, np.full(p.L, -p.sigma * p.F0 * p.b_pre), traj.impulse[late + 1:]]
    assert np.array_equal(out["impulse"], expected)
    assert out["impulse"][late - 1] != traj.impulse[late]  # here the missed b_0 shows


# --------------------------------------------------------------- 4. the closed loop
def _loop_reference(built, kw):
    p = PDOParams(n_modes=2, **kw)
    ref = np.array(run_isolated("tests.cases.crosstool_cases:master_bits", dict(n_modes=2, **kw), N,
                                str(built.beam), str(built.controller)))
    assert np.array_equal(ref, iterate_map(p, N).bits)
    assert np.count_nonzero(np.diff(ref)) > 100  # the loop oscillates
    return p, ref


@pytest.mark.parametrize("name", sorted(LOOP))
def test_fmusim_runs_the_loop_in_an_fmi3_container_of_the_fmi3_fmus(fmusim, fmi3_fmus,
                                                                     tmp_path, name):
    built = fmi3_fmus(2)
    p, ref = _loop_reference(built, LOOP[name])
    fmu = c3.make_container3(built.beam, built.controller, p, tmp_path / "container")
    out = c3.run_fmusim3(fmu, p.Ts, N, tmp_path, outputs=["y", "b", "impulse"],
                         fmusim=fmusim)
    assert len(out["y"]) == N + 1
    assert np.count_nonzero(cc.sign(out["y"]) != ref) == 0
    # the container transfers values after its embedded steps: its b at tau_(n+1) is the
    # controller's bit of tau_n (the documented one-step observation lag)
    assert np.count_nonzero(out["b"][1:] != ref[:-1]) == 0
    assert out["impulse"][0] == 0.0 and np.all(np.abs(out["impulse"][1:]) == p.F0)


@pytest.mark.parametrize("name", sorted(LOOP))
def test_ecos_runs_the_loop_of_the_plain_fmi3_fmus(ecospy, fmi3_fmus, name):
    built = fmi3_fmus(2)
    p, ref = _loop_reference(built, LOOP[name])
    pars = {f"beam::{k}": v for k, v in beam_parameters(p).items() if "[" not in k}
    pars |= {f"controller::{k}": v for k, v in controller_parameters(p).items()}
    r = run_isolated("tests.cases.crosstool3_cases:ecos_loop3",
                     str(built.beam), str(built.controller),
                     p.Ts, N, pars)
    assert r["bound"] == pars  # every scalar parameter reached the FMUs
    assert np.count_nonzero(cc.sign(r["y"]) != ref) == 0
    # ecos sets the connected inputs after each step before b is read: no lag
    assert np.count_nonzero(np.array(r["b"]) != ref) == 0


def test_the_fmi3_container_runs_the_clocked_fmus_without_ticking_them(fmusim, fmi3_fmus,
                                                                       tmp_path):
    # fmu-manipulation-toolbox 2.0 schedules only countdown clocks (LS-BUS); a fixed
    # periodic input clock (sample) and a triggered one (kick) are never set, even
    # linked together; the container itself declares hasEventMode="false"
    built = fmi3_fmus(2, True)
    p = PDOParams(n_modes=2)
    fmu = c3.make_container3(built.beam, built.controller, p, tmp_path / "container",
                             links=[["PulseController.fmu", "sample", "ModalBeam.fmu", "kick"]])
    out = c3.run_fmusim3(fmu, p.Ts, N, tmp_path, outputs=["y", "b", "impulse"],
                         fmusim=fmusim)
    assert set(out["impulse"]) == {0.0} and set(out["b"]) == {1.0}
    free = _free(p, N)
    assert _rel(out["y"], free.y) <= 1e-12  # the beam decays freely
    assert np.count_nonzero(cc.sign(out["y"]) != iterate_map(p, N).bits) > 100
    # asked for Event Mode anyway, the container refuses it
    with pytest.raises(RuntimeError, match="CONTAINER_STATE_EVENT_MODE to call fmi3EnterStepMode"):
        c3.run_fmusim3(fmu, p.Ts, 10, tmp_path, outputs=["y"], event_mode=True, fmusim=fmusim)


def test_ecos_cannot_run_the_clocked_fmus(ecospy, fmi3_fmus):
    # ecos instantiates FMI 3.0 with eventModeUsed = false: the clocked FMU refuses (its
    # message reaches ecos's log), ecos goes on and init() succeeds, and ecospy 0.7.2
    # then aborts the process when it frees the structure (double free in its fmi4c)
    built = fmi3_fmus(2, True)
    with pytest.raises(ChildFailed) as exc:
        run_isolated("tests.cases.crosstool3_cases:ecos_clocked", str(built.controller))
    text = str(exc.value)
    assert "eventModeUsed = false is invalid for the clocked PulseController" in text
    assert "ecos init returned True" in text
