"""The plain-float paths of the Grasp env's contact step (tactile stages, ideal reading,
observation, true angle, lift-test twists) against the numpy code they replaced, bit for bit
(signed zeros included), on recorded grasp states and on random and degenerate input.

The reference functions below are the earlier implementations, kept here verbatim (their
arithmetic is the specification), the methods and helpers they called copied beside them as they
were (``ref_divide``, ``ref_contact_rows``, ``ref_normal_forces``, ``ref_without_rows``); the true
angle is checked against the numpy grasp-angle reference of tests/test_reflex_bit_identity.py.
Every episode must stay identical to the bit.
"""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import reflex_envs  # noqa: F401
from policies import ReflexPolicy
from reflex_envs.envs.grasp_axis import across_rows, side_centre
from reflex_envs.envs.grasp_config import GraspTaskConfig
from reflex_envs.envs.grasp_interface import FORCE_RANGE, in_contact
from reflex_envs.envs.grasp_observation import (
    _buffer,
    contact_rows_in_world,
    fingertip_frames,
    grasp_observation,
)
from reflex_envs.envs.lift_test import LiftTest
from reflex_envs.sensors import (
    PRESETS,
    ContactProbability,
    LocationNoise,
    MinForce,
    TactileReading,
    TactileSensor,
    ideal_reading,
    scale_noise,
)
from reflex_envs.sim.robot import THREE_FINGER, TWO_FINGER, address_index
from tests.test_reflex_bit_identity import ref_grasp_angles, same


# ------------------------------------------------------------ the numpy reference arithmetic
def ref_divide(a: float, b: float) -> float:
    """a / b as numpy divides (inf or NaN, with its warning, for b == 0)."""
    return a / b if b != 0.0 else float(np.divide(a, b))


def ref_contact_rows(reading: TactileReading) -> list[bool]:
    return [any(row) for row in reading.point.tolist()]


def ref_normal_forces(reading: TactileReading) -> list[float]:
    # Plain floats: for two 3-vectors this is several times faster than numpy calls.
    values = []
    for (fx, fy, fz), (px, py, pz) in zip(
        reading.force.tolist(), reading.point.tolist(), strict=True
    ):
        norm = math.sqrt(px * px + py * py + pz * pz)
        values.append(-(fx * px + fy * py + fz * pz) / norm if norm > 0.0 else 0.0)
    return values


def ref_location_noise(reading: TactileReading, rng: np.random.Generator, std_rad: float):
    n = reading.n_fingertips
    z = rng.standard_normal(4 * n)
    if not any(reading.point.ravel().tolist()):  # no contact point: nothing to move
        return reading
    gauss = z[: 3 * n].reshape(n, 3)
    angle = 0.0 + std_rad * z[3 * n :]
    cos, sin = np.cos(angle).tolist(), np.sin(angle).tolist()
    point = reading.point
    radius = [math.sqrt(x) for x in np.einsum("ij,ij->i", point, point).tolist()]
    u = [  # zero rows stay zero
        [c / (r if r > 0.0 else 1.0) for c in row]
        for row, r in zip(point.tolist(), radius, strict=True)
    ]
    along = np.einsum("ij,ij->i", gauss, np.array(u)).tolist()
    tangent = [
        [g - a * c for g, c in zip(g_row, u_row, strict=True)]
        for g_row, a, u_row in zip(gauss.tolist(), along, u, strict=True)
    ]
    t_array = np.array(tangent)
    tangent_norm = [math.sqrt(x) for x in np.einsum("ij,ij->i", t_array, t_array).tolist()]
    rotated = np.array(
        [
            [(r * c) * uc + ref_divide(r * s, n) * tc for uc, tc in zip(u_row, t_row, strict=True)]
            for r, c, s, n, u_row, t_row in zip(radius, cos, sin, tangent_norm, u, tangent,
                                                strict=True)  # fmt: skip
        ]
    )
    return TactileReading(reading.prob, rotated, reading.force)


