"""Environment ids and their registration with Gymnasium, from one table of kwargs."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

ANTIPODAL_MAX_STEPS = 1000
"""Antipodal-v0 truncates after this many steps (Gymnasium's TimeLimit)."""

_GRASP = "reflex_envs.envs.grasp:GraspEnv"

HARDWARE_ENDPOINT = "tcp://127.0.0.1:5555"
"""GraspHardware-v0's default robot server: loopback, base port 5555 (the hardware transport's
defaults, here importable without the ``hardware`` extra)."""

_THREE_FINGER = {"hand": "three_finger"}


def _three_finger_specs() -> dict[str, dict[str, Any]]:
    """Grasp3F-v0, Grasp3F{Box,Cylinder,Ellipsoid,Superquadric,Torus}-v0, Grasp3FSlippery-v0: the
    two-finger ids' kwargs with ``hand="three_finger"``."""
    families = ("", "Box", "Cylinder", "Ellipsoid", "Superquadric", "Torus")
    objects = {"": {}, **{f: {"objects": (f.lower(),)} for f in families[1:]}}
    specs = {
        f"ReflexEnvs/Grasp3F{f}-v0": {
            "entry_point": _GRASP,
            "kwargs": {**objects[f], **_THREE_FINGER},
        }
        for f in families
    }
    specs["ReflexEnvs/Grasp3FSlippery-v0"] = {
        "entry_point": _GRASP,
        "kwargs": {**SLIPPERY, **_THREE_FINGER},
    }
    return specs


SLIPPERY: dict[str, Any] = {"friction": 0.4, "disturbance": "shake"}
"""GraspSlippery-v0's regime: slippery fingertips (sliding friction 0.4) and a shake after the
hold."""

ENV_SPECS: dict[str, dict[str, Any]] = {
    "ReflexEnvs/Antipodal-v0": {
        "entry_point": "reflex_envs.envs.antipodal:AntipodalEnv",
        "max_episode_steps": ANTIPODAL_MAX_STEPS,
        "kwargs": {},
    },
    # The paper's simulation set (box, cylinder, ellipsoid, five sizes each), then one family
    # each, then the procedural families beyond the paper. Grasp envs keep time themselves
    # (max_episode_seconds), so no TimeLimit wrapper.
    "ReflexEnvs/Grasp-v0": {"entry_point": _GRASP, "kwargs": {}},
    "ReflexEnvs/GraspBox-v0": {"entry_point": _GRASP, "kwargs": {"objects": ("box",)}},
    "ReflexEnvs/GraspCylinder-v0": {"entry_point": _GRASP, "kwargs": {"objects": ("cylinder",)}},
    "ReflexEnvs/GraspEllipsoid-v0": {
        "entry_point": _GRASP,
        "kwargs": {"objects": ("ellipsoid",)},
    },
    "ReflexEnvs/GraspSuperquadric-v0": {
        "entry_point": _GRASP,
        "kwargs": {"objects": ("superquadric",)},
    },
    "ReflexEnvs/GraspTorus-v0": {"entry_point": _GRASP, "kwargs": {"objects": ("torus",)}},
    # Beyond the paper: a regime in which grasp quality decides the outcome (docs/results.md,
    # "Robustness"): slippery fingertips (sliding friction 0.4) and a shake after the hold.
    "ReflexEnvs/GraspSlippery-v0": {
        "entry_point": _GRASP,
        "kwargs": dict(SLIPPERY),
    },
    # A three-finger hand of the same fingers (docs/environments.md, "Three-finger hand"): the
    # paper's set, one family each, the procedural families, and the slippery regime.
    **_three_finger_specs(),
    # The same spaces over a robot connection (docs/hardware.md); a server must be running.
    "ReflexEnvs/GraspHardware-v0": {
        "entry_point": "reflex_envs.hardware.env:HardwareGraspEnv",
        "kwargs": {"endpoint": HARDWARE_ENDPOINT},
    },
}
"""Every registered id with its entry point, time limit and default kwargs."""


def register_envs() -> None:
    """Register every id of :data:`ENV_SPECS` (idempotent)."""
    for env_id, spec in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **spec)


def grasp_env_ids() -> list[str]:
    """The simulated Grasp ids (served by ``GraspEnv``): the envs the benchmark runs and the video
    recorder renders (not Antipodal-v0, not GraspHardware-v0)."""
    return [env_id for env_id, spec in ENV_SPECS.items() if spec["entry_point"] == _GRASP]
