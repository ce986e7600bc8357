"""The FMU cores with a finite pulse, damping per mode and a comparator offset
(docs/model.md §10).

References are independent of the code under test: scipy's ``solve_ivp`` on the modal
ODE of eq. (6), ẍᵢ + γᵢẋᵢ + Ωᵢ⁴xᵢ = ψᵢ(ξa)F(τ) with the piecewise-constant force of
the pulses (augmented by the work ∫Fψᵢẋᵢ and the dissipation ∫γᵢẋᵢ² for the energy
tallies), quadrature of the impulse response, and bits by construction.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from pdo_fmu.core.beam import BeamModel
from pdo_fmu.core.controller import PulseControllerModel
from pdo_fmu.core.modes import cantilever_roots, mode_shapes
from pdo_fmu.core.oscillator import forced_response_coefficients, propagate_forced

TS = 0.33953365357471865  # the default Ts (f1 = 0.19 at gamma = 0.005)


def ode_reference(n_modes, gammas, xi_a, x0, xdot0, segments):
    """(x, ẋ, work, dissipation) after each (duration, force) segment, by solve_ivp.

    ``force`` is the constant F of the segment (modal force ψᵢ(ξa)·F); the state is
    integrated with DOP853 at rtol 1e-12 together with W = Σ∫ψᵢFẋᵢ and D = Σ∫γᵢẋᵢ².
    """
    w4 = cantilever_roots(n_modes) ** 4
    g = np.asarray(gammas, dtype=float)
    psi = mode_shapes(xi_a, n_modes)
    m = n_modes
    state = np.concatenate([x0, xdot0, [0.0, 0.0]])
    out = []
    for duration, force in segments:
        def rhs(_t, s, force=force):
            x, v = s[:m], s[m:2 * m]
            f = psi * force
            return np.concatenate([v, f - g * v - w4 * x, [f @ v, g @ (v * v)]])
        sol = solve_ivp(rhs, (0.0, duration), state, method="DOP853", rtol=1e-12,
                        atol=1e-18)
        state = sol.y[:, -1]
        out.append(state.copy())
    return np.array(out)


def pulse_segments(impulses, d, h):
    """The force segments of a pulse train: J/d for d after each instant, 0 up to h."""
    segs = []
    for j in impulses:
        if j != 0.0 and d > 0.0:
            segs += [(d, j / d), (h - d, 0.0)]
        else:
            segs += [(h, 0.0)]
    return segs


IMPULSES = [1e-3, -1e-3, 0.0, 1e-3, 1e-3, -1e-3, 0.0, -1e-3] * 3


@pytest.mark.parametrize("delta", [0.05, 0.3, 0.9])
@pytest.mark.parametrize("gammas", [(0.005, 0.005, 0.005), (0.005, 0.05, 0.3)])
def test_finite_pulse_beam_matches_the_modal_ode(delta, gammas):
    d = delta * TS
    x0, xdot0 = [1e-3, -2e-4, 5e-5], [0.0, 3e-4, 0.0]
    beam = BeamModel(3, list(gammas), 1.0, 0.8, x0, xdot0, pulse_duration=d)
    ref = ode_reference(3, gammas, 0.8, x0, xdot0, pulse_segments(IMPULSES, d, TS))
    ends = np.cumsum([2 if j != 0.0 else 1 for j in IMPULSES]) - 1  # row at each τₙ₊₁
    got = []
    for j in IMPULSES:
        beam.step(j, TS)
        got.append([*beam.x, *beam.xdot, beam.energy_injected, beam.energy_dissipated])
    got = np.array(got)
    want = ref[ends]
    scale = np.max(np.abs(want[:, :6]))
    assert np.max(np.abs(got[:, :6] - want[:, :6])) <= 1e-10 * scale
    # the tallies: work of the force and the damping's dissipation, each independent
    assert np.max(np.abs(got[:, 6] - want[:, 6])) <= 1e-10 * np.max(np.abs(want[:, 6]))
    assert np.max(np.abs(got[:, 7] - want[:, 7])) <= 1e-9 * np.max(np.abs(want[:, 7]))
    assert beam.pulse_left == 0.0 and beam.pulse_force == 0.0  # every pulse ended in its step


def test_energy_balance_holds_through_every_pulse():
    """E(τ) − E(0) = injected − dissipated at every communication point, inside pulses too."""
    beam = BeamModel(2, [0.01, 0.2], 0.9, 1.0, [1e-3, 0.0], [0.0, 0.0], pulse_duration=0.7 * TS)
    e0 = beam.energy
    for n, j in enumerate(IMPULSES):
        for k in range(4):
            beam.step(j if k == 0 else 0.0, TS / 4)
            balance = beam.energy - e0 - (beam.energy_injected - beam.energy_dissipated)
            assert abs(balance) <= 1e-13 * e0, (n, k, balance)
    assert beam.energy_dissipated > 0.0 and beam.energy_injected != 0.0


@pytest.mark.parametrize("delta", [0.1, 0.25, 0.5, 0.6, 0.9])
def test_pulses_spanning_substeps_equal_one_step_at_the_instants(delta):
    d = delta * TS
    one = BeamModel(2, 0.005, 1.0, 1.0, [1e-3, 0.0], [0.0, 0.0], pulse_duration=d)
    four = BeamModel(2, 0.005, 1.0, 1.0, [1e-3, 0.0], [0.0, 0.0], pulse_duration=d)
    for j in IMPULSES:
        one.step(j, TS)
        for k in range(4):
            four.step(j if k == 0 else 0.0, TS / 4)
        scale = max(map(abs, one.x + one.xdot))
        assert max(abs(a - b) for a, b in zip(one.x + one.xdot, four.x + four.xdot,
                                              strict=True)) <= 1e-13 * scale
        assert four.energy_injected == pytest.approx(one.energy_injected, rel=1e-12)
        assert four.energy_dissipated == pytest.approx(one.energy_dissipated, rel=1e-12)
        assert four.pulse_left == 0.0


def test_pulse_state_inside_a_pulse_and_overlap_refused():
    d = 0.6 * TS
    beam = BeamModel(2, 0.005, 1.0, 1.0, [1e-3, 0.0], [0.0, 0.0], pulse_duration=d)
    beam.step(2e-3, TS / 4)
    assert beam.pulse_force == 2e-3 / d
    assert beam.pulse_left == pytest.approx(d - TS / 4, rel=1e-15)
    before = beam.get_state()
    with pytest.raises(ValueError, match=r"impulse = 0\.001 is refused: the previous pulse "
                       r"\(pulse_duration = 0\.2037.*\) still acts for 0\.1188"):
        beam.step(1e-3, TS / 4)
    assert beam.get_state() == before  # unchanged
    beam.step(0.0, TS / 4)
    beam.step(0.0, TS / 4)  # the pulse ends inside this step
    assert beam.pulse_left == 0.0 and beam.pulse_force == 0.0
    beam.step(1e-3, TS / 4)  # a new pulse is accepted once the last one ended
    assert beam.pulse_force == 1e-3 / d


def test_state_round_trip_and_refusals_of_the_pulse_fields():
    d = 0.5 * TS
    beam = BeamModel(2, [0.005, 0.01], 1.0, 1.0, [1e-3, 0.0], [0.0, 0.0], pulse_duration=d)
    beam.step(1e-3, TS / 4)
    state = beam.get_state()
    other = BeamModel(2, [0.005, 0.01], 1.0, 1.0, [0.0, 0.0], [0.0, 0.0], pulse_duration=d)
    other.set_state(state)
    for b in (beam, other):
        b.step(0.0, TS / 4)
        b.step(0.0, TS / 2)
    assert other.get_state() == beam.get_state()
    bad = [({"pulse_left": -1e-3}, "pulse_left = -0.001 is invalid"),
           ({"pulse_left": 2 * d}, "pulse_left = 0.339"),
           ({"pulse_force": math.nan}, "pulse_force = nan is invalid"),
           ({"pulse_force": 0.0}, "allowed both 0 \\(no pulse\\) or neither"),
           ({"pulse_force": 1e300}, "pulse_force = 1e\\+300 is invalid")]
    for change, text in bad:
        with pytest.raises(ValueError, match=text):
            other.set_state({**state, **change})
    kick = BeamModel(2, 0.005, 1.0, 1.0, [0.0, 0.0], [0.0, 0.0])  # d = 0: no pulse allowed
    with pytest.raises(ValueError, match="pulse_left = 0.1 is invalid"):
        kick.set_state({**kick.get_state(), "pulse_left": 0.1, "pulse_force": 1.0})


def test_delta_zero_is_todays_kick_bit_for_bit():
    """d = 0: the same operations as the delta kick (kick, then free motion)."""
    a = BeamModel(2, 0.005, 1.0, 1.0, [1e-3, 0.0], [0.0, 0.0])
    b = BeamModel(2, [0.005, 0.005], 1.0, 1.0, [1e-3, 0.0], [0.0, 0.0], pulse_duration=0.0)
    for j in IMPULSES:
        a.kick(j)  # today's sequence, written out
        a.advance(TS)
        b.step(j, TS)
    moved = b.get_state()
    assert moved.pop("steps") == len(IMPULSES)  # step() counts the steps (the noise counter)
    assert {k: v for k, v in a.get_state().items() if k != "steps"} == moved


def test_a_short_pulse_tends_to_the_kick_at_rate_delta():
    errors = []
    for delta in (1e-2, 1e-3, 1e-4):
        kick = BeamModel(2, 0.005, 1.0, 1.0, [1e-3, 0.0], [0.0, 0.0])
        pulse = BeamModel(2, 0.005, 1.0, 1.0, [1e-3, 0.0], [0.0, 0.0],
                          pulse_duration=delta * TS)
        for j in IMPULSES[:8]:
            kick.step(j, TS)
            pulse.step(j, TS)
        errors.append(max(abs(a - b) for a, b in zip(kick.x, pulse.x, strict=True)))
    ratios = [errors[k] / errors[k + 1] for k in range(2)]
    assert all(8.0 < r < 12.0 for r in ratios), (errors, ratios)  # O(δ)


@pytest.mark.parametrize("h", [1e-9, 1e-4, 0.05, TS, 3.0])
def test_forced_response_against_quadrature_of_the_impulse_response(h):
    """g₂ = s(h) and g₁ = ∫₀ʰ s(σ) dσ with s the impulse response e^{−aσ} sin(ω_dσ)/ω_d."""
    w0 = cantilever_roots(3) ** 2
    gam = np.array([0.005, 0.3, 2.0])
    g1, g2 = forced_response_coefficients(h, w0, gam)
    for i in range(3):
        a = 0.5 * gam[i]
        wd = math.sqrt(w0[i] ** 2 - a * a)
        s = lambda t, a=a, wd=wd: math.exp(-a * t) * math.sin(wd * t) / wd  # noqa: E731
        want1 = quad(s, 0.0, h, epsabs=0.0, epsrel=1e-12, limit=2000)[0]
        assert g1[i] == pytest.approx(want1, rel=1e-11)
        assert g2[i] == pytest.approx(s(h), rel=1e-13)
    # and the state form: x under a constant force from rest, eq. (6)
    x, v = propagate_forced(0.0, 0.0, h, w0, gam, 1.0)
    assert np.array_equal(x, g1) and np.array_equal(v, g2)


def test_per_mode_gamma_kicked_beam_matches_the_modal_ode():
    gammas = (0.002, 0.04)
    beam = BeamModel(2, gammas, 0.7, 0.45, [1e-3, 1e-4], [0.0, 0.0])
    segs = [(TS, 0.0)] * len(IMPULSES)
    # the kicks as velocity jumps in the reference: integrate segment by segment
    psi = mode_shapes(0.45, 2)
    x, v = np.array([1e-3, 1e-4]), np.zeros(2)
    for j in IMPULSES:
        v = v + psi * j
        ref = ode_reference(2, gammas, 0.45, x, v, segs[:1])[-1]
        x, v = ref[:2], ref[2:4]
        beam.step(j, TS)
        assert np.max(np.abs(np.array(beam.x) - x)) <= 1e-10 * np.max(np.abs(x))
    assert beam.v(1) == pytest.approx(-(0.02 * beam.x[1] + beam.xdot[1])
                                      / math.sqrt((cantilever_roots(2)[1] ** 4) - 0.02 ** 2),
                                      rel=1e-14)


def test_per_mode_gamma_refused_by_name():
    with pytest.raises(ValueError, match=r"gamma\[2\] = 8.0 is invalid: allowed 0 <= "
                       r"gamma\[2\] < 7\.03"):
        BeamModel(2, [0.005, 8.0], 1.0, 1.0, [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match=r"gamma = \[0.005\] is invalid: allowed one value or "
                       "2 values"):
        BeamModel(2, [0.005], 1.0, 1.0, [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ValueError, match="pulse_duration = -1.0 is invalid"):
        BeamModel(2, 0.005, 1.0, 1.0, [0.0, 0.0], [0.0, 0.0], pulse_duration=-1.0)


def test_offset_controller_bits_by_construction():
    """b = sgn(y − y₀), sgn(0) = +1: the bits of a hand-made input sequence."""
    c = PulseControllerModel(1.0, 0, 1, 0.5, 0, offset=0.25)
    ys = [0.3, 0.25, 0.2, -0.1, 0.26, 0.0]
    want = [1, 1, -1, -1, 1, -1]  # y >= 0.25 → +1
    pulses = []
    for y, b in zip(ys, want, strict=True):
        c.y = y
        assert c.b == b
        pulses.append(c.impulse)
        c.step(1.0)
    # J_n = −σF₀b_(n−1) (L = 0), J_0 = 0
    assert pulses == [0.0] + [-0.5 * b for b in want[:-1]]
    plain = PulseControllerModel(1.0, 0, 1, 0.5, 0)  # y0 = 0: sgn(y) itself, −0.0 → +1
    plain.y = -0.0
    assert plain.b == 1
    with pytest.raises(ValueError, match="offset = 2e\\+150 is invalid"):
        PulseControllerModel(1.0, 0, 1, 0.5, 0, offset=2e150)
