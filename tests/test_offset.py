"""The comparator offset y₀ (issue #12): bₙ = sgn(u(ξs, τₙ) − y₀), sgn(0) = +1."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from issue12_reference import map_true_state, shifted_loop

from pdo_fmu.core.modes import cantilever_roots, mode_shapes
from pdo_fmu.physics.params import PDOParams
from pdo_fmu.physics.pdo_map import _stack, iterate_map, iterate_map_batch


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
