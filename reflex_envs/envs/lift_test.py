"""The scripted lift test: the same grip, raise, hold and disturbance for every policy."""

from __future__ import annotations

from bisect import bisect_right
from itertools import accumulate

import numpy as np

from reflex_envs.envs.disturbance import ShakeScript, check_disturbance
from reflex_envs.envs.grasp_config import GraspTaskConfig


def phase_steps(seconds: float, dt: float, name: str) -> int:
    """``seconds`` as a whole number of control steps of ``dt`` [s], or a ValueError."""
    steps = round(seconds / dt)
    if steps < 1 or abs(steps * dt - seconds) > 1e-9 * max(1.0, seconds):
        raise ValueError(f"{name} must be a positive multiple of the control step {dt} s, "
                         f"got {seconds}")  # fmt: skip
    return steps


def lift_phases(
    config: GraspTaskConfig, dt: float, disturbance: str
) -> tuple[tuple[str, int], ...]:
    """(phase, control steps) of the lift test, in order, computed once from ``config``.

    squeeze, raise, hold; then with "shake": shake, settle; with "wrench": twist, release and
    pull (the ramps at their longest; each ends early once the object slips). The torque ramp
    comes first because a force-ramp slip usually pulls the object out of the hand.
    """
    c = config
    phases = [
        ("squeeze", phase_steps(c.squeeze_time, dt, "squeeze_time")),
        ("raise", phase_steps(c.raise_time, dt, "raise_time")),
        ("hold", phase_steps(c.hold_time, dt, "hold_time")),
    ]
    if check_disturbance(disturbance) == "shake":
        phases.append(("shake", phase_steps(c.shake_time, dt, "shake_time")))
        phases.append(("settle", phase_steps(c.shake_settle_time, dt, "shake_settle_time")))
    elif disturbance == "wrench":
        pull = c.wrench_force_max / c.wrench_force_rate
        twist = c.wrench_torque_max / c.wrench_torque_rate
        phases.append(("twist", phase_steps(twist, dt, "wrench_torque_max / wrench_torque_rate")))
        phases.append(("release", phase_steps(c.wrench_release_time, dt, "wrench_release_time")))
        phases.append(("pull", phase_steps(pull, dt, "wrench_force_max / wrench_force_rate")))
    return tuple(phases)


class LiftTest:
    """Desired fingertip twists [m/s, rad/s; world frame] of the lift test, step by step.

    Grip: each fingertip moves along the line toward the other at
    ``clip(lift_grip_gain (lift_grip_force - F_i), +-squeeze_speed)``, F_i its sensed normal
    force [N] (0 without a sensed contact): a bounded, regulated pinch, the same for every
    policy. Phases (:func:`lift_phases`, whole control steps): squeeze (grip only), raise (grip
    plus ``raise_height / raise_time`` upward), hold (grip only), then the disturbance's
    phases: shake (grip plus :class:`~reflex_envs.envs.disturbance.ShakeScript`) and settle, or
    twist, release and pull (grip only; the env applies the wrench in twist and pull). It reads
    fingertip positions and the tactile reading only, never the object.
    """

    def __init__(self, config: GraspTaskConfig, dt: float, disturbance: str = "none") -> None:
        self.config = config
        self.dt = dt
        self.phases = lift_phases(config, dt, disturbance)
        self._starts = list(accumulate((n for _, n in self.phases), initial=0))
        """First step of each phase, then the total (plain ints)."""
        self.step = 0
        """Control steps of the test run so far."""
        self._shake = ShakeScript(config, dt)

    @property
    def total_steps(self) -> int:
        """Control steps of the whole test (the wrench ramps at their longest)."""
        return self._starts[-1]

    @property
    def done(self) -> bool:
        return self.step >= self.total_steps

    def _index(self) -> int:
        return bisect_right(self._starts, self.step) - 1  # = np.searchsorted(side="right")

    def phase(self) -> str:
        """The phase of the coming step ("done" after the last)."""
        return "done" if self.done else self.phases[self._index()][0]

    def phase_step(self) -> int:
        """The coming step's index within its phase (0 first)."""
        return self.step - self._starts[self._index()]

    def end_phase(self) -> None:
        """Skip the rest of the current phase (a wrench ramp whose object slipped)."""
        if not self.done:
            self.step = self._starts[self._index() + 1]

    def fingertip_twists(
        self, fingertip_pos: np.ndarray, normal_force: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
        """(linear (2, 3), angular (2, 3), angular weights) for the coming control step, from
        the fingertip centres (2, 3) [m] and sensed normal forces (2,) [N]; advances one step."""
        c = self.config
        phase, k = self.phase(), self.phase_step()
        inward = fingertip_pos[::-1] - fingertip_pos
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        error = c.lift_grip_force - np.asarray(normal_force, dtype=float)
        speed = np.minimum(np.maximum(c.lift_grip_gain * error, -c.squeeze_speed), c.squeeze_speed)
        linear = speed[:, None] * inward
        angular = np.zeros((2, 3))
        weights = (0.0, 0.0)
        if phase == "raise":
            linear[:, 2] += c.raise_height / c.raise_time
        elif phase == "shake":
            hand, angular = self._shake.twist(k, fingertip_pos)
            linear += hand
            weights = (1.0, 1.0)
        self.step += 1
        return linear, angular, weights
