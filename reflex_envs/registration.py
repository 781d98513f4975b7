"""Environment ids and their registration with Gymnasium, from one table of kwargs."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

ANTIPODAL_MAX_STEPS = 1000
"""Antipodal-v0 truncates after this many steps (Gymnasium's TimeLimit)."""

ENV_SPECS: dict[str, dict[str, Any]] = {
    "ReflexEnvs/Antipodal-v0": {
        "entry_point": "reflex_envs.envs.antipodal:AntipodalEnv",
        "max_episode_steps": ANTIPODAL_MAX_STEPS,
        "kwargs": {},
    },
}
"""Every registered id with its entry point, time limit and default kwargs."""


def register_envs() -> None:
    """Register every id of :data:`ENV_SPECS` (idempotent)."""
    for env_id, spec in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, **spec)
