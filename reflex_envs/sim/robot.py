"""The arm-hands' descriptions, read from their MJCF (the single source of the robot's numbers).

Two arm-hands share the 7-DoF arm, the palm and the finger design of ``arm_hand.xml``:
:data:`TWO_FINGER` (the MJCF as it is, the paper's platform, the default everywhere) and
:data:`THREE_FINGER`, built from the same MJCF with ``mujoco.MjSpec`` by copying finger 1's
subtree (joints, geoms, fingertip sites, actuator and velocity limits) to a third mount, so
every number of the finger still comes from the one file.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from importlib.resources import as_file, files
from pathlib import Path

import mujoco
import numpy as np

ROBOT_XML = "arm_hand.xml"
"""The robot's MJCF inside the package ``reflex_envs.assets``."""

ARM_JOINTS = tuple(f"joint{i}" for i in range(1, 8))
FINGER_JOINT_KINDS = ("splay", "mcp", "pip", "dip")
"""The joints of every finger, base to tip."""
FINGER_LINKS = ("base", "proximal", "middle", "distal")
"""The capsule links of every finger, base to tip (geoms ``finger{N}_{link}_geom``)."""
_COPY_PREFIX = "copy:"
"""Name prefix of a copied finger's elements until they are renamed."""


@dataclass(frozen=True)
class FingerMount:
    """A finger of an arm-hand that differs from ``arm_hand.xml``: finger ``source`` of the MJCF,
    its base shifted by ``offset`` [m] in the palm frame (x approach, y across the pinch, z = x
    cross y). ``finger == source`` moves that finger; another number adds a copy named
    ``finger{finger}_*`` with fingertip ``fingertip{finger}``."""

    finger: int
    source: int
    offset: tuple[float, float, float]


Opposition = tuple[tuple[int, ...], tuple[int, ...]]
"""Fingertip indices (0-based rows) of a grasp's two sides."""


def side_shares(opposition: Opposition, m: int) -> np.ndarray:
    """Per fingertip, 1 / (fingertips on its side), shape (m,): each side's fingertips share its
    grip force, so the forces across the axis balance (1, 1 for two fingers; 1/2, 1, 1/2)."""
    shares = np.zeros(m)
    for side in opposition:
        shares[list(side)] = 1.0 / len(side)
    return shares


def check_opposition(opposition: Opposition, m: int) -> None:
    """ValueError naming the bad indices unless ``opposition``'s two sides are non-empty,
    disjoint (each index once) and together cover the fingertips ``range(m)``."""
    first, second = (set(side) for side in opposition)
    problems = [f"side {k} is empty" for k, side in enumerate(opposition) if not side]
    for k, side in enumerate(opposition):
        if repeated := sorted({i for i in side if side.count(i) > 1}):
            problems.append(f"fingertips {repeated} repeated on side {k}")
    if first & second:
        problems.append(f"fingertips {sorted(first & second)} are on both sides")
    if outside := sorted((first | second) - set(range(m))):
        problems.append(f"fingertips {outside} are not in range({m})")
    if missing := sorted(set(range(m)) - first - second):
        problems.append(f"fingertips {missing} are on neither side")
    if problems:
        raise ValueError(f"opposition {opposition} of {m} fingertips: {'; '.join(problems)}")


