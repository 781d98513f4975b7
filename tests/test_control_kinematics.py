"""Kinematics backends: MuJoCo and Pinocchio agree, and their derivatives match differences."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from reflex_envs.control import (
    DEFAULT_COLLISION_PAIRS,
    Kinematics,
    MujocoKinematics,
    PinocchioKinematics,
)
from reflex_envs.sim.robot import load_robot_spec
from reflex_envs.sim.scene import build_controller_model

Q_PALM_DOWN = np.concatenate(([0.223, 0.508, 2.814, -1.727, 0.198, -0.931, 2.955], np.zeros(8)))
"""Palm pointing down at about (0.45, 0, 0.30), fingertips ~5 cm above the table."""
SITES = ("fingertip1", "fingertip2", "palm_site")
STEP = 1e-6


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_controller_model()


@pytest.fixture(scope="module")
def backends(model: mujoco.MjModel) -> dict[str, Kinematics]:
    return {"mujoco": MujocoKinematics(model), "pinocchio": PinocchioKinematics(model)}


def configurations(count: int) -> list[np.ndarray]:
    """Configurations around the palm-down pose, fingers flexed a little, all pairs apart."""
    rng = np.random.default_rng(7)
    low = np.concatenate((np.full(7, -0.05), np.full(8, -0.1)))
    high = np.concatenate((np.full(7, 0.05), np.full(8, 0.3)))
    return [Q_PALM_DOWN + rng.uniform(low, high) for _ in range(count)]


def rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """The rotation vector of a rotation matrix [rad]."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    vector = np.zeros(3)
    mujoco.mju_quat2Vel(vector, quat, 1.0)
    return vector


def finite_difference_site_jacobian(kinematics: Kinematics, site: str, q: np.ndarray):
    """Central differences of the site position and rotation, shape (6, nv)."""
    jacobian = np.zeros((6, q.size))
    for j in range(q.size):
        dq = np.zeros(q.size)
        dq[j] = STEP
        kinematics.update(q + dq)
        x_plus, r_plus = kinematics.site_position(site), kinematics.site_rotation(site)
        kinematics.update(q - dq)
        x_minus, r_minus = kinematics.site_position(site), kinematics.site_rotation(site)
        jacobian[:3, j] = (x_plus - x_minus) / (2 * STEP)
        jacobian[3:, j] = rotation_vector(r_plus @ r_minus.T) / (2 * STEP)
    kinematics.update(q)
    return jacobian


def finite_difference_distance_jacobian(kinematics: Kinematics, pairs, q: np.ndarray):
    jacobian = np.zeros((len(pairs), q.size))
    for j in range(q.size):
        dq = np.zeros(q.size)
        dq[j] = STEP
        kinematics.update(q + dq)
        plus = kinematics.distances(pairs).distance
        kinematics.update(q - dq)
        minus = kinematics.distances(pairs).distance
        jacobian[:, j] = (plus - minus) / (2 * STEP)
    kinematics.update(q)
    return jacobian


def test_backends_agree_on_site_frames_and_jacobians(backends: dict[str, Kinematics]) -> None:
    mj, pin = backends["mujoco"], backends["pinocchio"]
    for q in configurations(4):
        mj.update(q)
        pin.update(q)
        np.testing.assert_allclose(mj.q, q)
        np.testing.assert_allclose(pin.q, q)
        for site in SITES:
            np.testing.assert_allclose(mj.site_position(site), pin.site_position(site), atol=1e-10)
            np.testing.assert_allclose(mj.site_rotation(site), pin.site_rotation(site), atol=1e-10)
            np.testing.assert_allclose(mj.site_jacobian(site), pin.site_jacobian(site), atol=1e-10)


def test_backends_agree_on_separated_distances(backends: dict[str, Kinematics]) -> None:
    mj, pin = backends["mujoco"], backends["pinocchio"]
    pairs = DEFAULT_COLLISION_PAIRS
    compared = 0
    for q in configurations(4):
        mj.update(q)
        pin.update(q)
        a, b = mj.distances(pairs), pin.distances(pairs)
        separated = (a.distance > 1e-3) & (b.distance > 1e-3)
        compared += int(separated.sum())
        np.testing.assert_allclose(a.distance[separated], b.distance[separated], atol=1e-6)
        np.testing.assert_allclose(a.jacobian[separated], b.jacobian[separated], atol=1e-6)
    assert compared >= 3 * len(pairs)


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_site_jacobian_matches_finite_differences(
    backends: dict[str, Kinematics], backend: str
) -> None:
    kinematics = backends[backend]
    q = configurations(1)[0]
    kinematics.update(q)
    for site in SITES:
        expected = finite_difference_site_jacobian(kinematics, site, q)
        np.testing.assert_allclose(kinematics.site_jacobian(site), expected, atol=1e-8)


