"""Graspable objects: spec validation, the paper's set, generators, MjSpec assembly, physics."""

from __future__ import annotations

import pickle
from pathlib import Path

import mujoco
import numpy as np
import pytest

from reflex_envs.sim.meshes import TORUS_SEGMENTS, superquadric_vertices
from reflex_envs.sim.objects import (
    FAMILIES,
    MAX_GRASP_WIDTH,
    OBJECT_BODY,
    OBJECT_CENTER_SITE,
    OBJECT_JOINT,
    PAPER_FAMILIES,
    PAPER_OBJECTS,
    ObjectSpec,
    add_object,
    random_object,
)
from reflex_envs.sim.scene import TABLE_CENTRE_XY, TABLE_TOP_Z, robot_scene_spec

RANDOM_OBJECTS = [
    random_object(family, np.random.default_rng(seed))
    for family in ("superquadric", "torus")
    for seed in range(3)
]
SCENE_OBJECTS = [*PAPER_OBJECTS, *RANDOM_OBJECTS]
SCENE_IDS = [f"{o.name}-{i}" for i, o in enumerate(SCENE_OBJECTS)]
DROP_HEIGHT = 0.01
"""Height [m] above its resting pose from which each object is dropped."""
DROP_TILT = np.radians(3.0)
"""Tilt [rad] of each dropped object about a horizontal axis: an object balanced on an unstable
pole would topple from it."""


def _scene(obj: ObjectSpec, lift: float = 0.0, tilt: float = 0.0) -> mujoco.MjModel:
    """The robot scene with ``obj`` above the table centre, its lowest point ``lift`` [m] above
    the table, tilted by ``tilt`` [rad] about the world axis (1, 1, 0) / sqrt(2)."""
    spec = robot_scene_spec()
    axis = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    quat = np.array([np.cos(tilt / 2), *(np.sin(tilt / 2) * axis)])
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat)
    height = obj.support(rot.reshape(3, 3).T @ [0.0, 0.0, 1.0])
    pos = (*TABLE_CENTRE_XY, TABLE_TOP_Z + height + lift)
    assert add_object(spec, obj, pos, quat) == OBJECT_BODY
    return spec.compile()


def _tipping_angle(obj: ObjectSpec) -> float:
    """Smallest tilt [rad] from upright, over horizontal tilt axes, at which ``obj`` topples: where
    the height of its centre above the table stops rising (searched up to 60 deg)."""
    theta = np.radians(np.arange(0.0, 60.5, 0.5))
    worst = theta[-1]
    for phi in np.radians(np.arange(0.0, 91.0, 15.0)):
        d = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], 1)
        worst = min(worst, theta[np.argmax(obj.support(d))])
    return float(worst)


def test_paper_objects_are_five_sizes_of_three_families() -> None:
    assert len(PAPER_OBJECTS) == 15
    assert len({o.name for o in PAPER_OBJECTS}) == 15
    for family in PAPER_FAMILIES:
        objs = [o for o in PAPER_OBJECTS if o.family == family]
        assert len(objs) == 5
        volumes = [o.volume for o in objs]
        assert volumes == sorted(volumes), f"{family} sizes are not smallest first"
    for obj in PAPER_OBJECTS:
        narrow, wide = obj.horizontal_width_range()
        assert 0.030 <= narrow <= 0.075, obj.name
        assert wide < MAX_GRASP_WIDTH, obj.name
        assert 300.0 <= obj.density <= 700.0, obj.name
        assert 0.015 <= obj.mass <= 0.4, obj.name
        assert 0.6 <= obj.friction[0] <= 1.0, obj.name


@pytest.mark.parametrize("obj", SCENE_OBJECTS, ids=SCENE_IDS)
def test_object_compiles_in_scene_with_its_mass(obj: ObjectSpec) -> None:
    model = _scene(obj)
    body = model.body(OBJECT_BODY)
    assert body.mass[0] == pytest.approx(obj.mass, rel=1e-9)
    assert model.body_subtreemass[body.id] == pytest.approx(obj.mass, rel=1e-9)
    assert model.jnt_type[model.joint(OBJECT_JOINT).id] == mujoco.mjtJoint.mjJNT_FREE
    assert model.site(OBJECT_CENTER_SITE).bodyid[0] == body.id
    geoms = np.flatnonzero(model.geom_bodyid == body.id)
    assert len(geoms) == (TORUS_SEGMENTS if obj.family == "torus" else 1)
    assert np.all(model.geom_contype[geoms] == 1)
    assert np.all(model.geom_conaffinity[geoms] == 3)
    assert np.all(model.geom_condim[geoms] >= 4)
    np.testing.assert_allclose(model.geom_friction[geoms], np.tile(obj.friction, (len(geoms), 1)))


