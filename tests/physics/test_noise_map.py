"""Noise in the map (docs/model.md §11): parameters, seeds, streams, the wiring of each source.

The exact thermal increment and equipartition: tests/physics/test_noise_thermal.py; the
generator: tests/core/test_noise_generator.py; numpy loop = compiled kernel:
tests/physics/test_noise_kernel.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from pdo_fmu import PDOParams, iterate_map, iterate_map_batch
from pdo_fmu.core import noise
from pdo_fmu.core.limits import DEFAULTS, MAP_LIMITS
from pdo_fmu.physics import pdo_map

NOISY = dict(kT=1e-8, comparator_noise=2e-5, pulse_noise=0.05)


def same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


# ------------------------------------------------------------------ parameters
def test_defaults_are_noise_free_and_take_the_noise_free_loops():
    p = PDOParams()
    assert (p.kT, p.comparator_noise, p.pulse_noise, p.seed) == (
        DEFAULTS["kT"], DEFAULTS["comparator_noise"], DEFAULTS["pulse_noise"],
        DEFAULTS["seed"]) == (0.0, 0.0, 0.0, 0)
    assert not p.noisy
    c = pdo_map._stack([p, PDOParams(seed=9, pulse_width=0.2)])
    assert not any(k in c for k in pdo_map._NOISE_KEYS)
    # a seed alone changes nothing: the same bits and states as without it
    a, b = iterate_map(PDOParams(), 2000), iterate_map(PDOParams(seed=123), 2000)
    assert same(a.x, b.x) and same(a.bits, b.bits) and a.pulse is None


BAD = [
    ("kT", -1e-9, "0 <= kT <= 1e+100"), ("kT", float("nan"), "0 <= kT"),
    ("kT", float("inf"), "0 <= kT"), ("kT", 1e101, "kT <= 1e+100"), ("kT", "1", "0 <= kT"),
    ("comparator_noise", -1e-3, "0 <= comparator_noise <= 1e+150"),
    ("comparator_noise", float("nan"), "0 <= comparator_noise"),
    ("pulse_noise", -0.1, "0 <= pulse_noise <= 1"), ("pulse_noise", 1.5, "pulse_noise <= 1"),
    ("pulse_noise", True, "0 <= pulse_noise"),
    ("seed", -1, "0 <= seed <= 18446744073709551615"),
    ("seed", 2**64, "0 <= seed <= 18446744073709551615"), ("seed", 1.0, "an integer"),
    ("seed", True, "an integer"), ("seed", "3", "an integer"),
    ("F0", -1e-3, "0 <= F0 <= 1e+100"), ("F0", float("nan"), "0 <= F0"),
]


@pytest.mark.parametrize(("name", "value", "allowed"), BAD)
def test_bad_noise_values_are_refused_naming_parameter_value_and_range(name, value, allowed):
    with pytest.raises(ValueError) as err:
        PDOParams(**{name: value})
    msg = str(err.value)
    assert msg.startswith(f"{name} = {value!r} is invalid: allowed ") and allowed in msg


def test_limits_and_accepted_extremes():
    assert MAP_LIMITS["F0"].lo == 0.0 and not MAP_LIMITS["F0"].lo_open
    p = PDOParams(kT=1e100, comparator_noise=1e150, pulse_noise=1.0, seed=2**64 - 1, F0=0.0)
    assert (p.seed, p.F0) == (2**64 - 1, 0.0) and isinstance(p.seed, int)
    assert PDOParams(seed=np.uint64(2**64 - 1)).seed == 2**64 - 1  # numpy integers too
    assert PDOParams(kT=np.float32(0.5)).kT == 0.5


def test_replace_and_summary_carry_the_noise():
    p = PDOParams(seed=7, **NOISY)
    q = p.replace(f1=0.3)
    assert (q.kT, q.comparator_noise, q.pulse_noise, q.seed) == (1e-8, 2e-5, 0.05, 7)
    s = p.summary()
    assert {k: s[k] for k in ("kT", "comparator_noise", "pulse_noise", "seed")} == {
        "kT": 1e-8, "comparator_noise": 2e-5, "pulse_noise": 0.05, "seed": 7}


# ---------------------------------------------------------------------- seeds
def test_the_same_seed_replays_and_other_seeds_differ():
    p = PDOParams(seed=42, **NOISY)
    a, b = iterate_map(p, 5000), iterate_map(p, 5000)
    assert same(a.x, b.x) and same(a.v, b.v) and same(a.bits, b.bits)
    assert same(a.impulse, b.impulse)
    c = iterate_map(p.replace(seed=43), 5000)
    assert not np.array_equal(a.bits, c.bits) and np.all(a.x[1:] != c.x[1:])


def test_a_longer_run_starts_with_the_shorter_one():
    """Counter-based: the draws of sample n do not depend on the run's length or its
    chunking (the kernel computes them ahead per chunk, the loop in chunks of steps)."""
    p = PDOParams(seed=3, L=1, pulse_width=0.3, offset=1e-6, **NOISY)
    short, long_ = iterate_map(p, 777), iterate_map(p, 250_000)
    assert same(short.x, long_.x[:778]) and same(short.bits, long_.bits[:778])
    assert same(short.impulse, long_.impulse[:778])


def test_each_mode_has_its_own_stream():
    """Free beam: mode i's trajectory does not depend on how many modes run beside it,
    and a change of one mode's stream key leaves the others unchanged."""
    two = iterate_map(PDOParams(n_modes=2, F0=0.0, kT=1e-6, seed=8, x0=[0.0] * 2), 3000)
    three = iterate_map(PDOParams(n_modes=3, F0=0.0, kT=1e-6, seed=8, x0=[0.0] * 3), 3000)
    assert same(two.x, np.ascontiguousarray(three.x[:, :2]))
    assert same(two.v, np.ascontiguousarray(three.v[:, :2]))
    assert not np.allclose(three.x[:, 2], 0.0)


