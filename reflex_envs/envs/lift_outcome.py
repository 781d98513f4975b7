"""The lift test's run and verdicts: grip and disturbance commands, hold slip, resisted wrench.

Commands come from :class:`~reflex_envs.envs.lift_test.LiftTest` and
:class:`~reflex_envs.envs.disturbance.WrenchRamp`, which read no object state; the verdicts
(hold slip, whether the object is still held, when a ramp made it slip) read the object's state,
which the env hands to :meth:`LiftRun.observe` after each step's physics.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from reflex_envs.envs.disturbance import SlipMonitor, WrenchRamp
from reflex_envs.envs.grasp_axis import PINCH, Opposition, centroid, distance_to_fingertips
from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.envs.lift_test import LiftTest

RAMPS = ("pull", "twist")
"""The lift phases during which the external wrench acts."""


class LiftRun:
    """One lift test: its commands step by step, and the outcome metrics it measures.

    Metrics (:attr:`metrics`): ``hold_slip_mm`` (the object's motion relative to the fingertips'
    centroid over the hold [mm]; the midpoint of two), ``disturbance_survived`` (None without a
    disturbance; False when the lift already failed), ``resisted_force_n`` and
    ``resisted_torque_nm`` (with "wrench": the largest ramp value before the object slipped, the
    ramp's maximum if it never did, 0 when the lift failed; None otherwise). A failed lift ends the
    test after the hold.
    """

    def __init__(
        self, config: GraspTaskConfig, dt: float, disturbance: str, opposition: Opposition = PINCH
    ) -> None:
        self.config = config
        self.test = LiftTest(config, dt, disturbance, opposition)
        self.disturbance = disturbance
        self.ramp = WrenchRamp(config, dt, opposition)
        self.monitor = SlipMonitor(config.slip_distance, config.slip_angle)
        self.lift_success: bool | None = None
        """Verdict of the lift at the end of the hold; None before."""
        wrench = disturbance == "wrench"
        self.metrics: dict[str, Any] = {
            "hold_slip_mm": math.nan,
            "disturbance_survived": None if disturbance == "none" else False,
            "resisted_force_n": 0.0 if wrench else None,
            "resisted_torque_nm": 0.0 if wrench else None,
        }
        self._phase, self._k = "squeeze", 0
        self._hold_start = np.full(3, math.nan)

    @property
    def done(self) -> bool:
        return self.test.done

    @property
    def phase(self) -> str:
        """The phase of the last commanded step."""
        return self._phase

    def command(
        self, fingertip_pos: np.ndarray, normal_force: np.ndarray | list[float]
    ) -> tuple[np.ndarray, np.ndarray, tuple[float, float], np.ndarray]:
        """The coming step's fingertip twists (:meth:`LiftTest.fingertip_twists`) and the
        external wrench on the object (6,) [N, N m; world], from proprioception and touch."""
        self._phase, self._k = self.test.phase(), self.test.phase_step()
        linear, angular, weights = self.test.fingertip_twists(fingertip_pos, normal_force)
        wrench = np.zeros(6)
        if self._phase in RAMPS:
            wrench = self.ramp.wrench(self._phase, self._k, fingertip_pos)
        return linear, angular, weights, wrench

    def held(self, object_pos: np.ndarray, tips: np.ndarray, rest_z: float) -> bool:
        """The object's centre is ``success_height`` above its resting height ``rest_z`` [m]
        and within ``success_between_tips`` of the fingertip centres' hull (the segment between
        two, the triangle of three; :func:`~reflex_envs.envs.grasp_axis.distance_to_fingertips`)."""
        c = self.config
        raised = object_pos[2] - rest_z >= c.success_height
        return bool(raised and distance_to_fingertips(object_pos, tips) <= c.success_between_tips)

    def observe(
        self, object_pos: np.ndarray, object_quat: np.ndarray, tips: np.ndarray, rest_z: float
    ) -> None:
        """Verdicts after the step's physics, from the object's pose (world), the fingertip
        centres (m, 3) [m] and the object's resting height [m]. :meth:`held` is evaluated only
        at the steps whose verdict reads it (the end of the hold, the end of the test)."""
        phase, nxt = self._phase, self.test.phase()
        if phase == "raise" and nxt == "hold":
            self._hold_start = object_pos - centroid(tips)
        elif phase == "hold" and nxt != "hold":
            rel = object_pos - centroid(tips)
            self.metrics["hold_slip_mm"] = 1e3 * float(np.linalg.norm(rel - self._hold_start))
            self.lift_success = self.held(object_pos, tips, rest_z)
            if not self.lift_success:
                self.test.step = self.test.total_steps  # nothing left to disturb
        elif phase in RAMPS:
            key = "resisted_force_n" if phase == "pull" else "resisted_torque_nm"
            value = self.ramp.force if phase == "pull" else self.ramp.torque
            if self.monitor.slipped(phase, object_pos, object_quat, tips):
                self.metrics[key] = value(self._k - 1) if self._k > 0 else 0.0
                self.test.end_phase()
            elif nxt != phase:
                self.metrics[key] = value(self._k)  # held through the whole ramp (censored)
        if self.test.phase() in RAMPS and self.test.phase_step() == 0:
            self.monitor.start(object_pos, object_quat, tips)
        if self.test.done and self.disturbance != "none" and self.lift_success:
            self.metrics["disturbance_survived"] = self.held(object_pos, tips, rest_z)
