"""The finite pulse (docs/model.md §10.1): the affine map against the modal ODE, its δ → 0 limit.

References (tests/reference/finite_pulse_loop.py) integrate eq. (6) with the piecewise-constant
force F = Jₙ/(δTs) on [τₙ, τₙ + δTs) themselves (solve_ivp; the exact free oscillator
about the shifted rest position, stepped through the pulse in substeps) and run their
own loop; they never use P_δ or the map's complex form.
"""

from __future__ import annotations

import numpy as np
import pytest

from pdo_fmu.physics.params import PDOParams
from pdo_fmu.physics.pdo_map import _stack, iterate_map, iterate_map_batch
from tests.reference.finite_pulse_loop import ivp_loop, map_true_state, shifted_loop

CASES = [
    dict(pulse_width=0.3),
    dict(pulse_width=0.9, L=1, b_pre=1),
    dict(pulse_width=0.05, f1=0.024, x0=[0.0, 0.0]),
    dict(pulse_width=0.6, n_modes=3, sigma=-1, xi_s=0.7, xi_a=0.8, F0=3e-3,
         x0=[1e-3, -2e-4, 1e-5], xdot0=[0.0, 1e-3, 0.0]),
]


def _rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


@pytest.mark.parametrize("kw", CASES)
def test_finite_pulse_map_equals_the_exact_oscillator_stepped_through_the_pulse(kw):
    p = PDOParams(**kw)
    traj = iterate_map(p, 400)
    x, xd = map_true_state(traj)
    rx, rxd, rbits = shifted_loop(p, 400)
    assert np.array_equal(traj.bits, rbits)
    assert _rel(x, rx) < 1e-11 and _rel(xd, rxd) < 1e-11


@pytest.mark.slow
@pytest.mark.parametrize("kw", CASES[:2])
def test_finite_pulse_map_equals_solve_ivp_of_the_modal_ode(kw):
    p = PDOParams(**kw)
    traj = iterate_map(p, 150)  # 28 periods of mode 1, 178 of mode 2
    x, xd = map_true_state(traj)
    rx, rxd, rbits = ivp_loop(p, 150)
    assert np.array_equal(traj.bits, rbits)
    assert _rel(x, rx) < 1e-9 and _rel(xd, rxd) < 1e-9


def test_the_references_see_the_pulse_width():
    """The check can fail: the δ = 0.3 reference differs from the kick map."""
    p = PDOParams(pulse_width=0.3)
    rx, _, _ = shifted_loop(p, 200)
    kick = iterate_map(p.replace(pulse_width=0.0), 200)
    assert _rel(kick.x, rx) > 1e-3


def test_pulse_response_closed_form_of_the_rectangular_pulse():
    """P_δ by quadrature of ∫₀ᵈ e^{λ(Ts−t)} dt·iζ/d, and δ = 0 gives the kick αR·iζ."""
    p = PDOParams(pulse_width=0.4, n_modes=3, gamma=(0.01, 0.2, 1.0))
    lam = -0.5 * np.array([0.01, 0.2, 1.0]) + 1j * p.omega_d
    d = 0.4 * p.Ts
    t = np.linspace(0.0, d, 200_001)
    f = np.exp(lam[:, None] * (p.Ts - t)) * 1j * p.zeta[:, None] / d
    quad = (f[:, :-1] + f[:, 1:]).sum(axis=1) * (t[1] - t[0]) / 2  # trapezoid
    assert np.allclose(p.pulse_response, quad, rtol=1e-9, atol=0)
    p0 = p.replace(pulse_width=0.0)
    assert np.array_equal(p0.pulse_correction, np.zeros(3, dtype=complex))
    assert np.allclose(p0.pulse_response, p.alpha * np.exp(2j * np.pi * p.f) * 1j * p.zeta,
                       rtol=1e-15)


def test_delta_to_zero_tends_to_the_kick_at_rate_delta():
    """c = P_δ − αR·iζ = −αR·iζ·λTs·δ/2 + O(δ²) (docs/model.md §10)."""
    base = PDOParams(n_modes=3)
    lam = -0.5 * base.gamma + 1j * base.omega_d
    lead = -base.alpha * np.exp(2j * np.pi * base.f) * 1j * base.zeta * lam * base.Ts / 2
    errs = []
    for delta in (1e-2, 1e-3, 1e-4, 1e-5):
        c = base.replace(pulse_width=delta).pulse_correction
        errs.append(np.abs(c / delta - lead).max() / np.abs(lead).max())
    assert all(e2 < 0.2 * e1 for e1, e2 in zip(errs, errs[1:], strict=False))  # O(δ)
    assert errs[-1] < 1e-4
    # trajectories: the distance to the kick map shrinks like δ (bits equal)
    kick = iterate_map(base, 300)
    dists = []
    for delta in (1e-3, 1e-4, 1e-5):
        tr = iterate_map(base.replace(pulse_width=delta), 300)
        assert np.array_equal(tr.bits, kick.bits)
        dists.append(_rel(tr.x, kick.x))
    ratios = [d1 / d2 for d1, d2 in zip(dists, dists[1:], strict=False)]
    assert all(8.0 < r < 12.5 for r in ratios), ratios


