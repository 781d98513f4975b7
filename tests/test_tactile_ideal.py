"""The noiseless tactile reading from MuJoCo contacts: points, normals, forces and signs."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import pytest

from reflex_envs.sensors import TactileReading, ideal_reading
from reflex_envs.sim.robot import RobotInfo
from reflex_envs.sim.scene import robot_scene_spec

RADIUS = 0.01
MASS = 0.1
WEIGHT = MASS * 9.81
# The tip frame is turned 90 deg about world x, like the robot's: tip x = world x, tip y = world
# z, tip z = world -y. World "down" is tip -y, world "up" tip +y.
TIP_QUAT = "0.70710678 0.70710678 0 0"
DOWN_IN_TIP = np.array([0.0, -1.0, 0.0])


@dataclass(frozen=True)
class Tips:
    """The fingertip fields ideal_reading needs, for test models without the robot."""

    fingertip_geom_ids: np.ndarray
    fingertip_site_ids: np.ndarray
    fingertip_radius: float = RADIUS


def _model(worldbody: str) -> tuple[mujoco.MjModel, mujoco.MjData, Tips]:
    """A model with the given bodies plus an idle second tip far away; tips named tipA/tipB."""
    xml = f"""
    <mujoco>
      <compiler angle="radian"/>
      <option timestep="0.001" cone="elliptic" impratio="10"/>
      <worldbody>
        {worldbody}
        <body name="idle" pos="1 1 1">
          <geom name="tipB" type="sphere" size="{RADIUS}"/>
          <site name="tipB" quat="{TIP_QUAT}"/>
        </body>
      </worldbody>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    tips = Tips(
        fingertip_geom_ids=np.array([model.geom("tipA").id, model.geom("tipB").id]),
        fingertip_site_ids=np.array([model.site("tipA").id, model.site("tipB").id]),
    )
    return model, data, tips


def _free_tip(z: float, extra: str = "") -> str:
    return f"""
    <body name="tipA" pos="0 0 {z}"><freejoint/>
      <geom name="tipA" type="sphere" size="{RADIUS}" mass="{MASS}" {extra}/>
      <site name="tipA" quat="{TIP_QUAT}"/>
    </body>"""


def _settle(model: mujoco.MjModel, data: mujoco.MjData, seconds: float = 0.5) -> None:
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)


def _tip_in_contact(model: mujoco.MjModel, data: mujoco.MjData, slot: int) -> bool:
    """Whether tipA is geom1 (slot 0) or geom2 (slot 1) of every contact."""
    return bool(np.all(data.contact.geom[:, slot] == model.geom("tipA").id))


def _assert_resting_reading(reading: TactileReading) -> None:
    np.testing.assert_allclose(reading.prob, [1.0, 0.0])
    np.testing.assert_allclose(reading.point[0], RADIUS * DOWN_IN_TIP, atol=1e-9)
    np.testing.assert_allclose(reading.force[0], -WEIGHT * DOWN_IN_TIP, rtol=1e-3, atol=1e-4)
    np.testing.assert_allclose(reading.normal_force, [WEIGHT, 0.0], rtol=1e-3)
    np.testing.assert_array_equal(reading.point[1], 0.0)
    np.testing.assert_array_equal(reading.force[1], 0.0)


def test_no_contacts_gives_no_contact() -> None:
    model, data, tips = _model(_free_tip(0.5))
    mujoco.mj_forward(model, data)
    reading = ideal_reading(model, data, tips)
    assert data.ncon == 0
    for field in (reading.prob, reading.point, reading.force):
        np.testing.assert_array_equal(field, 0.0)


def test_tip_on_plane_as_geom2_reports_weight_straight_below() -> None:
    model, data, tips = _model('<geom type="plane" size="1 1 0.1"/>' + _free_tip(RADIUS))
    _settle(model, data)
    assert data.ncon == 1 and _tip_in_contact(model, data, slot=1)
    _assert_resting_reading(ideal_reading(model, data, tips))


def test_tip_on_box_as_geom1_gives_the_same_sign() -> None:
    box = '<geom type="box" size="0.1 0.1 0.1" pos="0 0 -0.1"/>'
    model, data, tips = _model(box + _free_tip(RADIUS))
    _settle(model, data)
    assert data.ncon == 1 and _tip_in_contact(model, data, slot=0)
    _assert_resting_reading(ideal_reading(model, data, tips))


def test_contact_without_force_is_no_contact() -> None:
    # Within the floor's margin and moving away: MuJoCo reports the contact, with zero force.
    floor = '<geom type="plane" size="1 1 0.1" margin="0.005"/>'
    model, data, tips = _model(floor + _free_tip(RADIUS + 0.002))
    data.qvel[2] = 1.0
    mujoco.mj_forward(model, data)
    assert data.ncon == 1
    reading = ideal_reading(model, data, tips)
    np.testing.assert_array_equal(reading.prob, 0.0)
    np.testing.assert_array_equal(reading.point, 0.0)
    np.testing.assert_array_equal(reading.force, 0.0)


