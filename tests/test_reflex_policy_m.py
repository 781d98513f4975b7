"""The reflex policy for m fingertips: the mode machine, the twists and the field choice for m = 3,
and the policy on the three-finger arm-hand (ReflexEnvs/Grasp3F-v0)."""

from __future__ import annotations

import copy
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

import reflex_envs  # noqa: F401
from policies import ReflexParams, ReflexPolicy
from policies.reflex.adjustment import FIELDS, adjustment_field
from policies.reflex.fields import (
    cfgd_velocity,
    m_contact_adjustment_velocity,
    pgd_velocity,
    tangent_projection,
)
from policies.reflex.grip import HoldForce
from policies.reflex.hand import fingertips_in
from policies.reflex.modes import Mode, ReflexModes
from policies.reflex.policy import adjusting_twists, closing_twists, rolling_velocity
from policies.reflex.virtual_fingers import SideAngles, SideField
from reflex_envs.evaluation import run_episode
from reflex_envs.geometry import grasp_angles

RADIUS = 0.01  # fingertip sphere radius [m]


def ring(n: int, radius: float = 0.03, twist_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """n contacts evenly spaced on a horizontal circle, normals toward its axis turned by
    ``twist_deg`` about world z (0: the normal lines meet at the centroid)."""
    angles = 2.0 * np.pi * np.arange(n) / n
    points = radius * np.stack([np.cos(angles), np.sin(angles), np.zeros(n)], axis=1)
    c, s = math.cos(math.radians(twist_deg)), math.sin(math.radians(twist_deg))
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return points, -points / radius @ turn.T


def feed(modes: ReflexModes, touching: list[bool], twist_deg: float, n: int):
    points, normals = ring(len(touching), twist_deg=twist_deg)
    prob = np.array([1.0 if t else 0.0 for t in touching])
    normals = normals * prob[:, None]  # a zero normal means no contact
    for _ in range(n):
        decision = modes.update(prob, points, normals)
    return decision


# ---------------------------------------------------------------- mode machine for m contacts
def test_three_fingertips_adjust_only_once_all_three_touch() -> None:
    modes = ReflexModes(ReflexParams(), n_fingertips=3)
    decision = feed(modes, [True, True, False], twist_deg=30.0, n=5)
    assert decision.mode is Mode.CLOSING and decision.touching.tolist() == [True, True, False]
    assert math.isnan(decision.mean_angle)
    decision = feed(modes, [True, True, True], twist_deg=30.0, n=2)
    assert decision.mode is Mode.ADJUSTING
    assert decision.mean_angle == pytest.approx(math.radians(30.0))  # every phi_i is the twist
    decision = feed(modes, [True, False, True], twist_deg=30.0, n=modes.params.loss_steps)
    assert decision.mode is Mode.CLOSING  # one lost contact of three is enough


def test_three_fingertips_lift_on_the_m_contact_angle() -> None:
    p = ReflexParams()
    modes = ReflexModes(p, n_fingertips=3)
    decision = feed(modes, [True] * 3, twist_deg=3.0, n=p.contact_steps + p.lift_steps - 2)
    assert decision.mode is Mode.ADJUSTING
    assert feed(modes, [True] * 3, twist_deg=3.0, n=1).mode is Mode.LIFTING
    vanilla = ReflexModes(p, adjust=False, n_fingertips=3)
    assert feed(vanilla, [True, True, False], twist_deg=40.0, n=5).mode is Mode.CLOSING
    assert feed(vanilla, [True] * 3, twist_deg=40.0, n=p.contact_steps).mode is Mode.LIFTING


def test_the_lift_deadline_counts_for_three_fingertips() -> None:
    p = ReflexParams(lift_deadline=0.1, adjust_timeout=math.inf)
    modes = ReflexModes(p, n_fingertips=3)
    late = int(round(p.lift_deadline / p.control_period))
    assert feed(modes, [True, True, False], twist_deg=40.0, n=late + 5).mode is Mode.CLOSING
    assert feed(modes, [True] * 3, twist_deg=40.0, n=p.contact_steps).mode is Mode.LIFTING


def test_hold_force_learns_the_edge_on_any_of_three_fingertips() -> None:
    p = ReflexParams(squeeze_detect_margin=2.0)
    grip = HoldForce(p, n_fingertips=3)
    on, off = np.array([True] * 3), np.array([True, True, False])
    for _ in range(p.contact_steps):
        grip.update(on, np.array([1.0, 1.0, 1.5]))
    for _ in range(p.loss_steps):
        target = grip.update(off, np.array([1.0, 1.0, 0.0]))
    assert grip.edge_force == pytest.approx(1.5) and target == pytest.approx(3.0)


# ---------------------------------------------------------------- fields and twists for m = 3
def test_the_field_for_two_contacts_is_the_papers_and_for_three_the_m_contact_one() -> None:
    assert adjustment_field("cfgd", 2) is cfgd_velocity is FIELDS["cfgd"]
    assert adjustment_field("pgd", 2) is pgd_velocity
    assert adjustment_field("vanilla", 2) is None and adjustment_field("vanilla", 3) is None
    assert adjustment_field("cfgd", 3) is cfgd_velocity  # the direct generalisation
    assert adjustment_field("pgd", 4) is pgd_velocity
    with pytest.raises(ValueError, match="at least 2 contacts"):
        adjustment_field("cfgd", 1)
    with pytest.raises(ValueError, match="cfgd, pgd, vanilla"):
        adjustment_field("sgd", 3)


def test_the_barrier_field_set_changes_cfgd_on_three_contacts_only() -> None:
    assert adjustment_field("cfgd", 3, "barrier") is m_contact_adjustment_velocity
    assert adjustment_field("cfgd", 2, "barrier") is cfgd_velocity  # the paper's on two
    assert adjustment_field("pgd", 3, "barrier") is pgd_velocity
    with pytest.raises(ValueError, match="m_contact"):
        adjustment_field("cfgd", 3, "spread")
    with pytest.raises(ValueError, match="m_contact_field"):
        ReflexPolicy("cfgd", m_contact_field="spread")


@pytest.mark.parametrize("method", ["cfgd", "pgd"])
def test_m_contact_field_vanishes_at_the_symmetric_grasp_and_turns_a_twisted_one(method) -> None:
    field = adjustment_field(method, 3)
    points, normals = ring(3)
    np.testing.assert_allclose(field(points, normals, 0.003), 0.0, atol=1e-12)
    points, normals = ring(3, twist_deg=20.0)
    v = field(points, normals, 0.003)
    np.testing.assert_allclose(tangent_projection(v, normals), v, atol=1e-12)
    step = points + 1e-3 * v / np.abs(v).max()
    assert grasp_angles(step, normals).sum() < grasp_angles(points, normals).sum()


def test_closing_twists_of_three_fingertips() -> None:
    p = ReflexParams()
    points, normals = ring(3)
    centres = points * (1.0 + RADIUS / 0.03) + np.array([0.0, 0.0, 0.2])
    modes = ReflexModes(p, n_fingertips=3)
    prob = np.array([1.0, 0.0, 0.0])
    for _ in range(p.contact_steps):
        decision = modes.update(prob, points, normals * prob[:, None])
    linear = closing_twists(decision, centres, np.array([0.4, 0.0, 0.0]), p)
    centroid = centres.mean(axis=0)
    for i in (1, 2):  # eq. (2): toward the centroid of the three fingertips
        direction = (centroid - centres[i]) / np.linalg.norm(centroid - centres[i])
        np.testing.assert_allclose(linear[i], p.closing_speed * direction, atol=1e-12)
    speed = p.squeeze_gain * (p.squeeze_force - 0.4)  # the touching one holds its force
    np.testing.assert_allclose(linear[0], speed * normals[0], atol=1e-12)


def test_adjusting_twists_of_three_fingertips_weigh_each_fingertip() -> None:
    p = ReflexParams()
    points, normals = ring(3, twist_deg=25.0)
    centres = points - RADIUS * normals
    modes = ReflexModes(p, n_fingertips=3)
    for _ in range(p.contact_steps):
        decision = modes.update(np.ones(3), points, normals)
    assert decision.mode is Mode.ADJUSTING
    # Fingertip frames: z along the normal, so the reference point (+z) is the contact.
    rot = np.stack([_frame(n) for n in normals])
    reference = np.array([0.0, 0.0, RADIUS])
    rot[0] = _frame(normals[0] + np.array([0.0, 0.0, 1.5]))  # contact 0 far from its reference
    field = adjustment_field("cfgd", 3)
    linear, angular, weights = adjusting_twists(
        decision, centres, rot, np.ones(3), reference, RADIUS, field, p
    )
    expected = field(points, normals, p.adjust_speed)
    expected *= min(1.0, p.adjust_speed_max / np.linalg.norm(expected, axis=1).max())  # one cap
    np.testing.assert_allclose(tangent_projection(linear, normals), expected, atol=1e-12)
    assert weights == (RADIUS**2, p.rolling_weight * RADIUS**2, p.rolling_weight * RADIUS**2)
    rolling = p.rolling * rolling_velocity(expected, normals, rot, RADIUS)
    np.testing.assert_allclose(angular[1:], rolling[1:], atol=1e-12)
    assert np.linalg.norm(angular[0]) == pytest.approx(p.rotation_speed)  # eq. (5)


def _frame(z: np.ndarray) -> np.ndarray:
    """A rotation whose z axis is ``z`` (normalised)."""
    z = z / np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def test_m_is_read_from_the_fingertip_positions() -> None:
    assert fingertips_in({"fingertip_pos": np.zeros((3, 3))}, 2) == 3
    assert fingertips_in({"fingertip_pos": np.zeros((5, 2, 3))}, 3) == 2  # a batch of 5
    assert fingertips_in({"qpos": np.zeros(15)}, 2) == 2  # missing: the check names it
    assert fingertips_in({"fingertip_pos": np.zeros(3)}, 2) == 2


# ---------------------------------------------------------------- the three-finger arm-hand
def pregrasp(env_id: str) -> dict[str, np.ndarray]:
    """The first observation (no contact yet) of ``env_id`` at seed 0."""
    with gym.make(env_id, tactile_noise="none") as env:
        return env.reset(seed=0)[0]


@pytest.mark.parametrize("method", ["cfgd", "pgd", "vanilla"])
def test_every_method_lifts_an_object_of_grasp3f(method: str) -> None:
    env = gym.make("ReflexEnvs/Grasp3F-v0")
    policy = ReflexPolicy(method)
    result = run_episode(env, policy, seed=2)
    env.close()
    info = result.final_info
    assert info["is_success"], info
    assert policy.controller.robot.n_fingertips == 3
    assert [len(d.touching) for d in policy.last_decisions] == [3]
    if method != "vanilla":  # lifted on the criterion, not on the timeout or the deadline
        assert info["measured_grasp_angle_at_lift_deg"] < 10.0
        assert info["time_to_lift_s"] < 2.0


def test_one_policy_drives_both_hands_and_a_given_controller_fixes_m() -> None:
    obs2, grasp3f_obs = pregrasp("ReflexEnvs/Grasp-v0"), pregrasp("ReflexEnvs/Grasp3F-v0")
    policy = ReflexPolicy("cfgd")
    assert policy.predict(obs2)[0].shape == (16,)
    action, _ = policy.predict(grasp3f_obs)  # another hand: a new episode on it
    assert action.shape == (20,) and action.dtype == np.float32
    assert policy.controller.robot.n_fingertips == 3
    batch = {k: np.stack([v, v]) for k, v in grasp3f_obs.items()}
    assert policy.predict(batch)[0].shape == (2, 20)
    assert policy.predict(obs2)[0].shape == (16,)
    fixed = ReflexPolicy("cfgd", controller=ReflexPolicy("cfgd").controller)
    with pytest.raises(ValueError, match=r"qpos.*\(15,\)"):
        fixed.predict(grasp3f_obs)
    four = {**grasp3f_obs, "fingertip_pos": np.zeros((4, 3), np.float32)}
    with pytest.raises(ValueError, match="no arm-hand with 4 fingertips; there are: 2, 3"):
        policy.predict(four)


def test_three_finger_observations_build_only_the_three_finger_hand_and_errors_keep_state() -> None:
    obs2, obs3 = pregrasp("ReflexEnvs/Grasp-v0"), pregrasp("ReflexEnvs/Grasp3F-v0")
    policy = ReflexPolicy("cfgd")
    bad3 = {**obs3, "qpos": np.full_like(obs3["qpos"], np.nan)}
    with pytest.raises(ValueError, match="qpos"):
        policy.predict(bad3)
    with pytest.raises(ValueError, match="episode_start"):
        policy.predict(obs3, episode_start=np.zeros(2, bool))
    assert policy._hands == {}  # nothing built is kept by a failed call
    for _ in range(3):
        assert policy.predict(obs3)[0].shape == (20,)
    assert list(policy._hands) == [3]  # no two-finger hand was built
    hand = policy._hands[3]
    with pytest.raises(ValueError, match="tactile_prob"):
        policy.predict({**obs2, "tactile_prob": np.full(2, np.inf, np.float32)})
    assert policy._hands == {3: hand} and policy.controller is hand.controller


# ---------------------------------------------------------------- virtual fingers
OPPOSITION_3F = ((0, 2), (1,))


def two_plus_one(offset: float = 0.0, gap: float = 0.023, width: float = 0.05):
    """Contacts on a box: fingertips 0 and 2 side by side (``gap`` apart along z) on the face
    x = -width/2, fingertip 1 on the face x = +width/2 at height ``offset`` [m]."""
    points = np.array(
        [[-width / 2, 0.0, gap / 2], [width / 2, 0.0, offset], [-width / 2, 0, -gap / 2]]
    )
    normals = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    return points, normals


def test_virtual_fingers_of_one_fingertip_a_side_are_the_papers_contacts() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        points = rng.normal(size=(2, 3)) * 0.03
        normals = rng.normal(size=(2, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        angles = SideAngles(((0,), (1,)))(points, normals)
        np.testing.assert_allclose(angles, grasp_angles(points, normals), atol=1e-12)
        sided = SideField(cfgd_velocity, ((0,), (1,)))(points, normals, 0.003)
        np.testing.assert_allclose(sided, cfgd_velocity(points, normals, 0.003), atol=1e-15)


def test_virtual_fingers_are_at_rest_where_the_thumb_faces_the_pair() -> None:
    points, normals = two_plus_one()
    # The m-contact criterion wants the side-by-side pair merged: about 20 deg at a 23 mm gap.
    assert np.degrees(grasp_angles(points, normals).mean()) > 15.0
    merge = cfgd_velocity(points, normals, 0.003)
    assert merge[0, 2] < 0.0 < merge[2, 2]  # the m-contact CFGD pulls the pair together
    np.testing.assert_allclose(SideAngles(OPPOSITION_3F)(points, normals), 0.0, atol=1e-12)
    np.testing.assert_allclose(SideField(cfgd_velocity, OPPOSITION_3F)(points, normals, 1.0), 0.0)
    points, normals = two_plus_one(offset=0.02)  # the thumb 2 cm off: it moves back, the pair
    v = SideField(cfgd_velocity, OPPOSITION_3F)(points, normals, 0.003)  # moves as one
    np.testing.assert_allclose(v[0], v[2], atol=1e-15)
    assert v[1, 2] < 0.0 < v[0, 2]  # eq. (8): each side descends the other side's angle
    np.testing.assert_allclose(v[:, 0], 0.0, atol=1e-15)  # in the faces' tangent planes


def test_virtual_finger_policy_lifts_a_box_of_grasp3f_before_the_timeout() -> None:
    env = gym.make("ReflexEnvs/Grasp3FBox-v0")
    plain = run_episode(env, ReflexPolicy("cfgd"), seed=1).final_info
    sides = ReflexPolicy("cfgd", virtual_fingers=True)
    info = run_episode(env, copy.deepcopy(pickle.loads(pickle.dumps(sides))), seed=1).final_info
    env.close()
    p = ReflexParams()
    assert info["is_success"] and info["time_to_lift_s"] < p.adjust_timeout
    assert plain["time_to_lift_s"] > p.adjust_timeout  # stalled on the merging criterion
