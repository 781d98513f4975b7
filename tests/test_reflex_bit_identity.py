"""The plain-float paths of the reflex policy and the grasp geometry against the numpy
expressions they replaced, bit for bit (signed zeros included), on random and degenerate input.

The reference functions below are the earlier numpy implementations, kept here verbatim (their
arithmetic is the specification): every episode must stay identical to the bit.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest

import reflex_envs  # noqa: F401
from policies import ReflexParams, ReflexPolicy
from policies.reflex import fields, policy
from policies.reflex.fields import BARRIER_RATIO
from policies.reflex.modes import Mode, ModeDecision, ReflexModes
from policies.reflex.virtual_fingers import SideAngles, SideField, side_contacts
from reflex_envs.envs.grasp_interface import encode_action, encode_velocities
from reflex_envs.geometry import (
    cross_finger_gradient,
    grasp_angle_gradients,
    grasp_angles,
    separation_barrier_gradient,
    stability_gradient,
)
from reflex_envs.geometry.vec3 import cross, dot, mean_row, norm, sum_rows, total

N_CASES = 300
FIELDS = (fields.cfgd_velocity, fields.pgd_velocity, fields.m_contact_adjustment_velocity)
"""Two with a plain-float form (a ``rows`` attribute) and one without (the general path)."""


# ------------------------------------------------------------ the numpy reference arithmetic
def ref_grasp_angles(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    b = points.sum(axis=0) / len(points) - points
    phi = np.arctan2(norm(cross(normals, b)), dot(normals, b))
    return np.where(norm(b) > 1e-12, phi, 0.5 * np.pi)


def ref_grasp_angle_gradients(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    m = len(points)
    b = points.sum(axis=0) / len(points) - points
    b_len = norm(b)
    safe_len = np.where(b_len > 1e-12, b_len, 1.0)
    b_hat = b / safe_len[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):
        n_hat = normals / norm(normals)[:, None]
    perp = n_hat - dot(n_hat, b_hat)[:, None] * b_hat
    sin = norm(perp)
    ok = (sin > 1e-12) & (b_len > 1e-12)
    d_phi_d_b = np.where(ok[:, None], -perp / np.where(ok, sin * safe_len, 1.0)[:, None], 0.0)
    weights = np.full((m, m), 1.0 / m) - np.eye(m)
    return weights[:, :, None] * d_phi_d_b[:, None, :]


def ref_cross_finger_gradient(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    g = ref_grasp_angle_gradients(points, normals)
    m = g.shape[0]
    return g.sum(axis=0) - g[np.arange(m), np.arange(m)]


def ref_tangent_projection(vectors: np.ndarray, normals: np.ndarray) -> np.ndarray:
    return vectors - dot(vectors, normals)[..., None] * normals


def ref_pgd(points: np.ndarray, normals: np.ndarray, speed: float) -> np.ndarray:
    grad = ref_grasp_angle_gradients(points, normals).sum(axis=0)
    return -speed * ref_tangent_projection(grad, normals)


def ref_cfgd(points: np.ndarray, normals: np.ndarray, speed: float) -> np.ndarray:
    return -speed * ref_tangent_projection(ref_cross_finger_gradient(points, normals), normals)


def ref_m_contact(points: np.ndarray, normals: np.ndarray, speed: float) -> np.ndarray:
    """fields.m_contact_adjustment_velocity (CFGD with the separation barrier) on the references."""
    if len(points) == 2:
        return ref_cfgd(points, normals, speed)
    gap = BARRIER_RATIO * np.sqrt(np.max(np.sum((points[:, None] - points[None]) ** 2, axis=-1)))
    push = -speed * ref_tangent_projection(separation_barrier_gradient(points, gap), normals)
    g = ref_tangent_projection(ref_grasp_angle_gradients(points, normals).sum(axis=0), normals)
    gg = float(np.sum(g * g))
    return ref_cfgd(points, normals, speed) + (
        push if gg <= 1e-24 else push - (np.sum(push * g) / gg) * g
    )


REF_FIELDS = (
    (fields.cfgd_velocity, ref_cfgd),
    (fields.pgd_velocity, ref_pgd),
    (fields.m_contact_adjustment_velocity, ref_m_contact),
)
"""Each field under test and its numpy reference."""


def ref_field(field: Callable) -> Callable:
    """The reference of ``field``: :data:`REF_FIELDS`' entry, a SideField's on its field's
    reference; a field of the tests' own is its own reference."""
    if isinstance(field, SideField):
        return lambda p, n, speed: ref_side_field(p, n, speed, field.field, field.opposition)
    return next((ref for f, ref in REF_FIELDS if f is field), field)


