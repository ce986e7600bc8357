"""Parameter object and derived constants (pdo_fmu.physics.params), eqs. (11)–(16)."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pdo_fmu import PDOParams
from pdo_fmu.core.modes import cantilever_roots

OMEGA1_SQ = 1.87510407**2  # published Ω₁ (see test_modes)


def test_defaults_are_the_papers_fig4_case_with_design_initial_state():
    p = PDOParams()
    assert (p.n_modes, p.gamma, p.f1, p.L, p.sigma, p.xi_s, p.xi_a, p.b_pre) == (
        2, 0.005, 0.19, 0, 1, 1.0, 1.0, 0)
    assert p.x0 == (1e-3, 0.0) and p.xdot0 == (0.0, 0.0)


def test_sampling_period_follows_from_f1_with_the_damped_frequency():
    # docs/design.md §1: f₁ = ω_d,₁Ts/(2π), ω_d,₁ = Ω₁²√(1−ρ₁²), ρ₁ = γ/(2Ω₁²)
    gamma, f1 = 0.005, 0.19
    rho1 = gamma / (2 * OMEGA1_SQ)
    ts = 2 * math.pi * f1 / (OMEGA1_SQ * math.sqrt(1 - rho1**2))
    p = PDOParams(gamma=gamma, f1=f1)
    assert p.Ts == pytest.approx(ts, rel=1e-8)  # published Ω₁ has 9 digits
    assert p.f[0] == pytest.approx(f1, rel=1e-15)


def test_Ts_and_f1_are_two_spellings_of_one_parameter():
    p = PDOParams(f1=0.024)
    q = PDOParams(Ts=p.Ts)
    assert q.f1 == pytest.approx(0.024, rel=1e-15)
    assert np.allclose(q.f, p.f, rtol=1e-15)
    with pytest.raises(ValueError, match="both given"):
        PDOParams(f1=0.1, Ts=0.2)


@pytest.mark.parametrize("n_modes", [2, 5, 30])
def test_contraction_is_the_same_for_all_modes(n_modes):
    p = PDOParams(n_modes=n_modes, gamma=0.3, f1=0.21)
    # eq. (14) as printed, evaluated with the exact fᵢ and ρᵢ of every mode
    alpha14 = np.exp(-2 * np.pi * p.rho * p.f / np.sqrt(1 - p.rho**2))
    assert np.allclose(alpha14, alpha14[0], rtol=1e-13)
    assert np.allclose(alpha14, math.exp(-0.3 * p.Ts / 2), rtol=1e-13)
    assert np.all(p.alpha == p.alpha[0])


def test_exact_constants_versus_the_approximations_of_eq_16(record_property):
    p = PDOParams(n_modes=2, gamma=0.005, f1=0.19)
    ap = p.approximations()
    rel_f = p.f[1] / ap.f[1] - 1
    rel_zeta = p.zeta[1] / ap.zeta[1] - 1
    record_property("f2_rel_diff_eq16", rel_f)
    record_property("zeta2_rel_diff_eq16", rel_zeta)
    print(f"eq. (16): f2 rel. diff {rel_f:.3e}, zeta2 rel. diff {rel_zeta:.3e}")
    # The approximations drop the √(1−ρᵢ²) factors. By hand:
    # f₂/(ν²f₁) = √(1−ρ₂²)/√(1−ρ₁²) and ζ₂/(μζ₁/ν²) = √(1−ρ₁²)/√(1−ρ₂²).
    r1, r2 = p.rho
    assert rel_f == pytest.approx(math.sqrt(1 - r2**2) / math.sqrt(1 - r1**2) - 1, rel=1e-6)
    assert rel_zeta == pytest.approx(math.sqrt(1 - r1**2) / math.sqrt(1 - r2**2) - 1, rel=1e-6)
    assert rel_f != 0.0  # the approximation is not exact
    assert ap.rho[1] == pytest.approx(p.rho[1], rel=1e-14)  # ρ₂ = ρ₁/ν² is exact
    assert ap.alpha[1] == p.alpha[1]


def test_tip_sensing_and_actuation_give_beta_mu_minus_one():
    p = PDOParams(xi_s=1.0, xi_a=1.0)
    # paper, after eq. (12): ξs = ξa = 1 ⇒ β = μ = −1
    assert p.beta[1] == pytest.approx(-1.0, abs=1e-12)
    assert p.mu[1] == pytest.approx(-1.0, abs=1e-12)
    assert np.allclose(p.F0_modes, p.F0 * np.array([2.0, -2.0]))


def test_increment_of_eq_14():
    p = PDOParams(sigma=-1, F0=0.01, xi_a=0.6, n_modes=3, gamma=0.1)
    omega_sq = cantilever_roots(3) ** 2
    rho = 0.1 / (2 * omega_sq)
    expected = -0.01 * p.psi_a / (omega_sq * np.sqrt(1 - rho**2))
    assert np.allclose(p.zeta, expected, rtol=1e-14)


def test_summary_is_plain_json():
    import json

    back = json.loads(json.dumps(PDOParams(n_modes=3, f1=0.3).summary()))
    assert back["f"][0] == pytest.approx(0.3) and len(back["zeta"]) == 3


def test_the_largest_f1_still_gives_a_valid_sampling_period():
    from pdo_fmu.core.controller import PulseControllerModel

    p = PDOParams(f1=F1_MAX * (1 - 1e-12))
    assert p.Ts <= 1e6
    PulseControllerModel(p.Ts, 0, 1, 1e-3, 0)  # the controller FMU's check accepts it
    with pytest.raises(ValueError, match=r"f1 = 1000000.0 is invalid: allowed 0 < f1 <= 559"):
        PDOParams(f1=1e6)


def test_replace_keeps_other_fields():
    p = PDOParams(f1=0.3, L=2, sigma=-1)
    q = p.replace(Ts=1.0)
    assert (q.L, q.sigma, q.Ts) == (2, -1, 1.0)
    assert p.replace(n_modes=3).x0 == (1e-3, 0.0, 0.0)


# ---------------------------------------------------------------- validation
BAD = [
    ("n_modes", 0, "1 <= n_modes <= 100"),
    ("n_modes", 101, "1 <= n_modes <= 100"),
    ("n_modes", 2.0, "an integer"),
    ("gamma", -0.1, "0 <= gamma < 7.03"),
    ("gamma", 8.0, "0 <= gamma < 7.03"),
    ("gamma", float("nan"), "0 <= gamma"),
    ("f1", 0.0, "0 < f1"),
    ("f1", float("inf"), "0 < f1"),
    ("Ts", -1.0, "0 < Ts"),
    ("L", -1, "0 <= L <= 1000"),
    ("L", 0.5, "an integer"),
    ("sigma", 0, "one of -1, +1"),
    ("sigma", True, "one of -1, +1"),
    ("F0", -1e-3, "0 <= F0"),  # F0 = 0 is the open loop (docs/model.md §11)
    ("F0", "1e-3", "0 <= F0"),
    ("xi_s", 0.0, "0 < xi_s <= 1"),
    ("xi_a", 1.01, "0 < xi_a <= 1"),
    ("b_pre", 2, "one of -1, 0, +1"),
    ("x0", [1e-3], "exactly 2"),
    ("x0", [1e-3, float("nan")], "x0[2]"),
    ("xdot0", 0.5, "a sequence"),
]


@pytest.mark.parametrize(("name", "value", "allowed"), BAD)
def test_invalid_values_name_parameter_value_and_range(name, value, allowed):
    with pytest.raises(ValueError) as err:
        PDOParams(**{name: value})
    msg = str(err.value)
    assert name in msg and allowed in msg
    if name not in ("x0", "xdot0"):
        assert repr(value) in msg


def test_over_critical_damping_is_refused_with_the_bound():
    # γ = 2Ω₁² makes mode 1 critically damped: eq. (13) has no rotation then
    with pytest.raises(ValueError, match=r"gamma = 7.0\d* is invalid: allowed 0 <= gamma < 7.03"):
        PDOParams(gamma=2 * float(cantilever_roots(1)[0] ** 2))


@settings(max_examples=80, deadline=None)
@given(
    n_modes=st.integers(1, 6),
    gamma=st.floats(0.0, 7.0),
    f1=st.floats(1e-4, 10.0),
    L=st.integers(0, 20),
    sigma=st.sampled_from([-1, 1]),
    F0=st.floats(1e-9, 1e3),
    xi_s=st.floats(1e-3, 1.0),
    xi_a=st.floats(1e-3, 1.0),
    b_pre=st.sampled_from([-1, 0, 1]),
)
def test_every_valid_combination_gives_finite_constants(
    n_modes, gamma, f1, L, sigma, F0, xi_s, xi_a, b_pre
):
    p = PDOParams(n_modes=n_modes, gamma=gamma, f1=f1, L=L, sigma=sigma, F0=F0,
                  xi_s=xi_s, xi_a=xi_a, b_pre=b_pre)
    for arr in (p.f, p.alpha, p.zeta, p.rho, p.psi_s, p.psi_a, *p.initial_map_state()):
        assert np.all(np.isfinite(arr))
    assert np.all((0 < p.alpha) & (p.alpha <= 1)) and np.all(p.rho < 1)


# The documented ranges (PDOParams docstring), written out independently of the code.
GAMMA_MAX = 2 * 1.8751040687119611**2
# f₁ ≤ ω_d,₁·Ts_max/(2π) with Ts_max = 1e6 at the default γ = 0.005 (≈ 5.596e5)
F1_MAX = math.sqrt(1.8751040687119611**4 - 0.0025**2) * 1e6 / (2 * math.pi)
DOCUMENTED = {
    "gamma": lambda v: 0 <= v < GAMMA_MAX,
    "f1": lambda v: 0 < v <= F1_MAX * (1 - 1e-15),
    "F0": lambda v: 0 <= v <= 1e100,  # 0: the open loop
    "xi_s": lambda v: 0 < v <= 1,
    "xi_a": lambda v: 0 < v <= 1,
}


@settings(max_examples=150, deadline=None)
@given(
    name=st.sampled_from(sorted(DOCUMENTED)),
    value=st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                    st.text(max_size=3), st.just(None).map(lambda _: [1.0])),
)
def test_reals_outside_the_documented_range_raise_naming_the_parameter(name, value):
    is_number = isinstance(value, float)
    assume(not (is_number and math.isfinite(value) and DOCUMENTED[name](value)))
    with pytest.raises(ValueError, match=rf"^{name} = .* is invalid: allowed "):
        PDOParams(**{name: value})


# values drawn inside each documented range (bounds included where the range includes them)
INSIDE = {
    "gamma": st.floats(0.0, GAMMA_MAX, exclude_max=True),
    "f1": st.floats(0.0, F1_MAX * (1 - 1e-15), exclude_min=True),
    "F0": st.floats(0.0, 1e100),
    "xi_s": st.floats(0.0, 1.0, exclude_min=True),
    "xi_a": st.floats(0.0, 1.0, exclude_min=True),
}


@settings(max_examples=60, deadline=None)
@given(case=st.sampled_from(sorted(INSIDE)).flatmap(
    lambda name: st.tuples(st.just(name), INSIDE[name])))
def test_reals_inside_the_documented_range_are_accepted(case):
    name, value = case
    assert DOCUMENTED[name](value)  # the strategy and the documented range agree
    assert getattr(PDOParams(**{name: value}), name) == value


@settings(max_examples=40, deadline=None)
@given(value=st.one_of(st.integers(), st.floats(), st.booleans(), st.text(max_size=2)))
def test_sigma_accepts_exactly_plus_and_minus_one(value):
    if type(value) is int and value in (-1, 1):
        assert PDOParams(sigma=value).sigma == value
    else:
        with pytest.raises(ValueError, match=r"sigma = .* allowed one of -1, \+1"):
            PDOParams(sigma=value)
