"""The thermomechanical noise (docs/model.md §11.2): the exact increment and equipartition.

The increment's covariance Q = Σ∞ − ΦΣ∞Φᵀ of :func:`pdo_fmu.core.noise.thermal_covariance`
is compared with independent references: scipy's quad of 2γkT ∫₀ʰ (s, ṡ)ᵀ(s, ṡ) du over
the pieces between the zeros of s and ṡ (per element to 1e−12; the off-diagonal relative
to √(Q₁₁Q₂₂), the scale a covariance's off-diagonal has), and for long steps Σ∞ − ΦΣ∞Φᵀ
with Φ = expm(Ah) (scipy) where that form has no cancellation. Equipartition is checked
on the free beam (F₀ = 0).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.linalg import expm

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.core import noise
from pdo_fmu.core.modes import cantilever_roots

OMEGA0 = cantilever_roots(3) ** 2  # ω₀ᵢ = Ωᵢ² of modes 1–3
#: (ω₀, γ): the beam's first three modes at light and moderate damping, a heavily damped
#: mode (ρ = 0.98) and one with a tiny γ
CASES = [(OMEGA0[0], 0.005), (OMEGA0[0], 0.2), (OMEGA0[1], 0.05), (OMEGA0[2], 1.0),
         (OMEGA0[0], 0.98 * 2 * OMEGA0[0]), (OMEGA0[1], 1e-9)]
STEPS = [1e-9, 1e-6, 1e-4, 1e-2, 0.1, 0.2, 0.28, 0.3, 1.0, 2.0, 10.0, 30.0]
KT = 1.7e-3


def quad_reference(h: float, w0: float, g: float, kT: float) -> np.ndarray:
    """2γkT ∫₀ʰ (s², sṡ, ṡ²) du by adaptive quadrature between the zeros of s and ṡ."""
    a = 0.5 * g
    wd = math.sqrt((w0 - a) * (w0 + a))

    def s(u: float) -> float:  # the impulse response x(u) of ẍ + γẋ + ω₀²x = δ(u)
        return math.exp(-a * u) * math.sin(wd * u) / wd

    def sd(u: float) -> float:
        return math.exp(-a * u) * (math.cos(wd * u) - a / wd * math.sin(wd * u))

    # split at the zeros of s (kπ/ω_d) and of ṡ (tan ω_d u = ω_d/a): every integrand keeps
    # one sign on each piece
    zeros = np.concatenate([np.arange(0.0, h, math.pi / wd),
                            np.arange(math.atan2(wd, a), wd * h, math.pi) / wd])
    edges = np.append(np.unique(zeros[zeros < h]), h)

    def integral(f, scale: float | None = None) -> float:
        """∫₀ʰ f, each piece to 1e−14 of the whole (a first pass finds its scale): the
        pieces far down the decay need no relative accuracy of their own."""
        if scale is None:
            scale = abs(math.fsum(quad(f, lo, hi, epsrel=1e-8, limit=200)[0]
                                  for lo, hi in zip(edges[:-1], edges[1:], strict=True)))
        eps = 1e-14 * scale / len(edges)
        return math.fsum(quad(f, lo, hi, epsabs=eps, epsrel=1e-13, limit=200)[0]
                         for lo, hi in zip(edges[:-1], edges[1:], strict=True))

    i11 = integral(lambda u: s(u) ** 2)
    i22 = integral(lambda u: sd(u) ** 2)
    # sṡ changes sign: its tolerance on the scale √(I₁₁I₂₂) the comparison uses
    i12 = integral(lambda u: s(u) * sd(u), math.sqrt(i11 * i22))
    return 2.0 * g * kT * np.array([i11, i12, i22])


def assert_close(got, ref, tol: float = 1e-12) -> None:
    q11, q12, q22 = got
    r11, r12, r22 = ref
    assert abs(q11 - r11) <= tol * r11 and abs(q22 - r22) <= tol * r22, (got, ref)
    assert abs(q12 - r12) <= tol * math.sqrt(r11 * r22), (got, ref)


@pytest.mark.parametrize(("w0", "g"), CASES)
@pytest.mark.parametrize("h", STEPS)
def test_covariance_equals_the_integral_for_any_step(h, w0, g):
    if w0 * h / math.pi > 200:
        pytest.skip("hundreds of periods: the long-step reference below covers it")
    assert_close(noise.thermal_covariance(h, w0, g, KT), quad_reference(h, w0, g, KT))


@pytest.mark.parametrize(("w0", "g"), [c for c in CASES if c[1] > 1e-3])
@pytest.mark.parametrize("h", [30.0, 100.0, 1e3, 1e4, 1e6])
def test_long_steps_equal_sigma_minus_phi_sigma_phi(h, w0, g):
    """Σ∞ − ΦΣ∞Φᵀ (Φ = expm(Ah)) once e^{−γh} < 0.5: no cancellation left in that form."""
    if math.exp(-g * h) > 0.5:
        pytest.skip("short against the decay time: the quadrature above covers it")
    a_mat = np.array([[0.0, 1.0], [-w0 * w0, -g]])
    with np.errstate(all="ignore"):
        phi = expm(a_mat * h) if g * h < 700 else np.zeros((2, 2))
    sigma = np.diag([KT / w0**2, KT])
    q = sigma - phi @ sigma @ phi.T
    assert_close(noise.thermal_covariance(h, w0, g, KT), (q[0, 0], q[0, 1], q[1, 1]))


def test_the_step_is_the_stationary_covariance_after_long_steps_and_vanishes_at_zero():
    q = noise.thermal_covariance(1e6, OMEGA0[:2], 0.1, KT)
    np.testing.assert_allclose(q[0], KT / OMEGA0[:2] ** 2, rtol=1e-14)
    np.testing.assert_allclose(q[2], KT, rtol=1e-14)
    assert np.all(q[1] == 0.0)
    assert all(np.all(v == 0.0) for v in noise.thermal_covariance(0.0, OMEGA0, 0.1, KT))
    # no damping: no coupling to the bath, no noise (fluctuation–dissipation)
    assert all(np.all(v == 0.0) for v in noise.thermal_covariance(0.3, OMEGA0, 0.0, KT))


@pytest.mark.parametrize(("w0", "g"), CASES)
@pytest.mark.parametrize("h", [1e-6, 0.01, 0.34, 5.0])
def test_cholesky_factors_in_both_coordinates(h, w0, g):
    """L Lᵀ = Q in (x, ẋ); in the map's (x, v) the factor is T·L (v = −(γx/2 + ẋ)/ω_d), its
    product equal to the complex form of docs/model.md §11.2: E|Δz|² = 2kT(1 − e^{−γh})/ω_d² and
    E Δz² = (γkT/ω_d²)(1 − e^{2λh})/λ, λ = −γ/2 + iω_d (Δz = Δx + iΔv)."""
    q = np.array(noise.thermal_covariance(h, w0, g, KT))
    l11, l21, l22 = noise.thermal_factor(h, w0, g, KT)
    assert_close((l11 * l11, l11 * l21, l21 * l21 + l22 * l22), q, 1e-14)
    m11, m21, m22 = noise.thermal_factor_map(h, w0, g, KT)
    a = 0.5 * g
    wd = math.sqrt((w0 - a) * (w0 + a))
    power = m11 * m11 + m21 * m21 + m22 * m22  # E|Δz|²
    square = complex(m11 * m11 - m21 * m21 - m22 * m22, 2 * m11 * m21)  # E Δz²
    lam = complex(-a, wd)
    e = math.exp(-g * h)
    one_minus = complex(-math.expm1(-g * h) * math.cos(2 * wd * h)
                        + 2 * math.sin(wd * h) ** 2, -e * math.sin(2 * wd * h))  # 1 − e^{2λh}
    assert power == pytest.approx(-2 * KT * math.expm1(-g * h) / wd**2, rel=1e-13)
    want = g * KT / wd**2 * one_minus / lam
    assert abs(square - want) <= 1e-13 * power
    # the same increment for the same normals: Δv = −(aΔx + Δẋ)/ω_d
    n1, n2 = 0.7, -1.3
    dx, dxdot = l11 * n1, l21 * n1 + l22 * n2
    assert m11 * n1 == dx
    assert m21 * n1 + m22 * n2 == pytest.approx(-(a * dx + dxdot) / wd, rel=1e-14, abs=1e-300)


def test_the_map_adds_exactly_the_factor_times_the_streams_normals():
    """Free beam (F₀ = 0): z_n − αR z_{n−1} is m₁₁n₁ + i(m₂₁n₁ + m₂₂n₂), (n₁, n₂) the pair
    of counter n of mode i's stream (seed and mode as documented)."""
    p = PDOParams(n_modes=3, F0=0.0, kT=KT, gamma=0.05, seed=77, x0=[0.0] * 3)
    tr = iterate_map(p, 400)
    z = tr.x + 1j * tr.v
    inc = z[1:] - z[:-1] * p.rotation
    for i in range(3):
        key = np.uint64(noise.stream_key(77, noise.thermal_stream(i + 1)))
        n1, n2 = noise.normal_pairs(key, np.arange(1, 401))
        m11, m21, m22 = p.thermal_factor[:, i]
        want = m11 * n1 + 1j * (m21 * n1 + m22 * n2)
        np.testing.assert_allclose(inc[:, i], want, rtol=0, atol=1e-12 * np.abs(want).max())
        assert np.abs(want).min() > 0


