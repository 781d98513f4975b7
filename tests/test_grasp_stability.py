"""The grasp-stability function f of eq. (1)/(7), its angles and analytic gradients."""

from __future__ import annotations

import numpy as np
import pytest

from reflex_envs.geometry import (
    cross_finger_gradient,
    grasp_angle_gradients,
    grasp_angles,
    grasp_stability,
    stability_gradient,
)


def _random_contacts(rng: np.random.Generator, m: int) -> tuple[np.ndarray, np.ndarray]:
    points = rng.normal(scale=0.03, size=(m, 3))
    normals = rng.normal(size=(m, 3))
    return points, normals / np.linalg.norm(normals, axis=1, keepdims=True)


def test_antipodal_pair_has_zero_angles() -> None:
    c = np.array([[-0.03, 0.0, 0.0], [0.03, 0.0, 0.0]])
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # into the object
    np.testing.assert_allclose(grasp_angles(c, n), 0.0, atol=1e-15)
    assert grasp_stability(c, n) == pytest.approx(0.0, abs=1e-15)


def test_angles_match_eq7_for_two_fingers() -> None:
    c = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])
    n = np.array([[0.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    phi = grasp_angles(c, n)
    np.testing.assert_allclose(phi, [np.pi / 2, np.pi / 4])  # angle(n_1, c2-c1), angle(n_2, c1-c2)


def test_angles_are_scale_and_normal_length_invariant(rng: np.random.Generator) -> None:
    c, n = _random_contacts(rng, 3)
    np.testing.assert_allclose(grasp_angles(3.0 * c, 7.0 * n), grasp_angles(c, n), atol=1e-14)


def test_coincident_contacts_report_right_angle() -> None:
    c = np.zeros((2, 3))
    n = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    np.testing.assert_array_equal(grasp_angles(c, n), [np.pi / 2, np.pi / 2])
    np.testing.assert_array_equal(stability_gradient(c, n), 0.0)


@pytest.mark.parametrize("m", [2, 3, 4])
def test_angle_gradients_match_finite_differences(rng: np.random.Generator, m: int) -> None:
    for _ in range(10):
        c, n = _random_contacts(rng, m)
        analytic = grasp_angle_gradients(c, n)
        h = 1e-7
        numeric = np.zeros((m, m, 3))
        for i in range(m):
            for k in range(3):
                dc = np.zeros((m, 3))
                dc[i, k] = h
                numeric[:, i, k] = (grasp_angles(c + dc, n) - grasp_angles(c - dc, n)) / (2 * h)
        np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-6)


def test_pgd_and_cfgd_gradients_combine_the_angle_gradients(rng: np.random.Generator) -> None:
    c, n = _random_contacts(rng, 2)
    g = grasp_angle_gradients(c, n)
    np.testing.assert_allclose(stability_gradient(c, n), g[0] + g[1])
    # Eq. (8): contact 1 follows grad_{c_1} phi_2, contact 2 follows grad_{c_2} phi_1.
    np.testing.assert_allclose(cross_finger_gradient(c, n), [g[1, 0], g[0, 1]])


def test_gradient_of_f_cancels_where_pgd_stalls() -> None:
    """The paper's local minimum: grad phi_1 = -grad phi_2 at c_i, so grad f = 0 but CFGD moves.

    Two contacts whose normals are tilted by the same angle to the same side of the line
    c_2 - c_1 (mirror-symmetric about the perpendicular bisector) give exactly that.
    """
    c = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])
    t = 0.4
    n = np.array([[np.cos(t), np.sin(t), 0.0], [-np.cos(t), np.sin(t), 0.0]])
    g = grasp_angle_gradients(c, n)
    np.testing.assert_allclose(g[0, 0], -g[1, 0], atol=1e-12)
    np.testing.assert_allclose(stability_gradient(c, n), 0.0, atol=1e-12)
    assert np.linalg.norm(cross_finger_gradient(c, n)) > 10.0


def test_cfgd_stalls_where_both_angles_are_right_angles() -> None:
    """The paper's Fig. 7: n_1 = n_2, both perpendicular to c_2 - c_1 (one flat face)."""
    from policies.reflex.fields import cfgd_velocity

    c = np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0]])
    n = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])
    np.testing.assert_allclose(grasp_angles(c, n), [np.pi / 2, np.pi / 2])
    np.testing.assert_allclose(cfgd_velocity(c, n, 1.0), 0.0, atol=1e-15)


def test_bad_shapes_raise() -> None:
    with pytest.raises(ValueError, match=r"shape \(m, 3\)"):
        grasp_angles(np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(ValueError, match="shape of points"):
        grasp_angles(np.zeros((2, 3)), np.zeros((3, 3)))