@pytest.mark.parametrize("backend", ["mujoco", "pinocchio"])
def test_distance_gradient_matches_finite_differences(
    backends: dict[str, Kinematics], backend: str
) -> None:
    kinematics = backends[backend]
    q = configurations(1)[0]
    kinematics.update(q)
    pairs = DEFAULT_COLLISION_PAIRS
    rows = kinematics.distances(pairs)
    assert np.all(rows.distance > 0.01)
    expected = finite_difference_distance_jacobian(kinematics, pairs, q)
    np.testing.assert_allclose(rows.jacobian, expected, atol=1e-5)
    assert np.abs(rows.jacobian).max() > 0.1  # not trivially zero


PENETRATION_XML = """
<mujoco>
  <compiler angle="radian"/>
  <worldbody>
    <geom name="slab" type="box" size="0.2 0.2 0.02" pos="0 0 -0.02"/>
    <body name="arm" pos="0 0 0.05">
      <joint name="j1" type="hinge" axis="0 1 0"/>
      <geom name="rod" type="capsule" fromto="0 0 0 0.1 0 0" size="0.01"/>
      <body name="tip" pos="0.1 0 0">
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <geom name="ball" type="sphere" size="0.02" pos="0.05 0 0"/>
        <site name="ball" pos="0.05 0 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_overlapping_pair_has_negative_distance_and_true_gradient(tmp_path: Path) -> None:
    path = tmp_path / "penetration.xml"
    path.write_text(PENETRATION_XML)
    model = mujoco.MjModel.from_xml_path(str(path))
    joints = ("j1", "j2")
    # Ball centre at height 0.05 - 0.15 sin(0.4) ~ -0.008: 28 mm into the slab.
    q = np.array([0.4, 0.0])
    pairs = (("ball", "slab"),)
    for kinematics in (MujocoKinematics(model, joints), PinocchioKinematics(model, path, joints)):
        kinematics.update(q)
        rows = kinematics.distances(pairs)
        height = kinematics.site_position("ball")[2]
        np.testing.assert_allclose(rows.distance, [height - 0.02], atol=1e-6)
        assert rows.distance[0] < -0.01
        expected = finite_difference_distance_jacobian(kinematics, pairs, q)
        np.testing.assert_allclose(rows.jacobian, expected, atol=1e-6)
        # Lifting the ball (negative j1 rotates the arm up) increases the signed distance.
        assert rows.jacobian[0, 0] < 0.0


def test_unknown_names_list_the_valid_ones(
    model: mujoco.MjModel, backends: dict[str, Kinematics]
) -> None:
    for kinematics in backends.values():
        with pytest.raises(ValueError, match="valid site names: .*fingertip1"):
            kinematics.site_jacobian("fingertip3")
        with pytest.raises(ValueError, match="valid geom names: .*palm_geom"):
            kinematics.distances([("fingertip1", "tabel")])
        with pytest.raises(ValueError, match="paired with itself"):
            kinematics.distances([("table", "table")])
        with pytest.raises(ValueError, match="shape"):
            kinematics.update(np.zeros(3))
    with pytest.raises(ValueError, match="valid joint names"):
        MujocoKinematics(model, ("joint1", "elbow"))


def test_pairs_that_are_no_sequence_are_a_type_error(model: mujoco.MjModel) -> None:
    """Fresh backends (no pairs queried yet) refuse ``None`` as pairs with a TypeError."""
    for kinematics in (MujocoKinematics(model), PinocchioKinematics(model)):
        with pytest.raises(TypeError, match="not iterable"):
            kinematics.distances(None)


def test_a_free_object_in_the_controller_model_is_rejected() -> None:
    spec = load_robot_spec()
    body = spec.worldbody.add_body(name="object", pos=[0.5, 0.0, 0.1])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.03, 0, 0])
    with pytest.raises(ValueError, match="robot alone"):
        MujocoKinematics(spec.compile())
