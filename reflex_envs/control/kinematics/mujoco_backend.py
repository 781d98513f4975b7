"""MuJoCo backend of :class:`~reflex_envs.control.kinematics.Kinematics`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from reflex_envs.control.kinematics.interface import GeomPair, PairDistances, lookup, validate_pairs
from reflex_envs.sim.robot import JOINTS

MAX_DISTANCE = 10.0
"""Distance queries stop at this separation [m]; every pair of a 1 m robot is closer."""

_MIN_WITNESS_GAP = 1e-12
"""Below this witness-point gap [m] the direction is undefined (the geoms touch)."""

_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[[0, 1, 2], [1, 2, 0], [2, 0, 1]] = 1.0
_LEVI_CIVITA[[0, 2, 1], [2, 1, 0], [1, 0, 2]] = -1.0
_LEVI_CIVITA_JK_I = np.ascontiguousarray(_LEVI_CIVITA.transpose(1, 2, 0).reshape(9, 3))
"""eps_ijk arranged as a (j k, i) matrix: (a_j b_k) @ it = a x b."""


@dataclass
class _PairSet:
    """Geom pairs resolved to MuJoCo ids, with the buffers their queries fill."""

    geoms: np.ndarray
    """(geom 1 id, geom 2 id) per pair, shape (k, 2)."""
    witness: np.ndarray
    """Witness points p1 (on geom 1), p2 (on geom 2), world frame [m], shape (k, 2, 3)."""
    point1: np.ndarray
    """View of witness[:, 0]."""
    point2: np.ndarray
    """View of witness[:, 1]."""
    queries: list[tuple[int, int, np.ndarray]]
    """(geom 1 id, geom 2 id, its row of fromto) per pair, ready for mj_geomDistance."""
    root: np.ndarray
    """Tree root body of each witness point's geom, shape (k, 2)."""
    signed_moves: np.ndarray
    """[-moves1, moves2], shape (k, 2, nv): moves_i[p, j] = 1.0 if joint j moves geom i of
    pair p."""
    lever: np.ndarray
    """Work buffer: [(p - c) x n, n] per witness point, shape (k, 2, 6)."""
    outer: np.ndarray
    """Work buffer: outer products (p - c) n^T per witness point, shape (k, 2, 3, 3)."""
    arm: np.ndarray
    """Work buffer: p - c per witness point, shape (k, 2, 3)."""
    com: np.ndarray
    """Work buffer: the tree's centre of mass c per witness point, shape (k, 2, 3)."""
    side_rates: np.ndarray
    """Work buffer: each witness point's signed n . J(p), shape (k, 2, nv)."""


