"""Bitstream analysis (pdo_fmu.studies.bitstream): spectrum, aliases, limit-cycle period."""

import json
import subprocess
import sys

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map
from pdo_fmu.studies.bitstream import alias, bit_period, spectrum


def test_alias_folds_into_half_a_cycle():
    assert alias([0.19, 1.1907, 0.8, 2.5, 3.0]).round(6).tolist() == [0.19, 0.1907, 0.2, 0.5, 0.0]


def test_period_of_synthetic_patterns():
    pattern = np.array([1, 1, -1, 1, -1, -1, -1])
    assert bit_period(np.tile(pattern, 300)) == 7
    assert bit_period(np.ones(100)) == 1
    rng = np.random.default_rng(0)
    assert bit_period(rng.choice([-1, 1], size=4000)) is None


def test_spectrum_of_a_square_wave():
    # a ±1 square wave of period 8 has its fundamental at 1/8 and odd harmonics 3/8;
    # Parseval: the density integrates to the variance (1 for ±1 with zero mean)
    bits = np.tile([1, 1, 1, 1, -1, -1, -1, -1], 4096)
    f, p = spectrum(bits)
    assert f[np.argmax(p)] == pytest.approx(1 / 8)
    assert np.sum(p) * f[1] == pytest.approx(1.0, rel=1e-3)
    third = p[np.argmin(np.abs(f - 3 / 8))] / p.max()
    # sampled square wave of period 8: DFT coefficients ∝ 1/sin(πk/8) for odd k
    assert third == pytest.approx(np.sin(np.pi / 8) ** 2 / np.sin(3 * np.pi / 8) ** 2, rel=1e-3)


@pytest.mark.parametrize(("f1", "x0", "mode"), [(0.19, [1e-3, 0.0], 1), (0.024, [0.0, 0.0], 2)])
def test_the_dominant_mode_is_the_strongest_line(f1, x0, mode):
    p = PDOParams(f1=f1, x0=x0)
    bits = iterate_map(p, 150_000).bits[-32768:]
    f, power = spectrum(bits)
    assert f[np.argmax(power)] == pytest.approx(alias(p.f)[mode - 1], abs=2 * f[1])


def naive_period(bits, pmax):
    """Independent reference: the shortest p with the text of the bits shifted by p equal."""
    text = "".join("+" if b > 0 else "-" for b in bits)
    return next((p for p in range(1, pmax + 1) if text[p:] == text[:-p]), None)


def test_papers_limit_cycles_are_periodic_in_the_bits():
    bits = iterate_map(PDOParams(f1=0.19), 150_000).bits[-30000:]
    period = bit_period(bits)
    assert period is not None and period == naive_period(bits, 15000)
    # a P-periodic sequence has its spectral lines at multiples of 1/P only; with a
    # segment of 16P the lines fall on bins, and the Hann window spreads each over ±1 bin
    segment = 16 * period
    f, power = spectrum(bits, segment=segment)
    strong = f[power > 1e-3 * power.max()]
    off = np.abs(strong * period - np.round(strong * period))
    assert strong.size > 3 and np.all(off <= 1.01 * period / segment)


def test_spectrum_command(tmp_path):
    r = subprocess.run([sys.executable, "-m", "pdo_fmu.cli", "spectrum", "--f1", "0.19",
                        "--steps", "60000", "--tail", "16384", "--out", str(tmp_path), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout.strip().splitlines()[-1])
    assert s["n_bits"] == 16384 and s["period"] == naive_period(
        iterate_map(PDOParams(f1=0.19), 60000).bits[-16384:], 8192)
    assert s["peak_frequencies"][0] == pytest.approx(0.19, abs=1e-3)
    assert (tmp_path / "spectrum.png").stat().st_size > 10_000
