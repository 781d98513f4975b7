"""The three-finger arm-hand: its model, env and lift test; the two-finger one unchanged."""

from __future__ import annotations

import hashlib
import re

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import reflex_envs  # noqa: F401
from policies import ReflexPolicy
from reflex_envs.control import FingertipController
from reflex_envs.control.limits.collision_pairs import DEFAULT_COLLISION_PAIRS, collision_pairs
from reflex_envs.envs.disturbance import ShakeScript, WrenchRamp
from reflex_envs.envs.grasp_axis import across_rows, distance_to_fingertips, grasp_axis
from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.envs.grasp_interface import decode_action, encode_action
from reflex_envs.envs.lift_test import LiftTest
from reflex_envs.sim.robot import (
    ROBOT_XML,
    THREE_FINGER,
    TWO_FINGER,
    ArmHand,
    RobotInfo,
    arm_hand_for,
    arm_hand_of,
    robot_xml_path,
    side_shares,
)
from reflex_envs.sim.scene import build_controller_model

TIPS3 = np.array([[0.02, 0.05, 0.1], [0.0, -0.05, 0.1], [-0.02, 0.05, 0.1]])
"""Fingertip centres like the three-finger pre-grasp's [m]: 1 and 3 on one side, 2 opposing."""


def flex(speed: float = 0.15, lift: bool = False) -> np.ndarray:
    """Curl every finger of the three-finger hand (MCP and PIP) at ``speed`` of their limits."""
    fractions = np.zeros(THREE_FINGER.n_joints)
    for f in THREE_FINGER.fingers:
        for joint in ("mcp", "pip"):
            fractions[THREE_FINGER.joints.index(f"finger{f}_{joint}")] = speed
    return encode_action(fractions, lift)


def test_the_three_finger_model_copies_finger_one_exactly() -> None:
    """19 joints and actuators; finger 3 has finger 1's numbers (ranges, damping, gains, effort
    and velocity limits, link geometry, the tactile sphere's contact settings)."""
    model = THREE_FINGER.spec().compile()
    assert (model.njnt, model.nu, model.nnumeric) == (19, 19, 19)
    assert THREE_FINGER.joints == tuple(model.joint(i).name for i in range(model.njnt))
    for kind in ("splay", "mcp", "pip", "dip"):
        one, three = model.joint(f"finger1_{kind}"), model.joint(f"finger3_{kind}")
        for field in ("range", "damping", "armature", "axis"):
            np.testing.assert_array_equal(getattr(one, field), getattr(three, field), field)
        a1, a3 = model.actuator(f"finger1_{kind}"), model.actuator(f"finger3_{kind}")
        np.testing.assert_array_equal(a1.gainprm, a3.gainprm)
        np.testing.assert_array_equal(a1.forcerange, a3.forcerange)
        assert model.numeric(f"velocity_limit/finger3_{kind}").data[0] == (
            model.numeric(f"velocity_limit/finger1_{kind}").data[0]
        )
    for link in ("base", "proximal", "middle", "distal"):
        g1, g3 = model.geom(f"finger1_{link}_geom"), model.geom(f"finger3_{link}_geom")
        np.testing.assert_array_equal(g1.size, g3.size)
        np.testing.assert_array_equal(g1.rgba, g3.rgba)
    t1, t3 = model.geom("fingertip1"), model.geom("fingertip3")
    for field in ("size", "friction", "solref", "solimp", "priority", "condim", "contype"):
        np.testing.assert_array_equal(getattr(t1, field), getattr(t3, field), field)
    # Fingers 1 and 3 side by side (40 mm apart along palm z), finger 2 opposing at z = 0.
    b1, b2, b3 = (model.body(f"finger{f}_base").pos for f in (1, 2, 3))
    np.testing.assert_allclose([b1[1], b3[1], b2[1]], [0.0565, 0.0565, -0.0565])
    np.testing.assert_allclose([b1[2], b3[2], b2[2]], [0.02, -0.02, 0.0])
    # Self-collisions: every fingertip pair, each fingertip with the palm, and every link and
    # fingertip of the side-by-side fingers 1 and 3 with the other's.
    pairs = {
        frozenset((model.geom(int(g1)).name, model.geom(int(g2)).name))
        for g1, g2 in zip(model.pair_geom1, model.pair_geom2, strict=True)
    }
    parts = ("base_geom", "proximal_geom", "middle_geom", "distal_geom", "tip")
    side_by_side = {
        frozenset((f"finger1_{a}".replace("finger1_tip", "fingertip1"),
                   f"finger3_{b}".replace("finger3_tip", "fingertip3")))
        for a in parts for b in parts if not a == b == "tip"
    }  # fmt: skip
    assert len(model.pair_geom1) == 6 + 24
    assert pairs == {frozenset(p) for p in collision_pairs(THREE_FINGER)[:6]} | side_by_side
    assert len(collision_pairs(THREE_FINGER)) == 30


