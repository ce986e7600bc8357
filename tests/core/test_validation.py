"""Shared parameter checks (pdo_fmu.core.validation): messages name parameter, value, range."""

import numpy as np
import pytest

from pdo_fmu.core.validation import check_choice, check_int, check_real, check_real_vector


def test_real_bounds_and_message():
    assert check_real("a", np.float32(0.5), 0, 1) == 0.5
    with pytest.raises(ValueError, match=r"^a = 1\.5 is invalid: allowed 0 <= a < 1 "):
        check_real("a", 1.5, 0, 1, hi_open=True)
    with pytest.raises(ValueError, match=r"^a = 0\.0 is invalid: allowed 0 < a"):
        check_real("a", 0.0, 0, None, lo_open=True)
    for bad in (float("nan"), float("inf"), True, "1", None, 1j):
        with pytest.raises(ValueError, match="a finite real number"):
            check_real("a", bad)


def test_integers_refuse_floats_and_bools():
    assert check_int("n", np.int64(3), 1, 5) == 3
    for bad in (3.0, True, "3", 7):
        with pytest.raises(ValueError, match=r"^n = .* is invalid: allowed 1 <= n <= 5"):
            check_int("n", bad, 1, 5)


def test_choices():
    assert check_choice("s", -1, (-1, 1)) == -1
    with pytest.raises(ValueError, match=r"^s = 0 is invalid: allowed one of -1, \+1"):
        check_choice("s", 0, (-1, 1))


def test_vectors_name_the_one_based_element():
    assert check_real_vector("x0", [1, 2.5], 2, 1e150) == (1.0, 2.5)
    with pytest.raises(ValueError, match=r"^x0\[2\] = nan is invalid"):
        check_real_vector("x0", [1.0, float("nan")], 2, 1e150)
    with pytest.raises(ValueError, match=r"x0 = \[1, 2, 3\] has 3 elements: allowed exactly 2"):
        check_real_vector("x0", [1, 2, 3], 2, 1e150)
    with pytest.raises(ValueError, match="x0 = 5 is invalid"):
        check_real_vector("x0", 5, 2, 1e150)
