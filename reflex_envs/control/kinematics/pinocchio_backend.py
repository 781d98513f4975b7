"""Pinocchio + coal backend of :class:`~reflex_envs.control.kinematics.Kinematics`.

The paper's stack (Pinocchio for kinematics, an FCL-family library for distances). The robot is
read from its MJCF with ``pinocchio.buildModelFromMJCF``; the static environment (the table)
is copied from the MuJoCo controller model's world-body geoms, so both backends see one scene.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import coal
import mujoco
import numpy as np
import pinocchio as pin

from reflex_envs.control.kinematics.interface import GeomPair, PairDistances, lookup, validate_pairs
from reflex_envs.sim.robot import JOINTS, robot_xml_path

_WORLD = pin.LOCAL_WORLD_ALIGNED


def _coal_shape(model: mujoco.MjModel, geom_id: int) -> coal.CollisionGeometry:
    """The coal shape of a primitive MuJoCo geom, in the geom's own frame."""
    size = model.geom_size[geom_id]
    kind = model.geom_type[geom_id]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return coal.Box(*(2.0 * size))
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return coal.Sphere(size[0])
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return coal.Capsule(size[0], 2.0 * size[1])
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return coal.Cylinder(size[0], 2.0 * size[1])
    if kind == mujoco.mjtGeom.mjGEOM_PLANE:
        return coal.Halfspace(np.array([0.0, 0.0, 1.0]), 0.0)
    name = model.geom(geom_id).name
    raise ValueError(
        f"static geom {name!r} has type {mujoco.mjtGeom(kind).name}; "
        "supported: box, sphere, capsule, cylinder, plane"
    )


class PinocchioKinematics:
    """Kinematics from Pinocchio (frames, Jacobians) and coal (signed distances).

    Args:
        model: The MuJoCo controller model; its world-body geoms that the MJCF lacks (the
            table) become static coal shapes. The robot itself is read from ``mjcf_path``.
        mjcf_path: The robot's MJCF (default: the package's ``arm_hand.xml``).
        joints: Joint names in the order of q.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        mjcf_path: str | Path | None = None,
        joints: Sequence[str] = JOINTS,
    ):
        path = str(mjcf_path if mjcf_path is not None else robot_xml_path())
        self._model = pin.buildModelFromMJCF(path)
        self._geometry = pin.buildGeomFromMJCF(self._model, path, pin.GeometryType.COLLISION)
        joint_ids = {name: i for i, name in enumerate(self._model.names) if i > 0}
        ids = [lookup("joint", name, joint_ids) for name in joints]
        multi = [n for n, i in zip(joints, ids, strict=True) if self._model.joints[i].nv != 1]
        if multi:
            raise ValueError(f"only one-degree-of-freedom joints are supported, got {multi}")
        if self._model.nv != len(joints):
            raise ValueError(
                f"the MJCF has {self._model.nv} degrees of freedom but {len(joints)} joints "
                "were given"
            )
        self._joints = tuple(joints)
        self._idx_q = np.array([self._model.joints[i].idx_q for i in ids])
        self._idx_v = np.array([self._model.joints[i].idx_v for i in ids])
        self._add_static_geoms(model)
        self._data = self._model.createData()
        self._geometry_data = pin.GeometryData(self._geometry)
        self._frame_ids = {
            frame.name: i
            for i, frame in enumerate(self._model.frames)
            if frame.type == pin.FrameType.OP_FRAME
        }
        self._geom_ids = {g.name: i for i, g in enumerate(self._geometry.geometryObjects)}
        self._request = coal.DistanceRequest()
        self._request.enable_signed_distance = True
        self._request.gjk_tolerance = 1e-9  # default 1e-6: cylinder witness points off 0.1 mm
        self._q_pin = pin.neutral(self._model)
        self.update(np.zeros(self.nv))

    def _add_static_geoms(self, model: mujoco.MjModel) -> None:
        """Add the MuJoCo model's world-body geoms that the MJCF lacks (the table)."""
        present = {g.name for g in self._geometry.geometryObjects}
        for geom_id in np.flatnonzero(model.geom_bodyid == 0):
            if model.geom(geom_id).name in present:
                continue
            rotation = np.zeros(9)
            mujoco.mju_quat2Mat(rotation, model.geom_quat[geom_id])
            placement = pin.SE3(rotation.reshape(3, 3), model.geom_pos[geom_id].copy())
            self._geometry.addGeometryObject(
                pin.GeometryObject(
                    model.geom(geom_id).name, 0, 0, placement, _coal_shape(model, geom_id)
                )
            )

    @property
    def joints(self) -> tuple[str, ...]:
        return self._joints

    @property
    def nv(self) -> int:
        return len(self._joints)

    @property
    def q(self) -> np.ndarray:
        return self._q_pin[self._idx_q].copy()

    def update(self, q: np.ndarray) -> None:
        if np.shape(q) != (self.nv,):
            raise ValueError(f"q must have shape ({self.nv},), got {np.shape(q)}")
        self._q_pin[self._idx_q] = q
        pin.computeJointJacobians(self._model, self._data, self._q_pin)
        pin.updateFramePlacements(self._model, self._data)
        pin.updateGeometryPlacements(
            self._model, self._data, self._geometry, self._geometry_data, self._q_pin
        )

    def site_position(self, name: str) -> np.ndarray:
        return self._data.oMf[lookup("site", name, self._frame_ids)].translation.copy()

    def site_rotation(self, name: str) -> np.ndarray:
        return self._data.oMf[lookup("site", name, self._frame_ids)].rotation.copy()

    def site_jacobian(self, name: str) -> np.ndarray:
        frame_id = lookup("site", name, self._frame_ids)
        jacobian = pin.getFrameJacobian(self._model, self._data, frame_id, _WORLD)
        return jacobian[:, self._idx_v]

    def distances(self, pairs: Sequence[GeomPair]) -> PairDistances:
        checked = validate_pairs(pairs)
        distance = np.empty(len(checked))
        jacobian = np.empty((len(checked), self.nv))
        for i, (name1, name2) in enumerate(checked):
            g1 = lookup("geom", name1, self._geom_ids)
            g2 = lookup("geom", name2, self._geom_ids)
            result = coal.DistanceResult()
            distance[i] = coal.distance(
                self._geometry.geometryObjects[g1].geometry,
                self._placement(g1),
                self._geometry.geometryObjects[g2].geometry,
                self._placement(g2),
                self._request,
                result,
            )
            normal = np.array(result.normal)  # from geom 1 towards geom 2
            gradient = self._point_row(g2, result.getNearestPoint2(), normal)
            gradient -= self._point_row(g1, result.getNearestPoint1(), normal)
            jacobian[i] = gradient
        return PairDistances(distance, jacobian)

    def _placement(self, geom_id: int) -> coal.Transform3s:
        placement = self._geometry_data.oMg[geom_id]
        return coal.Transform3s(placement.rotation, placement.translation)

    def _point_row(self, geom_id: int, point: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """n . J(point) for a point fixed to the geom's joint, shape (nv,)."""
        joint_id = self._geometry.geometryObjects[geom_id].parentJoint
        if joint_id == 0:
            return np.zeros(self.nv)
        jacobian = pin.getJointJacobian(self._model, self._data, joint_id, _WORLD)
        # v(p) = v(o) + w x (p - o), so n . v(p) = n . v(o) + ((p - o) x n) . w.
        lever = np.cross(np.asarray(point) - self._data.oMi[joint_id].translation, normal)
        return (normal @ jacobian[:3] + lever @ jacobian[3:])[self._idx_v]