@pytest.mark.parametrize("obj", SCENE_OBJECTS, ids=SCENE_IDS)
def test_dropped_object_settles_upright_on_the_table(obj: ObjectSpec) -> None:
    model = _scene(obj, lift=DROP_HEIGHT, tilt=DROP_TILT)
    data = mujoco.MjData(model)
    joint = model.joint(OBJECT_JOINT)
    adr, dof = joint.qposadr[0], joint.dofadr[0]
    mujoco.mj_step(model, data, nstep=round(0.5 / model.opt.timestep))
    pos, quat = data.qpos[adr : adr + 3], data.qpos[adr + 3 : adr + 7]
    assert np.all(np.isfinite(data.qpos))
    assert pos[2] - TABLE_TOP_Z == pytest.approx(obj.rest_height, abs=0.003)
    assert np.linalg.norm(pos[:2] - TABLE_CENTRE_XY) < 0.01, "the object slid or rolled away"
    tilt = 2.0 * np.arccos(min(1.0, abs(quat[0]) / np.linalg.norm(quat)))
    assert tilt < np.radians(5.0), "the object tipped over"
    assert np.linalg.norm(data.qvel[dof : dof + 3]) < 0.02


def test_objects_rest_stably() -> None:
    """Every paper object and random superquadric tips over only past a 15 deg tilt."""
    rng = np.random.default_rng(0)
    objs = [*PAPER_OBJECTS, *(random_object("superquadric", rng) for _ in range(100))]
    for obj in objs:
        assert _tipping_angle(obj) >= np.radians(15.0), obj
    # The measure can fail: an egg standing on its tip topples at once.
    assert _tipping_angle(ObjectSpec("ellipsoid", (0.02, 0.02, 0.03), 0.05)) == 0.0


def _rod_clearance(obj: ObjectSpec, rod_xy: tuple[float, float], rod_radius: float) -> float:
    """Smallest signed distance [m] from a vertical capsule at ``rod_xy`` to the flat torus."""
    spec = mujoco.MjSpec()
    add_object(spec, obj, (0.0, 0.0, obj.rest_height))
    spec.worldbody.add_geom(
        name="rod",
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        fromto=[rod_xy[0], rod_xy[1], -0.05, rod_xy[0], rod_xy[1], 0.1],
        size=[rod_radius, 0.0, 0.0],
        contype=1,
        conaffinity=1,
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    rod = model.geom("rod").id
    pieces = np.flatnonzero(model.geom_bodyid == model.body(OBJECT_BODY).id)
    touching = {int(g) for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2)}
    distances = [mujoco.mj_geomDistance(model, data, rod, int(g), 0.1, None) for g in pieces]
    assert (rod in touching) == (min(distances) < 0.0)
    return min(distances)


@pytest.mark.parametrize("obj", RANDOM_OBJECTS[3:], ids=lambda o: f"R{o.size[0]:.4f}")
def test_torus_hole_is_real(obj: ObjectSpec) -> None:
    major, minor = obj.size
    rod_radius = 0.002
    # Through the hole: clear of every piece, by the inner radius of the polygonal ring.
    inner = (major - minor) * np.cos(np.pi / TORUS_SEGMENTS)
    clearance = _rod_clearance(obj, (0.0, 0.0), rod_radius)
    assert clearance == pytest.approx(inner - rod_radius, abs=0.001)
    # Through the tube: the same rod collides, so the test above can fail.
    assert _rod_clearance(obj, (major, 0.0), rod_radius) < 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"family": "sphere", "size": (0.03,)}, "valid: box, cylinder, ellipsoid"),
        ({"family": "box", "size": (0.02, 0.02)}, r"\(hx, hy, hz\)"),
        ({"family": "box", "size": (0.02, 0.02, -0.01)}, "hz must be a positive length"),
        ({"family": "cylinder", "size": (0.02, 0.0)}, "half_height must be a positive"),
        ({"family": "box", "size": (0.006, 0.03, 0.03)}, "hx = 0.006 m"),
        ({"family": "box", "size": (0.03, 0.032, 0.03)}, "the diagonal"),
        ({"family": "cylinder", "size": (0.05, 0.04)}, "radius = 0.05 m"),
        ({"family": "ellipsoid", "size": (0.03, 0.045, 0.02)}, "b = 0.045 m"),
        ({"family": "torus", "size": (0.035, 0.015)}, "outer radius"),
        ({"family": "torus", "size": (0.02, 0.025)}, "minor_radius .* below major_radius"),
        ({"family": "superquadric", "size": (0.02, 0.02, 0.02)}, "needs exponents"),
        (
            {"family": "superquadric", "size": (0.02, 0.02, 0.02), "exponents": (1.0, 2.0)},
            "e2 must lie in",
        ),
        ({"family": "box", "size": (0.02, 0.02, 0.02), "exponents": (1.0, 1.0)}, "superquadrics"),
        ({"family": "box", "size": (0.02, 0.02, 0.02), "mass": 0.0}, "mass must be"),
        ({"family": "box", "size": (0.02, 0.02, 0.02), "friction": (0.0, 0.0, 0.0)}, "sliding"),
        ({"family": "box", "size": (0.02, 0.02, 0.02), "friction": (1.0, 0.1)}, "three"),
    ],
)
def test_invalid_spec_raises_naming_the_problem(kwargs: dict, message: str) -> None:
    kwargs = {"mass": 0.1, **kwargs}
    with pytest.raises(ValueError, match=message):
        ObjectSpec(**kwargs)


