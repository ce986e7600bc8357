"""pdo_fmu.studies.readout: the read-outs against the map's state and physics (docs/sensor.md)."""

import math

import numpy as np
import pytest

from pdo_fmu.physics.params import PDOParams
from pdo_fmu.physics.pdo_map import iterate_map
from pdo_fmu.physics.units import PhysicalBeam
from pdo_fmu.studies import readout as ro
from pdo_fmu.studies.bitstream import bit_period

N = 10**6


@pytest.fixture(scope="module")
def cases():
    """The three noise-free cases (F₀ = 1): f₁ = 0.19, 0.024 from rest (mode 2), 0.4123."""
    out = {}
    for f1, x0 in ((0.19, None), (0.024, (0.0, 0.0)), (0.4123, None)):
        p = PDOParams(f1=f1, F0=1.0, x0=x0)
        traj = iterate_map(p, N)
        out[f1] = (p, traj, ro.read_out(p, N, skip=10**5, gate=10_000, traj=traj))
    return out


@pytest.mark.parametrize("f1", [0.19, 0.024, 0.4123])
def test_the_bits_estimators_equal_the_modal_rotation_number(cases, f1):
    p, traj, s = cases[f1]
    # over 9·10⁵ samples: counting is within 1/(2N) ≈ 6e-7 by construction, demodulation far
    # finer; 1e-6 is the required agreement
    assert abs(s["f_osc_count"] - s["f_osc_modal"]) < 1e-6
    assert abs(s["f_osc_demod"] - s["f_osc_modal"]) < 1e-6
    assert s["demod_valid"]


@pytest.mark.parametrize(("f1", "mode", "pq"), [(0.19, 1, (65, 342)), (0.024, 2, (54, 359)),
                                                (0.4123, 1, (7, 17))])
def test_locked_is_the_period_of_the_map_state_and_p_over_q_the_rotation(cases, f1, mode, pq):
    p, traj, s = cases[f1]
    assert s["dominant_mode"] == mode
    assert tuple(s["locked"]) == pq and math.gcd(*pq) == 1
    assert s["f_osc"] == pq[0] / pq[1]
    # independently of the bits: the map's state repeats after q samples (a contracting
    # map's attracting cycle), and the modal phase advances by p turns (folded) per period
    q = pq[1]
    z = traj.x[-3 * q:] + 1j * traj.v[-3 * q:]
    assert np.max(np.abs(z[q:] - z[:-q])) < 1e-9 * np.max(np.abs(z))
    assert abs(s["f_osc_modal"] - pq[0] / pq[1]) < 1e-8
    # the facts measured before (rotation 0.1900585; pulling +5.8e-5 and -5.4e-4)
    if f1 == 0.19:
        assert abs(s["f_osc_modal"] - 0.1900585) < 1e-7
        assert s["pulling"] == pytest.approx(5.8e-5, abs=1e-6)
    if f1 == 0.4123:
        assert s["pulling"] == pytest.approx(-5.4e-4, abs=1e-5)


