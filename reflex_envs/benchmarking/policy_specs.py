"""Policy specs: the strings scripts take for a policy, resolved lazily into policy objects.

A spec is one of

* a registered name: a factory ``() -> Policy`` that an installed package declares in the
  entry-point group ``reflex_envs.policies`` (``reflex-envs`` declares the paper's methods
  "vanilla", "pgd", "cfgd", the scripted pinch closers "close25", "close10" and its shipped
  learned models), or one added in this process with :func:`register_policy`;
* a Stable-Baselines3 model file, ``PATH.zip``: with its ``PATH.json`` (as
  :mod:`reflex_envs.training` writes them) loaded by :func:`reflex_envs.learned.load_file`, so
  the training wrappers and observation normalisation apply; without it a bare SB3 model on the
  raw env (each SB3 algorithm tried in turn), or ``ALGO:PATH.zip`` (``ppo``, ``sac``, ...);
* ``MODULE:ATTR``: an importable policy object, or a callable returning one (a class, say).

A package registers its own policy in its pyproject.toml::

    [project.entry-points."reflex_envs.policies"]
    my_policy = "my_package.module:make_policy"

Names are found through the installed packages' metadata and imported only when resolved, so
``reflex_envs`` depends on no policy package, and worker processes resolve specs themselves.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from reflex_envs.evaluation import Policy
from reflex_envs.extras import install_hint

ENTRY_POINT_GROUP = "reflex_envs.policies"
"""The entry-point group of named policies (each a factory ``() -> Policy``)."""

SB3_ALGORITHMS = ("ppo", "sac", "td3", "a2c", "ddpg", "dqn")
"""SB3 algorithms tried, in this order, on a bare ``PATH.zip``."""


class PolicySpecError(ValueError):
    """A policy spec that names nothing known; the message lists the valid specs."""


@dataclass(frozen=True)
class PolicyEntry:
    """A named policy: ``entry_point`` ("module:attr") called with ``kwargs``."""

    entry_point: str
    kwargs: dict[str, Any] = field(default_factory=dict)


POLICY_REGISTRY: dict[str, PolicyEntry] = {}
"""Names registered in this process (:func:`register_policy`); they shadow entry points."""


def register_policy(name: str, entry_point: str, **kwargs: Any) -> None:
    """Register ``name`` in this process for the policy ``entry_point(**kwargs)``
    ("module:attr"); installed packages use the entry-point group instead."""
    if ":" not in entry_point:
        raise ValueError(f"entry_point must read 'module:attr', got {entry_point!r}")
    POLICY_REGISTRY[name] = PolicyEntry(entry_point, dict(kwargs))


def named_policies() -> dict[str, PolicyEntry]:
    """Every registered name: the installed packages' entry points by name (the first package
    found wins a name declared twice), then :data:`POLICY_REGISTRY`."""
    named: dict[str, PolicyEntry] = {}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda ep: ep.name):
        named.setdefault(ep.name, PolicyEntry(ep.value))
    return named | POLICY_REGISTRY


def valid_specs() -> list[str]:
    """Every spec form that resolves, for error messages and ``--help``."""
    return [
        *named_policies(),
        "PATH.zip",
        f"{{{','.join(SB3_ALGORITHMS)}}}:PATH.zip",
        "MODULE:ATTR",
    ]


def resolve_policy(spec: str) -> Policy:
    """The policy object ``spec`` names (see the module docstring); PolicySpecError if none."""
    named = named_policies()
    if spec in named:
        entry = named[spec]
        return _instantiate(_import(entry.entry_point, spec), entry.kwargs, spec)
    if spec.endswith(".zip"):
        return _load_sb3(spec)
    if ":" in spec:
        return _instantiate(_import(spec, spec), {}, spec)
    message = f"unknown policy {spec!r}; valid: {', '.join(valid_specs())}"
    if not named:
        message += (
            f" (no installed package declares the entry-point group {ENTRY_POINT_GROUP!r}: "
            "install reflex-envs, e.g. pip install -e ., for its named policies)"
        )
    raise PolicySpecError(message)


def _import(entry_point: str, spec: str) -> Any:
    module_name, _, attr = entry_point.partition(":")
    try:
        target: Any = importlib.import_module(module_name.strip())
        for part in attr.strip().split("."):
            target = getattr(target, part)
    except (ImportError, AttributeError) as exc:
        raise PolicySpecError(
            f"policy {spec!r}: cannot import {entry_point!r} ({exc}); valid: "
            f"{', '.join(valid_specs())}"
        ) from exc
    return target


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
        from reflex_envs.learned import load_file  # the training wrappers: the controller's QP

        return load_file(path)
    try:
        sb3 = importlib.import_module("stable_baselines3")
    except ImportError as exc:
        raise PolicySpecError(
            f"{spec!r} needs stable-baselines3, of the 'rl' extra: {install_hint('rl')}"
        ) from exc
    errors = []
    for name in (algo.lower(),) if algo else SB3_ALGORITHMS:
        try:
            return getattr(sb3, name.upper()).load(path, device="cpu")
        except Exception as exc:  # each algorithm rejects the others' files in its own way
            errors.append(f"{name}: {type(exc).__name__}: {exc}")
    raise PolicySpecError(f"policy {spec!r}: no SB3 algorithm loads it ({'; '.join(errors)})")
