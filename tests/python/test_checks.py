"""The shared argument checks: a bool is never a number, numpy scalars are, and every refusal
names the argument, the value and what would do."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexarm import _checks as c


@pytest.mark.parametrize("value", [3, np.int64(3), np.int32(3)])
def test_whole_numbers_of_either_kind_pass(value):
    assert c.whole_number("n", value) == 3 and type(c.whole_number("n", value)) is int


@pytest.mark.parametrize("value", [True, 3.0, "3", None, 0, -1, np.float64(3.0)])
def test_not_a_whole_number_at_least_one_is_refused_by_name(value):
    with pytest.raises(ValueError, match=r"^n = .* is invalid: expected a whole number >= 1$"):
        c.whole_number("n", value)


def test_a_minimum_and_a_description_of_the_expected_value():
    assert c.whole_number("delay", 0, 0) == 0
    with pytest.raises(ValueError, match=r"^size = 8 is invalid: expected pixels >= 16$"):
        c.whole_number("size", 8, 16, "pixels >= 16")


@pytest.mark.parametrize("value", [0.5, 2, np.float32(0.5), np.int8(2)])
def test_positive_numbers_pass_as_floats(value):
    assert c.positive_number("h", value) == float(value) and type(c.positive_number("h", value)) is float


@pytest.mark.parametrize("value", [True, False, 0, -1.0, math.inf, math.nan, "1", None, [1.0]])
def test_not_a_positive_finite_number_is_refused(value):
    with pytest.raises(ValueError, match=r"^h = .* is invalid: expected a positive finite number$"):
        c.positive_number("h", value)
    assert c.positive_number("h", None, allow_none=True) is None


def test_finite_numbers_with_and_without_a_minimum():
    assert c.finite_number("x", -2) == -2.0
    assert c.finite_number("r", 0, 0) == 0.0
    with pytest.raises(ValueError, match=r"^r = -0.1 is invalid: expected a finite number >= 0$"):
        c.finite_number("r", -0.1, 0)
    for bad in (True, math.nan, -math.inf):
        with pytest.raises(ValueError, match="x = "):
            c.finite_number("x", bad)
    assert c.is_real(np.float64(1.0)) and not c.is_real(True) and not c.is_real(1 + 0j)
