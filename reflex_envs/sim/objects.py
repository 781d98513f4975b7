"""Graspable objects for the arm-hand scene: specs, the paper's set, generators, MjSpec assembly.

Object frame: the centre of the object at the origin; z is up when the object rests upright on
the table (the axis of a cylinder, superquadric or torus). The hand grasps from above, so its
pinch axis is horizontal and may take any yaw about z: an object is graspable when its width
across every horizontal direction lies between :data:`MIN_GRASP_WIDTH` and
:data:`MAX_GRASP_WIDTH`.

Every number of the object set is here: the paper's 15 objects (:data:`PAPER_OBJECTS`), the
ranges of the procedural families, surface friction and the collision settings. Randomness
comes only from the ``np.random.Generator`` passed to :func:`random_object`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, singledispatch

import mujoco
import numpy as np

from reflex_envs.geometry import SOLIDS, Box, Cylinder, Ellipsoid, Solid, Superquadric, Torus
from reflex_envs.sim.meshes import superquadric_vertices, torus_piece_vertices

FAMILIES = tuple(SOLIDS)
"""Object families: the paper's three (Sec. IV-C) and the procedural two of its Table I."""
PAPER_FAMILIES = ("box", "cylinder", "ellipsoid")
"""The families of the paper's simulation study, five sizes each in :data:`PAPER_OBJECTS`."""
SIZE_NAMES: dict[str, tuple[str, ...]] = {family: cls.SIZE_NAMES for family, cls in SOLIDS.items()}
"""Meaning of ``ObjectSpec.size`` per family, all in metres along the object frame: box half
extents along x, y, z; cylinder radius and half height (axis z); ellipsoid and superquadric
semi-axes along x, y, z; torus major radius (tube centre line, in the xy plane) and minor radius
(tube)."""

MIN_GRASP_WIDTH = 0.020
"""Narrowest horizontal width an object may have [m]: thinner ones slip between the 10 mm
fingertip spheres as they close."""
MAX_GRASP_WIDTH = 0.085
"""Widest horizontal width an object may have [m]: the straight, open fingertips leave a 93 mm
gap (sphere centres 113 mm apart, radius 10 mm); 8 mm are kept for the approach."""

TORSIONAL_FRICTION = 0.005
"""Torsional friction of every object [m] (against the table: the fingertips' geoms have
priority and impose their own friction on the grasp contacts)."""
ROLLING_FRICTION = 0.0001
"""Rolling friction of every object [m]: stops ellipsoids rocking on the table."""
OBJECT_CONDIM = 6
"""Contact dimension of the object's geoms: sliding, torsional and rolling friction (creep)."""
OBJECT_CONTYPE = 1
OBJECT_CONAFFINITY = 3
"""Collision bits of environment geoms: they touch the robot (contype 2) and each other."""
OBJECT_RGBA = (0.2, 0.55, 0.85, 1.0)

OBJECT_BODY = "object"
"""Name of the object's free body; its joint is ``OBJECT_JOINT``, its centre site
``OBJECT_CENTER_SITE``."""
OBJECT_JOINT = "object_freejoint"
OBJECT_CENTER_SITE = "object_center"

RANDOM_DENSITY_RANGE = (300.0, 700.0)
"""Density of procedural objects [kg/m^3], uniform: packaged household goods."""
RANDOM_SLIDING_FRICTION_RANGE = (0.6, 1.0)
"""Sliding friction of procedural objects, uniform."""
SUPERQUADRIC_XY_RANGE = (0.018, 0.032)
"""Horizontal semi-axes a, b of procedural superquadrics [m], each uniform."""
SUPERQUADRIC_HEIGHT_RATIO_RANGE = (0.6, 1.25)
"""Vertical semi-axis c of procedural superquadrics as a fraction of min(a, b), uniform."""
SUPERQUADRIC_E1_RANGE = (0.3, 0.7)
"""Vertical shape exponent e1 of procedural superquadrics, uniform. With the height ratio above
it keeps the bottom flat enough to rest stably: the object tips over only past about 20 deg of tilt
(e1 = 1 would balance on a rounded pole, e1 > 1 on a point)."""
SUPERQUADRIC_E2_RANGE = (0.3, 1.4)
"""Horizontal shape exponent e2 of procedural superquadrics, uniform (boxy to diamond)."""
TORUS_MAJOR_RANGE = (0.020, 0.027)
"""Major radius R of procedural tori [m], uniform; lying flat, the outer diameter 2 (R + r)
stays below 84 mm."""
TORUS_MINOR_RATIO_RANGE = (0.4, 0.55)
"""Minor radius r of procedural tori as a fraction of R, uniform: a hole of 18 mm or more."""

