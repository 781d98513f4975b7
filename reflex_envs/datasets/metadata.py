"""What a recorded dataset says about itself: package versions, the recording, each episode.

Dataset metadata (Minari's ``metadata.json``) gets a ``recording`` entry (:func:`recording_info`)
and pip-style ``requirements`` pinning the versions that recorded it; each episode's metadata
(HDF5 attributes, :func:`episode_metadata`) holds its seed, policy, regime and the benchmark
record of its outcome (the metrics of the final ``info``; no privileged state per step).
"""

from __future__ import annotations

import json
from importlib.metadata import PackageNotFoundError, version
from typing import Any

from reflex_envs.benchmarking.episodes import plain_kwargs
from reflex_envs.datasets.recording import RecordedEpisode

VERSIONED_PACKAGES = ("reflex-envs", "mujoco", "gymnasium", "minari", "numpy")
"""The packages whose versions a dataset records."""


def package_versions() -> dict[str, str]:
    """Installed version of each of :data:`VERSIONED_PACKAGES` (reflex-envs: this checkout's)."""
    import reflex_envs

    out = {}
    for name in VERSIONED_PACKAGES:
        if name == "reflex-envs":
            out[name] = reflex_envs.__version__
            continue
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def requirements(versions: dict[str, str]) -> list[str]:
    """``versions`` as pip requirements (``mujoco==4.0.1``), as Minari keeps them."""
    return [f"{name}=={v}" for name, v in versions.items() if v != "not installed"]


def recording_info(
    policy: str, env_id: str, env_kwargs: dict[str, Any], first_seed: int, episodes: int,
    command: str | None = None,
) -> dict[str, Any]:  # fmt: skip
    """The dataset's ``recording`` metadata: what was recorded and with which versions."""
    return {
        "policy": policy,
        "env_id": env_id,
        "env_kwargs": plain_kwargs(env_kwargs),
        "first_seed": first_seed,
        "episodes": episodes,
        "seeds": f"{first_seed}-{first_seed + episodes - 1}",
        "versions": package_versions(),
        "command": command,
    }


def episode_metadata(episode: RecordedEpisode) -> dict[str, Any]:
    """An episode's HDF5 attributes: scalars for filtering, the full record and regime as JSON.

    Keys: ``policy``, ``env_id``, ``is_success``, ``outcome``, ``object_family``,
    ``object_size``, ``angle_at_lift_deg`` (NaN without a lift), ``record`` (JSON of the
    benchmark record), ``regime`` (JSON of the env kwargs). The seed is Minari's own ``seed``.
    """
    record = episode.record.metrics()
    return {
        "policy": episode.record.policy,
        "env_id": episode.record.env,
        "is_success": bool(episode.record.is_success),
        "outcome": episode.record.outcome,
        "object_family": episode.record.object_family,
        "object_size": int(episode.record.object_size),
        "angle_at_lift_deg": float(episode.record.angle_at_lift_deg),
        "record": json.dumps(record, allow_nan=False),
        "regime": json.dumps(record["env_kwargs"], allow_nan=False),
    }


def episode_record(metadata: dict[str, Any]) -> dict[str, Any]:
    """The benchmark record (JSON form, None for undefined) from an episode's metadata."""
    if "record" not in metadata:
        raise KeyError("episode metadata without a 'record': not recorded by reflex-envs")
    return json.loads(str(metadata["record"]))

