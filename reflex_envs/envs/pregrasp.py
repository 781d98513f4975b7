"""Sampling an episode's object and the imprecise pre-grasp target, as in the paper's Sec. IV-C."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.sim.objects import PAPER_OBJECTS, ObjectSpec, random_object


@dataclass(frozen=True)
class EpisodeSetup:
    """What a reset draws: the object, where it rests, and where the reach aims."""

    obj: ObjectSpec
    size_index: int
    """Index into the family's five paper sizes, or -1 for procedurally drawn objects."""
    position: np.ndarray
    """Object centre in the world frame [m], resting on the table."""
    yaw: float
    """Object rotation about the world z axis [rad]."""
    reach_target: np.ndarray
    """x* of eq. (9): where the reach brings the fingertip centre [m], world frame."""


def paper_sizes(family: str) -> tuple[ObjectSpec, ...]:
    """The five paper objects of ``family`` (box, cylinder or ellipsoid), smallest first."""
    return tuple(o for o in PAPER_OBJECTS if o.family == family)


def sample_setup(
    rng: np.random.Generator,
    families: tuple[str, ...],
    sizes: tuple[int, ...] | None,
    pregrasp_error: float,
    config: GraspTaskConfig,
) -> EpisodeSetup:
    """Draw the family, object, pose and pre-grasp error of one episode from ``rng``.

    The perception errors of the paper, scaled by ``pregrasp_error`` (0 = perfect pre-grasp):
    boxes are rotated about the vertical, so the pinch axis meets their faces obliquely; the reach
    target of cylinders is offset horizontally across the pinch axis (world x), that of
    ellipsoids vertically. Superquadrics and tori get a yaw and both offsets.
    """
    family = families[int(rng.integers(len(families)))]
    if family in ("box", "cylinder", "ellipsoid"):
        options = paper_sizes(family)
        allowed = sizes if sizes is not None else tuple(range(len(options)))
        size_index = int(allowed[int(rng.integers(len(allowed)))])
        obj = options[size_index]
    else:
        size_index = -1
        obj = random_object(family, rng)
    xy = np.asarray(config.object_xy) + rng.uniform(-1, 1, 2) * config.object_xy_jitter
    position = np.array([xy[0], xy[1], obj.rest_height])
    offset = np.zeros(3)
    yaw = 0.0
    e = pregrasp_error
    if family == "box":
        yaw = e * config.box_yaw_max * rng.uniform(-1, 1)
    elif family == "cylinder":
        offset[0] = e * config.cylinder_offset_max * obj.size[0] * rng.uniform(-1, 1)
    elif family == "ellipsoid":
        offset[2] = e * config.ellipsoid_offset_max * obj.size[2] * rng.uniform(-1, 1)
    else:
        yaw = e * config.other_yaw_max * rng.uniform(-1, 1)
        half = obj.rest_height
        offset[[0, 2]] = e * config.other_offset_max * half * rng.uniform(-1, 1, 2)
    return EpisodeSetup(obj, size_index, position, float(yaw), position + offset)