def ref_contact_probability(
    reading: TactileReading, rng: np.random.Generator, spec: ContactProbability
) -> TactileReading:
    has_contact = ref_contact_rows(reading)
    n = len(has_contact)
    if not any(has_contact):  # prob 0 everywhere; the same draws
        if spec.logit_std > 0.0:
            rng.normal(0.0, spec.logit_std, n)
        return TactileReading(np.zeros(n), reading.point, reading.force)
    f50, width = spec.force_50_newton, spec.width_newton
    logit = [(f - f50) / width for f in ref_normal_forces(reading)]
    if spec.logit_std > 0.0:
        noise = rng.normal(0.0, spec.logit_std, n).tolist()
        logit = [a + b for a, b in zip(logit, noise, strict=True)]
    tanh = np.tanh(np.array([0.5 * a for a in logit])).tolist()
    # the logistic function, overflow-free; 0 without a contact point
    prob = [0.5 * (1.0 + h) * c for h, c in zip(tanh, has_contact, strict=True)]
    return TactileReading(np.array(prob), reading.point, reading.force)


def ref_without_rows(reading: TactileReading, lost: list[bool]) -> TactileReading:
    if not any(lost):
        return reading
    keep = ~np.array(lost)
    return TactileReading(
        prob=reading.prob * keep,
        point=reading.point * keep[:, None],
        force=reading.force * keep[:, None],
    )


def ref_min_force(reading: TactileReading, newtons: float) -> TactileReading:
    if newtons > 0.0 and not any(reading.point.ravel().tolist()):  # every normal force 0
        return TactileReading(reading.prob * 0.0, reading.point * 0.0, reading.force * 0.0)
    return ref_without_rows(reading, [f < newtons for f in ref_normal_forces(reading)])


def ref_ideal_reading(model: mujoco.MjModel, data: mujoco.MjData, info) -> TactileReading:
    tip_geoms = info.fingertip_geom_ids.tolist()
    n = len(tip_geoms)
    if data.ncon == 0:
        return TactileReading.no_contact(n)
    contacts = data.contact
    # Plain ints: for the few contacts of a step, faster than numpy's comparisons.
    pairs = contacts.geom.tolist()
    touching = [i for i, (g1, g2) in enumerate(pairs) if g1 in tip_geoms or g2 in tip_geoms]
    reading = TactileReading.no_contact(n)
    if not touching:  # no contact involves a fingertip
        return reading
    frames = contacts.frame
    positions = contacts.pos
    force_world = np.zeros((n, 3))
    direction_world = np.zeros((n, 3))
    normal_total = [0.0] * n
    wrench = np.zeros(6)
    for i in touching:
        geom1, geom2 = pairs[i]
        mujoco.mj_contactForce(model, data, i, wrench)
        normal = float(wrench[0])
        if normal <= 0.0:
            continue
        # Contact frame rows: normal (geom1 -> geom2), two tangents; the force acts on geom2.
        force_on_geom2 = wrench[:3] @ frames[i].reshape(3, 3)
        for tip, geom_id in enumerate(tip_geoms):
            if geom_id == geom2:
                force_world[tip] += force_on_geom2
            elif geom_id == geom1:
                force_world[tip] -= force_on_geom2
            else:
                continue
            offset = positions[i] - data.geom_xpos[geom_id]
            dist = math.sqrt(offset @ offset)
            if dist > 0.0:
                direction_world[tip] += (normal / dist) * offset
            normal_total[tip] += normal
    for tip in range(n):
        length = math.sqrt(direction_world[tip] @ direction_world[tip])
        if normal_total[tip] <= 0.0 or length == 0.0:
            continue
        rot = data.site_xmat[info.fingertip_site_ids[tip]].reshape(3, 3)
        reading.point[tip] = (info.fingertip_radius / length) * direction_world[tip] @ rot
        reading.force[tip] = force_world[tip] @ rot
        reading.prob[tip] = 1.0
    return reading