def test_default_pulse_width_takes_todays_path():
    """δ = 0 and y₀ = 0: the constants of the fast loop only (today's operations)."""
    assert set(_stack([PDOParams()])) == {"rot", "zeta", "psi_s", "z0", "b_pre"}
    assert "corr" in _stack([PDOParams(pulse_width=0.1)])


def test_batch_with_mixed_pulse_widths_equals_single_runs():
    ps = [PDOParams(pulse_width=w, f1=f) for w, f in ((0.0, 0.19), (0.3, 0.19), (0.7, 0.1),
                                                      (0.95, 0.3))]
    res = iterate_map_batch(ps, 500, record_last=3, bits_last=50)
    for k, p in enumerate(ps):
        tr = iterate_map(p, 500)
        assert np.array_equal(res.x[k], tr.x[-1]) and np.array_equal(res.v[k], tr.v[-1])
        assert np.array_equal(res.bits_tail[:, k], tr.bits[-50:])
        assert np.array_equal(res.x_tail[:, k], tr.x[-3:])


def test_pulse_width_is_validated_naming_the_range():
    for bad in (1.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match=r"pulse_width = .* is invalid: allowed 0 <= "
                                             r"pulse_width < 1"):
            PDOParams(pulse_width=bad)


def test_summary_and_replace_carry_the_new_fields():
    import json

    p = PDOParams(pulse_width=0.25, offset=1e-5, gamma=(0.005, 0.02))
    s = json.loads(json.dumps(p.summary()))
    assert s["pulse_width"] == 0.25 and s["offset"] == 1e-5 and s["gamma"] == [0.005, 0.02]
    assert len(s["pulse_correction"]) == 2 and s["gamma_modes"] == [0.005, 0.02]
    q = p.replace(f1=0.1)
    assert (q.pulse_width, q.offset, q.gamma) == (0.25, 1e-5, (0.005, 0.02))


@pytest.mark.slow
@pytest.mark.parametrize("delta", [0.5, 0.9])
def test_energy_rule_with_the_pulse_centre_and_sinc_predicts_the_simulation(delta):
    """(E5)–(E6): growth iff σψψ|s| sin(2πf(L+1+δ/2) − arg s) > 0, radius G/(1 − α²).

    Single mode from x₀ = 1e−2 (≈ 17|ζ|: a finite pulse can make the ζ level a second
    attractor near f₁ → ½, docs/model.md §10); f₁ off simple rationals (a locked bit
    pattern is not phase-averaged), band edges |sin φ| < 0.35 left out.
    """
    from pdo_fmu.physics.energy import loop_phase, mode_grows, predicted_radius

    f1s = np.linspace(0.021, 0.479, 40)
    ps = [PDOParams(n_modes=1, f1=f, x0=[1e-2], pulse_width=delta, sigma=s)
          for s in (1, -1) for f in f1s]
    amp = iterate_map_batch(ps, 60_000, window=10_000).amplitude[:, 0]
    checked = {True: 0, False: 0}
    for p, a in zip(ps, amp, strict=True):
        if abs(np.sin(loop_phase(p)[0])) < 0.35:
            continue
        grows = bool(mode_grows(p)[0])
        checked[grows] += 1
        if grows:
            assert a == pytest.approx(predicted_radius(p)[0], rel=0.2), (p.f1, p.sigma)
        else:
            assert a < 10 * abs(p.zeta[0]), (p.f1, p.sigma)
    assert checked[True] > 20 and checked[False] > 20


def test_a_long_pulse_moves_the_band_edge_of_mode_one():
    """Kick: σ = +1 sustains mode 1 up to f₁ = ½; with δ = 0.9 only up to f₁(1 + δ/2) = ½."""
    from pdo_fmu.physics.energy import mode_grows

    p = PDOParams(n_modes=1, f1=0.4, x0=[1e-2])
    q = p.replace(pulse_width=0.9)
    assert mode_grows(p)[0] and not mode_grows(q)[0]
    amp = iterate_map_batch([p, q], 40_000, window=10_000).amplitude[:, 0]
    assert amp[0] > 20 * abs(p.zeta[0]) and amp[1] < 10 * abs(q.zeta[0])
    s = q.pulse_centre_factor[0]  # ≈ sinc(ω_d d/2), real for light damping
    x = q.omega_d[0] * 0.9 * q.Ts / 2
    assert abs(s - np.sin(x) / x) < 1e-3 and abs(s.imag) < 1e-3
