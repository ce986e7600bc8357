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


# ------------------------------- finite pulse, damping per mode, offset (model.md §10)
def test_one_quality_factor_per_mode_gives_one_gamma_per_mode():
    from pdo_fmu.core.modes import cantilever_roots

    beam = PhysicalBeam(**SI, q_factor=(1000.0, 3000.0))
    w2 = cantilever_roots(2) ** 2  # Ω₁² = 3.51602, Ω₂² = 22.0345
    assert beam.gamma == pytest.approx((3.51602e-3, 22.0345 / 3000.0), rel=1e-5)
    assert beam.gamma[1] == pytest.approx(w2[1] / 3000.0, rel=1e-15)
    p = beam.pdo_params(1e6, impulse=1e-12)
    assert p.gamma == beam.gamma and p.rho[1] == pytest.approx(1 / (2 * 3000.0), rel=1e-12)
    with pytest.raises(ValueError, match=r"q_factor\[2\] = 0\.2 is invalid: allowed 0\.5 < "):
        PhysicalBeam(**SI, q_factor=(1000.0, 0.2))
    with pytest.raises(ValueError, match=r"gamma = .* n_modes = 3"):
        beam.pdo_params(1e6, impulse=1e-12, n_modes=3)


def test_pulse_duration_is_a_finite_pulse_shorter_than_the_sampling_period():
    beam = PhysicalBeam(**SI, q_factor=1000.0)
    p = beam.pdo_params(1e6, impulse=1e-12, pulse_duration=0.25e-6)
    assert p.pulse_width == pytest.approx(0.25, rel=1e-12)  # δ = d·fs
    assert beam.pdo_params(1e6, impulse=1e-12).pulse_width == 0.0  # no duration: the kick
    q = beam.pdo_params(1e6, force=10e-6, pulse_duration=0.1e-6)  # P = 1e-12 N·s as before
    assert q.F0 == pytest.approx(2.18213e-3, rel=1e-5) and q.pulse_width == pytest.approx(0.1)
    for d in (1e-6, 2e-6):
        with pytest.raises(ValueError, match=r"pulse_duration = .* s is invalid with "
                                             r"sampling_frequency = 1000000\.0 Hz: allowed 0 <= "
                                             r"pulse_duration < 1/fs = 1e-06 s"):
            beam.pdo_params(1e6, impulse=1e-12, pulse_duration=d)


def test_impulse_and_force_together_are_refused():
    # before, --impulse with --force (and --pulse-duration) silently ignored the force
    beam = PhysicalBeam(**SI, q_factor=1000.0)
    for extra in ({}, {"pulse_duration": 0.1e-6}):
        with pytest.raises(ValueError, match=r"^force = 5e-06 N is invalid with impulse = "
                                             r"1e-12 N\*s: allowed one of them"):
            beam.pdo_params(1e6, impulse=1e-12, force=5e-6, **extra)


def test_validity_warnings_each_with_its_threshold():
    import warnings

    from pdo_fmu.physics.units import ModelValidityWarning

    beam = PhysicalBeam(**SI, q_factor=1000.0)
    p = beam.pdo_params(1e6, impulse=1e-12)
    # γ = 3.516e-3, Ts = 0.122926: 5 decay times 2/γ need N ≥ 5·2/(γTs) = 23 137 samples
    n_ok = math.ceil(5 * 2 / (p.gamma * p.Ts))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert beam.check_validity(p, n_steps=n_ok, tip_amplitude=0.049) == []
    with pytest.warns(ModelValidityWarning, match=r"covers 4\.978 decay times"):
        beam.check_validity(p, n_steps=n_ok - 100)
    with pytest.warns(ModelValidityWarning, match=r"tip amplitude 1\.02e-05 m is 0\.051 times the "
                                                  r"length 0\.0002 m, above 0\.05"):
        beam.check_validity(p, tip_amplitude=-0.051)
    # mode 2 rings at 431 090 Hz (T₂ = 2.3197 µs): 0.1 periods = 0.232 µs
    short = beam.pdo_params(1e6, impulse=1e-12, pulse_duration=0.23e-6)
    assert beam.check_validity(short, warn=False) == []
    long = beam.pdo_params(1e6, impulse=1e-12, pulse_duration=0.24e-6)
    with pytest.warns(ModelValidityWarning, match=r"0\.103 periods .* of mode 2, the highest"):
        beam.check_validity(long)
    one = beam.pdo_params(1e6, impulse=1e-12, pulse_duration=0.24e-6, n_modes=1)
    assert beam.check_validity(one, warn=False) == []  # mode 1: 0.017 periods


def test_cli_prints_the_validity_warnings_and_lists_them_in_json():
    import json

    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "map", "--length", "200e-6",
                        "--width", "20e-6", "--thickness", "2e-6", "--E", "169e9",
                        "--density", "2330", "--Q", "1000,3000", "--fs", "1e6", "--impulse",
                        "1e-14", "--pulse-duration", "0.5e-6", "--steps", "2000", "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["params"]["pulse_width"] == pytest.approx(0.5)
    assert s["si"]["q_factors"] == [1000.0, 3000.0] and len(s["params"]["gamma"]) == 2
    warned = s["si"]["warnings"]
    assert len(warned) == 2 and "periods" in warned[0] and "decay times" in warned[1]
    assert [t for t in r.stderr.splitlines() if t.startswith("warning: ")] == [
        f"warning: {t}" for t in warned]
    bad = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "map", "--length", "200e-6",
                          "--width", "20e-6", "--thickness", "2e-6", "--E", "169e9",
                          "--density", "2330", "--Q", "1000,3000,5000", "--fs", "1e6",
                          "--impulse", "1e-12"], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--Q = 1000,3000,5000 is invalid: allowed one quality " \
        "factor or one per mode (2 with --modes 2), not 3" in bad.stderr