@dataclass(frozen=True)
class ArmHand:
    """One arm-hand: its fingers, their order in every array, and how its MJCF is built.

    Args:
        name: what ``GraspEnv(hand=...)`` calls it.
        xml: the MJCF in ``reflex_envs.assets`` the model starts from.
        fingers: finger numbers in joint and fingertip order.
        opposition: fingertip indices (0-based, into :attr:`fingertips`) of the two sides of the
            grasp; the grasp axis runs from the mean of the second side's fingertip centres to
            the mean of the first's.
        mounts: changes to the MJCF's fingers (moves and copies), applied in order.
        side_by_side: pairs of finger numbers mounted next to each other: their links and
            fingertips get contact pairs (fingers on opposite sides meet only at the
            fingertips, which have pairs already).
    """

    name: str
    xml: str
    fingers: tuple[int, ...]
    opposition: Opposition
    mounts: tuple[FingerMount, ...] = ()
    side_by_side: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        check_opposition(self.opposition, len(self.fingers))

    @property
    def finger_joints(self) -> tuple[str, ...]:
        return tuple(f"finger{f}_{j}" for f in self.fingers for j in FINGER_JOINT_KINDS)

    @property
    def joints(self) -> tuple[str, ...]:
        """Joint order of qpos, qvel and actions: arm joints 1-7, then (splay, MCP, PIP, DIP)
        per finger."""
        return ARM_JOINTS + self.finger_joints

    @property
    def fingertips(self) -> tuple[str, ...]:
        """Names of the fingertip sphere geoms and of the sites at their centres."""
        return tuple(f"fingertip{f}" for f in self.fingers)

    @property
    def n_fingertips(self) -> int:
        return len(self.fingers)

    @property
    def n_joints(self) -> int:
        return len(ARM_JOINTS) + len(FINGER_JOINT_KINDS) * len(self.fingers)

    @property
    def centre_weights(self) -> tuple[float, ...]:
        """Per fingertip, its weight in the grasp centre: the midpoint between the two sides'
        mean fingertip centres (for two fingers the fingertip midpoint; 1/4, 1/2, 1/4 for the
        three-finger hand). The reach brings this point to its target."""
        return tuple(0.5 * side_shares(self.opposition, len(self.fingers)))

    def xml_path(self) -> Path:
        """Path of the installed MJCF the model starts from."""
        with as_file(files("reflex_envs.assets").joinpath(self.xml)) as path:
            return Path(path)

    def spec(self) -> mujoco.MjSpec:
        """A fresh, editable MjSpec of the arm-hand alone."""
        spec = mujoco.MjSpec.from_file(str(self.xml_path()))
        for mount in self.mounts:
            _mount_finger(spec, mount, self.xml_path())
        for a, b in self.side_by_side:
            _add_neighbour_pairs(spec, a, b)
        if self.mounts:
            spec.modelname = f"{spec.modelname}_{self.name}"
        return spec


def _mount_finger(spec: mujoco.MjSpec, mount: FingerMount, xml: Path) -> None:
    """Apply ``mount`` to ``spec``: move finger ``source``, or add a renamed copy of it."""
    source_base = f"finger{mount.source}_base"
    offset = np.array(mount.offset, dtype=float)
    if mount.finger == mount.source:
        body = spec.body(source_base)
        body.pos = np.array(body.pos) + offset
        return
    donor = mujoco.MjSpec.from_file(str(xml))
    body = spec.body("palm").add_frame().attach_body(donor.body(source_base), _COPY_PREFIX, "")
    body.pos = np.array(body.pos) + offset
    # Attaching brings the subtree, the actuators of its joints, the contact pairs of its geoms
    # and every numeric, all prefixed: rename the finger's, drop the other numerics.
    old = (f"finger{mount.source}_", f"fingertip{mount.source}")
    new = (f"finger{mount.finger}_", f"fingertip{mount.finger}")
    for numeric in list(spec.numerics):
        if numeric.name.startswith(_COPY_PREFIX):
            if old[0] in numeric.name:
                numeric.name = _renamed(numeric.name, old, new)
            else:
                spec.delete(numeric)
    elements = [*body.find_all(mujoco.mjtObj.mjOBJ_BODY), body, *spec.actuators, *spec.pairs]
    for kind in (mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_SITE):
        elements += body.find_all(kind)
    for element in elements:
        if element.name.startswith(_COPY_PREFIX):
            element.name = _renamed(element.name, old, new)
    for actuator in spec.actuators:
        actuator.target = _renamed(actuator.target, old, new)
    for pair in spec.pairs:
        pair.geomname1 = _renamed(pair.geomname1, old, new)
        pair.geomname2 = _renamed(pair.geomname2, old, new)
    # The copy's pairs keep it off the other fingertips and the palm; the source's own fingertip
    # was the only partner that attaching could not name.
    template = next(p for p in spec.pairs if p.geomname1 == new[1] and p.geomname2 != "palm_geom")
    spec.add_pair(geomname1=old[1], geomname2=new[1], condim=template.condim)


