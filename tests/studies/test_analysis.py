"""Trajectory read-outs (pdo_fmu.studies.analysis) and the deflection of eq. (4)."""

import numpy as np
import pytest

from pdo_fmu.core.modes import deflection
from pdo_fmu.studies.analysis import bit_string, dominant_mode, loop_state, steady_amplitude


def test_amplitude_is_half_peak_to_peak_of_the_tail():
    t = np.arange(1000)
    x = np.column_stack([np.where(t < 750, 5.0, 0.0) + 0.3 * np.sin(t), 0.1 * np.cos(t)])
    amp = steady_amplitude(x, tail=0.25)
    assert amp[0] == pytest.approx(0.3, rel=1e-3)  # the early offset is outside the tail
    assert amp[1] == pytest.approx(0.1, rel=1e-3)


def test_a_latched_constant_state_has_zero_amplitude():
    x = np.full((100, 2), [0.4, -0.2])  # √(x²+v²) would report 0.4 here
    assert np.all(steady_amplitude(x) == 0.0)
    assert loop_state([0.0, 0.0], [1e-3, 1e-4], np.ones(25)) == "latched"


def test_loop_state_and_dominant_mode():
    bits = np.array([1, -1] * 10)
    assert loop_state([0.5, 0.01], [1e-3, 1e-4], bits) == "oscillating"
    assert loop_state([2e-3, 1e-4], [1e-3, 1e-4], bits) == "chattering"
    assert dominant_mode([0.1, 0.3, 0.2]) == 2
    assert dominant_mode([0.1, 0.3, 0.2], "oscillating") == 2


@pytest.mark.parametrize("state", ["latched", "chattering"])
def test_a_loop_that_does_not_oscillate_has_no_dominant_mode(state):
    # a latched loop's amplitudes are 0 (argmax would say "mode 1"), a chattering
    # loop's are ζ-level wiggles: neither is a mode winning (docs/design.md §4)
    assert dominant_mode([0.0, 0.0], state) is None
    assert dominant_mode([2e-3, 1e-4], state) is None


def test_bad_tail_is_refused():
    with pytest.raises(ValueError, match=r"tail = 0 is invalid: allowed 0 < tail <= 1"):
        steady_amplitude(np.zeros((5, 2)), tail=0)


def test_bit_string():
    assert bit_string([1, -1, 0, 1]) == "+-0+"


def test_deflection_is_the_modal_sum_of_eq_4():
    # u(1) = Σ xᵢ ψᵢ(1) with ψᵢ(1) = 2(−1)ⁱ⁺¹ and u(0) = 0 (clamped)
    x = np.array([[0.3, 0.05, -0.01]])
    u = deflection(x, [0.0, 1.0])
    assert u.shape == (1, 2)
    assert u[0, 0] == pytest.approx(0.0, abs=1e-15)
    assert u[0, 1] == pytest.approx(2 * (0.3 - 0.05 - 0.01), rel=1e-12)