def test_states_scale_with_the_root_of_kT_exactly():
    """The free beam from rest is linear in the noise: 4·kT doubles every state, bit for bit
    (the factor of a power-of-two scaled covariance scales exactly)."""
    base = dict(n_modes=2, F0=0.0, gamma=0.02, seed=5, x0=[0.0, 0.0])
    one = iterate_map(PDOParams(kT=1e-6, **base), 3000)
    four = iterate_map(PDOParams(kT=4e-6, **base), 3000)
    assert np.array_equal(four.x, 2.0 * one.x) and np.array_equal(four.v, 2.0 * one.v)


def test_no_damping_means_no_thermal_noise():
    p = PDOParams(gamma=0.0, kT=1.0, F0=0.0)
    assert not p.thermal_noise and not p.noisy
    assert np.all(p.thermal_factor == 0.0)


# --------------------------------------------------------------- equipartition
GAMMA = 0.2
RUNS, STEPS_EQ, BURN = 64, 20000, 1000


def _relative_sd(w0: float, g: float, ts: float, n: int, velocity: bool) -> float:
    """Standard deviation of the sample mean of x²/⟨x²⟩ (or ẋ²) over n samples spaced Ts
    of the stationary Gaussian process, from its normalised autocovariance ρ(k):
    Var = (2/n²) Σⱼₖ ρ(j − k)² ≈ (2/n) Σ_k ρ(k)² — for light damping ≈ 2τ_c/T with
    τ_c = 1/γ the correlation time of the energy (docs/model.md §11.2)."""
    a = 0.5 * g
    wd = math.sqrt((w0 - a) * (w0 + a))
    k = np.arange(0, 40 * int(1 / (g * ts)) + 10)
    t = k * ts
    sign = -1.0 if velocity else 1.0
    rho = np.exp(-a * t) * (np.cos(wd * t) + sign * a / wd * np.sin(wd * t))
    s = 2.0 * np.sum(rho**2) - 1.0
    return math.sqrt(2.0 * s / n)