def _add_neighbour_pairs(spec: mujoco.MjSpec, a: int, b: int) -> None:
    """Contact pairs between every link and fingertip of finger ``a`` and of finger ``b`` (the
    fingertip-fingertip pair exists already), with the MJCF's fingertip pairs' condim."""
    condim = next(p for p in spec.pairs if p.geomname1 == f"fingertip{a}").condim
    parts = [*(f"finger{{}}_{link}_geom" for link in FINGER_LINKS), "fingertip{}"]
    for geom_a in (part.format(a) for part in parts):
        for geom_b in (part.format(b) for part in parts):
            if geom_a.startswith("fingertip") and geom_b.startswith("fingertip"):
                continue
            spec.add_pair(geomname1=geom_a, geomname2=geom_b, condim=condim)


def _renamed(name: str, old: tuple[str, str], new: tuple[str, str]) -> str:
    """``name`` without the copy prefix, the source finger's names replaced by the new ones."""
    if not name.startswith(_COPY_PREFIX):
        return name
    name = name[len(_COPY_PREFIX) :]
    return name.replace(old[1], new[1]).replace(old[0], new[0])


TWO_FINGER = ArmHand(name="two_finger", xml=ROBOT_XML, fingers=(1, 2), opposition=((0,), (1,)))
"""The paper's platform: fingers 1 (palm y = +56.5 mm) and 2 (y = -56.5 mm) pinch along palm y."""

THREE_FINGER_SPACING = 0.04
"""[m] between the bases of the three-finger hand's two side-by-side fingers (along palm z)."""

THREE_FINGER = ArmHand(
    name="three_finger",
    xml=ROBOT_XML,
    fingers=(1, 2, 3),
    opposition=((0, 2), (1,)),
    mounts=(
        FingerMount(1, 1, (0.0, 0.0, THREE_FINGER_SPACING / 2)),
        FingerMount(3, 1, (0.0, 0.0, -THREE_FINGER_SPACING / 2)),
    ),
    side_by_side=((1, 3),),
)
"""The layout of common three-finger grippers (Robotiq 3-finger, Barrett): fingers 1 and 3 side
by side on one side of the palm (palm y = +56.5 mm, z = +-20 mm), finger 2 opposing them
(y = -56.5 mm, z = 0), all of finger 1's (and 2's) design."""

ARM_HANDS = (TWO_FINGER, THREE_FINGER)
"""Every arm-hand, by fingertip count."""
HANDS = {hand.name: hand for hand in ARM_HANDS}
"""The arm-hands by name (``GraspEnv``'s ``hand``)."""


def arm_hand_for(n_fingertips: int) -> ArmHand:
    """The arm-hand with ``n_fingertips`` fingertips, or a ValueError naming the counts."""
    for hand in ARM_HANDS:
        if hand.n_fingertips == n_fingertips:
            return hand
    counts = ", ".join(str(h.n_fingertips) for h in ARM_HANDS)
    raise ValueError(f"no arm-hand with {n_fingertips!r} fingertips; there are: {counts}")


def arm_hand_named(name: object) -> ArmHand:
    """The arm-hand called ``name`` (:data:`HANDS`), or a ValueError naming the valid ones."""
    if not isinstance(name, str) or name not in HANDS:
        raise ValueError(f"hand must be one of {', '.join(map(repr, HANDS))}, got {name!r}")
    return HANDS[name]


def arm_hand_of(model: mujoco.MjModel) -> ArmHand:
    """The arm-hand in ``model`` (robot alone or a scene), by its ``fingertipN`` sites."""
    n = 0
    while mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"fingertip{n + 1}") >= 0:
        n += 1
    return arm_hand_for(n)


JOINTS = TWO_FINGER.joints
"""The two-finger hand's joint order (arm 1-7, then (splay, MCP, PIP, DIP) x 2)."""
FINGER_JOINTS = TWO_FINGER.finger_joints
FINGERTIPS = TWO_FINGER.fingertips
"""The two-finger hand's fingertip geoms and sites."""


def robot_xml_path() -> Path:
    """Path of the installed robot MJCF (``arm_hand.xml``, every arm-hand's source)."""
    return TWO_FINGER.xml_path()


def load_robot_spec(arm_hand: ArmHand = TWO_FINGER) -> mujoco.MjSpec:
    """A fresh, editable MjSpec of the robot alone."""
    return arm_hand.spec()


