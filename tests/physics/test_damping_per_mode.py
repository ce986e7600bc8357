"""One damping γᵢ per mode (docs/model.md §10.2): validation, the constants, the map against
the ODE."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pdo_fmu.core.modes import cantilever_roots
from pdo_fmu.physics.params import PDOParams
from pdo_fmu.physics.pdo_map import iterate_map, iterate_map_batch
from tests.reference.finite_pulse_loop import ivp_loop, map_true_state, shifted_loop


def test_per_mode_constants_from_their_definitions():
    g = (0.005, 0.09, 0.4)
    p = PDOParams(n_modes=3, gamma=g, f1=0.19)
    w0 = cantilever_roots(3) ** 2
    wd1 = math.sqrt(w0[0] ** 2 - 0.0025**2)  # a = γ₁/2 sets Ts
    assert p.Ts == pytest.approx(2 * math.pi * 0.19 / wd1, rel=1e-15)
    for i, gi in enumerate(g):
        assert p.rho[i] == pytest.approx(gi / (2 * w0[i]), rel=1e-15)
        assert p.alpha[i] == pytest.approx(math.exp(-gi * p.Ts / 2), rel=1e-15)
        wd = w0[i] * math.sqrt(1 - (gi / (2 * w0[i])) ** 2)
        assert p.omega_d[i] == pytest.approx(wd, rel=1e-15)
        assert p.f[i] == pytest.approx(wd * p.Ts / (2 * math.pi), rel=1e-15)
        assert p.zeta[i] == pytest.approx(p.F0 * p.psi_a[i] / wd, rel=1e-15)
    # the paper's α₂ = α₁ holds only for equal γᵢ: α₂/α₁ = exp(−(γ₂ − γ₁)Ts/2)
    assert p.alpha[1] / p.alpha[0] == pytest.approx(math.exp(-(0.09 - 0.005) * p.Ts / 2))
    assert p.alpha[1] < p.alpha[0]


def test_equal_per_mode_gammas_equal_the_scalar_bit_for_bit():
    a = iterate_map(PDOParams(gamma=0.005), 3000)
    b = iterate_map(PDOParams(gamma=(0.005, 0.005)), 3000)
    assert np.array_equal(a.bits, b.bits) and np.array_equal(a.x, b.x)
    assert np.array_equal(a.v, b.v)
    assert isinstance(PDOParams(gamma=0.005).gamma, float)
    assert PDOParams(gamma=[0.005, 0.01]).gamma == (0.005, 0.01)


@pytest.mark.parametrize("kw", [dict(gamma=(0.005, 0.2)),
                                dict(gamma=(0.3, 0.0, 2.0), n_modes=3, pulse_width=0.4,
                                     L=2, b_pre=-1)])
def test_per_mode_damping_map_equals_the_modal_ode(kw):
    p = PDOParams(**kw)
    traj = iterate_map(p, 300)
    x, xd = map_true_state(traj)
    rx, rxd, rbits = shifted_loop(p, 300)
    assert np.array_equal(traj.bits, rbits)
    assert np.abs(x - rx).max() < 1e-11 * np.abs(rx).max()
    assert np.abs(xd - rxd).max() < 1e-11 * np.abs(rxd).max()
    # and the damping matters: the scalar γ₁ run differs
    g1 = p.gamma[0]  # type: ignore[index]
    other = iterate_map(p.replace(gamma=g1), 300)
    assert np.abs(other.x - rx).max() > 1e-6 * np.abs(rx).max()


@pytest.mark.slow
def test_per_mode_damping_map_equals_solve_ivp():
    p = PDOParams(gamma=(0.005, 0.3))
    traj = iterate_map(p, 120)
    x, xd = map_true_state(traj)
    rx, rxd, rbits = ivp_loop(p, 120)
    assert np.array_equal(traj.bits, rbits)
    assert np.abs(x - rx).max() < 1e-9 * np.abs(rx).max()
    assert np.abs(xd - rxd).max() < 1e-9 * np.abs(rxd).max()


def test_batch_may_mix_scalar_and_per_mode_gammas():
    ps = [PDOParams(gamma=0.005), PDOParams(gamma=(0.005, 0.05)),
          PDOParams(gamma=(0.1, 0.01), pulse_width=0.2)]
    res = iterate_map_batch(ps, 400)
    for k, p in enumerate(ps):
        tr = iterate_map(p, 400)
        assert np.array_equal(res.x[k], tr.x[-1]) and np.array_equal(res.v[k], tr.v[-1])


@pytest.mark.parametrize("gamma, match", [
    ((0.005,), r"gamma = \[0\.005\] is invalid: allowed one number or a sequence of exactly "
               r"n_modes = 2 \(one per mode\), not 1"),
    ((0.005, 0.01, 0.02), r"n_modes = 2 .* not 3"),
    ((0.005, 8.0), r"gamma\[2\] = 8\.0 is invalid: allowed 0 <= gamma\[2\] < 7\.03"),
    ((-1.0, 0.0), r"gamma\[1\] = -1\.0 is invalid"),
    (((0.1, 0.2), (0.3, 0.4)), r"gamma = .* is invalid: allowed one finite real number or a "
                               r"sequence of 2"),
])
def test_gamma_sequences_are_validated_naming_element_and_range(gamma, match):
    with pytest.raises(ValueError, match=match):
        PDOParams(gamma=gamma)


def test_replace_with_new_n_modes_needs_a_new_gamma_sequence():
    p = PDOParams(gamma=(0.005, 0.01))
    with pytest.raises(ValueError, match=r"n_modes = 3"):
        p.replace(n_modes=3)
    assert p.replace(n_modes=3, gamma=(0.005, 0.01, 0.02)).alpha.shape == (3,)


@pytest.mark.parametrize("f1, x0, mode, gamma", [(0.19, [1e-3, 0.0], 0, (0.01, 0.05)),
                                                 (0.024, [0.0, 0.0], 1, (0.02, 0.005))])
def test_energy_rule_radius_uses_the_dominant_modes_own_alpha(f1, x0, mode, gamma):
    from pdo_fmu.physics.energy import predicted_radius

    p = PDOParams(f1=f1, x0=x0, gamma=gamma)
    amp = iterate_map_batch([p], 150_000, window=20_000).amplitude[0]
    assert int(np.argmax(amp)) == mode
    assert amp[mode] == pytest.approx(predicted_radius(p)[mode], rel=0.2)
    # with the other mode's damping the prediction is off by far more
    swapped = p.replace(gamma=gamma[::-1])
    assert abs(predicted_radius(swapped)[mode] / amp[mode] - 1) > 0.5


def test_sweep_carries_per_mode_gamma_pulse_width_and_offset():
    from pdo_fmu.physics.energy import growth_indicator
    from pdo_fmu.studies.sweep import sweep

    base = PDOParams(gamma=(0.05, 0.005), pulse_width=0.4, offset=1e-5)
    res = sweep([0.1, 0.3], base, [(1e-2, 0.0)], 2000)
    q = base.replace(f1=0.3)
    assert np.array_equal(res.growth[1], growth_indicator(q))
    # the slowest-decaying mode (γ₂ = 0.005) sets the decay times covered
    assert res.decay_times[1] == pytest.approx(2000 * (1 - math.exp(-0.005 * q.Ts / 2)),
                                               rel=1e-12)
    single = iterate_map_batch([q.replace(x0=[1e-2, 0.0], xdot0=[0.0, 0.0])], 2000)
    assert np.array_equal(res.amplitude[0, 1], single.amplitude[0])