def test_sources_draw_from_separate_streams():
    """Turning one source on or off leaves the others' draws as they were."""
    base = dict(n_modes=2, F0=0.0, seed=21, x0=[0.0, 0.0])
    thermal = iterate_map(PDOParams(kT=1e-6, **base), 2000)
    both = iterate_map(PDOParams(kT=1e-6, comparator_noise=1e-3, pulse_noise=0.3, **base),
                       2000)
    assert same(thermal.x, both.x)  # F₀ = 0: no pulse reaches the beam; the bits may differ
    assert not np.array_equal(thermal.bits, both.bits)


# ----------------------------------------------------------- each source wired
def test_comparator_noise_is_added_before_the_offset():
    """bₙ = sgn((u(ξs, τₙ) + eₙ) − y₀), eₙ = comparator_noise·(the comparator stream's
    normal of sample n); open loop, so the bits do not feed back."""
    p = PDOParams(F0=0.0, comparator_noise=3e-4, offset=1e-4, seed=12, x0=[2e-4, 1e-4])
    tr = iterate_map(p, 3000)
    e = p.comparator_noise * noise.normals(12, noise.STREAM_COMPARATOR, np.arange(3001))
    want = np.where((tr.y + e) - p.offset >= 0.0, 1, -1)
    assert np.array_equal(tr.bits, want)
    assert 0.2 < np.mean(tr.bits > 0) < 0.8 and not np.array_equal(
        tr.bits, np.where(tr.y - p.offset >= 0.0, 1, -1))


def test_pulse_noise_scales_each_pulse():
    """Jₙ = −σF₀b₍ₙ₋L₋₁₎(1 + pulse_noise·gₙ), gₙ the pulse stream's normal of sample n, and
    the kick it gives is ζᵢ times that amplitude."""
    p = PDOParams(L=1, sigma=1, b_pre=1, pulse_noise=0.2, seed=31)
    tr = iterate_map(p, 3000)
    g = 1.0 + 0.2 * noise.normals(31, noise.STREAM_PULSE, np.arange(3001))
    delayed = np.concatenate([[0.0, 1.0], tr.bits[:-2]])  # b_{n−2}, b_pre before the start
    amp = delayed * g
    amp[0] = 0.0
    np.testing.assert_array_equal(tr.pulse, amp)
    np.testing.assert_array_equal(tr.impulse[1:], amp[1:] * (-p.sigma * p.F0))
    kick = (tr.x[1:] + 1j * tr.v[1:]) - (tr.x[:-1] + 1j * tr.v[:-1]) * p.rotation
    np.testing.assert_allclose(kick.imag, np.outer(amp[1:], p.zeta), rtol=0, atol=1e-15)
    np.testing.assert_allclose(kick.real, 0.0, atol=1e-16)
    np.testing.assert_array_equal(tr.v_pre(), tr.v - np.outer(amp, p.zeta))
    assert g.std() == pytest.approx(0.2, rel=0.1)


