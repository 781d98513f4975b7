"""Small-array helpers for stacks of 3-vectors ``(..., 3)``.

numpy's general ``cross`` and ``linalg.norm`` cost several microseconds of Python overhead on
arrays of two or three vectors; these do the same arithmetic directly, which matters on the
per-step paths of the environments and policies.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

_NEXT = np.array([1, 2, 0])
_PREV = np.array([2, 0, 1])


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product, shape ``(...)``."""
    return (a * b).sum(axis=-1)


def norm(a: np.ndarray) -> np.ndarray:
    """Row-wise Euclidean norm, shape ``(...)``."""
    return np.sqrt((a * a).sum(axis=-1))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product a x b, shape ``(..., 3)``."""
    return a[..., _NEXT] * b[..., _PREV] - a[..., _PREV] * b[..., _NEXT]


# Plain-float forms for single 3-vectors (tuples or lists), for the per-step paths on two or
# three fingertips: the same arithmetic as the array forms above, bit for bit (numpy sums
# short rows in order, starting from +0.0, so that a row of -0.0 sums to +0.0).
Vec3 = tuple[float, float, float] | list[float]
"""One 3-vector of Python floats."""


def divide(a: float, b: float) -> float:
    """a / b as numpy divides two float64 values (inf or NaN, with numpy's warning, for b == 0
    where Python raises ZeroDivisionError)."""
    return a / b if b != 0.0 else float(np.divide(a, b))


def dot3(a: Vec3, b: Vec3) -> float:
    """a . b, as :func:`dot` of one row. Per-row loops on the per-step paths may write this sum
    out, ``0.0 + ax * bx + ay * by + az * bz`` (the same arithmetic), to save the call."""
    return 0.0 + a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def total(values: Sequence[float]) -> float:
    """The sum of m floats, as numpy's ``sum`` of the vector: in order from +0.0 for m < 8,
    numpy's own sum from m = 8 on (it sums 8 or more contiguous values pairwise; the column
    sums of :func:`sum_rows` stay in order for any m)."""
    if len(values) >= 8:
        return float(np.sum(values))
    s = 0.0
    for v in values:
        s += v
    return s


def sum_rows(rows: Sequence[Vec3]) -> list[float]:
    """The column sums of m rows of 3, as numpy's ``sum(axis=0)`` of an (m, 3) array (which
    adds the rows in order, from +0.0, for any m)."""
    x = y = z = 0.0
    for a, b, c in rows:
        x += a
        y += b
        z += c
    return [x, y, z]


def mean_row(rows: Sequence[Vec3]) -> list[float]:
    """The mean of m rows of 3, as numpy's ``mean(axis=0)`` of an (m, 3) array (the column sums
    of :func:`sum_rows`, each divided by m)."""
    m = len(rows)
    x, y, z = sum_rows(rows)
    return [x / m, y / m, z / m]
