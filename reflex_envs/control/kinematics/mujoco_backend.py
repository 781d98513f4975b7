"""MuJoCo backend of :class:`~reflex_envs.control.kinematics.Kinematics`."""

from __future__ import annotations

from collections.abc import Sequence
from itertools import starmap
from typing import Any

import mujoco
import numpy as np

from reflex_envs.control.kinematics.interface import GeomPair, PairDistances, lookup, validate_pairs
from reflex_envs.sim.robot import JOINTS, address_index

MAX_DISTANCE = 10.0
"""Distance queries stop at this separation [m]; every pair of a 1 m robot is closer."""

_MIN_WITNESS_GAP = 1e-12
"""Below this witness-point gap [m] the direction is undefined (the geoms touch)."""

_NO_PAIRS = object()
"""Stands for "no pairs queried yet" (never a caller's argument, unlike None)."""

_LINEAR, _ANGULAR = slice(0, 3), slice(3, 6)
"""The rows of a site Jacobian [linear; angular] that mj_jacSite fills separately."""

_LEVI_CIVITA = np.zeros((3, 3, 3))
_LEVI_CIVITA[[0, 1, 2], [1, 2, 0], [2, 0, 1]] = 1.0
_LEVI_CIVITA[[0, 2, 1], [2, 1, 0], [1, 0, 2]] = -1.0
_LEVI_CIVITA_JK_I = np.ascontiguousarray(_LEVI_CIVITA.transpose(1, 2, 0).reshape(9, 3))
"""eps_ijk arranged as a (j k, i) matrix: (a_j b_k) @ it = a x b."""