def _wall(contact_angle: float, name: str) -> str:
    """A frictionless box whose face touches the tip at ``contact_angle`` [rad] from straight
    down, tilted in the world y-z plane (positive toward +y)."""
    half = 0.02
    toward_contact = np.array([0.0, np.sin(contact_angle), -np.cos(contact_angle)])
    centre = RADIUS * toward_contact + half * toward_contact
    quat = [np.cos(contact_angle / 2), np.sin(contact_angle / 2), 0.0, 0.0]
    return (
        f'<geom name="{name}" type="box" size="{half} {half} {half}" condim="1" '
        f'pos="{" ".join(map(str, centre))}" quat="{" ".join(map(str, quat))}"/>'
    )


def test_two_contacts_give_a_point_on_the_sphere_weighted_by_normal_force() -> None:
    # A frictionless, asymmetric V groove (walls touching at 30 and 60 deg from straight down):
    # in equilibrium sum(N_i n_i) balances the weight, so the normal-force-weighted direction is
    # straight down; an unweighted mean of the two contact directions would be 15 deg off.
    angles = (np.radians(30.0), -np.radians(60.0))
    walls = _wall(angles[0], "wall1") + _wall(angles[1], "wall2")
    model, data, tips = _model(walls + _free_tip(0.0005, extra='condim="1"'))
    _settle(model, data, seconds=1.0)
    assert data.ncon == 2
    reading = ideal_reading(model, data, tips)
    point = reading.point[0]
    assert np.linalg.norm(point) == pytest.approx(RADIUS, rel=1e-12)
    np.testing.assert_allclose(point / RADIUS, DOWN_IN_TIP, atol=2e-3)
    np.testing.assert_allclose(reading.force[0], -WEIGHT * DOWN_IN_TIP, rtol=1e-3, atol=1e-4)
    # Between the contacts: 30 deg from one and 60 deg from the other.
    centre = data.geom_xpos[model.geom("tipA").id]
    rot = data.site_xmat[model.site("tipA").id].reshape(3, 3)
    to_contacts = (data.contact.pos - centre) @ rot
    cos = to_contacts @ point / (np.linalg.norm(to_contacts, axis=1) * RADIUS)
    np.testing.assert_allclose(
        sorted(np.degrees(np.arccos(cos))), sorted(np.degrees(np.abs(angles))), atol=0.5
    )


def test_tip_on_tip_gives_equal_and_opposite_forces() -> None:
    # tipB (second tip) rides a vertical slide joint and rests on tipA (fixed): one contact
    # involves both fingertips, one as geom1 and one as geom2.
    xml = f"""
    <mujoco>
      <compiler angle="radian"/>
      <option timestep="0.001"/>
      <worldbody>
        <body name="tipA">
          <geom name="tipA" type="sphere" size="{RADIUS}"/>
          <site name="tipA" quat="{TIP_QUAT}"/>
        </body>
        <body name="tipB" pos="0 0 {2 * RADIUS}">
          <joint type="slide" axis="0 0 1"/>
          <geom name="tipB" type="sphere" size="{RADIUS}" mass="{MASS}"/>
          <site name="tipB" quat="{TIP_QUAT}"/>
        </body>
      </worldbody>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    tips = Tips(
        fingertip_geom_ids=np.array([model.geom("tipA").id, model.geom("tipB").id]),
        fingertip_site_ids=np.array([model.site("tipA").id, model.site("tipB").id]),
    )
    _settle(model, data)
    assert data.ncon == 1
    reading = ideal_reading(model, data, tips)
    np.testing.assert_allclose(reading.prob, [1.0, 1.0])
    np.testing.assert_allclose(reading.point, RADIUS * np.array([-DOWN_IN_TIP, DOWN_IN_TIP]))
    np.testing.assert_allclose(reading.force[0], -reading.force[1])
    np.testing.assert_allclose(reading.normal_force, [WEIGHT, WEIGHT], rtol=1e-3)


def test_robot_fingertips_pressed_at_their_reference_points() -> None:
    # Boxes placed 1 mm into each fingertip at its reference point (+z of the fingertip frame).
    spec = robot_scene_spec()
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    info = RobotInfo.from_model(model)
    reading = ideal_reading(model, data, info)
    np.testing.assert_array_equal(reading.prob, 0.0)
    half = 0.01
    for tip in range(2):
        site = info.fingertip_site_ids[tip]
        rot = data.site_xmat[site].reshape(3, 3)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, data.site_xmat[site])
        spec.worldbody.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half, half, half],
            pos=data.site_xpos[site] + rot[:, 2] * (info.fingertip_radius + half - 0.001),
            quat=quat,
            contype=1,
            conaffinity=3,
        )
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    info = RobotInfo.from_model(model)
    reading = ideal_reading(model, data, info)
    np.testing.assert_allclose(reading.prob, [1.0, 1.0])
    np.testing.assert_allclose(reading.point, info.reference_local, atol=1e-9)
    assert np.all(reading.normal_force > 0.0)
    assert np.all(reading.force[:, 2] < 0.0)  # pushed from +z into the sphere
