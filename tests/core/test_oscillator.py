"""Exact damped oscillator between pulses (pdo_fmu.core.oscillator), eq. (6)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from pdo_fmu.core.oscillator import (
    free_response_coefficients,
    from_map_coordinates,
    kick,
    modal_energy,
    propagate,
    to_map_coordinates,
)


def ivp(x0, xd0, h, omega0, gamma):
    """Reference: eq. (6) with F = 0 integrated numerically (DOP853, tight tolerances)."""
    sol = solve_ivp(
        lambda t, s: [s[1], -gamma * s[1] - omega0**2 * s[0]],
        (0.0, h), [x0, xd0], method="DOP853", rtol=1e-13, atol=1e-15,
    )
    return sol.y[0, -1], sol.y[1, -1]


# (ω₀, γ): under-damped (the PDO's regime), critical (γ = 2ω₀), over-damped
REGIMES = {
    "under": (3.516, 0.005),
    "under_strong": (3.516, 5.0),
    "critical": (2.0, 4.0),
    "over": (1.5, 7.0),
}


@pytest.mark.parametrize("regime", REGIMES)
@pytest.mark.parametrize("h", [1e-3, 0.34, 2.7])
def test_free_motion_matches_numerical_integration(regime, h):
    omega0, gamma = REGIMES[regime]
    x, xd = propagate(0.3, -1.1, h, omega0, gamma)
    rx, rxd = ivp(0.3, -1.1, h, omega0, gamma)
    assert x == pytest.approx(rx, rel=1e-10, abs=1e-13)
    assert xd == pytest.approx(rxd, rel=1e-10, abs=1e-13)


def test_damping_regimes_join_continuously_at_critical():
    # ρ = 1 − ε, 1, 1 + ε must give nearly the same motion (no branch is off)
    omega0, h = 2.0, 0.8
    crit = np.array(propagate(1.0, 0.5, h, omega0, 2 * omega0))
    for eps in (1e-7, -1e-7):
        near = np.array(propagate(1.0, 0.5, h, omega0, 2 * omega0 * (1 + eps)))
        assert np.allclose(near, crit, rtol=1e-6)


@settings(max_examples=60, deadline=None)
@given(
    h1=st.floats(0.0, 5.0),
    h2=st.floats(0.0, 5.0),
    omega0=st.floats(0.1, 100.0),
    rho=st.floats(0.0, 3.0),
)
def test_propagation_is_a_semigroup(h1, h2, omega0, rho):
    # exact propagation: going h1 then h2 equals going h1 + h2 in one step
    gamma = 2 * rho * omega0
    a = propagate(*propagate(0.7, -0.2, h1, omega0, gamma), h2, omega0, gamma)
    b = propagate(0.7, -0.2, h1 + h2, omega0, gamma)
    scale = max(1.0, omega0)
    assert np.allclose(a, b, rtol=1e-9, atol=1e-12 * scale)


def test_huge_overdamped_step_does_not_overflow():
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # underflow is fine
        coeffs = free_response_coefficients(1e4, 1.0, 1e3)
    assert all(np.isfinite(c) for c in coeffs)


def test_undamped_motion_conserves_energy_over_many_steps():
    omega0 = 22.03  # ≈ Ω₂²
    x, xd = 0.4, 3.0
    e0 = modal_energy(x, xd, omega0)
    for _ in range(10_000):
        x, xd = propagate(x, xd, 0.339, omega0, 0.0)
    assert modal_energy(x, xd, omega0) == pytest.approx(e0, rel=1e-11)


def test_energy_loss_equals_viscous_dissipation():
    # dE/dτ = −γ ẋ² (eq. (6)): E(0) − E(h) = γ ∫₀ʰ ẋ² dτ, integral by adaptive quadrature
    omega0, gamma, h = 3.516, 0.3, 4.0
    e0 = modal_energy(0.2, 1.0, omega0)
    x, xd = propagate(0.2, 1.0, h, omega0, gamma)
    dissipated, _ = quad(lambda t: propagate(0.2, 1.0, t, omega0, gamma)[1] ** 2, 0, h,
                         epsabs=1e-14, epsrel=1e-13, limit=200)
    assert e0 - modal_energy(x, xd, omega0) == pytest.approx(gamma * dissipated, rel=1e-10)


def test_map_coordinates_round_trip_and_definition():
    omega0, gamma = np.array([3.516, 22.03]), 0.005
    x, xd = np.array([0.1, -0.02]), np.array([0.3, 1.2])
    xm, v = to_map_coordinates(x, xd, omega0, gamma)
    rho = gamma / (2 * omega0)
    # eq. (13) as printed: v = −(ρx + ẋ/Ω²)/√(1 − ρ²)
    assert np.allclose(v, -(rho * x + xd / omega0) / np.sqrt(1 - rho**2), rtol=1e-14)
    x2, xd2 = from_map_coordinates(xm, v, omega0, gamma)
    assert np.allclose(x2, x, rtol=1e-15) and np.allclose(xd2, xd, rtol=1e-14)


def test_free_motion_is_a_contracting_rotation_in_map_coordinates():
    # eq. (13) without pulse: (x, v) rotates by ω_d h and contracts by e^{−γh/2}
    omega0, gamma, h = 3.516, 0.05, 0.7
    x, v = 0.3, -0.4
    _, xd = from_map_coordinates(x, v, omega0, gamma)
    x1, xd1 = propagate(x, xd, h, omega0, gamma)
    _, v1 = to_map_coordinates(x1, xd1, omega0, gamma)
    wd, alpha = np.sqrt(omega0**2 - gamma**2 / 4), np.exp(-gamma * h / 2)
    c, s = np.cos(wd * h), np.sin(wd * h)
    assert x1 == pytest.approx(alpha * (c * x - s * v), rel=1e-13)
    assert v1 == pytest.approx(alpha * (s * x + c * v), rel=1e-13)


def test_map_coordinates_refuse_non_oscillating_modes():
    with pytest.raises(ValueError, match=r"rho = 1\.0 .* is invalid .* allowed rho < 1"):
        to_map_coordinates(0.1, 0.0, 2.0, 4.0)


def test_kick_adds_the_projected_impulse():
    assert np.allclose(kick([1.0, 2.0], [2.0, -2.0], 0.25), [1.5, 1.5])


@pytest.mark.parametrize(("gamma", "h"), [(0.005, 0.34), (0.3, 4.0), (2.0, 0.05), (0.0, 1.0)])
def test_closed_form_dissipation_matches_quadrature(gamma, h):
    from pdo_fmu.core.oscillator import dissipated_energy

    omega0 = 3.516
    ref, _ = quad(lambda t: propagate(0.2, -0.7, t, omega0, gamma)[1] ** 2, 0, h,
                  epsabs=1e-15, epsrel=1e-13, limit=200)
    assert dissipated_energy(0.2, -0.7, h, omega0, gamma) == pytest.approx(
        gamma * ref, rel=1e-11, abs=1e-300)