class MujocoKinematics:
    """Kinematics from ``mj_kinematics`` + ``mj_comPos`` on a robot-only MuJoCo model.

    Site Jacobians come from ``mj_jacSite`` (world-aligned), distances from
    ``mj_geomDistance`` with its witness points, and their gradients from MuJoCo's motion dofs
    (``cdof``, as ``mj_jac`` uses them) in one vectorised step.

    Args:
        model: The controller model (robot and static environment only, e.g.
            :func:`reflex_envs.sim.scene.build_controller_model`). Its only degrees of freedom
            must be the hinge joints ``joints``: a free object in the controller's model would
            be "moved" by the QP.
        joints: Joint names in the order of q.
    """

    def __init__(self, model: mujoco.MjModel, joints: Sequence[str] = JOINTS):
        joint_ids = {model.joint(i).name: i for i in range(model.njnt)}
        ids = np.array([lookup("joint", name, joint_ids) for name in joints])
        not_hinges = [
            n
            for n, i in zip(joints, ids, strict=True)
            if model.jnt_type[i] != mujoco.mjtJoint.mjJNT_HINGE
        ]
        if not_hinges:
            raise ValueError(f"only hinge joints are supported, got {not_hinges}")
        if model.nv != len(joints):
            raise ValueError(
                f"the model has {model.nv} degrees of freedom but {len(joints)} joints were "
                "given: the controller model must hold the robot alone (no free objects)"
            )
        self._model = model
        self._data = mujoco.MjData(model)
        self._joints = tuple(joints)
        self._joint_ids = ids
        self._qpos_adr = model.jnt_qposadr[ids]
        dof_adr = model.jnt_dofadr[ids]
        self._dof_order = None if np.array_equal(dof_adr, np.arange(model.nv)) else dof_adr
        self._site_ids = {model.site(i).name: i for i in range(model.nsite)}
        self._geom_ids = {model.geom(i).name: i for i in range(model.ngeom)}
        self._moves_body = self._joints_moving_each_body()
        self._pair_sets: dict[tuple[GeomPair, ...], _PairSet] = {}
        self.update(model.qpos0[self._qpos_adr])

    def _joints_moving_each_body(self) -> np.ndarray:
        """moves[b, j] = 1.0 if joint j is on the path from the world to body b."""
        model = self._model
        moves = np.zeros((model.nbody, len(self._joints)))
        for j, joint_id in enumerate(self._joint_ids):
            joint_body = model.jnt_bodyid[joint_id]
            for body in range(model.nbody):
                ancestor = body
                while ancestor not in (0, joint_body):
                    ancestor = model.body_parentid[ancestor]
                moves[body, j] = float(ancestor == joint_body)
        return moves

    @property
    def joints(self) -> tuple[str, ...]:
        return self._joints

    @property
    def nv(self) -> int:
        return len(self._joints)

    @property
    def q(self) -> np.ndarray:
        return self._data.qpos[self._qpos_adr]  # fancy indexing copies

    def update(self, q: np.ndarray) -> None:
        if np.shape(q) != (self.nv,):
            raise ValueError(f"q must have shape ({self.nv},), got {np.shape(q)}")
        self._data.qpos[self._qpos_adr] = q
        mujoco.mj_kinematics(self._model, self._data)
        mujoco.mj_comPos(self._model, self._data)

    def site_position(self, name: str) -> np.ndarray:
        return self._data.site_xpos[lookup("site", name, self._site_ids)].copy()

    def site_rotation(self, name: str) -> np.ndarray:
        return self._data.site_xmat[lookup("site", name, self._site_ids)].reshape(3, 3).copy()

    def site_jacobian(self, name: str) -> np.ndarray:
        jac = np.empty((6, self._model.nv))
        mujoco.mj_jacSite(
            self._model, self._data, jac[:3], jac[3:], lookup("site", name, self._site_ids)
        )
        return jac if self._dof_order is None else jac[:, self._dof_order]

    def distances(self, pairs: Sequence[GeomPair]) -> PairDistances:
        pair_set = self._pair_set(pairs)
        model, data = self._model, self._data
        distance = np.array(
            [
                mujoco.mj_geomDistance(model, data, g1, g2, MAX_DISTANCE, fromto)
                for g1, g2, fromto in pair_set.queries
            ]
        )
        gap = pair_set.point2 - pair_set.point1
        gap_norm = np.sqrt(np.einsum("ij,ij->i", gap, gap))
        # p2 - p1 points away from geom 1 when apart and into it when overlapping.
        normal = gap / np.copysign(np.maximum(gap_norm, _MIN_WITNESS_GAP), distance)[:, None]
        undefined = gap_norm <= _MIN_WITNESS_GAP
        if undefined.any():  # touching: fall back to the line between the geom centres
            centres = data.geom_xpos[pair_set.geoms[undefined]]
            centre_gap = centres[:, 1] - centres[:, 0]
            centre_norm = np.linalg.norm(centre_gap, axis=1, keepdims=True)
            normal[undefined] = centre_gap / np.maximum(centre_norm, _MIN_WITNESS_GAP)
        # MuJoCo's motion dofs (w_j, v_j) at the tree's centre of mass c (as in mj_jac):
        # n . J(p)[:, j] = n . (v_j + w_j x (p - c)) = [(p - c) x n, n] . [w_j, v_j].
        # (p - c) x n as one product: the outer products (p - c)_j n_k of all witness points
        # contracted with the Levi-Civita symbol in a single matrix product (two nonzero
        # terms per component, so the result is exactly the component-wise cross product).
        k = len(distance)
        outer, arm, com = pair_set.outer, pair_set.arm, pair_set.com
        np.take(data.subtree_com, pair_set.root, axis=0, out=com)
        np.subtract(pair_set.witness, com, out=arm)
        np.multiply(arm[:, :, :, None], normal[:, None, None, :], out=outer)
        lever = pair_set.lever
        lever[:, :, :3] = (outer.reshape(2 * k, 9) @ _LEVI_CIVITA_JK_I).reshape(k, 2, 3)
        lever[:, :, 3:] = normal[:, None]
        motion = data.cdof if self._dof_order is None else data.cdof[self._dof_order]
        # n . J(p2) - n . J(p1), each side zero where no joint moves its geom.
        sides = pair_set.side_rates
        np.multiply((lever.reshape(2 * k, 6) @ motion.T).reshape(k, 2, -1),
                    pair_set.signed_moves, out=sides)  # fmt: skip
        return PairDistances(distance, sides[:, 0] + sides[:, 1])

    def _pair_set(self, pairs: Sequence[GeomPair]) -> _PairSet:
        try:
            key = tuple(pairs)
            pair_set = self._pair_sets.get(key)
        except TypeError:  # unhashable pairs, e.g. lists: normalise them
            key = validate_pairs(pairs)
            pair_set = self._pair_sets.get(key)
        if pair_set is None:
            pair_set = self._resolve(validate_pairs(key))
            self._pair_sets[key] = pair_set
        return pair_set

    def _resolve(self, pairs: tuple[GeomPair, ...]) -> _PairSet:
        model = self._model
        geoms = np.array(
            [[lookup("geom", name, self._geom_ids) for name in pair] for pair in pairs]
        )
        bodies = model.geom_bodyid[geoms]
        witness = np.zeros((len(pairs), 2, 3))
        fromto = witness.reshape(len(pairs), 6)  # a view: mj_geomDistance fills witness
        return _PairSet(
            geoms=geoms,
            witness=witness,
            point1=witness[:, 0],
            point2=witness[:, 1],
            queries=[(int(a), int(b), row) for (a, b), row in zip(geoms, fromto, strict=True)],
            root=model.body_rootid[bodies],
            signed_moves=np.stack(
                (-self._moves_body[bodies[:, 0]], self._moves_body[bodies[:, 1]]), axis=1
            ),
            lever=np.zeros((len(pairs), 2, 6)),
            outer=np.zeros((len(pairs), 2, 3, 3)),
            arm=np.zeros((len(pairs), 2, 3)),
            com=np.zeros((len(pairs), 2, 3)),
            side_rates=np.zeros((len(pairs), 2, len(self._joints))),
        )