def test_locked_period_agrees_with_the_brute_force_period():
    rng = np.random.default_rng(5)
    for q in (1, 2, 7, 17, 359, 1000):
        pattern = np.where(rng.random(q) < 0.5, -1, 1).astype(np.int8)
        pattern[0] = 1 if q == 1 else pattern[0]
        bits = np.tile(pattern, 3000 // q + 2)[:3000]
        assert ro.locked_period(bits, 1400, repeats=2) == bit_period(bits, 1400)
    bits = np.where(np.cos(2 * np.pi * (0.1 + 2**0.5 / 100) * np.arange(5000)) >= 0, 1, -1)
    assert ro.locked_period(bits, 2000) is None and ro.locking(bits, 2000) is None
    # over a window of only ~3.6 periods the near-rational approximant 1393 still repeats
    # (why a period must repeat ro.REPEATS times)
    assert ro.locked_period(bits, 2000, repeats=2) == bit_period(bits, 2000) == 1393
    assert ro.locking(np.ones(100), 10) == (0, 1)  # latched


def test_staircase_finds_the_seven_seventeenths_plateau_where_the_sensor_is_dead():
    f1 = np.linspace(0.4120, 0.4126, 25)  # steps of 2.5e-5
    s = ro.staircase(PDOParams(), f1, 40_000, tail=6000, bits_tail=10_000, max_period=1000)
    top = next(q for q in s["plateaus"] if (q["p"], q["q"]) == (7, 17))
    assert top["f1_min"] <= 0.4123 <= top["f1_max"] and top["points"] >= 5
    assert 1e-4 < top["width"] < 2e-4  # measured 1.5e-4: the widest plateau near 0.4123
    on = [k for k, lk in enumerate(s["locked"]) if lk == [7, 17]]
    # on the plateau the modal rotation number is 7/17 (independent of the bits) and the
    # responsivity 0 inside it
    assert np.allclose(np.array(s["rotation"])[on], 7 / 17, atol=1e-9)
    inner = [k for k in on if k - 1 in on and k + 1 in on]
    assert inner and np.all(np.array(s["responsivity"])[inner] == 0.0)


@pytest.fixture(scope="module")
def thermal():
    """f₁ = 0.19 (F₀ = 10⁻³) with thermal noise dominant: kT = 10⁻⁴ and 4·10⁻⁴, one seed."""
    out = {}
    for kT in (1e-4, 4e-4):
        p = PDOParams(f1=0.19, kT=kT, seed=7)
        traj = iterate_map(p, N)
        a = ro.allan(traj, skip=50_000, gate=1000, taus=[1000, 2000, 4000, 8000, 16_000, 32_000])
        z = traj.x[50_000:, 0] + 1j * traj.v[50_000:, 0]
        a["line"] = ro.thermal_adev(p, 1, float(np.mean(np.abs(z) ** 2)), a["f_osc"], a["tau"])
        out[kT] = a
    return out


def test_modal_read_out_is_white_fm_on_the_derived_thermal_line(thermal):
    a = thermal[1e-4]
    tau, modal = np.array(a["tau"][:5]), np.array(a["modal"][:5])
    slope = np.polyfit(np.log(tau), np.log(modal), 1)[0]
    assert -0.65 < slope < -0.35  # over 1000 ... 16 000 samples (more than a decade)
    # the line of docs/model.md §12 (no fitted constant): the overlapping Allan deviation at
    # τ from 9.5·10⁵ samples has a relative standard error of ~0.75/√(N/τ) ≤ 10 % here
    # (NIST SP 1065, white FM); measured within 11 %, bound 25 %
    assert np.all(np.abs(modal / a["line"][:5] - 1.0) < 0.25)


def test_modal_read_out_scales_with_the_square_root_of_kT(thermal):
    ratio = np.array(thermal[4e-4]["modal"][:5]) / np.array(thermal[1e-4]["modal"][:5])
    # the same seed: the same normals scaled by 2, so the ratio's scatter is far below the
    # statistical error of either; measured 1.95 ... 2.04
    assert np.all(np.abs(ratio - 2.0) < 0.2)


def test_demodulated_bits_come_within_two_of_the_modal_read_out(thermal):
    for a in thermal.values():
        bits, modal = np.array(a["bits"]), np.array(a["modal"])
        assert np.all(bits[-2:] < 2.0 * modal[-2:])  # the longest gates
        # counting is dominated by its 1-bit quantisation (±1 change per gate): measured
        # 13 ... 110 times the modal read-out
        assert np.all(np.array(a["count"]) > 5 * modal)


def _si_beam(density: float = 2330.0) -> PhysicalBeam:
    return PhysicalBeam(200e-6, 20e-6, 2e-6, 169e9, density, q_factor=1000.0)


def test_an_added_uniform_mass_scales_every_frequency_exactly_and_the_read_out_follows():
    beam, fs = _si_beam(), 3.6e5
    dm = 1e-3
    light = beam.pdo_params(fs, impulse=1e-12)
    heavy_beam, heavy = ro.mass_params(beam, fs, dm, impulse=1e-12)
    s = ro.mass_scaling(dm)
    assert s == pytest.approx(1 / math.sqrt(1.001), rel=1e-15)
    assert np.allclose(heavy_beam.natural_frequencies_hz(3), s * beam.natural_frequencies_hz(3),
                       rtol=1e-13, atol=0)
    # the damped sample ratios at a fixed Q: f_i·fs in Hz scale by s too
    assert np.allclose(heavy.f, s * light.f, rtol=1e-13, atol=0)
    n = 200_000
    f_light = ro.read_out(light, n)["f_osc_modal"] * fs
    f_heavy = ro.read_out(heavy, n)["f_osc_modal"] * fs
    exact = (s - 1.0) * light.f[0] * fs
    # off the wide plateaus the read-out shift is the exact scaling times the responsivity
    # (≈ 1 − d(pulling)/df₁ averaged over the many narrow plateaus crossed: 0.97 … 1.0 over
    # the operating points of this page; measured 0.9995 here)
    assert (f_heavy - f_light) / exact == pytest.approx(1.0, abs=0.06)


def test_min_detectable_mass_inverts_the_first_order_shift():
    m, sigma = 1.9e-11, 3e-8
    dm = float(ro.min_detectable_mass(m, sigma))
    # δf/f = −½ Δm/m to first order; the exact scaling's shift at that Δm is σ_y to O(σ_y²)
    assert abs(ro.mass_scaling(dm / m) - 1.0) == pytest.approx(sigma, rel=1e-6)


def test_plateau_around_brackets_the_lock_between_the_grid_points():
    p = PDOParams(f1=0.4123)
    q = ro.plateau_around(p, 40_000, max_period=1000)
    assert (q["p"], q["q"]) == (7, 17)
    # the grid of the staircase test: 0.412175 unlocked, 0.4122 … 0.412325 at 7/17, 0.41235 not
    assert 0.412175 < q["f1_min"] < 0.4122 and 0.412325 < q["f1_max"] < 0.41235
    # just inside each edge still 7/17, just outside not (the bisection's own criterion,
    # re-run independently of it)
    w = q["width"]
    for f1, inside in ((q["f1_min"] + 0.01 * w, True), (q["f1_min"] - 0.01 * w, False),
                       (q["f1_max"] - 0.01 * w, True), (q["f1_max"] + 0.01 * w, False)):
        lock = ro.read_out(p.replace(f1=f1), 40_000, max_period=1000)["locked"]
        assert (lock == [7, 17]) is inside, f1
    assert ro.plateau_around(PDOParams(f1=0.2 + 2**0.5 / 1000), 40_000, max_period=1000) is None
