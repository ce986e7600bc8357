"""SI ↔ dimensionless conversion (pdo_fmu.physics.units), eq. (3), against a hand calculation.

Silicon cantilever: l = 200 µm, b = 20 µm, h = 2 µm, E = 169 GPa, ρ = 2330 kg/m³,
Q₁ = 1000, sampled at fs = 1 MHz, pulses of 10 µN for 0.1 µs (P = 1e−12 N·s).
By hand (calculator, 6 digits):
  A  = b h = 4.0e−11 m²,  I = b h³/12 = 1.33333e−23 m⁴
  EI = 2.25333e−12 N·m², ρA = 9.32e−8 kg/m,  ρA/EI = 41361.0 s²/m⁴
  T  = l²√(ρA/EI) = 4e−8 m² × 203.374 s/m² = 8.13496e−6 s
  f₁ = Ω₁²/(2πT) = 3.51602/(2π × 8.13496e−6 s) = 68 788.5 Hz  (the textbook
       1.8751²/(2π l²)·√(EI/ρA) for the fundamental of a cantilever)
  γ  = Ω₁²/Q₁ = 3.51602e−3;  Ts = 1/(fs T) = 0.122926;  f₁Ts-ratio ≈ 68 788.5/1e6
  F₀ = P l²/(EI·T) = 1e−12 × 4e−8/(2.25333e−12 × 8.13496e−6) = 2.18213e−3
"""

import math
import subprocess
import sys

import pytest

from pdo_fmu.physics.units import PhysicalBeam

SI = dict(length=200e-6, width=20e-6, thickness=2e-6, youngs_modulus=169e9, density=2330.0)


def test_silicon_cantilever_matches_the_hand_calculation():
    beam = PhysicalBeam(**SI, q_factor=1000.0)
    assert beam.inertia == pytest.approx(1.33333e-23, rel=1e-5)
    assert beam.bending_stiffness == pytest.approx(2.25333e-12, rel=1e-5)
    assert beam.mass_per_length == pytest.approx(9.32e-8, rel=1e-12)
    assert beam.time_scale == pytest.approx(8.13496e-6, rel=1e-5)
    assert beam.natural_frequencies_hz(1)[0] == pytest.approx(68788.5, rel=1e-5)
    assert beam.gamma == pytest.approx(3.51602e-3, rel=1e-5)
    p = beam.pdo_params(1e6, force=10e-6, pulse_duration=0.1e-6)
    assert p.Ts == pytest.approx(0.122926, rel=1e-5)
    assert p.F0 == pytest.approx(2.18213e-3, rel=1e-5)
    # the sample ratio is the damped mode-1 frequency over the sampling frequency
    assert p.f1 == pytest.approx(68788.5 / 1e6 * math.sqrt(1 - p.rho[0] ** 2), rel=1e-5)


def test_damping_coefficient_by_hand():
    # c = 1e−6 N·s/m²: γ = c l²/√(ρA·EI) = 1e−6 × 4e−8 / √(9.32e−8 × 2.25333e−12)
    #   = 4e−14 / 4.58270e−10 = 8.72849e−5
    assert PhysicalBeam(**SI, damping=1e-6).gamma == pytest.approx(8.72849e-5, rel=1e-5)


def test_damping_coefficient_and_q_factor_agree():
    # ρ₁ = γ/(2Ω₁²) = 1/(2Q₁): give c for Q₁ = 500 and get the same γ back
    q = PhysicalBeam(**SI, q_factor=500.0)
    c = q.gamma * math.sqrt(q.mass_per_length * q.bending_stiffness) / q.length**2
    assert PhysicalBeam(**SI, damping=c).gamma == pytest.approx(q.gamma, rel=1e-13)


def test_results_convert_back():
    beam = PhysicalBeam(**SI, q_factor=1000.0)
    assert beam.to_metres(0.4) == pytest.approx(80e-6)  # u = w/l
    assert beam.to_seconds(beam.to_tau(3e-3)) == pytest.approx(3e-3, rel=1e-15)


@pytest.mark.parametrize(("kw", "text"), [
    ({"length": -1.0}, "length = -1.0 is invalid: allowed 0 < length"),
    ({"q_factor": 0.3}, "q_factor = 0.3 is invalid: allowed 0.5 < q_factor"),
    ({"q_factor": None}, "allowed exactly one of them"),
    ({"damping": 1e-6}, "allowed exactly one of them"),
])
def test_bad_values(kw, text):
    args = SI | {"q_factor": 1000.0} | kw
    with pytest.raises(ValueError, match=text):
        PhysicalBeam(**args)


def test_cli_accepts_a_physical_beam_and_reports_si_results():
    import json

    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "map", "--length", "200e-6",
                        "--width", "20e-6", "--thickness", "2e-6", "--E", "169e9",
                        "--density", "2330", "--Q", "1000", "--fs", "1e6", "--impulse",
                        "1e-12", "--steps", "20000", "--json"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["params"]["Ts"] == pytest.approx(0.122926, rel=1e-5)
    assert s["si"]["natural_frequencies_Hz"][0] == pytest.approx(68788.5, rel=1e-5)
    assert s["si"]["amplitudes_m"][0] == pytest.approx(s["amplitudes"][0] * 200e-6, rel=1e-12)
    bad = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "map", "--length", "2e-4",
                          "--gamma", "0.1"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "needs --length, --width" in bad.stderr
