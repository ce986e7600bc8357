"""Energy per pulse and the loop-sign rule (pdo_fmu.physics.energy) against simulated onset."""

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map_batch
from pdo_fmu.core.oscillator import kick, modal_energy
from pdo_fmu.physics.energy import (
    growth_indicator,
    loop_phase,
    mode_grows,
    predicted_radius,
    pulse_energy,
)


def test_pulse_energy_is_the_energy_difference_across_the_kick():
    rng = np.random.default_rng(7)
    omega0 = np.array([3.516, 22.03, 61.7])
    for _ in range(20):
        x, xd, psi_a = rng.normal(size=(3, 3))
        j = rng.normal()
        before = modal_energy(x, xd, omega0)
        after = modal_energy(x, kick(xd, psi_a, j), omega0)
        # after − before cancels the (unchanged) potential energy: round-off of size ε·E
        tol = 1e-13 * np.maximum(before, after)
        assert np.all(np.abs(pulse_energy(xd, psi_a, j) - (after - before)) <= tol)


def test_rule_at_the_tip_reduces_to_sigma_sin():
    p = PDOParams(n_modes=1, f1=0.19, L=0, sigma=1)
    assert growth_indicator(p)[0] == pytest.approx(4 * np.sin(2 * np.pi * 0.19), rel=1e-12)
    assert loop_phase(p.replace(L=2))[0] == pytest.approx(2 * np.pi * 0.19 * 3, rel=1e-14)


@pytest.mark.slow
@pytest.mark.parametrize("L", [0, 1])
def test_energy_rule_predicts_simulated_onset(L):
    """Single mode (M = 1), 0.02 ≤ f₁ ≤ 0.48, σ = ±1, from a small start x₀ ≈ 2|ζ|.

    Expected from the rule (E4): growth where σψ(ξa)ψ(ξs)sin(2πf(L+1)) > 0, with the
    limit-cycle radius r* = G/(1 − α²) of (E3); elsewhere the mode stays at the ζ level.
    Points near the band edges (|sin φ| < 0.3, where r* → 0) are left out.
    """
    f1s = np.linspace(0.02, 0.48, 70)
    params = [PDOParams(n_modes=1, f1=f, sigma=s, L=L, x0=[1e-3], F0=1e-3)
              for s in (1, -1) for f in f1s]
    result = iterate_map_batch(params, 60_000, window=10_000)
    amp = result.amplitude[:, 0]
    checked = {True: 0, False: 0}
    for p, a in zip(params, amp, strict=True):
        if abs(np.sin(loop_phase(p)[0])) < 0.3:
            continue
        zeta = abs(p.zeta[0])
        grows = bool(mode_grows(p)[0])
        checked[grows] += 1
        if grows:
            assert a > 20 * zeta, (p.f1, p.sigma)
            assert a == pytest.approx(predicted_radius(p)[0], rel=0.2), (p.f1, p.sigma)
        else:
            assert a < 10 * zeta, (p.f1, p.sigma)
    assert checked[True] > 30 and checked[False] > 30  # both bands exercised


@pytest.mark.slow
def test_only_sigma_plus_one_sustains_the_papers_oscillations():
    """Figs. 4–5 (γ = 0.005, ξs = ξa = 1, M = 2) show sustained limit cycles.

    With the paper's stated σ = −1 (and L = 0 or 1) both modes have negative linear
    gain at f₁ = 0.19 and 0.024 and the beam stays at the ζ level (latched or
    chattering); with σ = +1, L = 0 both cases oscillate with amplitudes ≫ ζ.
    """
    cases = [(f1, sigma, L) for f1 in (0.19, 0.024) for sigma in (1, -1) for L in (0, 1)]
    by_L = {}
    for L in (0, 1):
        ps = [PDOParams(f1=f1, sigma=s, L=L) for (f1, s, lag) in cases if lag == L]
        by_L[L] = (ps, iterate_map_batch(ps, 400_000, window=50_000).amplitude)
    for L, (ps, amp) in by_L.items():
        for p, a in zip(ps, amp, strict=True):
            zeta1 = abs(p.zeta[0])
            if p.sigma == 1 and L == 0:
                assert mode_grows(p)[0] and a.max() > 100 * zeta1
            if p.sigma == -1:
                assert not np.any(mode_grows(p)), (p.f1, L)
                assert a.max() < 5 * zeta1, (p.f1, L)
