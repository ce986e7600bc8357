"""The closed-form map of eq. (13) (physics.pdo_map) against independent time-domain methods."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pdo_fmu import PDOParams, iterate_map, iterate_map_batch
from pdo_fmu.core.oscillator import to_map_coordinates
from pdo_fmu.physics.pdo_map import sgn
from tests.reference.impulse_loop import duhamel_pdo, ivp_pdo

# Cases: M = 2 and 3, L = 0 and ≥ 1, σ = ±1, off-tip ξs/ξa, b_pre ≠ 0.
# σ = −1 cases use L ≥ 1 and an f₁ where that sign oscillates (energy rule, test_energy),
# so that the bitstream is not trivially latched.
CASES = {
    "M2_L0_tip": dict(n_modes=2, f1=0.19, L=0, sigma=1),
    "M2_L0_fig5": dict(n_modes=2, f1=0.024, L=0, sigma=1, x0=[0.0, 0.0]),
    "M2_L1_minus_offtip": dict(n_modes=2, f1=0.36, L=1, sigma=-1, xi_s=0.8, xi_a=0.6, b_pre=1),
    "M3_L0_offtip": dict(n_modes=3, f1=0.11, L=0, sigma=1, xi_s=0.7, xi_a=0.45,
                         x0=[1e-3, -2e-4, 1e-4], xdot0=[0.0, 1e-3, 0.0]),
    "M3_L2_minus_offtip": dict(n_modes=3, f1=0.27, L=2, sigma=-1, xi_s=0.9, xi_a=0.75,
                               b_pre=-1),
    "M3_L3_plus": dict(n_modes=3, f1=0.05, L=3, sigma=1, xi_s=0.55, xi_a=1.0, gamma=0.02),
}


def rel_dev(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


@pytest.mark.parametrize("case", CASES)
def test_map_matches_duhamel_superposition_over_10k_steps(case):
    p = PDOParams(**CASES[case])
    n = 10_000
    traj = iterate_map(p, n)
    x_ref, xd_ref, bits_ref, impulse_ref = duhamel_pdo(p, n)
    _, v_ref = to_map_coordinates(x_ref, xd_ref, p.omega0, p.gamma)  # post-pulse, eq. (13)
    assert np.count_nonzero(traj.bits != bits_ref) == 0
    assert len(set(traj.bits.tolist())) == 2  # both signs occur: a real bitstream
    assert rel_dev(traj.x, x_ref) <= 1e-9
    assert rel_dev(traj.v, v_ref) <= 1e-9
    assert np.array_equal(traj.impulse, impulse_ref)


@pytest.mark.slow
@pytest.mark.parametrize(("case", "n"), [("M2_L0_tip", 1500), ("M3_L2_minus_offtip", 300)])
def test_map_matches_numerical_ode_integration(case, n):
    p = PDOParams(**CASES[case])
    traj = iterate_map(p, n)
    x_ref, xd_ref, bits_ref = ivp_pdo(p, n)
    _, v_ref = to_map_coordinates(x_ref, xd_ref, p.omega0, p.gamma)
    assert np.count_nonzero(traj.bits != bits_ref) == 0
    assert rel_dev(traj.x, x_ref) <= 1e-9
    assert rel_dev(traj.v, v_ref) <= 1e-9


def test_quantiser_treats_zero_as_positive():
    assert sgn(np.array([0.0, -0.0, 1e-300, -1e-300])).tolist() == [1, 1, 1, -1]
    # a beam at rest (y = 0) fires: b₀ = +1, so J₁ = −σF₀ (docs/design.md §1)
    traj = iterate_map(PDOParams(x0=[0.0, 0.0], sigma=1, F0=2e-3), 3)
    assert traj.bits[0] == 1
    assert traj.impulse.tolist()[:2] == [0.0, -2e-3]


@pytest.mark.parametrize("b_pre", [-1, 0, 1])
def test_pre_history_drives_the_first_L_pulses(b_pre):
    p = PDOParams(L=3, b_pre=b_pre, sigma=-1, F0=1e-3)
    traj = iterate_map(p, 6)
    # eq. (8): J_n = −σF₀ b_{n−L−1}; b_{−3..−1} = b_pre, J₀ = 0 (initial state is post-pulse)
    expected = [0.0] + [1e-3 * b_pre] * 3 + [1e-3 * b for b in traj.bits[:3]]
    assert traj.impulse.tolist() == expected


def test_velocity_conventions():
    p = PDOParams(**CASES["M3_L0_offtip"])
    traj = iterate_map(p, 50)
    # pre-pulse velocity at τ_{n+1} is the free rotation of the post-pulse state at τ_n
    c, s = np.cos(2 * np.pi * p.f), np.sin(2 * np.pi * p.f)
    v_free = p.alpha * (s * traj.x[:-1] + c * traj.v[:-1])
    assert np.allclose(traj.v_pre()[1:], v_free, rtol=1e-12, atol=1e-18)
    assert np.array_equal(traj.v_pre()[0], traj.v[0])


def test_batch_reproduces_single_trajectories_bit_for_bit():
    params = [
        PDOParams(n_modes=3, f1=0.19, L=1, sigma=1),
        PDOParams(n_modes=3, f1=0.33, L=1, sigma=-1, xi_s=0.6, xi_a=0.8, b_pre=1),
        PDOParams(n_modes=3, f1=0.07, L=1, sigma=1, gamma=0.05, x0=[0, 1e-3, 0], F0=0.02),
    ]
    n = 3000
    batch = iterate_map_batch(params, n, window=500, record_last=200)
    for k, p in enumerate(params):
        t = iterate_map(p, n)
        assert np.array_equal(batch.x[k], t.x[-1]) and np.array_equal(batch.v[k], t.v[-1])
        assert np.array_equal(batch.bits_tail[:, k], t.bits[-200:])
        assert np.array_equal(batch.x_tail[:, k], t.x[-200:])
        assert np.array_equal(batch.x_max[k], t.x[-500:].max(axis=0))
        assert np.array_equal(batch.amplitude[k], 0.5 * np.ptp(t.x[-500:], axis=0))


def test_batch_refuses_mixed_mode_counts():
    with pytest.raises(ValueError, match=r"params\[1\] has n_modes = 3"):
        iterate_map_batch([PDOParams(), PDOParams(n_modes=3)], 10)


def test_runs_are_deterministic():
    p = PDOParams(**CASES["M3_L2_minus_offtip"])
    a, b = iterate_map(p, 5000), iterate_map(p, 5000)
    assert np.array_equal(a.bits, b.bits) and np.array_equal(a.x, b.x)


@settings(max_examples=25, deadline=None)
@given(
    k=st.integers(-20, 20),
    f1=st.floats(0.01, 0.49),
    sigma=st.sampled_from([-1, 1]),
    L=st.integers(0, 3),
    xi_s=st.floats(0.05, 1.0),
    xi_a=st.floats(0.05, 1.0),
)
def test_scaling_F0_and_the_initial_state_scales_the_trajectory(k, f1, sigma, L, xi_s, xi_a):
    # eq. (13) is linear in (x, v, ζ) and the quantiser sees only signs: scaling F₀ and
    # the initial state by c scales the trajectory by c and keeps the bits. With c = 2^k
    # the scaling is exact in floating point, so equality is exact.
    c = 2.0**k
    base = PDOParams(f1=f1, sigma=sigma, L=L, xi_s=xi_s, xi_a=xi_a, x0=[1e-3, -3e-4],
                     xdot0=[2e-4, 0.0], F0=1e-3)
    scaled = base.replace(F0=c * base.F0, x0=[c * v for v in base.x0],
                          xdot0=[c * v for v in base.xdot0])
    a, b = iterate_map(base, 400), iterate_map(scaled, 400)
    assert np.array_equal(a.bits, b.bits)
    assert np.array_equal(c * a.x, b.x) and np.array_equal(c * a.v, b.v)


def test_non_power_of_two_scaling_is_linear_to_round_off():
    base = PDOParams(**CASES["M3_L0_offtip"])
    c = 3.7
    scaled = base.replace(F0=c * base.F0, x0=[c * v for v in base.x0],
                          xdot0=[c * v for v in base.xdot0])
    a, b = iterate_map(base, 10_000), iterate_map(scaled, 10_000)
    assert np.array_equal(a.bits, b.bits)
    assert rel_dev(b.x, c * a.x) < 1e-12


@pytest.mark.parametrize("bad", [-1, 1.5, True])
def test_bad_step_count_is_refused(bad):
    with pytest.raises(ValueError, match=r"n_steps = .* allowed 0 <= n_steps"):
        iterate_map(PDOParams(), bad)


def test_a_beam_exactly_at_rest_senses_plus_zero():
    # x0 = 0, b_pre = 0, L = 3: no pulse until τ₄, the state stays exactly zero (signed
    # zeros included) and every bit must be sgn(0) = +1; the first pulse is −σF₀ at τ₄.
    p = PDOParams(x0=[0.0, 0.0], L=3, b_pre=0, sigma=1, F0=1e-3)
    traj = iterate_map(p, 6)
    assert traj.bits[:4].tolist() == [1, 1, 1, 1]
    assert traj.impulse[:5].tolist() == [0.0, 0.0, 0.0, 0.0, -1e-3]
    x_ref, _, bits_ref, _ = duhamel_pdo(p, 6)
    assert np.array_equal(traj.bits, bits_ref)


def test_batch_split_over_worker_processes_gives_identical_results():
    params = [PDOParams(f1=f, sigma=s) for f in (0.05, 0.19, 0.3, 0.44) for s in (1, -1)]
    one = iterate_map_batch(params, 2000, record_last=50)
    two = iterate_map_batch(params, 2000, record_last=50, workers=2)
    for name in ("x", "v", "x_max", "x_min", "x_tail", "v_tail", "bits_tail"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
