"""Argument checks shared by the Python layers: one rule for what counts as a number, one message form.

A number is a Python or numpy real scalar and never a bool (``True`` is an ``int`` to Python, and
``render_size=True`` is a mistake, not 1). Every refusal reads ``<name> = <value> is invalid:
expected <what>``, so that the user learns the argument, what was passed and what would do.
"""

from __future__ import annotations

import math
import numbers


def is_real(value) -> bool:
    """True for a real scalar (int, float, numpy integer or floating), False for a bool and anything else."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _refuse(name: str, value, expected: str):
    raise ValueError(f"{name} = {value!r} is invalid: expected {expected}")


def whole_number(name: str, value, minimum: int = 1, expected: str | None = None) -> int:
    """`value` as an int when it is a whole number (not a bool, not a float) >= `minimum`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        _refuse(name, value, expected or f"a whole number >= {minimum}")
    return int(value)


def positive_number(name: str, value, expected: str | None = None, allow_none: bool = False) -> float | None:
    """`value` as a float when it is a finite number > 0 (None passes through when `allow_none`)."""
    if value is None and allow_none:
        return None
    if not is_real(value) or not math.isfinite(value) or value <= 0:
        _refuse(name, value, expected or "a positive finite number")
    return float(value)


def finite_number(name: str, value, minimum: float | None = None, expected: str | None = None) -> float:
    """`value` as a float when it is finite (and >= `minimum` when given)."""
    if not is_real(value) or not math.isfinite(value) or (minimum is not None and value < minimum):
        _refuse(name, value, expected or ("a finite number" if minimum is None else f"a finite number >= {minimum:g}"))
    return float(value)
