"""The Grasp observation: its construction from joints, kinematics and touch.

One implementation for the simulated and the hardware env: the observation depends on the
simulator only through the fingertip poses, forward kinematics of ``qpos`` in ``data``.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from reflex_envs.envs.grasp_interface import FORCE_RANGE, N_JOINTS
from reflex_envs.sensors import TactileReading
from reflex_envs.sim.robot import RobotInfo


def contacts_in_world(
    data: mujoco.MjData, robot: RobotInfo, point_local: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World-frame contact points [m] and unit normals (out of the fingertip, into the object).

    ``point_local`` (2, 3) are contact points in the fingertip frames; rows of zeros (no
    contact) give zero points and normals.
    """
    if not point_local.any():  # no contact: what the general path gives, without its work
        return np.zeros((2, 3)), np.zeros((2, 3))
    ids = robot.fingertip_site_ids
    rot = data.site_xmat[ids].reshape(2, 3, 3)
    offset = np.einsum("kij,kj->ki", rot, point_local).tolist()  # einsum: its summation order
    # Plain floats: np.linalg.norm's sequential sum and numpy's elementwise IEEE arithmetic.
    points, normals = [], []
    for (x, y, z), centre in zip(offset, data.site_xpos[ids].tolist(), strict=True):
        length = math.sqrt((x * x + y * y) + z * z)
        if length > 0.0:
            points.append([centre[0] + x, centre[1] + y, centre[2] + z])
            normals.append([x / length, y / length, z / length])
        else:
            points.append([0.0, 0.0, 0.0])
            normals.append([0.0, 0.0, 0.0])
    return np.array(points), np.array(normals)


def _layout(n_joints: int) -> tuple[tuple[str, int, int, tuple[int, ...]], ...]:
    """(key, start, stop, shape) of every observation entry in one flat buffer (the shapes of
    :func:`~reflex_envs.envs.grasp_interface.grasp_observation_space`)."""
    shapes = {
        "qpos": (n_joints,),
        "qvel": (n_joints,),
        "fingertip_pos": (2, 3),
        "fingertip_quat": (2, 4),
        "tactile_prob": (2,),
        "tactile_point": (2, 3),
        "tactile_force": (2, 3),
        "contact_point": (2, 3),
        "contact_normal": (2, 3),
    }
    layout, start = [], 0
    for key, shape in shapes.items():
        stop = start + int(np.prod(shape))
        layout.append((key, start, stop, shape))
        start = stop
    return tuple(layout)


_LAYOUT = _layout(N_JOINTS)
_SIZE = _LAYOUT[-1][2]
_SLICES = {key: slice(start, stop) for key, start, stop, _ in _LAYOUT}
_VIEWS = tuple(
    (key, slice(start, stop), shape if len(shape) > 1 else None)
    for key, start, stop, shape in _LAYOUT
)
"""(key, span in the flat buffer, shape or None for a vector) in the space's key order."""
_QPOS, _QVEL, _TIP_POS = _SLICES["qpos"], _SLICES["qvel"], _SLICES["fingertip_pos"]
_QUAT_START = _SLICES["fingertip_quat"].start
_QUAT = tuple(slice(_QUAT_START + 4 * k, _QUAT_START + 4 * k + 4) for k in range(2))
"""Each fingertip's quaternion (w, x, y, z) in the flat buffer."""
_PROB, _POINT, _FORCE = _SLICES["tactile_prob"], _SLICES["tactile_point"], _SLICES["tactile_force"]
_CONTACT_POINT, _CONTACT_NORMAL = _SLICES["contact_point"], _SLICES["contact_normal"]


def grasp_observation(
    data: mujoco.MjData, robot: RobotInfo, reading: TactileReading
) -> dict[str, np.ndarray]:
    """The observation (of :func:`~reflex_envs.envs.grasp_interface.grasp_observation_space`)
    from ``data`` (joints and forward kinematics) and a tactile reading.

    The entries are float32 views of one new array per call (one conversion instead of nine).
    """
    ids = robot.fingertip_site_ids
    flat = np.empty(_SIZE)
    flat[_QPOS] = data.qpos[robot.qpos_adr]
    flat[_QVEL] = data.qvel[robot.dof_adr]
    flat[_TIP_POS] = data.site_xpos[ids].ravel()
    site_xmat = data.site_xmat
    for quat, site in zip(_QUAT, ids.tolist(), strict=True):
        mujoco.mju_mat2Quat(flat[quat], site_xmat[site])
    flat[_PROB] = reading.prob
    flat[_POINT] = reading.point.ravel()
    # np.minimum/np.maximum: np.clip's values, without its Python dispatch.
    np.minimum(np.maximum(reading.force.ravel(), -FORCE_RANGE), FORCE_RANGE, out=flat[_FORCE])
    if reading.point.any():  # contacts_in_world gives zeros without a contact point
        points, normals = contacts_in_world(data, robot, reading.point)
        flat[_CONTACT_POINT] = points.ravel()
        flat[_CONTACT_NORMAL] = normals.ravel()
    else:
        flat[_CONTACT_POINT.start : _CONTACT_NORMAL.stop] = 0.0
    flat32 = flat.astype(np.float32)
    return {
        key: flat32[span] if shape is None else flat32[span].reshape(shape)
        for key, span, shape in _VIEWS
    }
