"""ReflexEnvs/Grasp-v0 and its variants: the simulated arm-hand (two or three fingers) closing on
an object."""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium.utils import EzPickle

from reflex_envs.checks import check_choice, check_int, check_number
from reflex_envs.control import FingertipController
from reflex_envs.envs.disturbance import check_disturbance
from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.envs.grasp_interface import (
    CONTACT_THRESHOLD,
    LIFT_METRIC_KEYS,
    decode_action,
    grasp_action_space,
    grasp_observation_space,
    in_contact,
    measured_mean_angle,
)
from reflex_envs.envs.grasp_observation import (
    contact_rows_in_world,
    fingertip_frames,
    grasp_observation,
)
from reflex_envs.envs.lift_outcome import LiftRun
from reflex_envs.envs.lift_test import lift_phases
from reflex_envs.envs.pregrasp import EpisodeSetup, sample_setup
from reflex_envs.envs.regime import PhysicalRegime, Value, regime_model
from reflex_envs.envs.validation import (
    MAX_EPISODE_SECONDS,
    MAX_FRAME_PX,
    PREGRASP_ERROR_MAX,
    check_families,
    check_sizes,
    validate_action,
)
from reflex_envs.geometry import grasp_angle_rows
from reflex_envs.geometry.vec3 import total
from reflex_envs.rendering import check_rendering
from reflex_envs.sensors import (
    TactileNoise,
    TactileReading,
    TactileSensor,
    ideal_reading,
    make_tactile_noise,
    scale_noise,
)
from reflex_envs.sim.objects import (
    OBJECT_BODY,
    OBJECT_JOINT,
    PAPER_FAMILIES,
    ObjectSpec,
    add_object,
)
from reflex_envs.sim.physics import (
    PhysicsDiverged,
    hold_configuration,
    state_key,
    step_joint_velocity,
)
from reflex_envs.sim.robot import TWO_FINGER, ArmHand, RobotInfo, arm_hand_named
from reflex_envs.sim.scene import build_controller_model, robot_scene_spec

