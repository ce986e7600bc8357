"""The comparator offset y₀ (docs/model.md §10.3): bₙ = sgn(u(ξs, τₙ) − y₀), sgn(0) = +1."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from pdo_fmu.core.modes import cantilever_roots, mode_shapes
from pdo_fmu.physics.params import PDOParams
from pdo_fmu.physics.pdo_map import _stack, iterate_map, iterate_map_batch
from tests.reference.finite_pulse_loop import map_true_state, shifted_loop


def _hand(x0: float, y0: float, n: int) -> list[int]:
    """One mode at the tip, L = 0, σ = +1, γ = 0.005, f₁ = 0.19, by hand (scalars only)."""
    w0 = float(cantilever_roots(1)[0]) ** 2
    a = 0.0025
    wd = math.sqrt(w0 * w0 - a * a)
    ts = 2 * math.pi * 0.19 / wd
    psi = float(mode_shapes(1.0, 1)[0])  # ψ₁(1) = 2
    zeta = 1e-3 * psi / wd
    rot = math.exp(-a * ts) * cmath.exp(1j * wd * ts)
    z = complex(x0, -(a * x0) / wd)
    bits = [1 if psi * z.real - y0 >= 0 else -1]
    for _ in range(n):
        z = rot * z + 1j * zeta * bits[-1]
        bits.append(1 if psi * z.real - y0 >= 0 else -1)
    return bits


@pytest.mark.parametrize("x0, y0", [(1e-3, 0.0), (1e-3, 1.5e-3), (1e-3, -2.5e-3),
                                    (1e-4, 2e-4), (1e-3, 2e-3)])
def test_offset_bits_by_hand(x0, y0):
    p = PDOParams(n_modes=1, x0=[x0], offset=y0)
    assert iterate_map(p, 12).bits.tolist() == _hand(x0, y0, 12)


def test_offset_changes_the_first_bit_and_sgn_zero_is_plus_one():
    # u(ξs, τ₀) = ψ₁(1)·x₀ = 2e-3 exactly: y₀ just above flips b₀, y₀ equal keeps +1
    p = PDOParams(n_modes=1, x0=[1e-3])
    y = float(p.psi_s[0]) * 1e-3
    assert y == 2e-3
    assert iterate_map(p.replace(offset=y), 0).bits.tolist() == [1]
    assert iterate_map(p.replace(offset=math.nextafter(y, 1.0)), 0).bits.tolist() == [-1]
    assert iterate_map(p.replace(offset=-y), 0).bits.tolist() == [1]


def test_an_offset_beyond_the_reachable_deflection_latches_the_loop():
    # every bit −1: the constant pulse train holds the beam at a static deflection < y₀
    p = PDOParams(offset=0.05)
    tr = iterate_map(p, 2000)
    assert np.all(tr.bits == -1)


def test_offset_map_equals_the_reference_loop():
    p = PDOParams(offset=3e-4, n_modes=3, pulse_width=0.2, gamma=(0.005, 0.01, 0.02))
    tr = iterate_map(p, 400)
    x, xd = map_true_state(tr)
    rx, rxd, rbits = shifted_loop(p, 400)
    assert np.array_equal(tr.bits, rbits)
    assert np.abs(x - rx).max() < 1e-11 * np.abs(rx).max()


def test_zero_offset_takes_todays_path_and_mixed_batch_equals_single():
    assert "offset" not in _stack([PDOParams(offset=0.0)])
    ps = [PDOParams(offset=y) for y in (0.0, 1e-4, -5e-4)]
    res = iterate_map_batch(ps, 600, bits_last=100)
    for k, p in enumerate(ps):
        tr = iterate_map(p, 600)
        assert np.array_equal(res.bits_tail[:, k], tr.bits[-100:])
        assert np.array_equal(res.x[k], tr.x[-1])


def test_offset_is_validated():
    with pytest.raises(ValueError, match=r"offset = inf is invalid: allowed -1e\+150 <= "
                                         r"offset <= 1e\+150"):
        PDOParams(offset=float("inf"))


@pytest.mark.parametrize("kw", [dict(), dict(pulse_width=0.6), dict(L=1),
                                dict(gamma=(0.005, 0.05))])
def test_from_rest_the_loop_latches_exactly_above_the_latch_offset(kw):
    """(E8): from rest, |y₀| > R keeps every bit at −sgn y₀; just below R the loop starts."""
    from pdo_fmu.physics.energy import rest_latch_offset
    from pdo_fmu.physics.params import paper_params

    for f1 in (0.011, 0.09, 0.19, 0.33, 0.47):
        p = paper_params(f1).replace(**kw)
        r = rest_latch_offset(p, 20_000)
        ps = [p.replace(offset=s * r * k) for k in (0.999, 1.001) for s in (1, -1)]
        bits = iterate_map_batch(ps, 20_000, bits_last=20_001).bits_tail
        constant = [bool(np.all(bits[:, j] == bits[0, j])) for j in range(4)]
        assert constant == [False, False, True, True], (f1, kw)
        assert bits[0, 2] == -1 and bits[0, 3] == 1  # b = −sgn y₀


def test_latch_level_is_the_fixed_point_of_the_constant_bit_map():
    from pdo_fmu.physics.energy import latch_bits, latch_level

    p = PDOParams(n_modes=1, f1=0.19, pulse_width=0.3)
    tr = iterate_map(p.replace(offset=1.0), 80_000)  # far above: latched at b = −1
    assert np.all(tr.bits == -1)
    y_end = float(tr.y[-1])
    assert y_end == pytest.approx(-latch_level(p), rel=1e-9)
    # kick, one mode, γ → 0: Y = −(ζ/2)ψ(ξs)cot(πf)
    q = PDOParams(n_modes=1, f1=0.19, gamma=0.0)
    assert latch_level(q) == pytest.approx(-q.zeta[0] / 2 * 2.0 / math.tan(math.pi * q.f[0]),
                                           rel=1e-12)
    assert latch_bits(q) == [] and latch_bits(q.replace(offset=0.5)) == [-1]
    # σ = −1 (the paper's sign with eq. (8) as printed): Y > 0, both latched states exist
    assert latch_level(q.replace(sigma=-1)) > 0 and latch_bits(q.replace(sigma=-1)) == [1, -1]


@pytest.mark.slow
def test_a_running_oscillation_shrinks_as_eq_e9_and_stops_above_half():
    from pdo_fmu.physics.energy import offset_amplitude_factor
    from pdo_fmu.studies.sweep import STATES, offset_sweep

    f1 = np.linspace(0.071, 0.421, 6)
    fr = [0.0, 0.2, 0.3, 0.4, 0.6]
    res = offset_sweep(f1, PDOParams(), fr, [(0.0, 0.0)], 120_000)
    running = len(res.labels) - 1
    a0 = res.amplitude[0, running, :, 0]
    for k, q in enumerate(fr[1:4], start=1):
        assert np.all(res.state[k, running] == STATES.index("oscillating"))
        ratio = res.amplitude[k, running, :, 0] / a0
        assert np.median(ratio) == pytest.approx(float(offset_amplitude_factor(q)), abs=0.02)
    assert np.all(res.state[4, running] == STATES.index("latched"))  # q = 0.6 > ½
    # from rest: latched exactly where the offset exceeds R of (E8)
    assert np.array_equal(res.state[:, 0] == STATES.index("latched"),
                          res.offset > res.rest_latch[None])
    assert np.isnan(offset_amplitude_factor(0.51))