def ref_contacts_in_world(data, robot, point_local):
    ids = robot.fingertip_site_ids
    m = len(ids)
    if not point_local.any():
        return np.zeros((m, 3)), np.zeros((m, 3))
    rot = data.site_xmat[ids].reshape(m, 3, 3)
    offset = np.einsum("kij,kj->ki", rot, point_local).tolist()
    points, normals = [], []
    for (x, y, z), centre in zip(offset, data.site_xpos[ids].tolist(), strict=True):
        length = math.sqrt((x * x + y * y) + z * z)
        if length > 0.0:
            points.append([centre[0] + x, centre[1] + y, centre[2] + z])
            normals.append([x / length, y / length, z / length])
        else:
            points.append([0.0, 0.0, 0.0])
            normals.append([0.0, 0.0, 0.0])
    return np.array(points), np.array(normals)


def ref_grasp_observation(data, robot, reading) -> dict[str, np.ndarray]:
    ids = robot.fingertip_site_ids
    buffer = _buffer(len(robot.qpos_adr), len(ids))
    at = buffer.slices
    flat = np.empty(buffer.size)
    flat[at["qpos"]] = data.qpos[robot.qpos_adr]
    flat[at["qvel"]] = data.qvel[robot.dof_adr]
    flat[at["fingertip_pos"]] = data.site_xpos[ids].ravel()
    site_xmat = data.site_xmat
    for quat, site in zip(buffer.quat, ids.tolist(), strict=True):
        mujoco.mju_mat2Quat(flat[quat], site_xmat[site])
    flat[at["tactile_prob"]] = reading.prob
    flat[at["tactile_point"]] = reading.point.ravel()
    # np.minimum/np.maximum: np.clip's values, without its Python dispatch.
    force = flat[at["tactile_force"]]
    np.minimum(np.maximum(reading.force.ravel(), -FORCE_RANGE), FORCE_RANGE, out=force)
    if reading.point.any():  # contacts_in_world gives zeros without a contact point
        points, normals = ref_contacts_in_world(data, robot, reading.point)
        flat[at["contact_point"]] = points.ravel()
        flat[at["contact_normal"]] = normals.ravel()
    else:
        flat[at["contact_point"].start : at["contact_normal"].stop] = 0.0
    flat32 = flat.astype(np.float32)
    return {
        key: flat32[span] if shape is None else flat32[span].reshape(shape)
        for key, span, shape in buffer.views
    }


def ref_across(fingertip_pos: np.ndarray, opposition) -> np.ndarray:
    a = side_centre(fingertip_pos, opposition[0])
    b = side_centre(fingertip_pos, opposition[1])
    out = np.empty((len(fingertip_pos), 3))
    out[list(opposition[0])] = b - a
    out[list(opposition[1])] = a - b
    return out


def ref_fingertip_twists(test: LiftTest, fingertip_pos: np.ndarray, normal_force):
    """LiftTest.fingertip_twists's numpy arithmetic, for the coming step (advances nothing)."""
    c = test.config
    phase, k = test.phase(), test.phase_step()
    m = len(fingertip_pos)
    inward = ref_across(fingertip_pos, test.opposition)
    inward /= np.linalg.norm(inward, axis=1, keepdims=True)
    error = test._grip_target - np.asarray(normal_force, dtype=float)
    speed = np.minimum(np.maximum(c.lift_grip_gain * error, -c.squeeze_speed), c.squeeze_speed)
    linear = speed[:, None] * inward
    angular = np.zeros((m, 3))
    weights = (0.0,) * m
    if phase == "raise":
        linear[:, 2] += c.raise_height / c.raise_time
    elif phase == "shake":
        hand, angular = test._shake.twist(k, fingertip_pos)
        linear += hand
        weights = (1.0,) * m
    return linear, angular, weights