def test_pulse_noise_with_a_finite_pulse_keeps_each_pulses_amplitude():
    """The rest of a finite pulse at τₙ₊₁ carries the amplitude it started with at τₙ."""
    p = PDOParams(pulse_width=0.5, pulse_noise=0.3, seed=2, L=0)
    q = p.replace(pulse_noise=0.0)
    tr = iterate_map(p, 400)
    z = tr.x + 1j * tr.v
    step = z[1:] - z[:-1] * p.rotation  # = c·a_{n−1} + iζ·a_n (docs/model.md §10.1, a: amplitudes)
    want = np.outer(tr.pulse[:-1], q.pulse_correction) + 1j * np.outer(tr.pulse[1:], q.zeta)
    np.testing.assert_allclose(step, want, rtol=0, atol=1e-15)


def test_open_loop_runs_and_v_pre_is_v():
    p = PDOParams(F0=0.0)
    tr = iterate_map(p, 500)
    assert np.all(tr.impulse == 0.0) and np.all(p.zeta == 0.0)
    np.testing.assert_array_equal(tr.v_pre(), tr.v)
    # the free, lossy beam only decays: the map's contraction, nothing else
    r = np.hypot(tr.x, tr.v)
    np.testing.assert_allclose(r[-1], r[0] * p.alpha**500, rtol=1e-12)
    b = iterate_map_batch([p, p.replace(kT=1e-8, seed=1)], 500, record_last=1)
    assert np.isfinite(b.x).all()


def test_a_noisy_set_in_a_batch_is_the_set_alone():
    sets = [PDOParams(f1=f, seed=s, **NOISY) for s, f in enumerate((0.11, 0.19, 0.31))]
    whole = iterate_map_batch(sets, 2000, record_last=5)
    for k, p in enumerate(sets):
        alone = iterate_map_batch([p, p], 2000, record_last=5)  # B ≥ 2: no batch-of-one
        assert same(whole.x[k], alone.x[0]) and same(whole.bits_tail[:, k],
                                                     alone.bits_tail[:, 0])
    assert same(whole.x, iterate_map_batch(sets, 2000, record_last=5, workers=2).x)


def test_a_quiet_set_in_a_noisy_batch_keeps_its_values():
    """Sets without noise in a noisy batch get zero draws: the same values (the signs of
    zeros aside) and bits as in a noise-free batch."""
    quiet = [PDOParams(f1=f) for f in (0.13, 0.27)]
    mixed = iterate_map_batch(quiet + [PDOParams(seed=1, **NOISY)], 3000, record_last=50)
    ref = iterate_map_batch(quiet, 3000, record_last=50)
    assert np.array_equal(mixed.x[:2], ref.x) and np.array_equal(mixed.x_tail[:, :2],
                                                                 ref.x_tail)
    assert np.array_equal(mixed.bits_tail[:, :2], ref.bits_tail)


def test_thermal_noise_perturbs_a_running_loop_in_proportion():
    """The default loop (f₁ = 0.19) is locked to the sampling clock: a thermal energy far
    below its limit cycle's (E ≈ 1) moves the state but not the bits; kT = 10⁻⁴ of it
    slips a few per cent of the bits, and the amplitude stays within 2 %."""
    p = PDOParams(f1=0.19)
    quiet = iterate_map(p, 40000)
    cold, hot = (iterate_map(p.replace(kT=kT, seed=4), 40000) for kT in (1e-10, 1e-4))
    amp0 = 0.5 * np.ptp(quiet.x[-5000:, 0])
    for tr in (cold, hot):
        assert 0.5 * np.ptp(tr.x[-5000:, 0]) == pytest.approx(amp0, rel=0.02)
    assert np.all(cold.x[1:] != quiet.x[1:])
    assert np.array_equal(cold.bits, quiet.bits)
    slipped = np.mean(hot.bits[-5000:] != quiet.bits[-5000:])
    assert 0.005 < slipped < 0.2
