"""The scripted lift test: the same grip, raise, hold and disturbance for every policy."""

from __future__ import annotations

import math
from bisect import bisect_right
from itertools import accumulate

import numpy as np

from reflex_envs.envs.disturbance import ShakeScript, check_disturbance
from reflex_envs.envs.grasp_axis import PINCH, Opposition, across_rows
from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.geometry.vec3 import divide
from reflex_envs.sim.robot import side_shares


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

    Grip: each fingertip moves across the grasp axis toward the other side
    (:func:`~reflex_envs.envs.grasp_axis.across_rows`; two fingers: along the line toward the
    other) at
    ``clip(lift_grip_gain (s_i lift_grip_force - F_i), +-squeeze_speed)``, F_i its sensed normal
    force [N] (0 without a sensed contact) and s_i its share of its side's force
    (:func:`~reflex_envs.sim.robot.side_shares`: 1 with two fingers; 1/2, 1, 1/2 with three,
    so 2.5 N on fingertips 1 and 3 balance 5 N on fingertip 2): a bounded, regulated pinch, the same
    for every policy. Phases (:func:`lift_phases`, whole control steps): squeeze (grip only), raise
    (grip plus ``raise_height / raise_time`` upward), hold (grip only), then the disturbance's
    phases: shake (grip plus :class:`~reflex_envs.envs.disturbance.ShakeScript`) and settle, or
    twist, release and pull (grip only; the env applies the wrench in twist and pull). It reads
    fingertip positions and the tactile reading only, never the object.
    """

    def __init__(
        self,
        config: GraspTaskConfig,
        dt: float,
        disturbance: str = "none",
        opposition: Opposition = PINCH,
    ) -> None:
        self.config = config
        self.dt = dt
        self.opposition = opposition
        self.phases = lift_phases(config, dt, disturbance)
        self._starts = list(accumulate((n for _, n in self.phases), initial=0))
        """First step of each phase, then the total (plain ints)."""
        self.step = 0
        """Control steps of the test run so far."""
        self._shake = ShakeScript(config, dt, opposition)
        m = sum(len(side) for side in opposition)
        self._grip_target = config.lift_grip_force * side_shares(opposition, m)
        """Normal force [N] each fingertip is regulated to while the test grips, (m,)."""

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
        self, fingertip_pos: np.ndarray, normal_force: np.ndarray | list[float]
    ) -> tuple[np.ndarray, np.ndarray, tuple[float, ...]]:
        """(linear (m, 3), angular (m, 3), m angular weights) for the coming control step, from
        the fingertip centres (m, 3) [m] and sensed normal forces (m,) [N]; advances one step."""
        c = self.config
        phase, k = self.phase(), self.phase_step()
        m = len(fingertip_pos)
        top, gain = c.squeeze_speed, c.lift_grip_gain
        rise = c.raise_height / c.raise_time if phase == "raise" else 0.0
        # Plain floats: numpy's elementwise IEEE arithmetic, each row's squared norm summed in
        # order from +0.0 (as np.add.reduce sums a row of 3), numpy's division (NaN for
        # coincident fingertips), the speed clipped as np.minimum/np.maximum clip (NaN kept,
        # the bound on a tie). The one difference from the numpy code: a NaN normal force on
        # coincident fingertips multiplies a NaN speed by a NaN direction, and which operand's
        # sign bit the NaN product keeps may differ from numpy's (which varies by SIMD lane).
        # The env never gets there: non-finite physics raises PhysicsDiverged first.
        rows = []
        for (x, y, z), target, force in zip(
            across_rows(np.asarray(fingertip_pos, dtype=float).tolist(), self.opposition),
            self._grip_target.tolist(),
            normal_force,
            strict=True,
        ):
            norm = math.sqrt(0.0 + x * x + y * y + z * z)
            speed = gain * (target - float(force))
            speed = speed if speed > -top or speed != speed else -top
            speed = speed if speed < top or speed != speed else top
            row = [speed * divide(x, norm), speed * divide(y, norm), speed * divide(z, norm)]
            if phase == "raise":
                row[2] += rise
            rows.append(row)
        linear = np.array(rows)
        angular = np.zeros((m, 3))
        weights = (0.0,) * m
        if phase == "shake":
            hand, angular = self._shake.twist(k, fingertip_pos)
            linear += hand
            weights = (1.0,) * m
        self.step += 1
        return linear, angular, weights
