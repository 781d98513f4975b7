"""The two sides of a grasp and the axis between them, for m fingertips (world frame, metres).

An arm-hand's ``opposition`` (:class:`~reflex_envs.sim.robot.ArmHand`) splits its fingertips
into two sides: fingertip 1 | fingertip 2 for the two-finger hand, fingertips 1 and 3 | 2 for the
three-finger one. The grasp axis runs from the second side's centre (the mean of its fingertip
centres) to the first's; for two fingers it is the pinch axis, from fingertip 2 to fingertip 1.
The scripted lift test squeezes across it and the disturbances turn about it.
"""

from __future__ import annotations

import math

import numpy as np

from reflex_envs.geometry.vec3 import sum_rows
from reflex_envs.sim.robot import Opposition

PINCH: Opposition = ((0,), (1,))
"""The two-finger hand's sides."""


def centroid(points: np.ndarray) -> np.ndarray:
    """Mean of the rows of ``points`` (n, 3): ``points.mean(axis=0)``'s operations (the sum over
    the rows, then one division by n), without its Python dispatch."""
    return np.add.reduce(points, axis=0) / len(points)


def side_centre(fingertip_pos: np.ndarray, side: tuple[int, ...]) -> np.ndarray:
    """Mean of the fingertip centres of ``side`` [m] (the row itself for one fingertip)."""
    if len(side) == 1:
        return fingertip_pos[side[0]]
    return centroid(fingertip_pos[list(side)])


def grasp_axis(fingertip_pos: np.ndarray, opposition: Opposition = PINCH) -> np.ndarray:
    """Unit vector from the second side's centre to the first's, world frame; (m, 3) input [m]."""
    axis = side_centre(fingertip_pos, opposition[0]) - side_centre(fingertip_pos, opposition[1])
    return axis / np.linalg.norm(axis)


def across_rows(
    fingertip_pos: list[list[float]], opposition: Opposition = PINCH
) -> list[list[float]]:
    """Per fingertip, the other side's centre minus its own side's [m], m rows of 3 plain floats:
    the direction in which it squeezes (for two fingers, each fingertip toward the other). Each
    side's centre is :func:`side_centre`'s value (vec3.sum_rows is numpy's column sum)."""
    a, b = (_side_centre_row(fingertip_pos, side) for side in opposition)
    out: list[list[float]] = [[] for _ in fingertip_pos]
    for side, (here, there) in zip(opposition, ((a, b), (b, a)), strict=True):
        for i in side:
            out[i] = [there[0] - here[0], there[1] - here[1], there[2] - here[2]]
    return out


def _side_centre_row(fingertip_pos: list[list[float]], side: tuple[int, ...]) -> list[float]:
    """:func:`side_centre` of plain-float rows (the row itself for one fingertip)."""
    if len(side) == 1:
        return fingertip_pos[side[0]]
    n = len(side)
    return [x / n for x in sum_rows([fingertip_pos[i] for i in side])]


def distance_to_fingertips(point: np.ndarray, fingertip_pos: np.ndarray) -> float:
    """Distance [m] from ``point`` to the convex hull of the fingertip centres: the segment
    between two fingertips, the triangle of three."""
    tips = np.asarray(fingertip_pos, dtype=float)
    if len(tips) == 2:
        return _distance_to_segment(point, tips[0], tips[1])
    if len(tips) != 3:
        raise ValueError(f"distance_to_fingertips takes 2 or 3 fingertips, got {len(tips)}")
    a, b, c = tips
    normal = np.cross(b - a, c - a)
    area2 = float(normal.dot(normal))
    if area2 > 0.0:  # inside the triangle's prism: the distance to its plane
        w = point - a
        u = np.cross(w, c - a).dot(normal) / area2  # barycentric weight of b
        v = np.cross(b - a, w).dot(normal) / area2  # ... and of c
        if u >= 0.0 and v >= 0.0 and u + v <= 1.0:
            return abs(float(w.dot(normal))) / math.sqrt(area2)
    return min(_distance_to_segment(point, p, q) for p, q in ((a, b), (b, c), (c, a)))


def _distance_to_segment(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    seg = b - a
    # min/max: np.clip's value; sqrt(v.dot(v)): np.linalg.norm's arithmetic, less dispatch
    s = min(max(float(np.dot(point - a, seg) / np.dot(seg, seg)), 0.0), 1.0)
    offset = point - (a + s * seg)
    return math.sqrt(offset.dot(offset))
