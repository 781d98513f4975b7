"""The Grasp observation: its construction from joints, kinematics and touch.

One implementation for the simulated and the hardware env: the observation depends on the
simulator only through the fingertip poses, forward kinematics of ``qpos`` in ``data``.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import mujoco
import numpy as np

from reflex_envs.envs.grasp_interface import FORCE_RANGE
from reflex_envs.sensors import TactileReading
from reflex_envs.sensors.reading import has_contact_rows
from reflex_envs.sim.robot import RobotInfo


def fingertip_frames(data: mujoco.MjData, robot: RobotInfo) -> tuple[np.ndarray, np.ndarray]:
    """The fingertip sites' rotation matrices (m, 9) and centres (m, 3) [m], world frame: their
    ``data.site_xmat`` and ``data.site_xpos`` rows (copies)."""
    ids = robot.fingertip_site_ids
    return data.site_xmat[ids], data.site_xpos[ids]


def contact_rows_in_world(
    site_xmat: np.ndarray, site_xpos: np.ndarray, point_local: np.ndarray
) -> tuple[list[list[float]], list[list[float]]]:
    """World-frame contact points [m] and unit normals (out of the fingertip, into the object),
    m rows of 3 plain floats each, from the fingertip frames (:func:`fingertip_frames`).

    ``point_local`` (m, 3) are contact points in the fingertip frames; rows of zeros (no
    contact) give zero points and normals.
    """
    rot = site_xmat.reshape(len(site_xmat), 3, 3)
    offset = np.einsum("kij,kj->ki", rot, point_local).tolist()  # einsum: its summation order
    # Plain floats: np.linalg.norm's sequential sum and numpy's elementwise IEEE arithmetic.
    points, normals = [], []
    for (x, y, z), (cx, cy, cz) in zip(offset, site_xpos.tolist(), strict=True):
        length = math.sqrt((x * x + y * y) + z * z)
        if length > 0.0:
            points.append([cx + x, cy + y, cz + z])
            normals.append([x / length, y / length, z / length])
        else:
            points.append([0.0, 0.0, 0.0])
            normals.append([0.0, 0.0, 0.0])
    return points, normals


def _layout(n_joints: int, m: int) -> tuple[tuple[str, int, int, tuple[int, ...]], ...]:
    """(key, start, stop, shape) of every observation entry in one flat buffer (the shapes of
    :func:`~reflex_envs.envs.grasp_interface.grasp_observation_space`), for ``n_joints`` joints
    and ``m`` fingertips."""
    shapes = {
        "qpos": (n_joints,),
        "qvel": (n_joints,),
        "fingertip_pos": (m, 3),
        "fingertip_quat": (m, 4),
        "tactile_prob": (m,),
        "tactile_point": (m, 3),
        "tactile_force": (m, 3),
        "contact_point": (m, 3),
        "contact_normal": (m, 3),
    }
    layout, start = [], 0
    for key, shape in shapes.items():
        stop = start + int(np.prod(shape))
        layout.append((key, start, stop, shape))
        start = stop
    return tuple(layout)


class _Buffer(NamedTuple):
    """The flat buffer's size, its spans and the views of one observation layout."""

    size: int
    slices: dict[str, slice]
    views: tuple[tuple[str, slice, tuple[int, ...] | None], ...]
    """(key, span in the flat buffer, shape or None for a vector) in the space's key order."""
    quat: tuple[slice, ...]
    """Each fingertip's quaternion (w, x, y, z) in the flat buffer."""


@lru_cache(maxsize=8)
def _buffer(n_joints: int, m: int) -> _Buffer:
    layout = _layout(n_joints, m)
    slices = {key: slice(start, stop) for key, start, stop, _ in layout}
    views = tuple(
        (key, slice(start, stop), shape if len(shape) > 1 else None)
        for key, start, stop, shape in layout
    )
    quat_start = slices["fingertip_quat"].start
    quat = tuple(slice(quat_start + 4 * k, quat_start + 4 * k + 4) for k in range(m))
    return _Buffer(layout[-1][2], slices, views, quat)


def grasp_observation(
    data: mujoco.MjData, robot: RobotInfo, reading: TactileReading
) -> dict[str, np.ndarray]:
    """The observation (of :func:`~reflex_envs.envs.grasp_interface.grasp_observation_space`)
    from ``data`` (joints and forward kinematics) and a tactile reading.

    The entries are float32 views of one new array per call (one conversion instead of nine).
    """
    ids = robot.fingertip_site_ids
    buffer = _buffer(len(robot.qpos_adr), len(ids))
    at = buffer.slices
    flat = np.empty(buffer.size)
    flat[at["qpos"]] = data.qpos[robot.qpos_index]
    flat[at["qvel"]] = data.qvel[robot.dof_index]
    site_xmat, site_xpos = fingertip_frames(data, robot)
    flat[at["fingertip_pos"]] = site_xpos.ravel()
    for quat, mat in zip(buffer.quat, site_xmat, strict=True):
        mujoco.mju_mat2Quat(flat[quat], mat)
    flat[at["tactile_prob"]] = reading.prob
    point = reading.point
    flat[at["tactile_point"]] = point.ravel()
    # np.minimum/np.maximum: np.clip's values, without its Python dispatch.
    force = flat[at["tactile_force"]]
    np.minimum(np.maximum(reading.force.ravel(), -FORCE_RANGE), FORCE_RANGE, out=force)
    if any(has_contact_rows(point.tolist())):  # point.any(); zeros without a contact point
        points, normals = contact_rows_in_world(site_xmat, site_xpos, point)
        flat[at["contact_point"]] = [x for row in points for x in row]
        flat[at["contact_normal"]] = [x for row in normals for x in row]
    else:
        flat[at["contact_point"].start : at["contact_normal"].stop] = 0.0
    flat32 = flat.astype(np.float32)
    return {
        key: flat32[span] if shape is None else flat32[span].reshape(shape)
        for key, span, shape in buffer.views
    }
