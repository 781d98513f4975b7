"""Checks on what callers hand an environment: actions and keyword arguments."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces


def validate_action(action: object, space: spaces.Box) -> np.ndarray:
    """``action`` as a float64 array inside ``space``, or a ValueError that says what is wrong.

    NaN, inf and a wrong shape are errors; finite values outside the bounds are clipped to them
    (the documented behaviour of every reflex-envs environment). The caller's array is not modified.
    """
    try:
        a = np.array(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"action must be a numeric array of shape {space.shape}: {exc}") from None
    if a.shape != space.shape:
        raise ValueError(f"action must have shape {space.shape}, got {a.shape}")
    finite = np.isfinite(a)
    if not finite.all():
        where = [tuple(int(i) for i in idx) for idx in np.argwhere(~finite)[:5]]
        raise ValueError(f"action contains NaN or inf at index {', '.join(map(str, where))}")
    return np.minimum(np.maximum(a, space.low), space.high)  # np.clip, without its dispatch