def ref_normal_force(force: np.ndarray, point: np.ndarray) -> np.ndarray:
    length = norm(point)
    inward = -dot(force, point)
    return np.divide(inward, length, out=np.zeros_like(inward), where=length > 0)


def ref_holding_speed(force: np.ndarray, p: ReflexParams, target: float | None) -> np.ndarray:
    limit, gain = p.squeeze_speed_max, p.squeeze_gain
    target = p.squeeze_force if target is None else target
    return np.array([max(-limit, min(limit, gain * (target - f))) for f in force.tolist()])


def ref_closing_twists(
    d: ModeDecision, pos: np.ndarray, force: np.ndarray, p: ReflexParams, hold: float | None
) -> np.ndarray:
    to_centre = pos.mean(axis=0) - pos
    dist = norm(to_centre)[:, None]
    linear = p.closing_speed * np.divide(
        to_centre, dist, out=np.zeros_like(to_centre), where=dist > 0
    )
    if d.touched.any():
        linear = np.where(d.touched[:, None], p.reclosing_speed * d.normals, linear)
    if d.touching.any():
        speed = ref_holding_speed(force, p, hold)[:, None] * d.normals
        linear = np.where(d.touching[:, None], speed, linear)
    return linear


def ref_rolling_velocity(
    tangential: np.ndarray, normals: np.ndarray, rot: np.ndarray, radius: float
) -> np.ndarray:
    roll = cross(tangential, normals) / radius
    flexion = rot[:, :, 1]
    finger_axis = rot[:, :, 0].sum(axis=0)
    finger_axis /= np.sqrt(finger_axis @ finger_axis)
    own = dot(roll, flexion)[:, None] * flexion
    return own + (roll @ finger_axis).mean() * finger_axis


def ref_adjusting_twists(d, pos, rot, force, reference_local, radius, field, p, hold_force):
    points, normals = d.points, d.normals
    tangential = ref_field(field)(points, normals, p.adjust_speed)
    peak = float(norm(tangential).max())
    if peak > p.adjust_speed_max:
        tangential *= p.adjust_speed_max / peak
    hold = ref_holding_speed(force, p, hold_force)[:, None] * normals
    linear = (tangential + hold) - p.normal_speed * normals
    u = np.einsum("mij,mj->mi", rot, np.broadcast_to(reference_local, pos.shape))
    w = points - pos
    theta = np.arctan2(norm(cross(u, w)), dot(u, w))
    rotate = (theta > p.valid_angle).tolist()
    rolling_alpha = p.rolling_weight if p.rolling > 0.0 else 0.0
    alpha = [1.0 if r else rolling_alpha for r in rotate]
    if not any(alpha):
        return linear, None, (0.0,) * len(alpha)
    if p.rolling > 0.0:
        angular = p.rolling * ref_rolling_velocity(tangential, normals, rot, radius)
    else:
        angular = np.zeros_like(linear)
    if any(rotate):
        axis = cross(u, w)
        length = norm(axis)[:, None]
        scale = (norm(u) * norm(w))[:, None]
        eq5 = p.rotation_speed * np.divide(
            axis, length, out=np.zeros_like(axis), where=length > 1e-12 * scale
        )
        angular[rotate] = eq5[rotate]
    return linear, angular, tuple(a * radius * radius for a in alpha)


def ref_side_contacts(points, normals, opposition):
    unit = normals / np.maximum(norm(normals), 1e-12)[:, None]
    centres = np.stack(
        [
            points[side[0]] if len(side) == 1 else points[list(side)].mean(axis=0)
            for side in opposition
        ]
    )
    sums = np.stack([unit[list(side)].sum(axis=0) for side in opposition])
    length = norm(sums)[:, None]
    side_normals = np.divide(sums, length, out=np.zeros_like(sums), where=length > 1e-12)
    return centres, side_normals