# ------------------------------------------------------------------------------- helpers
def same_reading(a: TactileReading, b: TactileReading) -> bool:
    return same(a.prob, b.prob) and same(a.point, b.point) and same(a.force, b.force)


def random_reading(rng: np.random.Generator, m: int) -> TactileReading:
    """Contacts on some fingertips (points on the 10 mm sphere, forces about it), with zero,
    tiny, NaN and exactly tangential rows now and then."""
    point, force, prob = np.zeros((m, 3)), rng.normal(0.0, 0.1, (m, 3)), np.zeros(m)
    for k in range(m):
        case = rng.integers(0, 8)
        if case == 0:
            continue  # no contact: only the force channel's noise
        u = rng.standard_normal(3)
        u /= np.linalg.norm(u)
        point[k] = 0.01 * u
        force[k] = -rng.uniform(0.0, 4.0) * u + rng.normal(0.0, 0.2, 3)
        prob[k] = 1.0
        if case == 1:
            point[k] = [1e-300, 0.0, -0.0]
        elif case == 2:
            force[k] = np.cross(u, rng.standard_normal(3))  # tangential: normal force 0
        elif case == 3 and rng.random() < 0.2:
            point[k, 0] = np.nan
    return TactileReading(prob, point, force)


@pytest.fixture(scope="module")
def grasp_states() -> list[tuple[mujoco.MjModel, mujoco.MjData]]:
    """Copies of the env's data after every step of CFGD closing on objects and lifting them
    (two- and three-finger hands): fingertips touching, one or two contacts each."""
    states = []
    for env_id, seed in (("ReflexEnvs/Grasp-v0", 0), ("ReflexEnvs/Grasp3F-v0", 1)):
        env = gym.make(env_id)
        policy = ReflexPolicy("cfgd")
        obs, _ = env.reset(seed=seed)
        for _ in range(260):
            obs, _, terminated, truncated, _ = env.step(policy.predict(obs)[0])
            data = env.unwrapped.data
            if data.ncon:
                states.append((env.unwrapped, mujoco.MjData(data.model)))
                mujoco.mj_copyData(states[-1][1], data.model, data)
            if terminated or truncated:
                break
        env.close()
    return states


# ------------------------------------------------------------------------------- the tests
@pytest.mark.parametrize("m", [2, 3])
def test_the_changed_sensor_stages_are_the_numpy_ones(rng: np.random.Generator, m: int) -> None:
    for std in (0.0, math.radians(2.5), math.radians(40.0)):
        location = LocationNoise(std).build(0.01)
        location.reset(np.random.default_rng(1))
        reference = np.random.default_rng(1)
        for _ in range(400):
            reading = random_reading(rng, m)
            with np.errstate(invalid="ignore", divide="ignore"):
                got, want = location(reading, 0.0), ref_location_noise(reading, reference, std)
            assert same_reading(got, want)
        assert location._rng.bit_generator.state == reference.bit_generator.state
    for spec in (ContactProbability(0.6, 0.1, 0.3), ContactProbability(1.7, 0.25, 0.0)):
        stage = spec.build(0.01)
        stage.reset(np.random.default_rng(2))
        reference = np.random.default_rng(2)
        for _ in range(400):
            reading = random_reading(rng, m)
            assert same_reading(
                stage(reading, 0.0), ref_contact_probability(reading, reference, spec)
            )
        assert stage._rng.bit_generator.state == reference.bit_generator.state
    for newtons in (0.0, 0.5, 2.0):
        stage = MinForce(newtons).build(0.01)
        for _ in range(400):
            reading = random_reading(rng, m)
            assert same_reading(stage(reading, 0.0), ref_min_force(reading, newtons))


