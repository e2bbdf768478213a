"""Checking one table of a document against its fields (:mod:`.schema`).

:class:`_Checker` holds the name of the document (`source`) for its errors;
each check returns the value normalised (floats, lists) or raises
:class:`ModelFileError` naming the key and what was expected.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from .schema import MAX_MODES, Field, ModelFileError


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return f"a boolean ({str(v).lower()})"
    if isinstance(v, str):
        return f"a string ({v!r})"
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, list):
        return "an array"
    return f"{type(v).__name__} {v!r}"


class _Checker:
    """Checks of keys and values; `source` names the document in errors."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, problem: str, expected: str = "") -> None:
        raise ModelFileError(self.source, key, problem, expected)

    def table(self, key: str, value: Any) -> dict:
        if not isinstance(value, Mapping):
            self.fail(key, f"got {_type_name(value)}", "a table")
        return dict(value)

    def check_keys(self, key: str, table: Mapping, fields: Mapping[str, Field]) -> None:
        for k in table:
            if k not in fields:
                prefix = f"{key}.{k}" if key else k
                self.fail(prefix, "unknown key", "one of " + ", ".join(fields))
        for k, f in fields.items():
            if f.required and k not in table:
                self.fail(f"{key}.{k}" if key else k, "missing", self.describe(f))

    @staticmethod
    def describe(f: Field) -> str:
        unit = f" [{f.unit}]" if f.unit else ""
        return {
            "number": "a finite number" + unit,
            "int": "a whole number >= 0",
            "whole": "a whole number >= 1",
            "positive": "a positive number" + unit,
            "accuracy": ("a relative accuracy in [1e-8, 1), e.g. 1e-3 (0.1 % of each signal's range; for a fixed "
                         "step give dt instead)"),
            "non_negative": "a number >= 0" + unit,
            "count": f"a whole number from 0 to {MAX_MODES}",
            "str": "a string",
            "vector2": "an array of 2 numbers" + unit,
            "ratio": "a number >= 0 or an array of numbers >= 0",
            "float_list": "an array of numbers",
            "table": "a table",
            "bool": "true or false",
        }[f.kind]

    # -- one check per kind of field: (key, value, expected) → the value ----

    def _bounded(self, key: str, v: Any, expected: str, kind: str) -> float:
        if not _is_number(v):
            self.fail(key, f"got {_type_name(v)}", expected)
        x = float(v)
        if not math.isfinite(x) or (kind in ("positive", "accuracy") and x <= 0) or (kind == "non_negative" and x < 0):
            self.fail(key, f"got {x!r}", expected)
        return x

    def _number(self, key: str, v: Any, expected: str) -> float:
        if not _is_number(v) or not math.isfinite(float(v)):
            self.fail(key, f"got {_type_name(v)}", expected)
        return float(v)

    def _int(self, key: str, v: Any, expected: str, low: int = 0) -> int:
        if not isinstance(v, int) or isinstance(v, bool):
            self.fail(key, f"got {_type_name(v)}", expected)
        if v < low:
            self.fail(key, f"got {v}", expected)
        return int(v)

    def _whole(self, key: str, v: Any, expected: str) -> int:
        # the type here; the range is the settings object's check (its own message)
        return self._int(key, v, expected, -2**63)

    def _count(self, key: str, v: Any, expected: str) -> int:
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= MAX_MODES:
            self.fail(key, f"got {_type_name(v)}", expected)
        return int(v)

    def _bool(self, key: str, v: Any, expected: str) -> bool:
        if not isinstance(v, bool):
            self.fail(key, f"got {_type_name(v)}", expected)
        return v

    def _str(self, key: str, v: Any, expected: str) -> str:
        if not isinstance(v, str):
            self.fail(key, f"got {_type_name(v)}", expected)
        return v

    def _vector2(self, key: str, v: Any, expected: str) -> list[float]:
        if not isinstance(v, (list, tuple)) or len(v) != 2 or not all(_is_number(x) for x in v):
            self.fail(key, f"got {_type_name(v)}", expected)
        out = [float(x) for x in v]
        if not all(math.isfinite(x) for x in out):
            self.fail(key, f"got {out!r}", "finite numbers")
        return out

    def _ratio(self, key: str, v: Any, expected: str) -> float | list[float]:
        items = v if isinstance(v, (list, tuple)) else [v]
        for j, x in enumerate(items):
            k = f"{key}[{j}]" if isinstance(v, (list, tuple)) else key
            if not _is_number(x) or not math.isfinite(float(x)) or float(x) < 0:
                self.fail(k, f"got {_type_name(x)}", "a number >= 0")
        return [float(x) for x in v] if isinstance(v, (list, tuple)) else float(v)

    def _float_list(self, key: str, v: Any, expected: str) -> list[float]:
        if not isinstance(v, (list, tuple)):
            self.fail(key, f"got {_type_name(v)}", expected)
        for j, x in enumerate(v):
            if not _is_number(x) or not math.isfinite(float(x)):
                self.fail(f"{key}[{j}]", f"got {_type_name(x)}", "a finite number")
        return [float(x) for x in v]

    def value(self, key: str, v: Any, f: Field) -> Any:
        expected = self.describe(f)
        kind = f.kind
        if kind in ("positive", "accuracy", "non_negative"):
            return self._bounded(key, v, expected, kind)
        check = {"number": self._number, "int": self._int, "whole": self._whole, "count": self._count, "str": self._str,
                 "vector2": self._vector2, "ratio": self._ratio, "float_list": self._float_list, "bool": self._bool}.get(kind)
        if check is None:
            raise AssertionError(kind)
        return check(key, v, expected)

    def fields(self, key: str, table: Mapping, fields: Mapping[str, Field], skip=()) -> dict:
        self.check_keys(key, table, fields)
        out = {}
        for k, f in fields.items():
            if k in skip or f.kind == "table":
                continue
            if k in table:
                out[k] = self.value(f"{key}.{k}" if key else k, table[k], f)
            elif f.default is not None:
                out[k] = list(f.default) if isinstance(f.default, tuple) else f.default
        return out
