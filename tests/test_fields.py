"""Velocity fields of the reflex controller, eq. (2)-(5), (8), (10): the adjustment fields of
policies/reflex/fields.py and the per-fingertip fields the twists of policies/reflex/twists.py
write out, against numpy expressions of the equations."""

from __future__ import annotations

import math

import numpy as np
import pytest

from policies.reflex.fields import cfgd_velocity, pgd_velocity, tangent_projection
from policies.reflex.modes import Mode, ModeDecision
from policies.reflex.params import ReflexParams
from policies.reflex.twists import adjusting_twists, closing_twists
from reflex_envs.geometry import (
    Ellipsoid,
    cross_finger_gradient,
    grasp_stability,
    stability_gradient,
)
from reflex_envs.geometry.vec3 import cross, dot, norm


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = _unit(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * kx + (1 - np.cos(angle)) * kx @ kx


def _turn(rot: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """Each R_i after rotating at the world-frame angular velocity omega_i for dt."""
    return np.stack(
        [_rotation(o, np.linalg.norm(o) * dt) @ r for o, r in zip(omega, rot, strict=True)]
    )


def _decision(points: np.ndarray, normals: np.ndarray, touching, touched) -> ModeDecision:
    m = len(points)
    return ModeDecision(Mode.CLOSING, touching, touched, points, normals, [False] * m, math.nan)


def _offset_angle(x: np.ndarray, rot: np.ndarray, c: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """theta_i [rad]: the angle at x_i between the reference direction u = R_i ref and c_i - x_i."""
    u = np.einsum("mij,j->mi", rot, ref)
    w = c - x
    return np.arctan2(norm(cross(u, w)), dot(u, w))


def _orientation_field(x, rot, c, ref, params: ReflexParams) -> np.ndarray | None:
    """The angular velocities [rad/s] of :func:`adjusting_twists` without rolling: eq. (5)."""
    m = len(x)
    decision = _decision(c, np.tile([0.0, 0.0, 1.0], (m, 1)), [True] * m, [True] * m)
    force = np.full(m, params.squeeze_force)
    return adjusting_twists(decision, x, rot, force, ref, 0.01, _no_field, params)[1]


def _no_field(points: np.ndarray, normals: np.ndarray, speed: float) -> np.ndarray:
    return np.zeros_like(points)


def test_closing_moves_each_fingertip_to_the_centroid_at_speed() -> None:
    """Eq. (2): V_c (x_c - x_i) / |x_c - x_i| for fingertips that never touched."""
    x = np.array([[0.0, 0.05, 0.0], [0.0, -0.03, 0.0], [0.04, 0.0, 0.0]])
    p = ReflexParams(closing_speed=0.1)
    v = closing_twists(_decision(x, np.zeros((3, 3)), [False] * 3, [False] * 3), x, np.zeros(3), p)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 0.1)
    np.testing.assert_allclose(_unit(v), _unit(x.mean(axis=0) - x))


def test_normal_closing_follows_the_normals() -> None:
    """Eq. (3): V_c n_i for fingertips that touched before and touch no more."""
    n = _unit(np.array([[1.0, 1.0, 0.0], [0.0, -1.0, 0.0]]))
    p = ReflexParams(reclosing_speed=0.2)
    x = np.array([[0.0, 0.05, 0.0], [0.0, -0.03, 0.0]])
    v = closing_twists(_decision(x, n, [False] * 2, [True] * 2), x, np.zeros(2), p)
    np.testing.assert_allclose(v, 0.2 * n)


@pytest.mark.parametrize("field", [pgd_velocity, cfgd_velocity])
def test_adjustment_fields_stay_in_the_tangent_plane(field, rng: np.random.Generator) -> None:
    c = rng.normal(scale=0.03, size=(2, 3))
    n = _unit(rng.normal(size=(2, 3)))
    v = field(c, n, 0.01)
    np.testing.assert_allclose(np.sum(v * n, axis=1), 0.0, atol=1e-14)


def test_pgd_and_cfgd_are_the_projected_negative_gradients(rng: np.random.Generator) -> None:
    c = rng.normal(scale=0.03, size=(2, 3))
    n = _unit(rng.normal(size=(2, 3)))
    np.testing.assert_allclose(
        pgd_velocity(c, n, 0.3), -0.3 * tangent_projection(stability_gradient(c, n), n)
    )
    np.testing.assert_allclose(
        cfgd_velocity(c, n, 0.3), -0.3 * tangent_projection(cross_finger_gradient(c, n), n)
    )


def test_pgd_decreases_f_for_a_small_step(rng: np.random.Generator) -> None:
    c = rng.normal(scale=0.03, size=(2, 3))
    n = _unit(rng.normal(size=(2, 3)))
    f0 = grasp_stability(c, n)
    assert grasp_stability(c + 1e-6 * pgd_velocity(c, n, 1.0), n) < f0


def test_normal_push_eases_off_along_the_normal() -> None:
    """Eq. (10): v_i - V_n n_i, at a hold force that asks for no normal speed of its own."""
    v = np.array([[0.01, 0.0, 0.0], [0.0, 0.01, 0.0]])
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    p = ReflexParams(normal_speed=0.002, rolling=0.0)
    x = np.array([[0.0, 0.0, -0.01], [0.0, 0.0, 0.01]])
    rot = np.stack([np.eye(3)] * 2)
    linear, _, _ = adjusting_twists(
        _decision(x + 0.01 * n, n, [True] * 2, [True] * 2), x, rot, np.full(2, p.squeeze_force),
        np.array([0.0, 0.0, 0.01]), 0.01, lambda c, normals, speed: v.copy(), p,
    )  # fmt: skip
    np.testing.assert_allclose(linear, v - 0.002 * n)


def test_orientation_field_reduces_theta_at_speed(rng: np.random.Generator) -> None:
    """Rotating the fingertip at omega for dt reduces theta by W dt (eq. 5, W in rad/s)."""
    x = rng.normal(scale=0.1, size=(2, 3))
    rot = np.stack([_rotation(rng.normal(size=3), rng.uniform(0, np.pi)) for _ in range(2)])
    ref = np.array([0.0, 0.0, 0.01])  # reference point 10 mm out along the fingertip z axis
    c = x + 0.01 * _unit(rng.normal(size=(2, 3)))
    w_speed, dt = 2.0, 1e-5
    p = ReflexParams(rotation_speed=w_speed, valid_angle=0.0, rolling=0.0)
    theta = _offset_angle(x, rot, c, ref)
    omega = _orientation_field(x, rot, c, ref, p)
    np.testing.assert_allclose(np.linalg.norm(omega, axis=1), w_speed)
    rotated = _turn(rot, omega, dt)
    np.testing.assert_allclose(
        (_offset_angle(x, rotated, c, ref) - theta) / dt, -w_speed, rtol=1e-4
    )
    # No rotation direction lowers theta faster than W (omega is the steepest descent).
    for _ in range(20):
        other = w_speed * _unit(rng.normal(size=(2, 3)))
        turned = _turn(rot, other, dt)
        assert np.all((_offset_angle(x, turned, c, ref) - theta) / dt >= -w_speed * 1.0001)


def test_orientation_field_is_zero_where_no_axis_is_defined() -> None:
    """At theta = pi (the contact opposite the reference point) u x w vanishes: no rotation;
    at theta = 0 (the contact at the reference point) none is asked for."""
    x = np.zeros((2, 3))
    rot = np.stack([np.eye(3)] * 2)
    ref = np.array([0.0, 0.0, 0.01])
    p = ReflexParams(valid_angle=0.0, rolling=0.0)
    opposite = np.array([[0.0, 0.0, -0.01], [0.0, 0.0, -0.01]])
    np.testing.assert_allclose(_offset_angle(x, rot, opposite, ref), np.pi)
    np.testing.assert_array_equal(_orientation_field(x, rot, opposite, ref, p), 0.0)
    at_reference = np.array([[0.0, 0.0, 0.01], [0.0, 0.0, 0.01]])
    np.testing.assert_allclose(_offset_angle(x, rot, at_reference, ref), 0.0)
    assert _orientation_field(x, rot, at_reference, ref, p) is None


def _descend(field, surface, c: np.ndarray, steps: int, step: float) -> np.ndarray:
    """The Table I iteration: move along the field, project back onto the surface."""
    for _ in range(steps):
        n = surface.inward_normal(c)
        v = field(c, n, 1.0)
        peak = np.abs(v).max()
        c = surface.project(c + step * (v / peak if peak > 1 else v))
    return c


def test_cfgd_converges_on_a_sphere_from_any_start(rng: np.random.Generator) -> None:
    sphere = Ellipsoid((0.04, 0.04, 0.04))
    for _ in range(30):
        c = sphere.sample(rng, 2)
        if np.linalg.norm(c[0] - c[1]) < 1e-3:
            continue
        c = _descend(cfgd_velocity, sphere, c, steps=600, step=5e-4)
        assert np.rad2deg(grasp_stability(c, sphere.inward_normal(c))) < 5.0