class _PairSet:
    """Geom pairs resolved to MuJoCo ids, with the buffers their queries fill and views of
    them (and of ``data``) made once.

    Args:
        model: The robot model.
        data: Its data, whose kinematics the queries read.
        geoms: (geom 1 id, geom 2 id) per pair, shape (k, 2).
        moves_body: moves[b, j] = 1.0 if joint j moves body b, shape (nbody, nv).
        dof_order: The dofs of the joints in q order, or None when they are 0 .. nv - 1.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        geoms: np.ndarray,
        moves_body: np.ndarray,
        dof_order: np.ndarray | None,
    ):
        k, nv = len(geoms), moves_body.shape[1]
        bodies = model.geom_bodyid[geoms]
        self.geoms = geoms
        self.witness = np.zeros((k, 2, 3))
        """Witness points p1 (on geom 1), p2 (on geom 2), world frame [m], shape (k, 2, 3)."""
        self.point1, self.point2 = self.witness[:, 0], self.witness[:, 1]
        fromto = self.witness.reshape(k, 6)  # a view: mj_geomDistance fills witness
        self.queries = [
            (model, data, int(a), int(b), MAX_DISTANCE, row)
            for (a, b), row in zip(geoms, fromto, strict=True)
        ]
        """mj_geomDistance's arguments per pair (its row of fromto last)."""
        self.root = model.body_rootid[bodies]
        """Tree root body of each witness point's geom, shape (k, 2)."""
        self.signed_moves = np.stack((-moves_body[bodies[:, 0]], moves_body[bodies[:, 1]]), 1)
        """[-moves1, moves2], shape (k, 2, nv): moves_i[p, j] = 1.0 if joint j moves geom i of
        pair p."""
        self.subtree_com = data.subtree_com
        self.motion_T = data.cdof.T if dof_order is None else None
        """MuJoCo's motion dofs, transposed (6, nv); None: gathered in q order per query."""
        self.gap, self.gap_norm, self.scale = np.zeros((k, 3)), np.zeros(k), np.zeros(k)
        """Work buffers: p2 - p1, its norm, and the signed divisor of the normal per pair."""
        self.gap_row, self.scale_column = self.gap[:, None], self.scale[:, None, None]
        self.undefined = np.zeros(k, dtype=bool)
        """Work buffer: whether a pair's witness gap is too small for a direction."""
        self.lever = np.zeros((k, 2, 6))
        """Work buffer: [(p - c) x n, n] per witness point, shape (k, 2, 6)."""
        self.lever_flat = self.lever.reshape(2 * k, 6)
        self.lever_cross = self.lever_flat[:, :3]
        self.lever_normals = self.lever[:, :, 3:]
        """Each witness point's copy of its pair's unit normal n, (k, 2, 3)."""
        self.normal = self.lever[:, 0, 3:]
        """The unit normal n per pair (a view of the first witness point's lever), (k, 3)."""
        self.arm = np.zeros((k, 2, 3))
        """Work buffer: p - c per witness point, c the centre of mass of its geom's tree."""
        self.outer = np.zeros((2 * k, 3, 3))
        """Work buffer: outer products (p - c) n^T per witness point."""
        self.outer_flat = self.outer.reshape(2 * k, 9)
        # p - c as columns times each witness point's n (the lever's copy) as rows: (2k, 3, 3)
        self.arm_column = self.arm.reshape(2 * k, 3)[:, :, None]
        self.normal_row = self.lever_flat[:, None, 3:]
        self.rates = np.zeros((k, 2, nv))
        """Work buffer: each witness point's n . J(p)."""
        self.rates_flat = self.rates.reshape(2 * k, nv)
        self.side_rates = np.zeros((k, 2, nv))
        """Work buffer: each witness point's signed n . J(p)."""
        self.side1, self.side2 = self.side_rates[:, 0], self.side_rates[:, 1]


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
        self._qpos_index = address_index(self._qpos_adr)
        """Where q sits in qpos: a slice when contiguous (assigned without fancy indexing)."""
        dof_adr = model.jnt_dofadr[ids]
        self._dof_order = None if np.array_equal(dof_adr, np.arange(model.nv)) else dof_adr
        self._site_ids = {model.site(i).name: i for i in range(model.nsite)}
        self._geom_ids = {model.geom(i).name: i for i in range(model.ngeom)}
        self._moves_body = self._joints_moving_each_body()
        self._pair_sets: dict[tuple[GeomPair, ...], _PairSet] = {}
        self._last_pairs: tuple[object, _PairSet | None] = (_NO_PAIRS, None)
        """The pairs tuple of the latest query and its resolved set."""
        self.update(model.qpos0[self._qpos_adr])

    def __getstate__(self) -> dict[str, Any]:
        """Pickle (and deep-copy) without the resolved pairs: their mj_geomDistance outputs
        are views of their witness buffers, which a copy would separate; the copy resolves its
        pairs again on first use."""
        state = self.__dict__.copy()
        state["_pair_sets"], state["_last_pairs"] = {}, (_NO_PAIRS, None)
        return state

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
        return self._data.qpos[self._qpos_index].copy()

    def update(self, q: np.ndarray) -> None:
        if np.shape(q) != (self.nv,):
            raise ValueError(f"q must have shape ({self.nv},), got {np.shape(q)}")
        self._data.qpos[self._qpos_index] = q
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

    def write_site_jacobian(self, name: str, rows: slice, out: np.ndarray) -> None:
        """:meth:`site_jacobian` ``[rows]`` into ``out``: mj_jacSite fills a C-contiguous float64
        ``out`` itself; any other (or other rows, or joints out of dof order) gets a copy."""
        if (
            self._dof_order is not None
            or rows not in (_LINEAR, _ANGULAR)
            or out.dtype != np.float64
            or not out.flags.c_contiguous
        ):
            out[...] = self.site_jacobian(name)[rows]
            return
        site = lookup("site", name, self._site_ids)
        if rows == _LINEAR:  # mj_jac fills each part on its own: the same numbers
            mujoco.mj_jacSite(self._model, self._data, out, None, site)
        else:
            mujoco.mj_jacSite(self._model, self._data, None, out, site)

    def distances(self, pairs: Sequence[GeomPair]) -> PairDistances:
        pair_set = self._pair_set(pairs)
        k = len(pair_set.geoms)
        distance, jacobian = np.empty(k), np.empty((k, self.nv))
        self._write(pair_set, distance, jacobian)
        return PairDistances(distance, jacobian)

    def write_distances(
        self, pairs: Sequence[GeomPair], distance: np.ndarray, jacobian: np.ndarray
    ) -> None:
        self._write(self._pair_set(pairs), distance, jacobian)

    def _write(self, pair_set: _PairSet, distance: np.ndarray, jacobian: np.ndarray) -> None:
        """The resolved pairs' signed distances [m] into ``distance`` (k,) and their gradients
        [m/rad] into ``jacobian`` (k, nv)."""
        distance[:] = [*starmap(mujoco.mj_geomDistance, pair_set.queries)]
        gap, gap_norm, scale = pair_set.gap, pair_set.gap_norm, pair_set.scale
        np.subtract(pair_set.point2, pair_set.point1, out=gap)
        np.sqrt(np.einsum("ij,ij->i", gap, gap), out=gap_norm)
        # p2 - p1 points away from geom 1 when apart and into it when overlapping.
        np.copysign(np.maximum(gap_norm, _MIN_WITNESS_GAP, out=scale), distance, out=scale)
        # n into both witness points' levers at once (each pair's n twice)
        np.divide(pair_set.gap_row, pair_set.scale_column, out=pair_set.lever_normals)
        undefined = np.less_equal(gap_norm, _MIN_WITNESS_GAP, out=pair_set.undefined)
        normal = pair_set.normal
        if np.count_nonzero(undefined):  # touching: the line between the geom centres instead
            centres = self._data.geom_xpos[pair_set.geoms[undefined]]
            centre_gap = centres[:, 1] - centres[:, 0]
            centre_norm = np.linalg.norm(centre_gap, axis=1, keepdims=True)
            normal[undefined] = centre_gap / np.maximum(centre_norm, _MIN_WITNESS_GAP)
            pair_set.lever[:, 1, 3:] = normal
        # MuJoCo's motion dofs (w_j, v_j) at the tree's centre of mass c (as in mj_jac):
        # n . J(p)[:, j] = n . (v_j + w_j x (p - c)) = [(p - c) x n, n] . [w_j, v_j].
        # (p - c) x n as one product: the outer products (p - c)_j n_k of all witness points
        # contracted with the Levi-Civita symbol in a single matrix product (two nonzero
        # terms per component, so the result is exactly the component-wise cross product).
        np.subtract(pair_set.witness, pair_set.subtree_com[pair_set.root], out=pair_set.arm)
        np.multiply(pair_set.arm_column, pair_set.normal_row, out=pair_set.outer)
        np.matmul(pair_set.outer_flat, _LEVI_CIVITA_JK_I, out=pair_set.lever_cross)
        motion_T = pair_set.motion_T
        if motion_T is None:
            motion_T = self._data.cdof[self._dof_order].T
        # n . J(p2) - n . J(p1), each side zero where no joint moves its geom.
        np.matmul(pair_set.lever_flat, motion_T, out=pair_set.rates_flat)
        np.multiply(pair_set.rates, pair_set.signed_moves, out=pair_set.side_rates)
        np.add(pair_set.side1, pair_set.side2, out=jacobian)

    def _pair_set(self, pairs: Sequence[GeomPair]) -> _PairSet:
        if pairs is self._last_pairs[0]:  # the same sequence as last time: no hashing
            return self._last_pairs[1]
        try:
            key = tuple(pairs)
            pair_set = self._pair_sets.get(key)
        except TypeError:  # unhashable pairs, e.g. lists: normalise them
            key = validate_pairs(pairs)
            pair_set = self._pair_sets.get(key)
        if pair_set is None:
            pair_set = self._resolve(validate_pairs(key))
            self._pair_sets[key] = pair_set
        if key is pairs:  # a hashable tuple (immutable): recognised by identity next time
            self._last_pairs = (pairs, pair_set)
        return pair_set

    def _resolve(self, pairs: tuple[GeomPair, ...]) -> _PairSet:
        geoms = np.array(
            [[lookup("geom", name, self._geom_ids) for name in pair] for pair in pairs]
        )
        return _PairSet(self._model, self._data, geoms, self._moves_body, self._dof_order)
