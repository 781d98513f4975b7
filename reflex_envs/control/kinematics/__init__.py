"""Kinematics behind one interface, two backends loaded from the same MJCF.

:class:`MujocoKinematics` is the default (and the fast path); :class:`PinocchioKinematics`
(Pinocchio + coal, the paper's stack) is imported only when it is first asked for, so importing
the controller never loads Pinocchio.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from reflex_envs.control.kinematics.interface import GeomPair, Kinematics, PairDistances
from reflex_envs.control.kinematics.mujoco_backend import MujocoKinematics

if TYPE_CHECKING:
    from reflex_envs.control.kinematics.pinocchio_backend import PinocchioKinematics

__all__ = ["GeomPair", "Kinematics", "MujocoKinematics", "PairDistances", "PinocchioKinematics"]


def __getattr__(name: str) -> Any:
    """Import the Pinocchio backend (and with it ``pinocchio`` and ``coal``) on first use."""
    if name == "PinocchioKinematics":
        from reflex_envs.control.kinematics.pinocchio_backend import PinocchioKinematics

        return PinocchioKinematics
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