def test_the_two_finger_model_is_arm_hand_xml_unchanged() -> None:
    built = TWO_FINGER.spec().compile()
    direct = mujoco.MjModel.from_xml_path(str(robot_xml_path()))
    for field in ("body_pos", "jnt_range", "geom_size", "actuator_gainprm", "numeric_data"):
        np.testing.assert_array_equal(getattr(built, field), getattr(direct, field), field)
    assert collision_pairs(TWO_FINGER) == DEFAULT_COLLISION_PAIRS
    assert len(DEFAULT_COLLISION_PAIRS) == 18


def test_arm_hands_are_found_by_fingertip_count_and_in_a_model() -> None:
    assert arm_hand_for(2) is TWO_FINGER and arm_hand_for(3) is THREE_FINGER
    with pytest.raises(ValueError, match="no arm-hand with 4 fingertips; there are: 2, 3"):
        arm_hand_for(4)
    model = build_controller_model(THREE_FINGER)
    assert arm_hand_of(model) is THREE_FINGER
    robot = RobotInfo.from_model(model)
    assert (robot.nq, robot.n_fingertips) == (19, 3)
    np.testing.assert_allclose(robot.reference_local, [[0.0, 0.0, 0.01]] * 3)
    assert THREE_FINGER.centre_weights == (0.25, 0.5, 0.25)
    assert TWO_FINGER.centre_weights == (0.5, 0.5)


def test_the_controller_tracks_three_fingertips_and_checks_shapes() -> None:
    controller = FingertipController(build_controller_model(THREE_FINGER))
    q = np.zeros(19)
    q[:7] = [0.2442, 0.3613, 2.7839, -1.4274, 0.1265, -1.3755, 3.0248]
    up = np.tile([0.0, 0.0, 0.05], (3, 1))
    result = controller.track(q, up)
    assert result.qdot.shape == (19,)
    kin = controller.kinematics
    kin.update(q)
    for tip in THREE_FINGER.fingertips:
        velocity = kin.site_jacobian(tip)[:3] @ result.qdot
        np.testing.assert_allclose(velocity, [0.0, 0.0, 0.05], atol=2e-3)
    with pytest.raises(ValueError, match=r"track needs \(3, 3\) velocities and 3 angular"):
        controller.track(q, np.zeros((2, 3)))


def test_grasp3f_spaces_and_a_bad_hand_is_named() -> None:
    env = gym.make("ReflexEnvs/Grasp3F-v0")
    shapes = {k: s.shape for k, s in env.observation_space.spaces.items()}
    assert shapes["qpos"] == shapes["qvel"] == (19,)
    assert shapes["fingertip_quat"] == (3, 4) and shapes["tactile_prob"] == (3,)
    for key in ("fingertip_pos", "tactile_point", "tactile_force", "contact_point"):
        assert shapes[key] == (3, 3), key
    assert env.action_space.shape == (20,)
    fractions, lift = decode_action(encode_action(np.full(19, 0.5), True))
    assert fractions.shape == (19,) and lift
    with pytest.raises(ValueError, match="hand must be one of 'two_finger', 'three_finger'"):
        gym.make("ReflexEnvs/Grasp-v0", hand="four_finger")
    with pytest.raises(ValueError, match="shape"):
        env.reset(seed=0)
        env.step(np.zeros(16, np.float32))  # a two-finger action
    env.close()


