"""Policy specs: the strings scripts take for a policy, resolved lazily into policy objects.

A spec is one of

* a registered name: "vanilla", "pgd", "cfgd" (``policies.ReflexPolicy(method)``), "close25",
  "close10" (``policies.PinchClosePolicy``), or one added with :func:`register_policy`;
* a Stable-Baselines3 model file, ``PATH.zip``: with its ``PATH.json`` (as
  ``scripts/train_rl.py`` writes them) loaded by ``policies.learned.load_file``, so the training
  wrappers and observation normalisation apply; without it a bare SB3 model on the raw env
  (each SB3 algorithm tried in turn), or ``ALGO:PATH.zip`` (``ppo``, ``sac``, ...);
* ``MODULE:ATTR``: an importable policy object, or a callable returning one (a class, say);
* a shipped model name from ``policies.learned.available()``, once that module exists.

Names are resolved through import strings, like Gymnasium's entry points, so ``reflex_envs``
never imports ``policies`` unless asked to, and worker processes resolve specs themselves.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from reflex_envs.evaluation import Policy

SB3_ALGORITHMS = ("ppo", "sac", "td3", "a2c", "ddpg", "dqn")
"""SB3 algorithms tried, in this order, on a bare ``PATH.zip``."""


class PolicySpecError(ValueError):
    """A policy spec that names nothing known; the message lists the valid specs."""


@dataclass(frozen=True)
class PolicyEntry:
    """A registered policy: ``entry_point`` ("module:attr") called with ``kwargs``."""

    entry_point: str
    kwargs: dict[str, Any] = field(default_factory=dict)


POLICY_REGISTRY: dict[str, PolicyEntry] = {
    **{
        method: PolicyEntry("policies:ReflexPolicy", {"method": method})
        for method in ("vanilla", "pgd", "cfgd")
    },
    "close25": PolicyEntry("policies:PinchClosePolicy", {"lift_angle_deg": 25.0}),
    "close10": PolicyEntry("policies:PinchClosePolicy", {"lift_angle_deg": 10.0}),
}
"""Registered names: the paper's three methods, then the scripted pinch closer
(``policies.PinchClosePolicy``) lifting at a measured angle below 25 or 10 deg."""


def register_policy(name: str, entry_point: str, **kwargs: Any) -> None:
    """Register ``name`` for the policy ``entry_point(**kwargs)`` ("module:attr")."""
    if ":" not in entry_point:
        raise ValueError(f"entry_point must read 'module:attr', got {entry_point!r}")
    POLICY_REGISTRY[name] = PolicyEntry(entry_point, dict(kwargs))


def valid_specs() -> list[str]:
    """Every spec form that resolves, for error messages and ``--help``."""
    return [
        *POLICY_REGISTRY,
        *_learned_names(),
        "PATH.zip",
        f"{{{','.join(SB3_ALGORITHMS)}}}:PATH.zip",
        "MODULE:ATTR",
    ]


def resolve_policy(spec: str) -> Policy:
    """The policy object ``spec`` names (see the module docstring); PolicySpecError if none."""
    if spec in POLICY_REGISTRY:
        entry = POLICY_REGISTRY[spec]
        return _instantiate(_import(entry.entry_point, spec), entry.kwargs, spec)
    if spec.endswith(".zip"):
        return _load_sb3(spec)
    if ":" in spec:
        return _instantiate(_import(spec, spec), {}, spec)
    if spec in _learned_names():
        return importlib.import_module("policies.learned").load(spec)
    raise PolicySpecError(f"unknown policy {spec!r}; valid: {', '.join(valid_specs())}")


def _import(entry_point: str, spec: str) -> Any:
    module_name, _, attr = entry_point.partition(":")
    try:
        return getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise PolicySpecError(
            f"policy {spec!r}: cannot import {entry_point!r} ({exc}); valid: "
            f"{', '.join(valid_specs())}"
        ) from exc


def _instantiate(target: Any, kwargs: dict[str, Any], spec: str) -> Policy:
    """``target`` itself if it is a policy object, else ``target(**kwargs)``."""
    is_object = hasattr(target, "predict") and not isinstance(target, type)
    policy = target if is_object or not callable(target) else target(**kwargs)
    if isinstance(policy, type) or not isinstance(policy, Policy):
        raise PolicySpecError(f"policy {spec!r} resolved to {policy!r}, which has no predict()")
    return policy


def _load_sb3(spec: str) -> Policy:
    algo, sep, path = spec.partition(":")
    if not sep:
        algo, path = "", spec
    elif algo.lower() not in SB3_ALGORITHMS:
        raise PolicySpecError(f"unknown SB3 algorithm {algo!r} in {spec!r}; valid: "
                              f"{', '.join(SB3_ALGORITHMS)}")  # fmt: skip
    if not Path(path).is_file():
        raise PolicySpecError(f"policy {spec!r}: no such file {path!r}")
    if Path(path).with_suffix(".json").is_file():
        return importlib.import_module("policies.learned").load_file(path)
    try:
        sb3 = importlib.import_module("stable_baselines3")
    except ImportError as exc:
        raise PolicySpecError(f"{spec!r} needs stable-baselines3 (pip install '.[rl]')") from exc
    errors = []
    for name in (algo.lower(),) if algo else SB3_ALGORITHMS:
        try:
            return getattr(sb3, name.upper()).load(path, device="cpu")
        except Exception as exc:  # each algorithm rejects the others' files in its own way
            errors.append(f"{name}: {type(exc).__name__}: {exc}")
    raise PolicySpecError(f"policy {spec!r}: no SB3 algorithm loads it ({'; '.join(errors)})")


def _learned_names() -> list[str]:
    """Model names ``policies.learned`` ships, or none while that module does not exist."""
    try:
        learned = importlib.import_module("policies.learned")
    except ImportError:
        return []
    available: Callable[[], list[str]] = learned.available
    return list(available())
