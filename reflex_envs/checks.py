"""Argument checks shared by the whole package, one style for every entry point.

Each check returns the value in its canonical type (``float``, ``int``, a tuple, a float64
array) or raises ``TypeError`` (wrong kind: a string, None, a bool where a number is asked for)
or ``ValueError`` (right kind, value not allowed), naming the argument, the value it got and
what is allowed. Nothing is coerced silently: ``1.9`` is not an index, ``"1.0"`` is not a
number, ``True`` is neither.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Sequence
from numbers import Integral, Real
from typing import Any

import numpy as np

REAL_KINDS = "iuf"
"""NumPy dtype kinds of a real numeric array (signed, unsigned integers, floats)."""


def _describe(low: float, high: float, low_open: bool, high_open: bool) -> str:
    """'finite', '> 0', '<= 3', 'in [0, 3]', ... for the error messages."""
    has_low, has_high = low > -math.inf, high < math.inf
    if has_low and has_high:
        return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    if has_low:
        return f"{'>' if low_open else '>='} {low:g}"
    if has_high:
        return f"{'<' if high_open else '<='} {high:g}"
    return "finite"


def _is_real(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool | np.bool_)


def check_number(
    name: str,
    value: Any,
    *,
    low: float = -math.inf,
    high: float = math.inf,
    low_open: bool = False,
    high_open: bool = False,
    allow_inf: bool = False,
) -> float:
    """``value`` as a float: a real number (not a bool or a string), not NaN, finite unless
    ``allow_inf``, within ``[low, high]`` (``low_open``/``high_open`` exclude the end)."""
    if not _is_real(value):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__} {value!r}")
    try:
        x = float(value)
    except OverflowError:
        raise ValueError(f"{name} must be {_describe(low, high, low_open, high_open)}, "
                         f"got {value!r} (beyond float range)") from None  # fmt: skip
    inside = (x > low if low_open else x >= low) and (x < high if high_open else x <= high)
    if math.isnan(x) or (math.isinf(x) and not allow_inf) or not inside:
        allowed = _describe(low, high, low_open, high_open)
        if allow_inf and allowed != "finite":
            allowed += " (inf allowed)"
        raise ValueError(f"{name} must be {allowed}, got {value!r}")
    return x


def check_positive(name: str, value: Any, *, high: float = math.inf) -> float:
    """A finite number > 0 (and <= ``high``)."""
    return check_number(name, value, low=0.0, low_open=True, high=high)


def check_non_negative(name: str, value: Any, *, high: float = math.inf) -> float:
    """A finite number >= 0 (and <= ``high``)."""
    return check_number(name, value, low=0.0, high=high)


def check_probability(name: str, value: Any) -> float:
    """A probability in [0, 1]."""
    return check_number(name, value, low=0.0, high=1.0)


def check_int(name: str, value: Any, *, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an int: an integer type (Python or NumPy; not a bool, a float or a string)
    within ``[low, high]``."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, Integral):
        raise TypeError(f"{name} must be an integer, got {type(value).__name__} {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        lo = -math.inf if low is None else low
        hi = math.inf if high is None else high
        raise ValueError(f"{name} must be an integer {_describe(lo, hi, False, False)}, "
                         f"got {value!r}")  # fmt: skip
    return int(value)


def check_choice(name: str, value: Any, choices: Collection[Any]) -> Any:
    """``value`` if it is one of ``choices`` (compared by equality; strings only match strings)."""
    if not any(type(value) is type(c) and value == c for c in choices):
        valid = ", ".join(str(c) for c in choices)
        raise ValueError(f"unknown {name} {value!r}; valid: {valid}")
    return value


def check_sequence(name: str, value: Any) -> tuple[Any, ...]:
    """A non-empty list or tuple (or other non-string sequence) as a tuple."""
    if isinstance(value, str | bytes) or not isinstance(value, Sequence | np.ndarray):
        raise TypeError(f"{name} must be a list or tuple, got {type(value).__name__} {value!r}")
    items = tuple(value)
    if not items:
        raise ValueError(f"{name} must not be empty")
    return items


def check_index_tuple(name: str, value: Any, *, size: int) -> tuple[int, ...]:
    """A non-empty sequence of distinct integer indices in ``0 .. size - 1``, as a tuple."""
    items = check_sequence(name, value)
    indices = tuple(check_int(f"{name}[{i}]", v, low=0, high=size - 1) for i, v in enumerate(items))
    if len(set(indices)) != len(indices):
        raise ValueError(f"{name} must not repeat an index, got {indices}")
    return indices


def as_real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float64 array, from a real numeric array or nested sequence of numbers.

    Bool, complex, string and object entries are a TypeError (no silent cast: ``"0.5"`` is not
    0.5, ``True`` is not 1, ``1 + 2j`` is not 1); a number beyond float64's range (``10**400``)
    is a ValueError. A ragged nesting is a ValueError. NaN and inf pass: check them where they
    matter.
    """
    try:
        raw = np.asarray(value)
    except ValueError as exc:  # ragged nesting
        raise ValueError(f"{name} must be a rectangular numeric array: {exc}") from None
    if raw.dtype.kind in REAL_KINDS:
        return raw.astype(np.float64, copy=False)
    if raw.dtype.kind == "O" and all(_is_real(v) for v in raw.flat):
        try:
            return np.array([float(v) for v in raw.flat], dtype=np.float64).reshape(raw.shape)
        except OverflowError:
            raise ValueError(
                f"{name} has an entry beyond float64's range (|x| > 1.8e308)"
            ) from None
    kind = {"b": "bool", "c": "complex", "U": "string", "S": "bytes", "O": "object"}
    raise TypeError(
        f"{name} must be a real numeric array (integer or float entries), got "
        f"{kind.get(raw.dtype.kind, str(raw.dtype))} entries ({raw.dtype})"
    )