@pytest.mark.parametrize("n_modes", [2, 3])
def test_equipartition_of_the_free_beam(n_modes):
    """⟨ẋᵢ²⟩/kT and Ωᵢ⁴⟨xᵢ²⟩/kT within 3 % of 1 for every mode.

    64 seeds × 19 000 samples (after 1000 samples ≫ 1/(γTs) ≈ 15 of burn-in from rest),
    γ = 0.2: the expected standard deviation of each ratio (computed here from the
    process's autocorrelation, ≈ √(2τ_c/T)/√64 with τ_c = 1/γ) is ≈ 0.5 %, so 3 % is six
    of them (≥ 4.5 asserted) and the check still fails for an error of a few per cent.
    """
    kT = 2.5e-7
    p0 = PDOParams(n_modes=n_modes, F0=0.0, kT=kT, gamma=GAMMA, x0=[0.0] * n_modes)
    a, wd, w0 = 0.5 * GAMMA, p0.omega_d, p0.omega0
    sum_x2 = np.zeros(n_modes)
    sum_v2 = np.zeros(n_modes)
    for seed in range(RUNS):
        tr = iterate_map(p0.replace(seed=seed), STEPS_EQ)
        x = tr.x[BURN:]
        xdot = -a * x - wd * tr.v[BURN:]
        sum_x2 += np.sum(x * x, axis=0)
        sum_v2 += np.sum(xdot * xdot, axis=0)
    n = RUNS * (STEPS_EQ + 1 - BURN)
    pot = w0**2 * sum_x2 / n / kT
    kin = sum_v2 / n / kT
    for i in range(n_modes):
        for ratio, vel in ((pot[i], False), (kin[i], True)):
            sd = _relative_sd(w0[i], GAMMA, p0.Ts, STEPS_EQ + 1 - BURN, vel) / math.sqrt(RUNS)
            assert 0.03 >= 4.5 * sd, (i, sd)  # the run is long enough for the tolerance
            assert abs(ratio - 1.0) < 0.03, (i, vel, ratio, sd)
