"""Recorded episodes into a local Minari dataset, in episode order, as they arrive.

Minari is imported only here (the ``datasets`` extra). Datasets live under Minari's local root:
``MINARI_DATASETS_PATH`` if set, else ``~/.minari/datasets``; nothing is uploaded. Observations
are the raw env's ``Dict`` (float32 per key), actions its ``Box(16,)``, stored losslessly
(HDF5, no image encoding); ``infos`` are not stored (privileged state stays out of the data).
"""

from __future__ import annotations

import shutil
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import gymnasium as gym

from reflex_envs.datasets.metadata import episode_metadata, recording_info, requirements
from reflex_envs.datasets.recording import RecordedEpisode
from reflex_envs.extras import require_extra

DATA_FORMAT = "hdf5"
"""Minari's storage format of the datasets written here."""


def import_minari() -> Any:
    """The ``minari`` module; MissingExtraError naming the ``datasets`` extra when absent."""
    require_extra("datasets", "minari", "h5py", purpose="Minari datasets")
    import minari

    return minari


def dataset_path(dataset_id: str) -> Path:
    """Where the local dataset ``dataset_id`` lives (it may not exist yet); ValueError for an
    id Minari does not accept (``(namespace/)name-vN``)."""
    import_minari()
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage import get_dataset_path

    parse_dataset_id(dataset_id)  # ValueError naming the expected form
    return Path(get_dataset_path(dataset_id))


def check_new_dataset(dataset_id: str) -> Path:
    """:func:`dataset_path` of ``dataset_id``; ValueError if a dataset is already there."""
    path = dataset_path(dataset_id)
    if path.exists():
        raise ValueError(f"a dataset {dataset_id!r} exists already at {path}; "
                         "choose another id or delete it")  # fmt: skip
    return path


class DatasetWriter:
    """Writes episodes 0, 1, 2, ... of a recording into a new Minari dataset.

    ``add(index, episode)`` takes episodes in any order and writes each as soon as every one
    before it has been written, so the dataset is the same whatever order workers finish in.
    ``close()`` checks every episode arrived; ``discard()`` removes a partial dataset.

    Args:
        dataset_id: Minari id, ``(namespace/)name-vN``; must not exist yet.
        env: An env of the recorded id and kwargs (its spec and spaces go in the metadata).
        policy: The recorded policy's spec.
        first_seed: Seed of episode 0 (episode k has seed ``first_seed + k``).
        episodes: How many episodes the recording has.
        command: The command line that recorded it, for the metadata.
    """

    def __init__(
        self, dataset_id: str, env: gym.Env, policy: str, first_seed: int, episodes: int,
        command: str | None = None,
    ) -> None:  # fmt: skip
        minari = import_minari()
        self.path = check_new_dataset(dataset_id)
        self.dataset_id, self.episodes = dataset_id, episodes
        self.info = recording_info(policy, env.spec.id, dict(env.spec.kwargs), first_seed,
                                   episodes, command)  # fmt: skip
        with warnings.catch_warnings():  # Minari asks for an author email and a code link
            warnings.filterwarnings("ignore", "`(author_email|code_permalink)` is set to None",
                                    UserWarning)  # fmt: skip
            self.dataset = minari.create_dataset_from_buffers(
                dataset_id, [], env=env, eval_env=env, algorithm_name=policy,
                author="reflex-envs",
                description=f"{policy} on {env.spec.id}, seeds {self.info['seeds']}, recorded "
                            "by reflex-envs (observations and actions of the raw env)",
                data_format=DATA_FORMAT, requirements=requirements(self.info["versions"]),
                jpeg_encoding=False,
            )  # fmt: skip
        self.dataset.storage.update_metadata({"recording": self.info})
        self._pending: dict[int, RecordedEpisode] = {}
        self.written = 0

    def add(self, index: int, episode: RecordedEpisode) -> None:
        """Queue episode ``index``; write it and any queued successors once it is next."""
        if not 0 <= index < self.episodes or index < self.written or index in self._pending:
            raise ValueError(f"episode {index} out of range or given twice")
        self._pending[index] = episode
        ready = []
        while self.written + len(ready) in self._pending:
            ready.append(self._pending.pop(self.written + len(ready)))
        if ready:
            self._write(ready)

    def _write(self, episodes: list[RecordedEpisode]) -> None:
        from minari.data_collector import EpisodeBuffer

        first = self.written
        buffers = [
            EpisodeBuffer(
                id=first + i, seed=ep.job.seed, observations=ep.steps.observations,
                actions=ep.steps.actions, rewards=ep.steps.rewards,
                terminations=ep.steps.terminations, truncations=ep.steps.truncations,
            )  # fmt: skip
            for i, ep in enumerate(episodes)
        ]
        storage = self.dataset.storage
        storage.update_episodes(buffers)
        storage.update_episode_metadata(
            [episode_metadata(ep) for ep in episodes], range(first, first + len(episodes))
        )
        self.written += len(episodes)

    def close(self) -> Any:
        """The finished dataset, read back by ``minari.load_dataset``."""
        if self.written != self.episodes:
            raise RuntimeError(f"{self.written} of {self.episodes} episodes written")
        return import_minari().load_dataset(self.dataset_id)

    def discard(self) -> None:
        """Remove the dataset written so far (an interrupted or failed recording)."""
        shutil.rmtree(self.path, ignore_errors=True)


def write_episodes(writer: DatasetWriter, finished: Iterable[tuple[int, list[RecordedEpisode]]],
                   cells: list[list[int]]) -> None:  # fmt: skip
    """Feed ``writer`` each finished cell (index into ``cells``, its episodes in order)."""
    for cell, episodes in finished:
        for index, episode in zip(cells[cell], episodes, strict=True):
            writer.add(index, episode)
