"""Hyperparameters of a behaviour-cloning fit (no torch: the command line reads its defaults)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class BCConfig:
    """Hyperparameters of one fit."""

    net_arch: tuple[int, ...] = (256, 256)
    epochs: int = 30
    batch_size: int = 512
    learning_rate: float = 1e-3
    lift_weight: float = 20.0
    """Loss weight of the lift entry on steps whose expert action requests the lift."""
    validation_fraction: float = 0.1
    """Share of the steps held out to report the validation loss (0: none), drawn step by step
    across all episodes: a fit check, not a held-out-episode measure of generalisation."""
    seed: int = 0
