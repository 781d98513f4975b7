"""The optional extras of reflex-envs (``[project.optional-dependencies]`` in pyproject.toml),
checked before a job needs them, with the command that installs them."""

from __future__ import annotations

import importlib.util


class MissingExtraError(ImportError):
    """A module of an optional extra is not installed; the message says what to install."""


def install_hint(extra: str) -> str:
    """How to install ``extra``: from the package index, and in a checkout of the repository."""
    return f'pip install "reflex-envs[{extra}]" (in a checkout: pip install -e ".[{extra}]")'


def missing_modules(*modules: str) -> list[str]:
    """The top-level ``modules`` (import names) that are not installed."""
    return [m for m in modules if importlib.util.find_spec(m) is None]


def require_extra(extra: str, *modules: str, purpose: str) -> None:
    """Raise :class:`MissingExtraError` if one of ``modules`` (import names, from the ``extra``
    extra) is not installed; ``purpose`` names what needs them ("--plots", "reflex-deploy")."""
    missing = missing_modules(*modules)
    if missing:
        raise MissingExtraError(
            f"{purpose} needs the '{extra}' extra ({', '.join(missing)} not installed): "
            f"{install_hint(extra)}"
        )