def ref_side_angles(points, normals, opposition):
    centres, side_normals = ref_side_contacts(points, normals, opposition)
    with np.errstate(invalid="ignore", divide="ignore"):
        angles = ref_grasp_angles(centres, side_normals)
    return np.where(norm(side_normals) > 0.0, angles, np.pi / 2)


def ref_side_field(points, normals, speed, field, opposition):
    centres, side_normals = ref_side_contacts(points, normals, opposition)
    if not np.all(norm(side_normals) > 0.0):
        return np.zeros_like(points, dtype=float)
    side_velocity = ref_field(field)(centres, side_normals, speed)
    velocity = np.empty_like(points, dtype=float)
    for side, v in zip(opposition, side_velocity, strict=True):
        velocity[list(side)] = v
    return ref_tangent_projection(velocity, normals)


# ------------------------------------------------------------------------------ the inputs
def same(a: np.ndarray | float, b: np.ndarray | float) -> bool:
    """Equal bit for bit (float64), signed zeros included."""
    return np.asarray(a, dtype=float).tobytes() == np.asarray(b, dtype=float).tobytes()


def vectors(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Entries over many magnitudes, with exact and negative zeros and repeated values."""
    x = rng.standard_normal(shape) * 10.0 ** rng.integers(-6, 3, shape)
    kind = rng.integers(0, 12, shape)
    x[kind == 0] = 0.0
    x[kind == 1] = -0.0
    return x


def contacts(rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Contact points and normals, some degenerate: coincident points, zero normals, normals
    along the levers (phi = 0 or pi)."""
    points, normals = vectors(rng, (m, 3)), vectors(rng, (m, 3))
    case = rng.integers(0, 6)
    if case == 0:
        points[1] = points[0]
    elif case == 1:
        normals[0] = 0.0
    elif case == 2:
        normals = points.sum(axis=0) / m - points  # phi = 0
    elif case == 3:
        normals[-1] = -(points.sum(axis=0) / m - points)[-1]  # phi = pi
    elif case == 4:
        points[:] = points[0]
    return points, normals


def rotations(rng: np.random.Generator, m: int) -> np.ndarray:
    quat = rng.standard_normal((m, 4))
    return policy.quat_to_rotation(quat / np.linalg.norm(quat, axis=1, keepdims=True))


def decision(rng: np.random.Generator, m: int) -> ModeDecision:
    points, normals = contacts(rng, m)
    flags = [tuple(bool(b) for b in rng.integers(0, 2, m)) for _ in range(3)]
    touching, touched = flags[0], tuple(a or b for a, b in zip(*flags[:2], strict=True))
    return ModeDecision(
        "closing",
        touching,
        touched,
        tuple(map(tuple, points.tolist())),
        tuple(map(tuple, normals.tolist())),
        flags[2],
        float("nan"),
    )


# ------------------------------------------------------------------------------- the tests
def test_the_sum_helpers_are_numpys_sums(rng: np.random.Generator) -> None:
    for m in range(1, 13):
        for _ in range(N_CASES // 10):
            x = vectors(rng, (m, 3))
            assert same(sum_rows(x.tolist()), x.sum(axis=0))
            assert same(mean_row(x.tolist()), x.mean(axis=0))
            assert same(total(x[:, 0].tolist()), x[:, 0].sum())  # pairwise from m = 8 on
    assert same(sum_rows([(-0.0, -0.0, -0.0)] * 2), np.full((2, 3), -0.0).sum(axis=0))
    assert same(mean_row([(-0.0, -0.0, -0.0)] * 2), np.full((2, 3), -0.0).mean(axis=0))


@pytest.mark.parametrize("m", [2, 3, 4, 9])
def test_grasp_angles_and_gradients_are_the_numpy_ones(rng: np.random.Generator, m: int) -> None:
    for _ in range(N_CASES):
        points, normals = contacts(rng, m)
        with np.errstate(invalid="ignore", divide="ignore"):
            assert same(grasp_angles(points, normals), ref_grasp_angles(points, normals))
        g = ref_grasp_angle_gradients(points, normals)
        assert same(grasp_angle_gradients(points, normals), g)
        assert same(stability_gradient(points, normals), g.sum(axis=0))
        assert same(
            cross_finger_gradient(points, normals), ref_cross_finger_gradient(points, normals)
        )
        assert same(fields.pgd_velocity(points, normals, 0.003), ref_pgd(points, normals, 0.003))
        assert same(fields.cfgd_velocity(points, normals, 0.003), ref_cfgd(points, normals, 0.003))


@pytest.mark.parametrize("m", [2, 3, 4, 9])
def test_normal_force_and_closing_twists_are_the_numpy_ones(
    rng: np.random.Generator, m: int
) -> None:
    p = ReflexParams()
    for _ in range(N_CASES):
        force, point = vectors(rng, (m, 3)), vectors(rng, (m, 3))
        expected = ref_normal_force(force, point)
        assert same(policy.normal_force(force, point), expected)
        pos, d = vectors(rng, (m, 3)), decision(rng, m)
        if rng.integers(0, 4) == 0:
            pos[:] = pos[0]  # no centroid direction
        hold = None if rng.integers(0, 2) else float(rng.uniform(0.5, 4.0))
        closing = policy.closing_twists(d, pos, expected, p, hold)
        assert same(closing, ref_closing_twists(d, pos, expected, p, hold))


@pytest.mark.parametrize("m", [2, 3, 4, 9])
@pytest.mark.parametrize(
    "params",
    [ReflexParams(), ReflexParams(rolling=0.0), ReflexParams(normal_speed=0.002, rolling=0.5)],
    ids=["default", "no_rolling", "push"],
)
def test_adjusting_twists_are_the_numpy_ones(
    rng: np.random.Generator, m: int, params: ReflexParams
) -> None:
    reference = np.tile([0.0, 0.0, 0.01], (m, 1))
    for k in range(N_CASES):
        d = decision(rng, m)
        pos = np.array(d.point_rows) + 0.01 * rng.standard_normal((m, 3))
        rot = rotations(rng, m)
        force = rng.uniform(0.0, 3.0, m)
        field = FIELDS[k % 3]
        with np.errstate(invalid="ignore", divide="ignore"):
            expected = ref_adjusting_twists(
                d, pos, rot, force, reference, 0.01, field, params, None
            )
        got = policy.adjusting_twists(d, pos, rot, force, reference, 0.01, field, params)
        assert same(got[0], expected[0])
        assert (got[1] is None) == (expected[1] is None)
        if got[1] is not None:
            assert same(got[1], expected[1])
        assert got[2] == expected[2]


def test_the_normal_force_of_negative_zero_products_is_numpys() -> None:
    """Products of -0.0 only: numpy's row sum from +0.0 gives -(+0.0) / |p| = -0.0."""
    force, point = np.array([[-0.0, 0.0, -0.0]]), np.array([[1.0, -2.0, 3.0]])
    expected = ref_normal_force(force, point)
    assert np.signbit(expected[0]) and expected[0] == 0.0
    assert same(policy.normal_force(force, point), expected)


def test_rolling_velocity_is_the_numpy_one(rng: np.random.Generator) -> None:
    for m in (2, 3, 4, 9):
        for _ in range(N_CASES):
            t, n, rot = vectors(rng, (m, 3)), vectors(rng, (m, 3)), rotations(rng, m)
            assert same(
                policy.rolling_velocity(t, n, rot, 0.01), ref_rolling_velocity(t, n, rot, 0.01)
            )


@pytest.mark.parametrize(
    "opposition",
    [
        ((0, 2), (1,)),
        ((0,), (1,)),
        ((0, 1), (2, 3)),
        ((0, 2, 4, 6, 8), (1, 3, 5, 7)),
        (tuple(range(8)), (8,)),
    ],
    ids=["2+1", "1+1", "2+2", "5+4", "8+1"],
)
def test_virtual_fingers_are_the_numpy_ones(rng: np.random.Generator, opposition) -> None:
    m = 1 + max(max(side) for side in opposition)
    angles = SideAngles(opposition)
    for k in range(N_CASES):
        points, normals = contacts(rng, m)
        if k % 5 == 0:
            normals[opposition[0][-1]] = -normals[opposition[0][0]]  # a side's normals cancel
        assert same(
            side_contacts(points, normals, opposition),
            ref_side_contacts(points, normals, opposition),
        )
        assert same(angles(points, normals), ref_side_angles(points, normals, opposition))
        field = FIELDS[k % 2]
        expected = ref_side_field(points, normals, 0.003, field, opposition)
        assert same(SideField(field, opposition)(points, normals, 0.003), expected)


@pytest.mark.parametrize("opposition", [((0, 2), (1,)), ((0, 1), (2, 3))], ids=["2+1", "2+2"])
def test_adjusting_on_virtual_fingers_is_the_numpy_one(rng: np.random.Generator, opposition):
    """adjusting_twists on a SideField (its row form, no arrays between) against the numpy
    reference of the field on arrays."""
    m, p = 1 + max(max(side) for side in opposition), ReflexParams()
    reference = np.tile([0.0, 0.0, 0.01], (m, 1))
    for k in range(N_CASES):
        d = decision(rng, m)
        pos = np.array(d.point_rows) + 0.01 * rng.standard_normal((m, 3))
        rot, force = rotations(rng, m), rng.uniform(0.0, 3.0, m)
        field = SideField(FIELDS[k % 2], opposition)
        with np.errstate(invalid="ignore", divide="ignore"):
            expected = ref_adjusting_twists(d, pos, rot, force, reference, 0.01, field, p, None)
        got = policy.adjusting_twists(d, pos, rot, force, reference, 0.01, field, p)
        assert same(got[0], expected[0])
        assert (got[1] is None) == (expected[1] is None)
        if got[1] is not None:
            assert same(got[1], expected[1])


@dataclass
class ScaledField:
    """A field of the tests' own, without a row form: ``factor`` times ``field``; unhashable (a
    dataclass that is not frozen)."""

    field: Callable[[np.ndarray, np.ndarray, float], np.ndarray]
    factor: float

    def __call__(self, points: np.ndarray, normals: np.ndarray, speed: float) -> np.ndarray:
        return self.factor * self.field(points, normals, speed)


def test_an_unhashable_field_is_called_on_arrays(rng: np.random.Generator) -> None:
    """A field without a row form, hashable or not, is called on new arrays of the contacts,
    directly and on the virtual fingers."""
    field = ScaledField(ref_cfgd, 0.5)
    with pytest.raises(TypeError):
        hash(field)
    p, m, opposition = ReflexParams(), 3, ((0, 2), (1,))
    reference = np.tile([0.0, 0.0, 0.01], (m, 1))
    for _ in range(N_CASES // 10):
        d = decision(rng, m)
        pos = np.array(d.point_rows) + 0.01 * rng.standard_normal((m, 3))
        rot, force = rotations(rng, m), rng.uniform(0.0, 3.0, m)
        for f in (field, SideField(field, opposition)):
            with np.errstate(invalid="ignore", divide="ignore"):
                expected = ref_adjusting_twists(d, pos, rot, force, reference, 0.01, f, p, None)
            got = policy.adjusting_twists(d, pos, rot, force, reference, 0.01, f, p)
            assert same(got[0], expected[0])


def test_a_nan_in_the_field_is_not_scaled_as_by_numpys_max(rng: np.random.Generator) -> None:
    """numpy's max of the row lengths is NaN where any is (then nothing is capped); Python's max
    would drop a NaN that is not first and cap the other rows."""

    def nan_field(points: np.ndarray, normals: np.ndarray, speed: float) -> np.ndarray:
        velocity = np.ones_like(points)  # far above adjust_speed_max
        velocity[-1] = np.nan
        return velocity

    p, m = ReflexParams(), 3
    d = decision(rng, m)
    pos, rot, force = vectors(rng, (m, 3)), rotations(rng, m), rng.uniform(0.0, 3.0, m)
    reference = np.tile([0.0, 0.0, 0.01], (m, 1))
    got = policy.adjusting_twists(d, pos, rot, force, reference, 0.01, nan_field, p)
    with np.errstate(invalid="ignore", divide="ignore"):
        expected = ref_adjusting_twists(d, pos, rot, force, reference, 0.01, nan_field, p, None)
    assert np.isnan(got[0][-1]).all() and np.isfinite(got[0][0]).all()
    assert same(got[0], expected[0])


def test_the_velocity_action_is_the_clipped_encoding(rng: np.random.Generator) -> None:
    v_max = rng.uniform(0.5, 3.0, 15)
    for _ in range(N_CASES):
        qdot = vectors(rng, (15,)) * 100.0
        expected = encode_action(np.minimum(np.maximum(qdot / v_max, -1.0), 1.0), lift=False)
        assert encode_velocities(qdot, v_max, lift=False).tobytes() == expected.tobytes()


def test_the_modes_sense_as_the_numpy_row_sums(rng: np.random.Generator) -> None:
    """A normal counts where its squared length, numpy's (n * n).sum(axis=1), exceeds 0.25."""
    modes = ReflexModes(ReflexParams(), n_fingertips=2)
    for _ in range(N_CASES):
        normals = rng.standard_normal((2, 3)) * 0.3
        expected = ((normals * normals).sum(axis=1) > 0.25).tolist()
        modes.reset()
        assert list(modes.update(np.ones(2), np.zeros((2, 3)), normals).sensed_flags) == expected


@pytest.mark.parametrize("m", [2, 3, 4, 9])
def test_the_modes_mean_angle_is_numpys_mean(rng: np.random.Generator, m: int) -> None:
    """The measured angle of every fingertip in contact is numpy's mean of the angles (a
    pairwise sum from m = 8 on)."""
    p = ReflexParams()
    modes = ReflexModes(p, n_fingertips=m)
    for _ in range(N_CASES):
        points, normals = rng.standard_normal((m, 3)), rng.standard_normal((m, 3))
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        modes.reset()
        for _ in range(p.contact_steps):
            d = modes.update(np.ones(m), points, normals)
        assert all(d.touching_flags)
        assert same(d.mean_angle, ref_grasp_angles(points, normals).mean())


@pytest.fixture(scope="module")
def closing_and_adjusting_observations() -> list[dict[str, np.ndarray]]:
    """The first 120 observations of a CFGD episode (Grasp-v0, seed 3): closing, then adjusting."""
    env = gym.make("ReflexEnvs/Grasp-v0")
    obs, _ = env.reset(seed=3)
    reflex = ReflexPolicy("cfgd")
    history = []
    for _ in range(120):
        history.append(obs)
        obs, *_ = env.step(reflex.predict(obs)[0])
    env.close()
    return history


def test_the_fast_observation_path_acts_as_the_checked_one(
    closing_and_adjusting_observations: list,
) -> None:
    """float32 observations (the fast path) and the same values as float64 lists or as a
    batch of one (the general check) give the same actions and modes, bit for bit."""
    fast, general, batched = ReflexPolicy("cfgd"), ReflexPolicy("cfgd"), ReflexPolicy("cfgd")
    hand = fast._hand(2)
    assert hand.check.flat(closing_and_adjusting_observations[0]) is not None
    modes = set()
    for obs in closing_and_adjusting_observations:
        as_lists = {k: v.astype(float).tolist() for k, v in obs.items()}
        assert hand.check.flat(as_lists) is None
        action = fast.predict(obs)[0]
        assert action.tobytes() == general.predict(as_lists)[0].tobytes()
        one = {k: v[None] for k, v in obs.items()}
        assert action.tobytes() == batched.predict(one)[0][0].tobytes()
        assert fast.last_decisions == general.last_decisions == batched.last_decisions
        modes.add(fast.last_decisions[0].mode)
    assert modes == {Mode.CLOSING, Mode.ADJUSTING}
    assert pickle.loads(pickle.dumps(fast)).last_decisions == fast.last_decisions


def test_the_fast_path_leaves_non_finite_and_odd_entries_to_the_check(
    closing_and_adjusting_observations: list,
) -> None:
    check = ReflexPolicy("cfgd")._hand(2).check
    obs = closing_and_adjusting_observations[0]
    flat = check.flat(obs)
    assert flat.dtype == np.float64
    assert same(flat, np.concatenate([obs[k].astype(float).ravel() for k in check.shapes]))
    for key in check.shapes:
        for bad in (np.nan, np.inf):
            value = obs[key].copy()
            value.reshape(-1)[-1] = bad
            assert check.flat({**obs, key: value}) is None
        assert check.flat({**obs, key: obs[key].astype(np.float16)}) is None
        assert check.flat({**obs, key: obs[key][None]}) is None
        assert check.flat({k: v for k, v in obs.items() if k != key}) is None
    as_float64 = {**obs, "qpos": obs["qpos"].astype(float) * 1e300}  # finite, for the check
    assert check.flat(as_float64) is None and check(as_float64)[1] is None
