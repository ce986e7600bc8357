"""The beam PDE models of studies/fidelity.py and the truncation study.

References are independent of the code under test: the roots Ωᵢ of eq. (5) from
core/modes (bisection), the O(h⁴) eigenvalue rate of cubic Hermite elements, quadrature
orthonormality, scipy's eigh(K, M) for the FE pencil, the map of eq. (13) (complex form,
pdo_map) against the Galerkin stepping (real 2×2 transition, fidelity), and a closed-form
incoherent estimate of the truncation error for a random bitstream.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from pdo_fmu.core.modes import cantilever_roots, mode_shapes
from pdo_fmu.physics.params import PDOParams, paper_params
from pdo_fmu.physics.pdo_map import iterate_map
from pdo_fmu.studies import fidelity as F

FIG4 = paper_params(0.19, (1e-3, 0.0))


def _open(model, p, bits, record_modes=2, **kw):
    x0, xd0 = F._initial(model, p)
    return F.run_loop(model, p, len(bits) - 1, x0, xd0, bits=bits, record_modes=record_modes,
                      **kw)


# --- analytic modes beyond core's MAX_MODES ------------------------------------------------

def test_asymptotic_modes_equal_core_where_both_exist():
    xi = np.linspace(0.0, 1.0, 41)
    idx = np.arange(30, 101)
    omega, psi = F._asymptotic_modes(idx, xi)
    assert np.allclose(omega, cantilever_roots(100)[29:], rtol=0, atol=1e-12)
    assert np.abs(psi - mode_shapes(xi, 100)[29:]).max() < 1e-10


def test_analytic_modes_orthonormal_across_the_switch_and_tip_value():
    # composite Gauss–Legendre (200 cells × 20 nodes) integrates ψᵢψⱼ (Ω ≤ 120π) to ~1e-13
    nodes, weights = np.polynomial.legendre.leggauss(20)
    cells = np.arange(200) / 200
    xi = (cells[:, None] + (nodes + 1.0) / 400).ravel()
    w = np.tile(weights / 400, 200)
    omega, psi = F.analytic_modes(120, xi)
    block = psi[90:120]
    gram = (block * w) @ block.T
    assert np.abs(gram - np.eye(30)).max() < 1e-9
    _, tip = F.analytic_modes(400, [1.0])
    assert np.allclose(tip[:, 0], 2.0 * (-1.0) ** np.arange(400), atol=1e-9)
    assert abs(omega[100] - omega[99] - math.pi) < 1e-12  # no jump at the switch


# --- finite elements -----------------------------------------------------------------------

def test_fe_factor_reproduces_the_stiffness_matrix():
    for n in (1, 3, 10):
        k, m = F.fe_matrices(n)
        g, m_scaled = F.fe_factors(n)
        d = np.tile([1.0, float(n)], n)  # q = D q̃: w' = (h w')/h
        assert np.allclose(g.T @ g, k * np.outer(d, d), rtol=1e-12, atol=1e-9)
        assert np.allclose(m_scaled, m * np.outer(d, d), rtol=1e-14)
        assert np.allclose(k, k.T) and np.allclose(m, m.T)


def test_fe_eigenvalues_converge_at_h4_to_the_analytic_roots():
    from scipy.linalg import eigh

    ref = cantilever_roots(3) ** 4
    errs = []
    for n in (8, 16):  # eigh(K, M) of the assembled pencil (small N: no precision loss)
        k, m = F.fe_matrices(n)
        errs.append(eigh(k, m, eigvals_only=True)[:3] / ref - 1.0)
    for n in (32, 64):  # the model's factored form, where eigh would lose mode 1's digits
        errs.append(F.finite_element_model(FIG4, n).omega0[:3] ** 2 / ref - 1.0)
    errs = np.array(errs)
    assert np.all(errs > 0)  # a conforming Rayleigh–Ritz method bounds from above
    rate = np.log2(errs[:-1] / errs[1:])
    assert np.all((rate > 3.9) & (rate < 4.1)), rate


def test_fe_model_frequencies_equal_eigh_and_keep_the_low_modes_at_large_n():
    from scipy.linalg import eigh

    fe = F.finite_element_model(FIG4, 16)
    k, m = F.fe_matrices(16)
    assert np.allclose(fe.omega0**2, eigh(k, m, eigvals_only=True), rtol=1e-9)
    # at N = 200 the h⁴ error of mode 1 is ~1e-11 (2.6e-7 at N = 16, times (16/200)⁴); the
    # model's SVD of the factored pencil keeps it, eigh(K, M) loses ~eps·λ_max/λ₁ ≳ 1e-7
    fe = F.finite_element_model(FIG4, 200)
    err = fe.omega0[0] ** 2 / cantilever_roots(1)[0] ** 4 - 1.0
    assert 0 < err < 3e-11, err
    # mass-normalised modes: nodal w of mode j → ψⱼ(ξ) at the nodes, signs as ψⱼ(1)
    nodes = np.arange(1, 201) / 200
    w = fe.vectors[0::2, :3].T
    assert np.abs(w - mode_shapes(nodes, 3)).max() < 1e-7
    assert np.allclose(fe.phi_tip[:3], [2.0, -2.0, 2.0], atol=1e-7)


def test_fe_low_modes_converge_at_h4_under_a_pulse_train():
    # open loop, the map's bits: FE modal coordinates 1-3 against the Galerkin model's
    bits = iterate_map(FIG4, 200).bits
    ref = _open(F.galerkin_model(FIG4, 400), FIG4, bits, record_modes=3)
    errs = []
    for n in (25, 50, 100):
        run = _open(F.finite_element_model(FIG4, n), FIG4, bits, record_modes=3)
        errs.append(np.abs(run.x - ref.x).max(0) / np.abs(ref.x).max(0))
    rate = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((rate > 3.7) & (rate < 4.4)), rate
    assert errs[-1][0] < 3e-8


def test_fe_and_galerkin_tip_agree_within_the_dispersion_bound():
    # The tip sums every mode; mode i's FE phase error grows like t·Ωᵢ⁶h⁴, so over a fixed
    # run the sampled tip converges like O(h) (measured 0.9–1.3 per doubling,
    # docs/findings/fidelity.md, "How far the two PDE models agree"): 8.9e-4 (N = 100),
    # 4.7e-4 (200), 2.5e-4 (400) relative.
    bits = iterate_map(FIG4, 200).bits
    ref = _open(F.galerkin_model(FIG4, 1600), FIG4, bits)
    amp = np.abs(ref.tip).max()
    err = {n: np.abs(_open(F.finite_element_model(FIG4, n), FIG4, bits).tip - ref.tip).max()
           / amp for n in (100, 200, 400)}
    assert err[400] < 4e-4 and err[200] < 7e-4
    assert err[400] < err[200] / 1.5 < err[100] / 2.0


# --- Galerkin: mode convergence ------------------------------------------------------------

def test_galerkin_truncation_error_matches_the_incoherent_estimate():
    # Random bits: the modes i > M ring with uncorrelated phases, each at |ζᵢ|-level
    # amplitudes, E xᵢ² = (ψᵢ(ξa)F₀/ω_d,ᵢ)²/(2(1 − α²)); the tip error's mean square is then
    # Σ_{i>M} ψᵢ(1)² E xᵢ², i.e. ∝ M⁻³ (rms ∝ M^-3/2) for Ωᵢ ≈ (i − ½)π.
    p = FIG4
    n = 6000
    bits = np.where(np.random.default_rng(7).random(n + 1) < 0.5, 1, -1).astype(np.int8)
    ref = F.galerkin_model(p, 800)
    run = _open(ref, p, bits, dense=True)
    rms = np.sqrt(run.tail_error_sq / (n + 1 - run.window_start))
    alpha = math.exp(-0.5 * p.gamma * p.Ts)
    c2 = (ref.phi_a * ref.phi_tip * p.F0 / ref.omega0) ** 2 / (2.0 * (1.0 - alpha**2))
    estimate = np.sqrt(np.cumsum(c2[::-1])[::-1][1:])
    for m in (30, 60, 100, 200):
        assert 0.75 < rms[m - 1] / estimate[m - 1] < 1.3, (m, rms[m - 1], estimate[m - 1])
    ms = np.arange(30, 201)
    slope = np.polyfit(np.log(ms), np.log(rms[ms - 1]), 1)[0]
    assert -1.7 < slope < -1.3


def test_dense_partial_sums_are_the_truncated_models():
    bits = iterate_map(FIG4, 300).bits
    ref = F.galerkin_model(FIG4, 60)
    run = _open(ref, FIG4, bits, dense=True, window_start=100)
    for m in (1, 7, 30):
        part = _open(ref.truncated(m), FIG4, bits)
        assert abs(np.abs(part.tip[100:] - run.tip[100:]).max() - run.tail_error_max[m - 1]) \
            < 1e-15


# --- the map = the Galerkin model truncated to M (two codes, same physics) ------------------

@pytest.mark.parametrize("extra", [{}, {"pulse_width": 0.3}, {"offset": 2e-3},
                                   {"L": 2, "b_pre": -1, "pulse_width": 0.05}])
@pytest.mark.parametrize("m", [1, 2, 3, 5])
def test_map_equals_galerkin_truncated_to_m(m, extra):
    x0 = [1e-3, -2e-4, 1e-5, 0.0, 3e-6][:m]
    p = PDOParams(n_modes=m, f1=0.19, x0=x0, xdot0=[0.0, 0.01, 0.0, 0.0, 0.0][:m], **extra)
    traj = iterate_map(p, 3000)
    model = F.galerkin_model(p, m)
    run = F.run_loop(model, p, 3000, np.array(p.x0), np.array(p.xdot0), record_modes=m)
    assert np.array_equal(run.bits, traj.bits)
    assert np.abs(run.x - traj.x).max() < 1e-12
    assert np.abs(F.map_open_loop(p, traj.bits) - run.tip).max() < 1e-12


def test_map_open_loop_is_the_closed_loop_on_its_own_bits():
    p = paper_params(0.024)
    traj = iterate_map(p, 2000)
    assert np.abs(F.map_open_loop(p, traj.bits) - traj.x @ mode_shapes(1.0, 2)).max() < 1e-15


def test_finite_pulse_filters_the_high_modes():
    # a pulse of length d acts on mode i as a kick times sinc(ω_d,ᵢ d/2) ~ 2/(Ωᵢ²d):
    # the tip error decays ~M^-7/2 (rms) instead of M^-3/2 once Ωᵢ²δTs ≫ 1
    n = 3000
    slopes = {}
    for delta in (0.0, 0.1):
        p = FIG4.replace(pulse_width=delta)
        ref = F.galerkin_model(p, 400)
        bits = iterate_map(p, n).bits
        run = _open(ref, p, bits, dense=True)
        rms = np.sqrt(run.tail_error_sq / (n + 1 - run.window_start))
        ms = np.arange(30, 101)
        slopes[delta] = np.polyfit(np.log(ms), np.log(rms[ms - 1]), 1)[0]
    assert -2.0 < slopes[0.0] < -0.8
    assert -4.0 < slopes[0.1] < -3.0


# --- fidelity() and its refusals -----------------------------------------------------------

def test_fidelity_small_run_is_consistent():
    r = F.fidelity(FIG4, 1500, galerkin_modes=120, elements=60, map_modes=(1, 2, 5, 30))
    ol = r["open_loop"]
    for m, e in ol["map"].items():
        assert abs(e["max_abs"] - e["galerkin_truncated_max_abs"]) < 1e-12, m
        assert abs(e["max_rel"] - ol["dense_max_rel"][int(m) - 1]) < 1e-10
    assert ol["map"]["1"]["max_rel"] > ol["map"]["2"]["max_rel"] > ol["map"]["30"]["max_rel"]
    assert r["closed_loop"]["galerkin"]["bits"]["fraction_all"] == 1.0
    assert r["modes_needed"] is not None and r["modes_needed"] <= 30
    env = np.maximum.accumulate(np.array(ol["dense_max_rel"])[::-1])[::-1]
    assert env[r["modes_needed"] - 1] <= 1e-3 and env[r["modes_needed"] - 2] > 1e-3
    json.dumps(r)  # JSON-serialisable


def test_fidelity_refusals():
    with pytest.raises(ValueError, match="gamma = .* allowed one damping"):
        F.fidelity(PDOParams(gamma=(0.005, 0.009)), 10)
    with pytest.raises(ValueError, match="galerkin_modes = 20 is invalid"):
        F.fidelity(FIG4, 10, galerkin_modes=20)
    with pytest.raises(ValueError, match="accuracy"):
        F.fidelity(FIG4, 10, accuracy=0.0)
    with pytest.raises(ValueError, match="bits_from = 'fe'"):
        F.fidelity(FIG4, 10, bits_from="fe")
    with pytest.raises(ValueError, match="n_elements"):
        F.finite_element_model(FIG4, 0)
    # equal per-mode values are one γ: accepted
    F.fidelity(PDOParams(gamma=(0.005, 0.005)), 20, galerkin_modes=40, elements=10,
               map_modes=(1, 2))


# --- CLI -----------------------------------------------------------------------------------

def _cli(*args):
    return subprocess.run([sys.executable, "-m", "pdo_fmu.cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_cli_fidelity_smoke_and_reproducible_figure(tmp_path):
    common = ("fidelity", "--steps", "600", "--galerkin-modes", "40", "--elements", "12",
              "--map-modes", "1,2,3", "--json")
    r1 = _cli(*common, "--out", str(tmp_path / "a"))
    assert r1.returncode == 0, r1.stderr
    summary = json.loads(r1.stdout.strip().splitlines()[-1])
    assert summary["command"] == "fidelity" and set(summary["open_loop_max_rel"]) == {
        "1", "2", "3"}
    full = json.loads((tmp_path / "a" / "fidelity.json").read_text())
    assert full["n_samples"] == 600 and len(full["open_loop"]["dense_M"]) == 40
    assert "modes needed for a tip accuracy 0.001" in r1.stdout
    r2 = _cli(*common, "--out", str(tmp_path / "b"))
    assert r2.returncode == 0, r2.stderr
    assert (tmp_path / "a" / "fidelity.png").read_bytes() == (
        tmp_path / "b" / "fidelity.png").read_bytes()


def test_cli_fidelity_refuses_bad_input(tmp_path):
    r = _cli("fidelity", "--map-modes", "1,2.5", "--out", str(tmp_path))
    assert r.returncode == 2 and "--map-modes = '1,2.5' is invalid" in r.stderr
    r = _cli("fidelity", "--steps", "10", "--galerkin-modes", "10", "--out", str(tmp_path))
    assert r.returncode == 2 and "galerkin_modes = 10 is invalid" in r.stderr


def _shares(p, n, k):
    ref = F.galerkin_model(p, k)
    x0, xd0 = F._initial(ref, p)
    own = F.run_loop(ref, p, n, x0, xd0)
    run = F.run_loop(ref, p, n, x0, xd0, bits=own.bits, dense=True)
    count = n + 1 - run.window_start
    wd = np.sqrt((ref.omega0 - 0.5 * p.gamma) * (ref.omega0 + 0.5 * p.gamma))
    alpha = math.exp(-0.5 * p.gamma * p.Ts)
    white = np.sqrt((ref.phi_a * ref.phi_tip * p.F0 / wd) ** 2 / (2 * (1 - alpha**2)))
    return (np.sqrt(run.mode_sq / count), white, (wd * p.Ts / (2 * np.pi)) % 1.0,
            np.sqrt(run.tail_error_sq / count))


def test_fig4_tail_modes_sit_on_the_bitstream_line_of_mode_1():
    # the bits follow mode 1: their spectrum has its line at ±f₁ (mod 1); the high modes
    # whose alias falls there are driven hardest (docs/findings/fidelity.md, "Why it is slow")
    p = FIG4
    share, _, alias, _ = _shares(p, 10000, 100)
    top = np.argsort(share[10:])[::-1][:5] + 10
    dist = np.minimum(np.abs(alias[top] - p.f1), np.abs(alias[top] - (1 - p.f1)))
    assert np.all(dist < 0.02), (top + 1, alias[top])


def test_fig5_plateau_is_mode_112_on_the_third_harmonic_of_mode_2():
    # Fig. 5 from rest: mode 2 dominates (f₂ = 0.1504); mode 112's alias 0.5487 = 1 − 3f₂
    # sits on the bitstream's third harmonic: driven ~15x above the white-bit level, it
    # holds the tail error flat from M ≈ 40 until M = 112
    p = paper_params(0.024)
    share, white, alias, rms = _shares(p, 60000, 120)
    assert int(np.argmax(share[10:])) + 11 == 112
    assert abs(alias[111] - (1 - 3 * p.f[1])) < 2e-3
    assert share[111] > 5 * white[111]
    assert rms[39] / rms[110] < 2.0 and rms[111] / rms[110] < 0.2


def test_cli_fidelity_without_scipy_says_so(tmp_path):
    # scipy is a dependency, but a broken or trimmed environment gets a clear exit 2
    code = ("import sys\n"
            "class Block:\n"
            "    def find_spec(self, name, path=None, target=None):\n"
            "        if name.split('.')[0] == 'scipy':\n"
            "            raise ImportError('blocked')\n"
            "sys.meta_path.insert(0, Block())\n"
            "from pdo_fmu.cli import run\n"
            f"sys.exit(run(['fidelity', '--steps', '10', '--out', {str(tmp_path)!r}]))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2, r.stderr
    assert "needs scipy, which is not installed" in r.stderr
