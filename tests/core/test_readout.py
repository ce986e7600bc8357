"""pdo_fmu.core.readout: the bit-stream estimators, gate by gate (docs/sensor.md)."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pdo_fmu.core import readout as r


def _square(f: float, n: int, phase: float = 0.3) -> np.ndarray:
    """sgn cos(2πfn + phase): a clean sampled oscillation of f cycles per sample."""
    k = np.arange(n)
    return np.where(np.cos(2 * np.pi * f * k + phase) >= 0, 1, -1).astype(np.int8)


def test_sincos_turns_is_cos_and_sin_to_a_few_ulp():
    t = np.random.default_rng(1).uniform(0.0, 1.0, 200_000)
    c, s = r.sincos_turns(t)
    assert np.abs(c - np.cos(2 * np.pi * t)).max() < 2e-15
    assert np.abs(s - np.sin(2 * np.pi * t)).max() < 2e-15
    # the quarter turns are exact (the reduction is exact, the polynomials give 1 and 0)
    c, s = r.sincos_turns([0.0, 0.25, 0.5, 0.75, 3.0])
    assert c.tolist() == [1.0, 0.0, -1.0, 0.0, 1.0]
    assert s.tolist() == [0.0, 1.0, 0.0, -1.0, 0.0]


def test_phase_turns_is_atan2_over_two_pi():
    rng = np.random.default_rng(2)
    worst = 0.0
    for y, x in rng.normal(size=(20_000, 2)) * 10.0 ** rng.uniform(-6, 6, (20_000, 2)):
        worst = max(worst, abs(r.phase_turns(y, x) - math.atan2(y, x) / (2 * math.pi)))
    assert worst < 3e-16
    # the axes are exact (the octant and quadrant are restored by exact operations)
    assert [r.phase_turns(0, 1), r.phase_turns(1, 0), r.phase_turns(-1, 0),
            r.phase_turns(0, 0)] == [0.0, 0.25, -0.25, 0.0]
    assert abs(r.phase_turns(1, 1) - 0.125) < 1e-16
    assert r.phase_turns(0.0, -1.0) == 0.5


def _phasor_loop(bits, f_ref):
    """gate_phasor as a scalar loop (the order of operations a C mirror runs)."""
    re = im = 0.0
    for j, b in enumerate(bits):
        c, s = r.sincos_turns(f_ref * float(j))
        re = re + float(b) * float(c)
        im = im + -(float(b) * float(s))
    return re, im


def test_gate_phasor_sums_in_sample_order_bit_for_bit():
    bits = _square(0.1900585, 777)
    for f_ref in (0.19, 0.1900585, 0.4117647):
        assert r.gate_phasor(bits, f_ref) == _phasor_loop(bits, f_ref)


def test_counts_of_consecutive_gates_add_up_and_stay_within_one():
    rng = np.random.default_rng(3)
    for f in rng.uniform(0.01, 0.49, 40):
        bits = _square(f, 20_000, rng.uniform(0, 2 * np.pi))
        total, last, pairs_total = 0, 0, 0
        for g in bits.reshape(20, 1000):
            changes, pairs, last = r.count_gate(g, last)
            total, pairs_total = total + changes, pairs_total + pairs
        whole, pairs_whole, _ = r.count_gate(bits)
        assert (total, pairs_total) == (whole, pairs_whole) == (total, 19_999)
        # a half-cycle boundary falls between two samples at most once (f < ½): the count
        # over P pairs is 2fP to within one
        assert abs(r.count_frequency(total, pairs_total) - f) < 1 / (2 * pairs_total)
    assert r.count_run(bits, 1000).shape == (20,)


@pytest.mark.parametrize("f", [0.0237, 0.15, 0.1900585, 0.4117, 0.48])
def test_demodulation_is_far_finer_than_counting(f):
    bits = _square(f, 200_000)
    freq, valid = r.demod_run(bits, 2000)
    assert valid.all()
    # phases of successive gates telescope: the mean over the run is the phase advance over
    # 2·10⁵ samples, whose 1-bit error is ~1/N per gate phase (harmonic leakage), not
    # 1/(2·2000) per gate as for counting; measured ≤ 4e-9, bound 1e-7
    assert abs(freq.mean() - f) < 1e-7
    assert abs(freq[0] - f) < 1e-5  # acquisition: the split of one gate


def test_demodulation_flags_a_latched_gate_and_a_jump_and_reacquires():
    const = np.ones(100, dtype=np.int8)
    f, ok, state = r.demod_gate(const)
    assert not ok and state == r.DemodState()
    a, b = _square(0.2, 1000), _square(0.3, 1000)
    f, ok, state = r.demod_gate(a)
    assert ok and state.gates == 1 and abs(f - 0.2) < 1e-5
    f, ok, state = r.demod_gate(b, state)  # far outside the capture range ¼/N
    assert not ok and state.gates == 0
    f, ok, state = r.demod_gate(b, state)
    assert ok and abs(f - 0.3) < 1e-5


def test_constant_gates_after_acquisition_are_invalid_and_reacquire():
    # f_ref·N = 4.758 is within ¼ of 5: constant bits have a small non-zero phasor whose
    # phase repeats gate after gate, and the phase advance alone would read
    # f = round(f_ref·N)/N = 0.3125 "valid"; no sign change is no oscillation (invalid,
    # f = 0, and the next gate acquires: docs/sensor.md, "The estimators")
    f_ref, n = 0.29737396, 16
    for level in (1, -1):
        const = np.full(n, level, dtype=np.int8)
        re, im = r.gate_phasor(const, f_ref)
        assert math.hypot(re, im) > 0.5  # not X = 0: the phasor does not flag them
        state = r.DemodState(f_ref, r.phase_turns(im, re), 3)
        for _ in range(4):
            f, ok, state = r.demod_gate(const, state)
            assert (f, ok, state) == (0.0, False, r.DemodState())
    # acquired on the oscillation, then latched: every constant gate invalid, f = 0
    bits = np.concatenate([_square(f_ref, 4 * n), np.full(10 * n, -1, dtype=np.int8)])
    f, valid = r.demod_run(bits, n)
    assert valid[:4].all() and not valid[4:].any() and not f[4:].any()
    # and a gate that oscillates again after the latch acquires again
    f, ok, state = r.demod_gate(_square(f_ref, n), r.DemodState())
    assert ok and state.gates == 1


@given(f_ref=st.floats(1e-3, 0.499), n=st.integers(r.MIN_GATE, 4000),
       phase=st.floats(-0.5, 0.5), gates=st.integers(0, 10**6), level=st.sampled_from([1, -1]))
def test_a_gate_without_a_sign_change_is_never_valid(f_ref, n, phase, gates, level):
    f, ok, state = r.demod_gate(np.full(n, level, dtype=np.int8),
                                r.DemodState(f_ref if gates else 0.0, phase if gates else 0.0,
                                             gates))
    assert (f, ok, state) == (0.0, False, r.DemodState())


def test_bad_gates_are_refused_naming_the_parameter():
    with pytest.raises(ValueError, match="bits"):
        r.count_gate([1, -1])
    with pytest.raises(ValueError, match="-1 and \\+1"):
        r.count_gate([1, 0, 1, -1])
    with pytest.raises(ValueError, match="last_bit"):
        r.count_gate([1, -1, 1, -1], 2)
    with pytest.raises(ValueError, match="gate = 3"):
        r.count_run(np.ones(10), 3)
    with pytest.raises(ValueError, match="gate = 20"):
        r.demod_run(np.ones(10), 20)