def address_index(adr: np.ndarray) -> slice | np.ndarray:
    """The slice of the addresses ``adr`` (e.g. ``jnt_qposadr`` rows) where they are consecutive
    and increasing, else ``adr``: either indexes the same entries in the same order (a slice is
    numpy's basic indexing: a view to read, assigned without fancy indexing)."""
    values = adr.tolist()
    if values and values == list(range(values[0], values[0] + len(values))):
        return slice(values[0], values[0] + len(values))
    return adr


@dataclass(frozen=True)
class RobotInfo:
    """Indices and limits of an arm-hand inside a compiled model (robot alone or a scene).

    All joint arrays follow ``arm_hand.joints``, fingertip arrays ``arm_hand.fingertips`` (m
    rows). Angles in rad, velocities in rad/s, efforts in N m, lengths in m; fingertip frames
    are the ``fingertipN`` sites (z axis toward the pinching side).
    """

    arm_hand: ArmHand
    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator_ids: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    effort_max: np.ndarray
    fingertip_site_ids: np.ndarray
    fingertip_geom_ids: np.ndarray
    fingertip_body_ids: np.ndarray
    fingertip_radius: float
    reference_local: np.ndarray
    """Reference contact point x_{i,r} - x_i in each fingertip frame [m], shape (m, 3)."""

    @property
    def nq(self) -> int:
        return len(self.qpos_adr)

    @cached_property
    def qpos_index(self) -> slice | np.ndarray:
        """``qpos_adr`` as an index of ``data.qpos``: a slice where the addresses are consecutive
        (numpy's basic indexing, a view: copy it to keep the values), else the array itself."""
        return address_index(self.qpos_adr)

    @cached_property
    def dof_index(self) -> slice | np.ndarray:
        """``dof_adr`` as an index of ``data.qvel`` (as :attr:`qpos_index`)."""
        return address_index(self.dof_adr)

    @property
    def joints(self) -> tuple[str, ...]:
        return self.arm_hand.joints

    @property
    def fingertips(self) -> tuple[str, ...]:
        return self.arm_hand.fingertips

    @property
    def n_fingertips(self) -> int:
        return len(self.fingertip_site_ids)

    @classmethod
    def from_model(cls, model: mujoco.MjModel, arm_hand: ArmHand | None = None) -> RobotInfo:
        """The indices and limits of ``arm_hand`` in ``model`` (None: :func:`arm_hand_of`)."""
        hand = arm_hand_of(model) if arm_hand is None else arm_hand
        joints = [model.joint(name) for name in hand.joints]
        actuators = [model.actuator(name) for name in hand.joints]
        v_max = np.array([model.numeric(f"velocity_limit/{name}").data[0] for name in hand.joints])
        sites = [model.site(name) for name in hand.fingertips]
        geoms = [model.geom(name) for name in hand.fingertips]
        radii = {float(g.size[0]) for g in geoms}
        if len(radii) != 1:
            raise ValueError(f"fingertip spheres must share one radius, got {sorted(radii)}")
        reference = []
        for name, site in zip(hand.fingertips, sites, strict=True):
            ref = model.site(f"{name}_ref")
            if ref.bodyid[0] != site.bodyid[0]:
                raise ValueError(f"{name}_ref must sit on the fingertip's body")
            # Both sites are fixed in the same body: express the reference in the tip frame.
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, site.quat)
            reference.append(rot.reshape(3, 3).T @ (ref.pos - site.pos))
        return cls(
            arm_hand=hand,
            qpos_adr=np.array([j.qposadr[0] for j in joints]),
            dof_adr=np.array([j.dofadr[0] for j in joints]),
            actuator_ids=np.array([a.id for a in actuators]),
            q_min=np.array([j.range[0] for j in joints]),
            q_max=np.array([j.range[1] for j in joints]),
            v_max=v_max,
            effort_max=np.array([a.forcerange[1] for a in actuators]),
            fingertip_site_ids=np.array([s.id for s in sites]),
            fingertip_geom_ids=np.array([g.id for g in geoms]),
            fingertip_body_ids=np.array([s.bodyid[0] for s in sites]),
            fingertip_radius=radii.pop(),
            reference_local=np.array(reference),
        )