def test_support_width_and_rest_height() -> None:
    box = ObjectSpec("box", (0.02, 0.03, 0.04), 0.1)
    assert box.rest_height == pytest.approx(0.04)
    assert box.width((1.0, 0.0, 0.0)) == pytest.approx(0.04)
    assert box.horizontal_width_range() == pytest.approx((0.04, 2 * np.hypot(0.02, 0.03)), 1e-4)
    torus = ObjectSpec("torus", (0.025, 0.01), 0.05)
    assert torus.rest_height == pytest.approx(0.01)
    assert torus.width((0.0, 1.0, 0.0)) == pytest.approx(0.07)
    # On its side (x up), the box's centre rests hx above the table.
    assert box.support((1.0, 0.0, 0.0)) == pytest.approx(0.02)
    # A superquadric's analytic support bounds its mesh from above, within a millimetre.
    directions = np.random.default_rng(0).normal(size=(50, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    for obj in RANDOM_OBJECTS[:3]:
        mesh_support = (superquadric_vertices(obj.shape) @ directions.T).max(axis=0)
        support = obj.support(directions)
        assert np.all(mesh_support <= support + 1e-9)
        assert np.all(support - mesh_support < 0.001)
    assert ObjectSpec(
        "superquadric", (0.02, 0.03, 0.025), 0.1, exponents=(1.0, 1.0)
    ).volume == pytest.approx(ObjectSpec("ellipsoid", (0.02, 0.03, 0.025), 0.1).volume)


@pytest.mark.parametrize("family", FAMILIES)
def test_random_object_is_reproducible(family: str) -> None:
    same = [random_object(family, np.random.default_rng(7)) for _ in range(2)]
    assert same[0] == same[1]
    assert hash(same[0]) == hash(same[1])
    assert pickle.loads(pickle.dumps(same[0])) == same[0]
    if family in PAPER_FAMILIES:
        draws = {random_object(family, np.random.default_rng(s)) for s in range(40)}
        assert draws == {o for o in PAPER_OBJECTS if o.family == family}
    else:
        others = [random_object(family, np.random.default_rng(s)) for s in range(8, 40)]
        assert all(o != same[0] for o in others)
        assert all(300.0 <= o.density <= 700.0 for o in others)


def test_random_object_rejects_unknown_family() -> None:
    with pytest.raises(ValueError, match="valid: box, cylinder, ellipsoid, superquadric, torus"):
        random_object("cone", np.random.default_rng(0))


def test_no_global_numpy_randomness() -> None:
    np.random.seed(3)  # noqa: NPY002 (the legacy global state is what must stay untouched)
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    rng = np.random.default_rng(0)
    for family in FAMILIES:
        add_object(mujoco.MjSpec(), random_object(family, rng), (0.0, 0.0, 0.1))
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002


def _rss_bytes() -> int:
    return int(Path("/proc/self/statm").read_text().split()[1]) * 4096


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs Linux /proc")
def test_add_object_on_fresh_specs_does_not_leak() -> None:
    objs = [RANDOM_OBJECTS[0], RANDOM_OBJECTS[3], PAPER_OBJECTS[0]]

    def add_many(n: int) -> None:
        for i in range(n):
            add_object(mujoco.MjSpec(), objs[i % len(objs)], (0.0, 0.0, 0.1))

    add_many(200)
    before = _rss_bytes()
    add_many(1000)
    # Keeping the 1000 specs alive would add about 50 MB.
    assert _rss_bytes() - before < 10e6
