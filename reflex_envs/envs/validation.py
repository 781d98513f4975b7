"""Checks on what callers hand an environment or a policy: actions, keyword arguments and
observations. Errors name the argument, the value and what is allowed (:mod:`reflex_envs.checks`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from gymnasium import spaces

from reflex_envs.checks import as_real_array, check_index_tuple, check_sequence
from reflex_envs.sim.objects import FAMILIES, PAPER_FAMILIES

PAPER_SIZES = 5
"""Sizes per paper family (``sizes`` indexes them, smallest first)."""
PREGRASP_ERROR_MAX = 3.0
"""Largest ``pregrasp_error`` [-]: at 3 the reach target of a cylinder is off by 2.1 radii and a
box turned by up to 1.8 rad, i.e. the fingertips may miss the object altogether; beyond it the
scale has no physical meaning left."""
MAX_EPISODE_SECONDS = 3600.0
"""Longest ``max_episode_seconds`` [s] (720,000 control steps)."""
MAX_FRAME_PX = 4096
"""Largest rendered frame side [px]; the offscreen buffer is sized to the request."""
_FLOAT32 = np.dtype(np.float32)
"""The entry dtype of :meth:`ObservationCheck.flat`'s fast path."""


def validate_action(action: object, space: spaces.Box) -> np.ndarray:
    """``action`` as a float64 array inside ``space``, or an error that says what is wrong.

    Only real numeric arrays are actions: bool, complex, string and object entries raise a
    TypeError. NaN, inf, a number beyond float64's range and a wrong shape raise a ValueError;
    finite values outside the bounds are clipped to them (the documented behaviour of every
    reflex-envs environment). The caller's array is not modified; a rejected action changes
    nothing (checked before any state or random draw is touched).
    """
    a = as_real_array("action", action)
    if a.shape != space.shape:
        raise ValueError(f"action must have shape {space.shape}, got {a.shape}")
    finite = np.isfinite(a)
    if not np.logical_and.reduce(finite, axis=None):  # = finite.all(), less dispatch
        where = [tuple(int(i) for i in idx) for idx in np.argwhere(~finite)[:5]]
        raise ValueError(f"action contains NaN or inf at index {', '.join(map(str, where))}")
    return np.minimum(np.maximum(a, space.low), space.high)  # np.clip, without its dispatch


def check_families(objects: Any) -> tuple[str, ...]:
    """``objects`` (a family name or a non-empty list of them) as a tuple of known families."""
    if isinstance(objects, str):
        return check_families((objects,))
    if isinstance(objects, bytes) or not isinstance(objects, Sequence | np.ndarray):
        raise TypeError(
            f"objects must be a family name or a list of them ({', '.join(FAMILIES)}), "
            f"got {type(objects).__name__} {objects!r}"
        )
    families = check_sequence("objects", objects)
    unknown = [f for f in families if not isinstance(f, str) or f not in FAMILIES]
    if unknown:
        raise ValueError(f"unknown object families {unknown}; valid: {', '.join(FAMILIES)}")
    return families


def check_sizes(sizes: Any, families: tuple[str, ...]) -> tuple[int, ...] | None:
    """``sizes``: None (all), or distinct integer indices 0-4 of the paper sizes; an error when
    none of ``families`` has paper sizes (superquadric and torus are drawn procedurally)."""
    if sizes is None:
        return None
    indices = check_index_tuple("sizes", sizes, size=PAPER_SIZES)
    if not set(families) & set(PAPER_FAMILIES):
        raise ValueError(
            f"sizes index the paper sizes of {', '.join(PAPER_FAMILIES)}; objects={families} "
            "has none (superquadric and torus sizes are drawn at random): pass sizes=None"
        )
    return indices


class ObservationCheck:
    """Checks an observation for the entries a policy reads, before it acts on any of them.

    Each entry must be a real numeric array of its space's shape, or of shape (n, *shape) for a
    batch of n >= 1 observations (the same n for every entry), and finite. A violation raises a
    ValueError (TypeError for a non-mapping or non-numeric entry) naming the entry; nothing of
    the policy's state has changed then.

    Args:
        space: The observation space (a ``Dict`` of ``Box``es).
        keys: The entries to check (the policy reads these); None for all.
        owner: Named in the error messages, e.g. ``"ReflexPolicy"``.
    """

    def __init__(
        self, space: spaces.Dict, keys: Sequence[str] | None = None, owner: str = "policy"
    ) -> None:
        if not isinstance(space, spaces.Dict):
            raise TypeError(f"{owner} needs a Dict observation space, got {space!r}")
        keys = tuple(space.spaces) if keys is None else tuple(keys)
        self.shapes = {k: tuple(space[k].shape) for k in keys}
        self.owner = owner
        self._items = tuple(self.shapes.items())

    def flat(self, observation: Any) -> np.ndarray | None:
        """The fast path for one observation as the envs give it: its entries concatenated in
        key order (each in C order) as one float64 vector, where every entry is a float32 array
        of exactly its space's shape and every value is finite; None otherwise (a batch,
        another type, a missing or non-finite entry): call the check itself then, which takes
        the batch or raises the error naming the entry."""
        if not isinstance(observation, dict):
            return None
        arrays = []
        for key, shape in self._items:
            a = observation.get(key)
            if type(a) is not np.ndarray or a.shape != shape or a.dtype != _FLOAT32:
                return None
            arrays.append(a.ravel())
        flat = np.concatenate(arrays, dtype=np.float64)
        # finite <=> the sum of squares is (float32 values cannot overflow it)
        return flat if math.isfinite(flat.dot(flat)) else None

    def __call__(self, observation: Any) -> tuple[dict[str, np.ndarray], int | None]:
        """The entries as float64 arrays, and the batch size (None for one observation)."""
        if not isinstance(observation, Mapping):
            raise TypeError(
                f"{self.owner} needs a dict observation, got {type(observation).__name__}"
            )
        missing = [k for k in self.shapes if k not in observation]
        if missing:
            raise ValueError(f"observation lacks {missing}; {self.owner} reads {list(self.shapes)}")
        arrays: dict[str, np.ndarray] = {}
        batch: list[int | None] = []
        for key, shape in self.shapes.items():
            name = f"observation[{key!r}]"
            a = as_real_array(name, observation[key])
            if a.shape == shape:
                batch.append(None)
            elif a.ndim == len(shape) + 1 and a.shape[1:] == shape:
                batch.append(a.shape[0])
            else:
                raise ValueError(
                    f"{name} must have shape {shape} or (n, {', '.join(map(str, shape))}) for a "
                    f"batch of n, got {a.shape}"
                )
            if batch[-1] != batch[0]:
                raise ValueError(
                    f"{name} is for {self._count(batch[-1])} but "
                    f"observation[{next(iter(self.shapes))!r}] for {self._count(batch[0])}"
                )
            arrays[key] = a
        if batch[0] == 0:
            raise ValueError(f"{self.owner} got a batch of 0 observations")
        if not np.isfinite(np.concatenate([a.ravel() for a in arrays.values()])).all():
            key = next(k for k, a in arrays.items() if not np.isfinite(a).all())
            where = tuple(int(i) for i in np.argwhere(~np.isfinite(arrays[key]))[0])
            raise ValueError(
                f"observation[{key!r}] is not finite at index {where}: {arrays[key][where]}"
            )
        return arrays, batch[0]

    @staticmethod
    def _count(batch: int | None) -> str:
        return "one observation" if batch is None else f"a batch of {batch}"