def test_the_ideal_reading_observation_and_true_angle_are_the_numpy_ones(grasp_states) -> None:
    angles = 0
    for env, data in grasp_states:
        robot = env.robot
        noisy = TactileSensor(scale_noise(PRESETS["paper"], 2.0), robot.fingertip_radius)
        ideal = ideal_reading(data.model, data, robot)
        assert same_reading(ideal, ref_ideal_reading(data.model, data, robot))
        noisy.reset(np.random.default_rng(data.ncon))
        for reading in (ideal, noisy(ideal, 0.0), TactileReading.no_contact(len(ideal.prob))):
            got, want = (
                grasp_observation(data, robot, reading),
                ref_grasp_observation(data, robot, reading),
            )
            assert list(got) == list(want)
            for key in want:
                assert got[key].dtype == want[key].dtype and got[key].shape == want[key].shape
                assert got[key].tobytes() == want[key].tobytes(), key
            world = contact_rows_in_world(*fingertip_frames(data, robot), reading.point)
            ref_world = ref_contacts_in_world(data, robot, reading.point)
            assert same(world[0], ref_world[0]) and same(world[1], ref_world[1])
        true_contact = in_contact(ideal.prob)
        env.data = data
        angle = env._true_mean_angle(ideal, true_contact)
        if true_contact.all():
            points, normals = ref_contacts_in_world(data, robot, ideal.point)
            assert same(angle, float(ref_grasp_angles(points, normals).mean()))
            angles += 1
        else:
            assert math.isnan(angle)
    assert angles >= 50  # steps with every fingertip touching


@pytest.mark.parametrize("opposition", [TWO_FINGER.opposition, THREE_FINGER.opposition])
def test_across_and_the_lift_twists_are_the_numpy_ones(
    rng: np.random.Generator, opposition
) -> None:
    m = sum(len(side) for side in opposition)
    configs = (
        GraspTaskConfig(),
        GraspTaskConfig(squeeze_speed=0.0),  # a clip bound of 0: numpy's signed-zero ties
        GraspTaskConfig(squeeze_speed=1.0, lift_grip_gain=1.0),
    )
    phases = set()
    for config in configs:
        for disturbance in ("none", "shake", "wrench"):
            test = LiftTest(config, 0.005, disturbance, opposition)
            while not test.done:
                phases.add(test.phase())
                tips = rng.standard_normal((m, 3)) * 0.05
                tips[rng.random((m, 3)) < 0.1] = -0.0
                force = rng.uniform(0.0, 10.0, m)
                force[rng.random(m) < 0.2] = config.lift_grip_force  # error exactly 0
                if rng.random() < 0.05:
                    tips[:] = tips[0]  # coincident fingertips: no squeeze direction (NaN)
                else:  # (a NaN times a NaN: which NaN's sign numpy keeps varies by lane)
                    force[rng.random(m) < 0.05] = np.nan
                normal_force = force if rng.random() < 0.5 else force.tolist()
                got_across = np.array(across_rows(tips.tolist(), opposition))
                assert same(got_across, ref_across(tips, opposition))
                with np.errstate(invalid="ignore", divide="ignore"):
                    want = ref_fingertip_twists(test, tips, normal_force)
                    got = test.fingertip_twists(tips, normal_force)
                assert same(got[0], want[0]) and same(got[1], want[1]) and got[2] == want[2]
    assert {"shake", "twist", "release", "pull"} <= phases


def test_the_robot_indices_are_slices_of_the_same_entries() -> None:
    env = gym.make("ReflexEnvs/Grasp3F-v0").unwrapped
    env.reset(seed=0)
    robot, data = env.robot, env.data
    assert isinstance(robot.qpos_index, slice) and isinstance(robot.dof_index, slice)
    assert same(data.qpos[robot.qpos_index], data.qpos[robot.qpos_adr])
    assert same(data.qvel[robot.dof_index], data.qvel[robot.dof_adr])
    gappy = np.array([3, 4, 6])
    assert address_index(gappy) is gappy and address_index(np.array([5])) == slice(5, 6)
    env.close()
