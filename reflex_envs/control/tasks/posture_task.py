"""Joint-velocity regulariser: damping, optionally toward a posture (keeps the QP convex)."""

from __future__ import annotations

import numpy as np

from reflex_envs.control.kinematics.interface import Kinematics
from reflex_envs.control.tasks.task import Residual, Task


class PostureTask(Task):
    """Cost ``sum_j w_j (qdot_j - gain (posture_j - q_j))^2``; without a posture, ``w ||qdot||^2``.

    A small weight makes the QP strictly convex and picks the least joint motion among equally
    good solutions. It also biases tracking by about ``weight / sigma_min(J)^2`` relative: the
    default 1e-6 keeps a feasible fingertip twist exact to ~1e-6; 1e-4 .. 1e-3 trades that for
    smoother motion near singularities (the reach uses 1e-3).

    Args:
        weight: Weight per joint [1/(rad/s)^2 in task-cost units], a scalar or shape (nv,),
            finite and > 0.
        posture: Joint positions to drift toward [rad], shape (nv,), or None for pure damping.
        gain: Rate of the drift toward the posture [1/s], >= 0.
    """

    def __init__(
        self,
        weight: float | np.ndarray = 1e-6,
        posture: np.ndarray | None = None,
        gain: float = 1.0,
    ):
        weights = np.atleast_1d(np.asarray(weight, dtype=float))
        if weights.ndim != 1 or not np.all(np.isfinite(weights)) or np.any(weights <= 0.0):
            raise ValueError(f"posture weights must be finite and > 0, got {weight}")
        if not np.isfinite(gain) or gain < 0.0:
            raise ValueError(f"posture gain must be finite and >= 0, got {gain}")
        self._weights = weights
        self._root_weights = np.sqrt(weights)
        self._damping: Residual | None = None
        """Cached residual of pure damping (it depends on nv only)."""
        self.gain = float(gain)
        self._posture: np.ndarray | None = None
        if posture is not None:
            self.set_posture(posture)

    @property
    def posture(self) -> np.ndarray | None:
        """The posture drifted toward [rad] (a copy), or None for pure damping."""
        return None if self._posture is None else self._posture.copy()

    def set_posture(self, posture: np.ndarray | None) -> None:
        """Drift toward ``posture`` [rad], shape (nv,); None switches to pure damping."""
        if posture is None:
            self._posture = None
            return
        values = np.asarray(posture, dtype=float)
        if values.ndim != 1 or not np.all(np.isfinite(values)):
            raise ValueError(f"a posture must be a finite vector, got {posture}")
        self._posture = values.copy()

    def residual_size(self, nv: int) -> int:
        return nv

    def compute_residual(self, kinematics: Kinematics) -> Residual:
        nv = kinematics.nv
        if self._weights.size not in (1, nv):
            raise ValueError(f"posture weights have {self._weights.size} entries, need 1 or {nv}")
        if self._damping is None or self._damping.A.shape != (nv, nv):
            root_weights = np.broadcast_to(self._root_weights, (nv,))
            self._damping = Residual(np.diag(root_weights), np.zeros(nv))
        if self._posture is None:
            return self._damping
        if self._posture.shape != (nv,):
            raise ValueError(f"the posture has shape {self._posture.shape}, need ({nv},)")
        velocity = self.gain * (self._posture - kinematics.q)
        return Residual(self._damping.A, np.diagonal(self._damping.A) * velocity)
