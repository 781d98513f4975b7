"""The trained Stable-Baselines3 baselines shipped in ``policies/models/``: list and load them.

Each model is ``NAME.zip`` with its training run ``NAME.json`` (the file pair of
:mod:`reflex_envs.learned`, re-exported here); :func:`load` returns it as a raw-env
:class:`LearnedPolicy`. Stable-Baselines3 is imported only when a model is loaded.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from reflex_envs.learned import LearnedPolicy, ObservationNormalizer, load_file, save

__all__ = [
    "MODELS_DIR",
    "LearnedPolicy",
    "ObservationNormalizer",
    "available",
    "load",
    "load_file",
    "model_info",
    "save",
]

MODELS_DIR = Path(__file__).resolve().parent / "models"
"""Where the shipped models live (``NAME.zip`` + ``NAME.json``)."""


def available() -> list[str]:
    """Names of the shipped models (``policies/models/NAME.zip`` with its ``NAME.json``)."""
    return sorted(p.stem for p in MODELS_DIR.glob("*.zip") if p.with_suffix(".json").is_file())


def load(name: str) -> LearnedPolicy:
    """The shipped model ``name`` (see :func:`available`) as a raw-env policy."""
    return load_file(_model_path(name))


def model_info(name: str) -> dict[str, Any]:
    """The training-run JSON of the shipped model ``name`` (command, budget, results)."""
    return json.loads(_model_path(name).with_suffix(".json").read_text())


def _model_path(name: str) -> Path:
    if name not in available():
        raise ValueError(f"unknown learned policy {name!r}; available: {', '.join(available())}")
    return MODELS_DIR / f"{name}.zip"