def test_closing_three_fingers_touches_and_lifts_the_object() -> None:
    """Joint-space closing brings all three fingertips onto the object (true and sensed
    contact); the lift test then raises it and reports finite outcome metrics."""
    env = gym.make("ReflexEnvs/Grasp3F-v0", disturbance="shake")
    obs, info = env.reset(seed=0)
    assert not info["true_contact"].any()
    touched = sensed = None
    for step in range(1500):
        lift = sensed is not None and step > sensed + 10
        obs, _, terminated, truncated, info = env.step(flex(lift=lift))
        if touched is None and info["true_contact"].all():
            touched = step
            assert info["true_grasp_angle_deg"] is not None
        if sensed is None and (obs["tactile_prob"] > 0.5).all():
            sensed = step  # the paper's sensor: latency and a minimum force after the touch
            normals = obs["contact_normal"]
            np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-5)
        if terminated or truncated:
            break
    assert touched is not None and sensed is not None and touched <= sensed < 100
    assert terminated and info["is_success"]
    assert info["disturbance_survived"] is True
    assert 0.0 <= info["hold_slip_mm"] < 5.0
    assert np.isfinite(info["grasp_angle_at_lift_deg"])
    env.close()


@pytest.mark.parametrize(
    ("opposition", "named"),
    [
        (((0, 2), ()), "side 1 is empty"),
        (((0, 2), (1, 2)), "fingertips [2] are on both sides"),
        (((0, 3), (1,)), "fingertips [3] are not in range(3)"),
        (((0,), (1,)), "fingertips [2] are on neither side"),
        (((0, 2, 0), (1,)), "fingertips [0] repeated on side 0"),
    ],
)
def test_an_opposition_that_does_not_split_the_fingertips_is_named(opposition, named) -> None:
    with pytest.raises(ValueError, match=re.escape(named)):
        ArmHand(name="bad", xml=ROBOT_XML, fingers=(1, 2, 3), opposition=opposition)


def test_grasp_axis_sides_and_hull_distance() -> None:
    axis = grasp_axis(TIPS3, THREE_FINGER.opposition)
    np.testing.assert_allclose(axis, [0.0, 1.0, 0.0])
    inward = np.array(across_rows(TIPS3.tolist(), THREE_FINGER.opposition))
    np.testing.assert_allclose(inward, [[0, -0.1, 0], [0, 0.1, 0], [0, -0.1, 0]], atol=1e-15)
    np.testing.assert_array_equal(side_shares(THREE_FINGER.opposition, 3), [0.5, 1.0, 0.5])
    # two fingertips: the segment; three: the triangle (inside: the plane distance)
    tips2 = TIPS3[:2]
    assert distance_to_fingertips(np.array([0.01, 0.0, 0.13]), tips2) == pytest.approx(0.03)
    assert distance_to_fingertips(np.array([0.0, 0.02, 0.13]), TIPS3) == pytest.approx(0.03)
    assert distance_to_fingertips(np.array([0.0, 0.09, 0.1]), TIPS3) == pytest.approx(0.04)
    assert distance_to_fingertips(np.array([0.05, 0.05, 0.1]), TIPS3) == pytest.approx(0.03)


def test_the_lift_grip_balances_the_sides_of_three_fingertips() -> None:
    """At 2.5 N on fingertips 1 and 3 and 5 N on fingertip 2 the grip holds still; without
    contact every fingertip squeezes across the grasp axis at the squeeze speed."""
    config = GraspTaskConfig()
    test = LiftTest(config, 0.005, opposition=THREE_FINGER.opposition)
    linear, angular, weights = test.fingertip_twists(TIPS3.copy(), np.array([2.5, 5.0, 2.5]))
    np.testing.assert_allclose(linear, 0.0, atol=1e-15)
    assert angular.shape == (3, 3) and weights == (0.0, 0.0, 0.0)
    linear, *_ = test.fingertip_twists(TIPS3.copy(), np.zeros(3))
    speed = config.squeeze_speed
    np.testing.assert_allclose(linear, [[0, -speed, 0], [0, speed, 0], [0, -speed, 0]])


def test_the_shake_turns_three_fingertips_as_one_rigid_hand() -> None:
    """Fingertip velocities during the shake are a rigid-body twist about the grasp axis:
    v_i - v_j = omega x (x_i - x_j); the wrench's torque acts about the same axis."""
    config = GraspTaskConfig()
    shake = ShakeScript(config, 0.005, THREE_FINGER.opposition)
    linear, angular = shake.twist(37, TIPS3)
    omega = angular[0]
    np.testing.assert_array_equal(angular, np.tile(omega, (3, 1)))
    assert np.linalg.norm(np.cross(omega, [0.0, 1.0, 0.0])) < 1e-15 < np.linalg.norm(omega)
    for i, j in ((0, 1), (1, 2), (0, 2)):
        np.testing.assert_allclose(
            linear[i] - linear[j], np.cross(omega, TIPS3[i] - TIPS3[j]), atol=1e-15
        )
    wrench = WrenchRamp(config, 0.005, THREE_FINGER.opposition).wrench("twist", 9, TIPS3)
    np.testing.assert_allclose(wrench[3:], [0.0, config.wrench_torque_rate * 0.05, 0.0])