_YAW_SAMPLES = 91
"""Horizontal directions (over a quarter turn, all families being mirror-symmetric about x and
y) at which the grasp width range is evaluated."""


@dataclass(frozen=True)
class ObjectSpec:
    """A graspable rigid object: shape, mass and surface friction (validated, hashable).

    Attributes:
        family: one of :data:`FAMILIES`.
        size: lengths [m] in the object frame, meaning per family in :data:`SIZE_NAMES`.
        mass: total mass [kg], uniform density.
        friction: (sliding, torsional [m], rolling [m]) MuJoCo friction coefficients.
        exponents: (e1, e2) shape exponents in (0, 2), superquadrics only (None otherwise).
        name: a label for logs; the family when left empty.
    """

    family: str
    size: tuple[float, ...]
    mass: float
    friction: tuple[float, float, float] = (0.8, TORSIONAL_FRICTION, ROLLING_FRICTION)
    exponents: tuple[float, float] | None = None
    name: str = ""

    def __post_init__(self) -> None:
        if self.family not in FAMILIES:
            raise ValueError(f"unknown object family {self.family!r}; valid: {', '.join(FAMILIES)}")
        names = SIZE_NAMES[self.family]
        size = _float_tuple(self.size, f"{self.family} size ({', '.join(names)}) [m]")
        if len(size) != len(names):
            raise ValueError(
                f"{self.family} size must be ({', '.join(names)}) [m], got {len(size)} values"
            )
        for key, value in zip(names, size, strict=True):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{self.family} {key} must be a positive length [m], got {value}")
        object.__setattr__(self, "size", size)
        self._check_exponents()
        if self.family == "torus" and not size[1] < size[0]:
            raise ValueError(
                f"torus minor_radius ({size[1]} m) must be below major_radius ({size[0]} m), or "
                "the hole closes"
            )
        mass = _float_tuple(self.mass, "object mass [kg]")
        if len(mass) != 1 or not (math.isfinite(mass[0]) and mass[0] > 0.0):
            raise ValueError(f"object mass must be one positive number [kg], got {self.mass!r}")
        object.__setattr__(self, "mass", mass[0])
        friction = _float_tuple(self.friction, "friction (sliding, torsional, rolling)")
        if len(friction) != 3 or not all(math.isfinite(f) and f >= 0.0 for f in friction):
            raise ValueError(
                f"friction must be three non-negative numbers (sliding, torsional, rolling), "
                f"got {self.friction!r}"
            )
        if friction[0] <= 0.0:
            raise ValueError("sliding friction must be positive, or nothing can be grasped")
        object.__setattr__(self, "friction", friction)
        object.__setattr__(self, "name", self.name or self.family)
        self._check_grasp_width()

    def _check_exponents(self) -> None:
        if self.family != "superquadric":
            if self.exponents is not None:
                raise ValueError(f"exponents apply to superquadrics only, not to {self.family}")
            return
        if self.exponents is None:
            raise ValueError("a superquadric needs exponents (e1, e2) in (0, 2)")
        exponents = _float_tuple(self.exponents, "superquadric exponents (e1, e2)")
        if len(exponents) != 2:
            raise ValueError(f"superquadric exponents must be (e1, e2), got {self.exponents!r}")
        for key, e in zip(("e1", "e2"), exponents, strict=True):
            if not (math.isfinite(e) and 0.0 < e < 2.0):
                raise ValueError(f"superquadric {key} must lie in (0, 2) (convex), got {e}")
        object.__setattr__(self, "exponents", exponents)

    def _check_grasp_width(self) -> None:
        narrow, wide = self.horizontal_width_range()
        if narrow <= MIN_GRASP_WIDTH:
            raise ValueError(
                f"{self.name}: narrowest horizontal width {narrow * 1e3:.1f} mm, set by "
                f"{self.shape.width_culprit(widest=False)}, must exceed "
                f"MIN_GRASP_WIDTH = {MIN_GRASP_WIDTH * 1e3:.0f} mm"
            )
        if wide >= MAX_GRASP_WIDTH:
            raise ValueError(
                f"{self.name}: widest horizontal width {wide * 1e3:.1f} mm, set by "
                f"{self.shape.width_culprit(widest=True)}, must stay below "
                f"MAX_GRASP_WIDTH = {MAX_GRASP_WIDTH * 1e3:.0f} mm (open fingertip gap)"
            )

    @cached_property
    def shape(self) -> Solid:
        """The family's shape model (:data:`reflex_envs.geometry.SOLIDS`) of this size."""
        return SOLIDS[self.family].from_size(self.size, self.exponents)

    def support(self, direction: np.ndarray | tuple[float, float, float]) -> float | np.ndarray:
        """Farthest extent [m] of the object from its centre along ``direction`` (object frame).

        ``direction``: shape (3,) (returns a float) or (N, 3) (returns shape (N,)), not
        necessarily unit length. Every family is centrally symmetric, so the object spans
        [-support, support] along a direction. Resting with orientation R (object to world) on
        the table, the centre sits support(R^T z) above it.
        """
        d = np.asarray(direction, dtype=float)
        unit = np.atleast_2d(d) / np.linalg.norm(np.atleast_2d(d), axis=1, keepdims=True)
        values = self.shape.support(unit)
        return float(values[0]) if d.ndim == 1 else values

    def width(self, direction: np.ndarray | tuple[float, float, float]) -> float | np.ndarray:
        """Width [m] of the object across ``direction`` (object frame): 2 support(direction)."""
        return 2.0 * self.support(direction)

    def horizontal_width_range(self) -> tuple[float, float]:
        """(narrowest, widest) width [m] across the horizontal directions of the object frame."""
        yaw = np.linspace(0.0, np.pi / 2, _YAW_SAMPLES)
        widths = 2.0 * self.shape.support(np.stack([np.cos(yaw), np.sin(yaw), 0.0 * yaw], axis=1))
        return float(widths.min()), float(widths.max())

    @property
    def rest_height(self) -> float:
        """Height [m] of the centre above the table when resting upright: the half extent in z."""
        return float(self.support((0.0, 0.0, 1.0)))

    @property
    def volume(self) -> float:
        """Volume [m^3] of the analytic shape."""
        return self.shape.volume

    @property
    def density(self) -> float:
        """Mean density [kg/m^3]."""
        return self.mass / self.volume