HOME_ARM = np.array([0.2442, 0.3613, 2.7839, -1.4274, 0.1265, -1.3755, 3.0248])
"""Arm configuration [rad] with the palm at (0.45, 0, 0.45) m pointing down, pinch axis along
world y (least-squares IK of the palm pose); the fingertips clear every object from here."""
PALM_DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""World-from-palm rotation of the pre-grasp: palm x (approach) down, palm y along world y."""


def home_configuration(config: GraspTaskConfig, arm_hand: ArmHand = TWO_FINGER) -> np.ndarray:
    """Joint positions [rad] (``arm_hand.joints``): the arm at :data:`HOME_ARM`, every finger
    pre-shaped open so the fingertips face the other side (MCP = -opening, PIP = +opening)."""
    joints = arm_hand.joints
    q = np.zeros(len(joints))
    q[:7] = HOME_ARM
    for finger in arm_hand.fingers:
        q[joints.index(f"finger{finger}_mcp")] = -config.finger_opening
        q[joints.index(f"finger{finger}_pip")] = config.finger_opening
    return q


@lru_cache(maxsize=32)
def _scene_model(obj: ObjectSpec, arm_hand: ArmHand) -> mujoco.MjModel:
    """``arm_hand``, the table and ``obj`` compiled once per pair (MjSpec composition)."""
    spec = robot_scene_spec(arm_hand=arm_hand)
    add_object(spec, obj, pos=np.zeros(3), quat=np.array([1.0, 0.0, 0.0, 0.0]))
    return spec.compile()


class GraspEnv(gym.Env[dict[str, np.ndarray], np.ndarray], EzPickle):
    """The arm-hand closes on an object from an imprecise pre-grasp, sensing only by touch.

    Lee et al.'s simulation study (Sec. IV-C): a 7-DoF arm with an 8-DoF two-finger hand and
    10 mm spherical tactile fingertips; ``hand="three_finger"`` swaps in a 12-DoF three-finger
    hand of the same fingers (fingers 1 and 3 side by side, finger 2 opposing them; see
    docs/environments.md). Shapes below are the two-finger hand's; with three fingers the
    joint entries have 19 rows, the fingertip entries 3, and the action 20 entries.

    Each reset draws an object (``objects``, ``sizes``) and a pose from ``env.np_random``, and
    reaches (eq. 9, through the joint-space QP) to a pre-closure
    configuration whose target carries the paper's perception error, scaled by
    ``pregrasp_error``: boxes rotated about the vertical, cylinders offset horizontally,
    ellipsoids vertically. The fingers are open and not touching; closing them makes contact.

    Observation (``Dict`` of float32 ``Box``es, identical for sim and hardware):

    ===================  =======  ==============================================================
    key                  shape    meaning
    ===================  =======  ==============================================================
    ``qpos``, ``qvel``   (15,)    arm joints 1-7, then (splay, MCP, PIP, DIP) x 2 [rad, rad/s]
    ``fingertip_pos``    (2, 3)   fingertip sphere centres, world frame [m] (forward kinematics)
    ``fingertip_quat``   (2, 4)   fingertip frames, world, wxyz (z toward the pinching side)
    ``tactile_prob``     (2,)     contact probability as the sensor reports it
    ``tactile_point``    (2, 3)   contact point on the sphere, fingertip frame [m] (0 if none)
    ``tactile_force``    (2, 3)   contact force on the fingertip, fingertip frame [N]
    ``contact_point``    (2, 3)   the sensed contact in the world frame [m] (0 if none)
    ``contact_normal``   (2, 3)   unit normal out of the fingertip (into the object), world
    ===================  =======  ==============================================================

    ``contact_point`` and ``contact_normal`` are computed from the sensor reading and the
    fingertip pose, as a robot would; no simulator state enters the observation.

    Action: ``Box(-1, 1, (16,), float32)``. ``a[:15]`` is the joint velocity command as a fraction
    of each joint's velocity limit (MJCF); ``a[15] > 0`` asks for the lift test. Values outside
    [-1, 1] are clipped; NaN, inf, overflow or a wrong shape raise ValueError, bool, complex,
    string or object entries TypeError, and a rejected action changes nothing. Joint velocities
    are tracked at 1 kHz by PD on an integrated target with gravity compensation; one step is
    5 ms.

    Lift test: once asked for, the env ignores the joint commands and runs the same script for
    every policy (:class:`~reflex_envs.envs.lift_test.LiftTest`): squeeze 0.25 s, raise 10 cm in
    1 s, hold 1 s, each fingertip regulating its sensed normal force to
    ``config.lift_grip_force`` (5 N); then the ``disturbance`` (docs/environments.md), and it
    terminates. ``info["is_success"]``: after the hold, the object is still between the
    fingertips and above the table. "shake" shakes the hand (``disturbance_survived``: still
    held after it); "wrench" ramps a torque about the pinch axis, then a downward force, on the
    object until it slips (``resisted_torque_nm``, ``resisted_force_n``). The scripts read no
    object state.

    Reward (shaping for learning; reward == sum of ``info["reward_*"]``): ``reward_contact``
    per fingertip truly touching the object, ``reward_angle`` times the decrease of the true mean
    grasp angle while both touch, ``reward_success`` at a successful lift, ``reward_knocked``
    when the object is knocked away (weights in :class:`GraspTaskConfig`).

    The true angle at the lift request falls back to the last one with both fingertips truly
    touching within ``config.lift_angle_window`` (sliding contacts flicker for single physics
    steps). Truncation: ``max_episode_seconds`` (a lift test asked for before it runs to its
    end), the object knocked away (``info["knocked_away"]``), or a
    physics blow-up (``info["physics_diverged"]``; the last finite observation is returned).

    Each step's first physics substep reuses the previous step's final ``mj_forward`` (bit for
    bit the full step) unless ``qpos`` or ``qvel`` was changed since; after changing the model
    or other ``data`` fields between steps, call ``mujoco.mj_forward(model, data)`` so that the
    change also applies to that substep.

    ``info`` (privileged, for metrics only): ``object_pos``, ``object_quat``, ``true_contact``
    (2,), ``true_grasp_angle_deg`` (mean of phi_1, phi_2; None unless both fingertips touch),
    ``lifting``, ``qp_status``; at the end
    of an episode also ``is_success``, ``grasp_angle_at_lift_deg``,
    ``measured_grasp_angle_at_lift_deg``, ``time_to_lift_s``, ``object_displacement_m`` (NaN when
    no lift was asked for), ``object_family``, ``object_size``, the episode's ``friction`` and
    ``mass_scale``, ``hold_slip_mm`` (the object's motion relative to the fingertip midpoint
    over the hold [mm]; NaN unless the hold ran), ``disturbance_survived``,
    ``resisted_force_n`` [N] and ``resisted_torque_nm`` [N m] (None unless they apply).

    Args:
        objects: families to draw from: "box", "cylinder", "ellipsoid" (the paper's, five sizes
            each), "superquadric", "torus" (procedural).
        sizes: distinct integer indices (0-4, smallest first) of the paper sizes to draw from;
            None for all. They apply to box, cylinder and ellipsoid; an error if ``objects``
            holds none of these.
        tactile_noise: "none", "paper", "harsh", or a :class:`~reflex_envs.sensors.TactileNoise`.
        pregrasp_error: scale of the pre-grasp error, in [0, 3] (0 = perfect pre-grasp).
        max_episode_seconds: time limit [s], in (0, 3600].
        render_mode: None, "rgb_array" or "human".
        width, height: rgb_array frame size [px], integers in [1, 4096].
        config: task constants (:class:`GraspTaskConfig`).
        friction: sliding friction of the fingertip-object contacts, in [0.01, 10], or a
            (low, high) range drawn uniformly at each reset.
        mass_scale: factor on the object's mass and inertia, in [0.01, 100], or a range.
        tactile_noise_scale: factor on every magnitude of the ``tactile_noise`` model (0: ideal
            sensor, 1: the model as given, 2: twice as noisy; rate and latency unchanged).
        disturbance: "none", "shake" or "wrench" (after the lift test's hold).
        hand: "two_finger" (the paper's) or "three_finger"
            (:data:`~reflex_envs.sim.robot.HANDS`).

    Ranges are drawn from ``env.np_random`` at reset after the object and its pose (friction,
    then mass scale); numbers draw nothing, so the default regime's episodes are unchanged.

    Every argument is checked here: a TypeError (wrong kind) or ValueError (not allowed) names
    it, its value and what is allowed.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 50}

    def __init__(
        self,
        objects: tuple[str, ...] | list[str] | str = PAPER_FAMILIES,
        sizes: tuple[int, ...] | list[int] | None = None,
        tactile_noise: str | TactileNoise = "paper",
        pregrasp_error: float = 1.0,
        max_episode_seconds: float = 8.0,
        render_mode: str | None = None,
        width: int = 320,
        height: int = 240,
        config: GraspTaskConfig | None = None,
        friction: Value = 1.0,
        mass_scale: Value = 1.0,
        tactile_noise_scale: float = 1.0,
        disturbance: str = "none",
        hand: str = "two_finger",
    ) -> None:
        EzPickle.__init__(
            self, objects, sizes, tactile_noise, pregrasp_error, max_episode_seconds,
            render_mode, width, height, config, friction, mass_scale, tactile_noise_scale,
            disturbance, hand,
        )  # fmt: skip
        self.arm_hand = arm_hand_named(hand)
        self.families = check_families(objects)
        self.sizes = check_sizes(sizes, self.families)
        self.pregrasp_error = check_number(
            "pregrasp_error", pregrasp_error, low=0.0, high=PREGRASP_ERROR_MAX
        )
        self.max_episode_seconds = check_number(
            "max_episode_seconds", max_episode_seconds, low=0.0, low_open=True,
            high=MAX_EPISODE_SECONDS,
        )  # fmt: skip
        self.render_mode = check_choice(
            "render_mode", render_mode, (None, *self.metadata["render_modes"])
        )
        check_rendering(render_mode)
        self.width = check_int("width", width, low=1, high=MAX_FRAME_PX)
        self.height = check_int("height", height, low=1, high=MAX_FRAME_PX)
        if config is not None and not isinstance(config, GraspTaskConfig):
            raise TypeError(f"config must be a GraspTaskConfig or None, got {config!r}")
        self.regime = PhysicalRegime(friction, mass_scale)
        self.disturbance = check_disturbance(disturbance)
        noise = scale_noise(make_tactile_noise(tactile_noise), tactile_noise_scale)
        self.config = config or GraspTaskConfig()
        self.controller = FingertipController(
            build_controller_model(self.arm_hand), self.arm_hand
        )
        self.robot: RobotInfo = self.controller.robot
        self.sensor = TactileSensor(noise, self.robot.fingertip_radius)
        self.dt = self.config.substeps * self.controller.model.opt.timestep
        lift_phases(self.config, self.dt, self.disturbance)  # phase times in whole steps
        self.observation_space = grasp_observation_space(self.robot)
        self.action_space = grasp_action_space(self.robot.nq)

        self.model: mujoco.MjModel | None = None
        self.data: mujoco.MjData | None = None
        self._renderer: mujoco.Renderer | None = None
        self._viewer = None
        self._regime_models: dict[ObjectSpec, mujoco.MjModel] = {}

    # ------------------------------------------------------------------ reset
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if options:
            raise ValueError(f"GraspEnv.reset takes no options, got {sorted(options)}")
        rng = self.np_random
        setup = sample_setup(rng, self.families, self.sizes, self.pregrasp_error, self.config)
        self.setup = setup
        pristine = _scene_model(setup.obj, self.arm_hand)
        self._object_body = pristine.body(OBJECT_BODY).id
        self._friction, self._mass_scale = self.regime.sample(rng)
        self.model = regime_model(pristine, self._regime_models, setup.obj,
                                  self.robot.fingertip_geom_ids, self._object_body,
                                  self._friction, self._mass_scale)  # fmt: skip
        self.data = mujoco.MjData(self.model)
        self._object_qpos_adr = int(self.model.joint(OBJECT_JOINT).qposadr[0])
        self._place_object(setup)
        q = self._pregrasp_configuration(setup)
        self.data.qpos[self.robot.qpos_adr] = q
        hold_configuration(self.model, self.data, self.robot)
        for _ in range(self.config.settle_steps):
            step_joint_velocity(self.model, self.data, self.robot, np.zeros(self.robot.nq),
                                self.config.substeps, forwarded=True)  # fmt: skip
        self.data.time = 0.0
        self._forwarded = state_key(self.data)
        self.sensor.reset(np.random.default_rng(rng.integers(2**63)))
        self._lift: LiftRun | None = None
        self._lift_metrics: dict[str, Any] = {}
        self._object_start = self._object_pos().copy()
        ideal = ideal_reading(self.model, self.data, self.robot)
        true_contact = in_contact(ideal.prob)
        self._true_angle = self._true_mean_angle(ideal, true_contact)
        self._last_touch = (float("nan"), -np.inf)  # last true angle with all contacts, time
        self._reading = self.sensor(ideal, 0.0)
        self._obs = grasp_observation(self.data, self.robot, self._reading)
        self._qp_status = "ok"
        return self._obs, self._info(true_contact)

    def _pregrasp_configuration(self, setup: EpisodeSetup) -> np.ndarray:
        """Reach (eq. 9 through the QP) from home to the pre-closure configuration.

        The reach runs on the controller's model (robot and table, no object) and integrates
        joint velocities kinematically (``config.reach_step``): first to a point above the
        target, then down to it, with the palm held pointing down.
        """
        c = self.config
        q = home_configuration(self.config, self.arm_hand)
        above = setup.reach_target.copy()
        above[2] = max(above[2], setup.position[2] + setup.obj.rest_height + c.palm_clearance)
        q_min, q_max = self.robot.q_min, self.robot.q_max
        for waypoint in (above, setup.reach_target):
            for _ in range(c.reach_max_steps):
                result = self.controller.reach_step(q, waypoint, PALM_DOWN)
                # np.clip's and np.linalg.norm's values, without their Python dispatch
                q = np.minimum(np.maximum(q + result.qdot * c.reach_step, q_min), q_max)
                offset = self.controller.reach.fingertip_centre(q) - waypoint
                if math.sqrt(offset.dot(offset)) < c.reach_tolerance:
                    break
        return q

    def _lift_command(self) -> np.ndarray:
        """Joint velocities [rad/s] of the lift test's next step, through the same QP, from
        proprioception and the sensed normal forces; sets the step's external wrench."""
        tips = self.data.site_xpos[self.robot.fingertip_site_ids]
        reading = self._reading  # the sensed normal forces [N], 0 without a sensed contact
        sensed = [f if p > CONTACT_THRESHOLD else 0.0
                  for p, f in zip(reading.prob.tolist(), reading.normal_forces(), strict=True)]
        linear, angular, weights, wrench = self._lift.command(tips, sensed)
        self.data.xfrc_applied[self._object_body] = wrench
        q = self.data.qpos[self.robot.qpos_index]  # a view: track copies it into its own model
        result = self.controller.track(q, linear, angular, weights)
        self._qp_status = result.status
        return result.qdot

    def _place_object(self, setup: EpisodeSetup) -> None:
        joint = self.model.joint(OBJECT_JOINT)
        adr = joint.qposadr[0]
        half = 0.5 * setup.yaw
        self.data.qpos[adr : adr + 3] = setup.position
        self.data.qpos[adr + 3 : adr + 7] = [np.cos(half), 0.0, 0.0, np.sin(half)]

    # ------------------------------------------------------------------ step
    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self.data is None:
            raise RuntimeError("call reset() before step()")
        qdot_fraction, lift = decode_action(validate_action(action, self.action_space))
        if self._lift is None and lift:
            self._start_lift()
        if self._lift is not None:
            qdot = self._lift_command()
        else:
            qdot = qdot_fraction * self.robot.v_max
        # The last step left data forwarded, unless its state was changed from outside since.
        forwarded = state_key(self.data) == self._forwarded
        try:
            step_joint_velocity(self.model, self.data, self.robot, qdot, self.config.substeps,
                                forwarded)  # fmt: skip
        except PhysicsDiverged as exc:
            return self._end_diverged(str(exc))
        self._forwarded = state_key(self.data)
        ideal = ideal_reading(self.model, self.data, self.robot)
        self._reading = self.sensor(ideal, float(self.data.time))
        self._obs = grasp_observation(self.data, self.robot, self._reading)
        if self._lift is not None:
            adr = self._object_qpos_adr
            self._lift.observe(self._object_pos(), self.data.qpos[adr + 3 : adr + 7],
                               self.data.site_xpos[self.robot.fingertip_site_ids],
                               self.setup.position[2])  # fmt: skip

        c = self.config
        true_contact = in_contact(ideal.prob)
        touching = true_contact.tolist()
        angle = self._true_mean_angle(ideal, true_contact)
        rewards = {
            "reward_contact": c.reward_contact * float(sum(touching)),
            "reward_angle": 0.0,
            "reward_success": 0.0,
            "reward_knocked": 0.0,
        }
        if math.isfinite(angle) and math.isfinite(self._true_angle):
            rewards["reward_angle"] = c.reward_angle * (self._true_angle - angle)
        self._true_angle = angle
        if math.isfinite(angle):
            self._last_touch = (angle, float(self.data.time))

        terminated = truncated = False
        knocked = self._lift is None and self._object_displacement() > c.knocked_distance
        if self._lift is not None and self._lift.done:
            terminated = True
            success = bool(self._lift.lift_success)
            self._lift_metrics["is_success"] = success
            rewards["reward_success"] = c.reward_success * success
        elif knocked:
            truncated = True
            rewards["reward_knocked"] = c.reward_knocked
        elif self._lift is None and self.data.time >= self.max_episode_seconds - 1e-9:
            truncated = True  # a lift test asked for in time runs to its end
        info = self._info(true_contact)
        info.update(rewards)
        info["knocked_away"] = bool(knocked)
        if terminated or truncated:
            info.update(self._episode_metrics())
        if self.render_mode == "human":
            self.render()
        return self._obs, float(sum(rewards.values())), terminated, truncated, info

    def _end_diverged(self, message: str) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        """Truncate on a physics blow-up, returning the last finite observation."""
        info = {"physics_diverged": True, "error": message, **self._episode_metrics()}
        self.data = None  # the state is unusable until the next reset
        return self._obs, 0.0, False, True, info

    # ------------------------------------------------------------------ lift test
    def _start_lift(self) -> None:
        self._lift = self._lift_run()
        measured = measured_mean_angle(self._obs)
        angle = self._true_angle
        last_angle, last_time = self._last_touch
        if not np.isfinite(angle) and self.data.time - last_time <= self.config.lift_angle_window:
            angle = last_angle
        self._lift_metrics = {
            "grasp_angle_at_lift_deg": float(np.rad2deg(angle)),
            "measured_grasp_angle_at_lift_deg": float(np.rad2deg(measured)),
            "time_to_lift_s": float(self.data.time),
            "object_displacement_m": self._object_displacement(),
        }

    def _lift_run(self) -> LiftRun:
        return LiftRun(self.config, self.dt, self.disturbance, self.arm_hand.opposition)

    def _episode_metrics(self) -> dict[str, Any]:
        metrics: dict[str, Any] = {"is_success": False}
        metrics.update(dict.fromkeys(LIFT_METRIC_KEYS, float("nan")))
        outcome = self._lift_run() if self._lift is None else None
        metrics.update((outcome or self._lift).metrics)
        metrics.update(self._lift_metrics)
        metrics["object_family"] = self.setup.obj.family
        metrics["object_size"] = self.setup.size_index
        metrics["friction"] = self._friction
        metrics["mass_scale"] = self._mass_scale
        return metrics

    # ------------------------------------------------------------------ state helpers
    def _object_pos(self) -> np.ndarray:
        return self.data.xpos[self._object_body]

    def _object_displacement(self) -> float:
        offset = self._object_pos() - self._object_start
        return math.sqrt(offset.dot(offset))  # np.linalg.norm's arithmetic, less dispatch

    def _true_mean_angle(self, ideal: TactileReading, true_contact: np.ndarray) -> float:
        """Mean of phi_1 .. phi_m [rad] from the true contacts (``true_contact``: in_contact of
        the reading); NaN unless every fingertip touches."""
        if not all(true_contact.tolist()):
            return float("nan")
        frames = fingertip_frames(self.data, self.robot)
        points, normals = contact_rows_in_world(*frames, ideal.point)
        phi = grasp_angle_rows(points, normals).tolist()
        return total(phi) / len(phi)  # np.mean's operations: numpy's sum, one division

    def _info(self, true_contact: np.ndarray) -> dict[str, Any]:
        """The step's info; ``true_contact``: per fingertip, truly touching (bool (m,))."""
        adr = self._object_qpos_adr
        angle = self._true_angle
        return {
            "object_pos": self.data.qpos[adr : adr + 3].copy(),
            "object_quat": self.data.qpos[adr + 3 : adr + 7].copy(),
            "true_contact": true_contact,
            "true_grasp_angle_deg": math.degrees(angle) if math.isfinite(angle) else None,
            "lifting": self._lift is not None,
            "lift_phase": None if self._lift is None else self._lift.phase,
            "qp_status": self._qp_status,
        }

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        if self.render_mode is None or self.data is None:
            return None
        if self.render_mode == "human":
            return self._render_human()
        if self._renderer is None or self._renderer.model is not self.model:
            if self._renderer is not None:
                self._renderer.close()
            buffer = self.model.vis.global_  # the offscreen buffer, sized to the request
            buffer.offwidth = max(buffer.offwidth, self.width)
            buffer.offheight = max(buffer.offheight, self.height)
            self._renderer = mujoco.Renderer(self.model, self.height, self.width)
        camera = mujoco.MjvCamera()
        camera.lookat[:] = self.setup.position
        camera.distance, camera.azimuth, camera.elevation = 0.55, 150.0, -25.0
        self._renderer.update_scene(self.data, camera)
        return self._renderer.render()

    def _render_human(self) -> None:
        import mujoco.viewer

        if self._viewer is not None and self._viewer_model is not self.model:
            self._viewer.close()
            self._viewer = None
        if self._viewer is None:
            self._viewer = mujoco.viewer.launch_passive(self.model, self.data)
            self._viewer_model = self.model
        self._viewer.sync()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
