"""Small-array helpers for stacks of 3-vectors ``(..., 3)``.

numpy's general ``cross`` and ``linalg.norm`` cost several microseconds of Python overhead on
arrays of two or three vectors; these do the same arithmetic directly, which matters on the
per-step paths of the environments and policies.
"""

from __future__ import annotations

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