def _episode_digest(env_id: str, seed: int, steps: int, policy: str) -> str:
    """sha256 of a seeded episode: observations, actions, rewards, flags and infos."""
    env = gym.make(env_id)
    digest = hashlib.sha256()

    def feed(obs: dict, *rest: object) -> None:
        for key in sorted(obs):
            digest.update(np.ascontiguousarray(obs[key]).tobytes())
        digest.update(repr(rest).encode())

    obs, info = env.reset(seed=seed)
    reflex = ReflexPolicy("cfgd") if policy == "cfgd" else None
    rng = np.random.default_rng(seed)
    feed(obs, sorted(info.items()).__repr__())
    for t in range(steps):
        if reflex is not None:
            action, _ = reflex.predict(obs)
        else:
            action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
            action[-1] = 1.0 if t == steps - 20 else -1.0
        obs, reward, terminated, truncated, info = env.step(action)
        digest.update(action.tobytes())
        feed(obs, reward, terminated, truncated, sorted((k, repr(v)) for k, v in info.items()))
    env.close()
    return digest.hexdigest()


PINNED_VERSIONS = {"mujoco": "4.0.1", "numpy": "2.4.6"}
"""The versions the digests below were made with (before the three-finger hand existed)."""
PINNED = {
    ("ReflexEnvs/Grasp-v0", 3, 60, "random"): (
        "67617f3e5b5fad71b54d4a6e977ad37dbeac5e828be897953c85eadb3bfe29f0"
    ),
    ("ReflexEnvs/GraspSlippery-v0", 0, 60, "random"): (
        "2252dd6a646b1c9b3ab7a92b2d588f4973b678face2b5dbd3cfe66f51e0d2c66"
    ),
    ("ReflexEnvs/Grasp-v0", 1, 150, "cfgd"): (
        "c40ef45aea16995e7afdfbd12e0b079070cef9b6b8d20a1dd0923bf0bcbd392a"
    ),
    ("ReflexEnvs/GraspSlippery-v0", 2, 150, "cfgd"): (
        "d581f63eb3294991d99fe4604eff3b5d76984cc137aee854429f590b86c403bb"
    ),
}


@pytest.mark.parametrize("case", sorted(PINNED))
def test_two_finger_episodes_are_bit_identical_to_before_the_three_finger_hand(case) -> None:
    """Seeded Grasp-v0 / GraspSlippery-v0 episodes, random and CFGD actions, hash as they did
    before the arm-hand description was generalised (floating point differs across library
    versions, so the digests hold for the versions they were made with)."""
    versions = {"mujoco": mujoco.__version__, "numpy": np.__version__}
    if versions != PINNED_VERSIONS:
        pytest.skip(f"digests pinned with {PINNED_VERSIONS}, running {versions}")
    assert _episode_digest(*case) == PINNED[case]


def test_the_noisy_sensor_reads_three_fingertips_reproducibly() -> None:
    """Every noise stage (the "harsh" preset has them all) keeps three rows; the same seed gives
    the same readings; a fingertip without contact gets ghost contacts, one pressed loses some."""
    from reflex_envs.sensors import TactileReading, TactileSensor

    point = np.array([[0.0, 0.0, 0.01], [0.0, 0.01, 0.0], [0.0, 0.0, 0.0]])
    ideal = TactileReading(np.array([1.0, 1.0, 0.0]), point, -400.0 * point)  # 4 N pressed

    def readings(seed: int) -> list[TactileReading]:
        sensor = TactileSensor("harsh", 0.01)
        sensor.reset(np.random.default_rng(seed))
        return [sensor(ideal, 0.005 * k) for k in range(400)]

    a, b = readings(1), readings(1)
    assert all(r.point.shape == (3, 3) and r.prob.shape == (3,) for r in a)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.point, y.point)
        np.testing.assert_array_equal(x.force, y.force)
    sensed = np.array([r.prob > 0.5 for r in a[10:]])  # after the latency
    assert 0 < sensed[:, 2].sum() < 40  # ghosts on the free fingertip (1 % a sample)
    assert 300 < sensed[:, 0].sum() < 390  # the pressed ones are mostly seen, sometimes lost