def _float_tuple(values: object, what: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in np.ravel(np.asarray(values, dtype=float)))
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be numbers, got {values!r}") from None


def _paper(
    family: str, sizes: list[tuple[tuple[float, ...], float]], sliding: float
) -> tuple[ObjectSpec, ...]:
    """Five paper objects of ``family`` from (size [m], mass [kg]) rows, smallest first."""
    friction = (sliding, TORSIONAL_FRICTION, ROLLING_FRICTION)
    return tuple(
        ObjectSpec(family, size, mass, friction, name=f"{family}_{i + 1}")
        for i, (size, mass) in enumerate(sizes)
    )


PAPER_OBJECTS: tuple[ObjectSpec, ...] = (
    # Boxes, half extents (hx, hy, hz): cardboard packages, 30-55 mm across the narrow side,
    # diagonals up to 81 mm so that any yaw fits the open hand. Densities 480-620 kg/m^3.
    *_paper(
        "box",
        [
            ((0.0150, 0.0225, 0.030), 0.050),
            ((0.0200, 0.0250, 0.035), 0.080),
            ((0.0225, 0.0275, 0.040), 0.100),
            ((0.0250, 0.0300, 0.045), 0.130),
            ((0.0275, 0.0300, 0.050), 0.160),
        ],
        sliding=0.7,
    ),
    # Cylinders, (radius, half height): bottles and cans 35-75 mm across. 415-585 kg/m^3.
    *_paper(
        "cylinder",
        [
            ((0.0175, 0.040), 0.045),
            ((0.0225, 0.045), 0.080),
            ((0.0275, 0.050), 0.120),
            ((0.0325, 0.055), 0.170),
            ((0.0375, 0.060), 0.220),
        ],
        sliding=0.8,
    ),
    # Ellipsoids, semi-axes (a, b, c): fruit-like, 40-75 mm across, c < min(a, b) so that they
    # rest stably on their bottom pole. 515-610 kg/m^3.
    *_paper(
        "ellipsoid",
        [
            ((0.0200, 0.0225, 0.0175), 0.020),
            ((0.0225, 0.0275, 0.0200), 0.030),
            ((0.0275, 0.0300, 0.0225), 0.045),
            ((0.0300, 0.0350, 0.0250), 0.060),
            ((0.0350, 0.0375, 0.0300), 0.085),
        ],
        sliding=0.9,
    ),
)
"""The paper's simulation set (Sec. IV-C): box, cylinder and ellipsoid in five sizes each,
grouped by family in that order, smallest first within a family."""


