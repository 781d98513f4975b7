"""The kinematics interface the QP needs: site frames, site Jacobians, pair distances.

Two backends load the same robot: :class:`~reflex_envs.control.MujocoKinematics` (the reference
and the fast path) and :class:`~reflex_envs.control.PinocchioKinematics` (Pinocchio + coal, the
paper's stack). Conventions shared by both:

- ``q`` and every Jacobian column follow the backend's ``joints`` (by default
  :data:`reflex_envs.sim.robot.JOINTS`), angles in rad.
- Positions in m, rotations as world-from-site matrices, all in the world frame.
- Site Jacobians are world-aligned with rows ``[linear (m/rad); angular (rad/rad)]``: the site
  origin's world velocity is ``J[:3] @ qdot`` and the site's world angular velocity is
  ``J[3:] @ qdot``.
- A geom pair's distance is signed (negative when the geoms overlap) and its gradient
  ``d distance / dq`` is ``n . (J(p2) - J(p1))``: the witness points ``p1`` on geom 1 and ``p2``
  on geom 2, ``n`` the unit direction in which moving geom 2 away from geom 1 increases the
  distance.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import NamedTuple, Protocol

import numpy as np

GeomPair = tuple[str, str]
"""Two geom names whose signed distance is constrained (order fixes the gradient's sign only)."""


class PairDistances(NamedTuple):
    """Signed distances of k geom pairs and their gradients."""

    distance: np.ndarray
    """Signed distance per pair [m], shape (k,); negative when the geoms overlap."""
    jacobian: np.ndarray
    """d distance / dq [m/rad], shape (k, nv), columns in the backend's joint order."""


class Kinematics(Protocol):
    """Forward kinematics of one robot at the configuration of the last :meth:`update`.

    A backend may add two optional fast paths that fill the QP's buffers in place,
    ``write_site_jacobian(name, rows, out)`` and ``write_distances(pairs, distance, jacobian)``
    (see :func:`write_site_jacobian` and :func:`write_distances` for their contract); without
    them the QP copies what :meth:`site_jacobian` and :meth:`distances` return, the same numbers.
    """

    @property
    def joints(self) -> tuple[str, ...]:
        """Joint names in the order of q and of Jacobian columns."""
        ...

    @property
    def nv(self) -> int:
        """Number of joints (length of q and qdot)."""
        ...

    @property
    def q(self) -> np.ndarray:
        """Joint positions of the last :meth:`update` [rad], shape (nv,) (a copy)."""
        ...

    def update(self, q: np.ndarray) -> None:
        """Compute frames, Jacobians and geometry placements at q [rad], shape (nv,)."""
        ...

    def site_position(self, name: str) -> np.ndarray:
        """Site origin in the world frame [m], shape (3,)."""
        ...

    def site_rotation(self, name: str) -> np.ndarray:
        """World-from-site rotation matrix, shape (3, 3)."""
        ...

    def site_jacobian(self, name: str) -> np.ndarray:
        """World-aligned site Jacobian [linear; angular], shape (6, nv)."""
        ...

    def distances(self, pairs: Sequence[GeomPair]) -> PairDistances:
        """Signed distances of the geom pairs and their gradients d distance / dq."""
        ...


def write_site_jacobian(kinematics: Kinematics, name: str, rows: slice, out: np.ndarray) -> None:
    """``site_jacobian(name)[rows]`` written into ``out`` (rows, nv): by the backend's optional
    fast path ``write_site_jacobian(name, rows, out)`` where it has one, else copied.

    The fast path's contract: ``out`` is float64 of shape (len(rows), nv), from the QP a
    C-contiguous slice of its stacked rows (any other layout must still be filled correctly);
    it receives the world-aligned rows [linear (m/rad); angular (rad/rad)], columns in the
    backend's joint order, exactly as :meth:`Kinematics.site_jacobian` gives them.
    """
    write = getattr(kinematics, "write_site_jacobian", None)
    if write is None:
        out[...] = kinematics.site_jacobian(name)[rows]
    else:
        write(name, rows, out)


def write_distances(
    kinematics: Kinematics, pairs: Sequence[GeomPair], distance: np.ndarray, jacobian: np.ndarray
) -> None:
    """:meth:`Kinematics.distances` written into ``distance`` (k,) and ``jacobian`` (k, nv): by
    the backend's optional fast path ``write_distances(pairs, distance, jacobian)`` where it has
    one, else copied.

    The fast path's contract: both arrays are float64, ``distance`` C-contiguous (k,) and
    ``jacobian`` (k, nv) a strided view (from the QP, rows of its Fortran-order constraint
    matrix); they receive the signed distances [m] and their gradients d distance / dq [m/rad]
    (columns in the backend's joint order) exactly as :meth:`Kinematics.distances` gives them.
    """
    write = getattr(kinematics, "write_distances", None)
    if write is None:
        distance[...], jacobian[...] = kinematics.distances(pairs)
    else:
        write(pairs, distance, jacobian)


def lookup(kind: str, name: str, ids: dict[str, int]) -> int:
    """The id of a named element; a ValueError listing the valid names if there is none."""
    try:
        return ids[name]
    except KeyError:
        valid = ", ".join(sorted(ids))
        raise ValueError(f"unknown {kind} {name!r}; valid {kind} names: {valid}") from None


def validate_pairs(pairs: Iterable[GeomPair]) -> tuple[GeomPair, ...]:
    """Pairs as a hashable tuple; a ValueError for a geom paired with itself or no pairs."""
    checked = tuple((str(a), str(b)) for a, b in pairs)
    if not checked:
        raise ValueError("at least one geom pair is needed")
    for a, b in checked:
        if a == b:
            raise ValueError(f"geom {a!r} is paired with itself")
    return checked
