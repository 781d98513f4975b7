"""Grasp demonstrations as local Minari datasets: record any benchmark policy, replay, read.

* :mod:`~reflex_envs.datasets.recording`: benchmark episodes with every step kept.
* :mod:`~reflex_envs.datasets.collect`: :func:`record_dataset`, the recording on any backend.
* :mod:`~reflex_envs.datasets.writer`: episodes into a Minari dataset, in episode order.
* :mod:`~reflex_envs.datasets.metadata`: versions and per-episode outcome metadata.
* :mod:`~reflex_envs.datasets.replay`: a recorded episode replayed from its seed, compared.

Minari (the ``datasets`` extra) is imported only when a dataset is written or read.
"""

from reflex_envs.datasets.collect import record_dataset
from reflex_envs.datasets.metadata import episode_record, package_versions
from reflex_envs.datasets.recording import EpisodeSteps, RecordedEpisode, StepRecorder, record_job
from reflex_envs.datasets.replay import ReplayCheck, replay_episode, replay_steps

__all__ = [
    "EpisodeSteps",
    "RecordedEpisode",
    "ReplayCheck",
    "StepRecorder",
    "episode_record",
    "package_versions",
    "record_dataset",
    "record_job",
    "replay_episode",
    "replay_steps",
]