def random_object(family: str, rng: np.random.Generator) -> ObjectSpec:
    """An object of ``family`` drawn from ``rng`` only.

    Paper families: one of their five :data:`PAPER_OBJECTS`, uniformly. Superquadric and torus:
    shape, density and sliding friction uniform in the ``SUPERQUADRIC_*``, ``TORUS_*`` and
    ``RANDOM_*`` ranges (all of which fit the hand); the mass follows from density and volume.
    """
    if family in PAPER_FAMILIES:
        options = [obj for obj in PAPER_OBJECTS if obj.family == family]
        return options[int(rng.integers(len(options)))]
    if family == "superquadric":
        a, b = rng.uniform(*SUPERQUADRIC_XY_RANGE, size=2)
        size = (a, b, min(a, b) * rng.uniform(*SUPERQUADRIC_HEIGHT_RATIO_RANGE))
        exponents = (rng.uniform(*SUPERQUADRIC_E1_RANGE), rng.uniform(*SUPERQUADRIC_E2_RANGE))
    elif family == "torus":
        major = rng.uniform(*TORUS_MAJOR_RANGE)
        size = (major, major * rng.uniform(*TORUS_MINOR_RATIO_RANGE))
        exponents = None
    else:
        raise ValueError(f"unknown object family {family!r}; valid: {', '.join(FAMILIES)}")
    density = rng.uniform(*RANDOM_DENSITY_RANGE)
    sliding = rng.uniform(*RANDOM_SLIDING_FRICTION_RANGE)
    return ObjectSpec(
        family,
        size,
        mass=density * SOLIDS[family].from_size(size, exponents).volume,
        friction=(sliding, TORSIONAL_FRICTION, ROLLING_FRICTION),
        exponents=exponents,
        name=f"random_{family}",
    )


def add_object(
    spec: mujoco.MjSpec,
    obj: ObjectSpec,
    pos: np.ndarray | tuple[float, float, float],
    quat: np.ndarray | tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
) -> str:
    """Add ``obj`` to ``spec`` as a free body at ``pos`` [m] with orientation ``quat`` (wxyz).

    The pose is of the object frame in the world frame (rest it on the table at
    ``z = TABLE_TOP_Z + obj.rest_height``). Box, cylinder and ellipsoid become primitive geoms,
    a superquadric one convex mesh and a torus ``TORUS_SEGMENTS`` convex mesh pieces; the geoms
    share ``obj.mass`` equally, so the body's mass is ``obj.mass``. Adds the joint
    :data:`OBJECT_JOINT` and the site :data:`OBJECT_CENTER_SITE` at the centre; meshes are
    named ``object_mesh<i>``. Call once per spec. Returns the body name, :data:`OBJECT_BODY`.
    """
    body = spec.worldbody.add_body(
        name=OBJECT_BODY, pos=np.asarray(pos, dtype=float), quat=np.asarray(quat, dtype=float)
    )
    body.add_freejoint(name=OBJECT_JOINT)
    body.add_site(name=OBJECT_CENTER_SITE, size=[0.003, 0.003, 0.003], rgba=[1.0, 0.2, 0.2, 1.0])
    shapes = geom_shapes(obj.shape)
    for i, (geom_type, size, mesh_vertices) in enumerate(shapes):
        geom = body.add_geom(
            name=f"{OBJECT_BODY}_geom{i}",
            type=geom_type,
            mass=obj.mass / len(shapes),
            friction=list(obj.friction),
            condim=OBJECT_CONDIM,
            contype=OBJECT_CONTYPE,
            conaffinity=OBJECT_CONAFFINITY,
            rgba=list(OBJECT_RGBA),
        )
        if mesh_vertices is None:
            geom.size = size
        else:
            mesh_name = f"{OBJECT_BODY}_mesh{i}"
            spec.add_mesh(name=mesh_name, uservert=mesh_vertices.ravel().tolist())
            geom.meshname = mesh_name
    return OBJECT_BODY


GeomShape = tuple[mujoco.mjtGeom, list[float], np.ndarray | None]
"""(geom type, primitive size, mesh vertices or None) of one geom."""


@singledispatch
def geom_shapes(shape: Solid) -> list[GeomShape]:
    """The MuJoCo geoms of ``shape``, one :data:`GeomShape` each."""
    raise TypeError(f"no MuJoCo geoms for {type(shape).__name__}")


@geom_shapes.register
def _(shape: Box) -> list[GeomShape]:
    return [(mujoco.mjtGeom.mjGEOM_BOX, list(shape.size), None)]


@geom_shapes.register
def _(shape: Cylinder) -> list[GeomShape]:
    return [(mujoco.mjtGeom.mjGEOM_CYLINDER, [shape.radius, shape.half_height, 0.0], None)]


@geom_shapes.register
def _(shape: Ellipsoid) -> list[GeomShape]:
    return [(mujoco.mjtGeom.mjGEOM_ELLIPSOID, list(shape.size), None)]


@geom_shapes.register
def _(shape: Superquadric) -> list[GeomShape]:
    return [(mujoco.mjtGeom.mjGEOM_MESH, [], superquadric_vertices(shape))]


@geom_shapes.register
def _(shape: Torus) -> list[GeomShape]:
    return [(mujoco.mjtGeom.mjGEOM_MESH, [], piece) for piece in torus_piece_vertices(shape)]
