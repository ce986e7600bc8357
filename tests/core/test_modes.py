"""Cantilever modes (pdo_fmu.core.modes), eq. (5) of the paper."""

import numpy as np
import pytest

from pdo_fmu.core.modes import MAX_MODES, cantilever_roots, frequency_ratio, mode_shapes

# Published roots of cos Ω cosh Ω = −1 (the classical table of the
# clamped-free beam, e.g. Blevins, "Formulas for natural frequency and mode shape").
PUBLISHED = [1.87510407, 4.69409113, 7.85475744, 10.99554073, 14.13716839]


def gauss(n: int = 600):
    """Gauss–Legendre nodes and weights on [0, 1] (exact for polynomials of degree < 2n)."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (x + 1.0), 0.5 * w


def test_first_roots_match_published_values():
    assert np.allclose(cantilever_roots(5), PUBLISHED, rtol=0, atol=5e-9)


def test_roots_solve_the_characteristic_equation_up_to_mode_60():
    omega = cantilever_roots(60)
    # cos Ω cosh Ω = −1 in the overflow-free form cos Ω + 1/cosh Ω = 0
    residual = np.cos(omega) + 1.0 / np.cosh(np.minimum(omega, 700.0))
    # |d/dΩ (cos Ω + sech Ω)| ≈ 1 at the roots: the residual is one float spacing of Ω
    assert np.all(np.abs(residual) <= 2 * np.spacing(omega))
    assert np.all(np.diff(omega) > 2.8)  # one root per bracket, increasing
    # asymptotically Ω_i → (2i − 1)π/2 (exponentially fast)
    i = np.arange(1, 61)
    assert np.allclose(omega[5:], (2 * i[5:] - 1) * np.pi / 2, atol=1e-6)


def test_roots_do_not_overflow_for_the_largest_mode_count():
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        omega = cantilever_roots(MAX_MODES)
        shapes = mode_shapes(np.linspace(0, 1, 11), MAX_MODES)
    assert np.all(np.isfinite(omega)) and np.all(np.isfinite(shapes))


def test_frequency_ratio_of_eq_15():
    nu = frequency_ratio(2)
    assert nu[0] == 1.0
    assert nu[1] == pytest.approx(PUBLISHED[1] / PUBLISHED[0], rel=1e-8)


def test_orthonormality_of_30_modes_by_quadrature():
    x, w = gauss()
    psi = mode_shapes(x, 30)
    gram = (psi * w) @ psi.T
    assert np.max(np.abs(gram - np.eye(30))) < 1e-12


def test_strain_energy_orthogonality():
    # ∫ ψ_i'' ψ_j'' dξ = Ω_i⁴ δ_ij follows from eq. (1)–(2) by two integrations by parts.
    x, w = gauss()
    d2 = mode_shapes(x, 12, derivative=2)
    omega = cantilever_roots(12)
    gram = (d2 * w) @ d2.T
    assert np.allclose(gram, np.diag(omega**4), rtol=0, atol=1e-9 * omega.max() ** 4)


@pytest.mark.parametrize("n_modes", [1, 8, 30])
def test_boundary_conditions_of_eq_2(n_modes):
    omega = cantilever_roots(n_modes)
    scale = [omega**k for k in range(4)]  # each derivative is of size Ω^k
    at0 = [mode_shapes(0.0, n_modes, k) / scale[k] for k in range(4)]
    at1 = [mode_shapes(1.0, n_modes, k) / scale[k] for k in range(4)]
    assert np.max(np.abs(at0[0])) < 1e-14  # u(0) = 0
    assert np.max(np.abs(at0[1])) < 1e-14  # u'(0) = 0
    assert np.max(np.abs(at1[2])) < 1e-12  # u''(1) = 0
    assert np.max(np.abs(at1[3])) < 1e-12  # u'''(1) = 0


def test_tip_value_alternates_with_magnitude_two():
    i = np.arange(1, 31)
    assert np.allclose(mode_shapes(1.0, 30), 2.0 * (-1.0) ** (i + 1), rtol=0, atol=1e-12)


def test_stable_form_equals_textbook_form_where_that_is_accurate():
    # eq. (5) as printed is accurate for the lowest modes (little cancellation)
    xi = np.linspace(0, 1, 101)
    omega = cantilever_roots(4)[:, None]
    nu = (np.cos(omega) + np.cosh(omega)) / (np.sin(omega) + np.sinh(omega))
    t = omega * xi
    textbook = np.cosh(t) - np.cos(t) + nu * (np.sin(t) - np.sinh(t))
    assert np.allclose(mode_shapes(xi, 4), textbook, rtol=0, atol=1e-10)


@pytest.mark.parametrize("k", [1, 2, 3])
def test_derivatives_match_finite_differences(k):
    xi = np.linspace(0.05, 0.95, 37)
    h = 1e-6
    fd = (mode_shapes(xi + h, 6, k - 1) - mode_shapes(xi - h, 6, k - 1)) / (2 * h)
    exact = mode_shapes(xi, 6, k)
    scale = cantilever_roots(6)[:, None] ** k
    assert np.allclose(fd / scale, exact / scale, rtol=0, atol=1e-7)


def test_shape_follows_xi_array():
    xi = np.linspace(0, 1, 12).reshape(3, 4)
    assert mode_shapes(xi, 5).shape == (5, 3, 4)
    assert mode_shapes(0.5, 3).shape == (3,)


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan")])
def test_xi_outside_the_beam_is_refused(bad):
    with pytest.raises(ValueError, match=r"xi = .* allowed 0 <= xi <= 1"):
        mode_shapes([0.2, bad], 2)


@pytest.mark.parametrize("bad", [0, -3, MAX_MODES + 1, 2.0, True])
def test_bad_mode_count_is_refused(bad):
    with pytest.raises(ValueError, match=r"n_modes = .* allowed 1 <= n_modes <= 100"):
        cantilever_roots(bad)
