"""Timing helpers of ``scripts/bench_speed.py``: figures with denominators, physics floors.

Every timed figure names the figure it is compared with (its denominator) and carries the ratio
value / denominator, so that a run reads as ratios measured side by side. Physics floors are
timed on a copy of the env's own state just before each step (the same scene, contacts and
command), interleaved with the steps they are the floor of.
"""

from __future__ import annotations

import math
import multiprocessing
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from multiprocessing.connection import Connection
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

CLOCK = time.perf_counter_ns


@dataclass(frozen=True)
class Figure:
    """One measured number, and the figure of the same run it is read against."""

    label: str
    value: float
    unit: str
    denominator: str | None = None
    """Key of the figure this one is divided by; None for an anchor."""
    ratio: float | None = None
    """value / the denominator's value (set by :meth:`Figures.add`)."""


class Figures:
    """Figures of one run, in the order they were added; ratios computed on insertion."""

    def __init__(self) -> None:
        self.items: dict[str, Figure] = {}

    def add(
        self, key: str, label: str, value: float, unit: str, denominator: str | None = None
    ) -> None:
        """Record a figure: finite and > 0; ``denominator`` must be a key added before."""
        value = float(value)
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"figure {key!r} must be finite and > 0, got {value}")
        ratio = None
        if denominator is not None:
            if denominator not in self.items:
                raise ValueError(f"figure {key!r}: no figure {denominator!r} to divide by")
            ratio = value / self.items[denominator].value
        self.items[key] = Figure(label, value, unit, denominator, ratio)

    def as_json(self) -> dict[str, dict[str, object]]:
        return {key: asdict(figure) for key, figure in self.items.items()}

    def table(self) -> list[str]:
        """Rows: label, value and unit, the denominator's label and value, the ratio."""
        rows = [("figure", "value", "denominator", "ratio")]
        for figure in self.items.values():
            den = ""
            ratio = ""
            if figure.denominator is not None:
                d = self.items[figure.denominator]
                den = f"{d.label} ({format_value(d.value, d.unit)})"
                ratio = f"{figure.ratio:.2f}x"
            rows.append((figure.label, format_value(figure.value, figure.unit), den, ratio))
        widths = [max(len(row[i]) for row in rows) for i in range(3)]
        return [
            "  ".join((*(cell.ljust(w) for cell, w in zip(row[:3], widths, strict=True)), row[3]))
            for row in rows
        ]


def format_value(value: float, unit: str) -> str:
    digits = 0 if abs(value) >= 100 else (1 if abs(value) >= 10 else 2)
    return f"{value:,.{digits}f} {unit}"


def median_us(times_ns: Iterable[float]) -> float:
    return float(np.median(np.asarray(list(times_ns), dtype=float)) / 1e3)


def p99_us(times_ns: Iterable[float]) -> float:
    return float(np.percentile(np.asarray(list(times_ns), dtype=float), 99) / 1e3)


def call_times_ns(fn: Callable[[], object], calls: int, warmup: int = 200) -> np.ndarray:
    """Each of ``calls`` calls of ``fn`` timed on its own [ns] (after ``warmup`` untimed)."""
    for _ in range(warmup):
        fn()
    times = np.empty(calls)
    for i in range(calls):
        t0 = CLOCK()
        fn()
        times[i] = CLOCK() - t0
    return times


def env_step_us(env: gym.Env, steps: int, seed: int) -> float:
    """Mean wall time per random-action step [us], resets included when an episode ends."""
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(min(steps, 5000))]
    env.reset(seed=seed)
    start = CLOCK()
    for i in range(steps):
        *_, terminated, truncated, _ = env.step(actions[i % len(actions)])
        if terminated or truncated:
            env.reset()
    return (CLOCK() - start) / steps / 1e3


@dataclass
class FloorTimer:
    """The physics floor of a control step, timed on a copy of the env's current state.

    What it times: ``substeps`` full ``mj_step`` calls and one ``mj_forward``, every substep
    from its position stage on. The env's own step computes slightly less: its state was left
    forwarded by its previous step, so its first substep starts at ``mj_step2``, skipping the
    position and velocity stages (and ``mj_checkPos``, ``mj_checkVel``) that the first
    ``mj_step`` here recomputes from the same state (``forwarded`` of
    :func:`reflex_envs.sim.physics.step_joint_velocity`). The floor stays this fixed
    denominator of the speed figures. Each ``mj_step`` is also kept on its own.
    """

    substeps: int
    floor_ns: list[float]
    mj_step_ns: list[float]
    _model: mujoco.MjModel | None = None
    _scratch: mujoco.MjData | None = None

    @classmethod
    def new(cls, substeps: int) -> FloorTimer:
        return cls(substeps, [], [])

    def time(self, model: mujoco.MjModel, data: mujoco.MjData, ctrl: np.ndarray | None) -> None:
        """Time the floor from ``data``'s state (``ctrl``: the command to apply, or None)."""
        if self._model is not model:
            self._model, self._scratch = model, mujoco.MjData(model)
        scratch = self._scratch
        mujoco.mj_copyData(scratch, model, data)
        if ctrl is not None:
            scratch.ctrl[:] = ctrl
        step, forward = mujoco.mj_step, mujoco.mj_forward
        start = CLOCK()
        for _ in range(self.substeps):
            t0 = CLOCK()
            step(model, scratch)
            self.mj_step_ns.append(CLOCK() - t0)
        forward(model, scratch)
        self.floor_ns.append(CLOCK() - start)


def integration_state(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Everything ``mj_step`` reads of ``data`` (``mjSTATE_INTEGRATION``: state, controls,
    applied forces, warm start)."""
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    return state


class StepTimer(gym.Wrapper):
    """Keeps the wall time [ns] of every ``step`` of the env it wraps (``step_ns``) and of every
    ``step`` or ``reset`` in call order (``call_ns``: one entry per call of a vector env that
    autoresets), also inside a vector env's worker (read them with ``get_attr``)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.step_ns: list[int] = []
        self.call_ns: list[int] = []

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        t0 = CLOCK()
        result = self.env.step(action)
        self.step_ns.append(CLOCK() - t0)
        self.call_ns.append(self.step_ns[-1])
        return result

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        t0 = CLOCK()
        result = self.env.reset(**kwargs)
        self.call_ns.append(CLOCK() - t0)
        return result


def _echo(conn: Connection) -> None:
    while (message := conn.recv()) is not None:
        conn.send(message)


def pipe_round_trip_ns(calls: int, warmup: int = 200) -> np.ndarray:
    """Round trips [ns] of a one-byte message to a child process and back over a
    ``multiprocessing`` Pipe (the default start method, as ``AsyncVectorEnv`` uses): the wake-up
    latency every vector-env step pays twice (the command out, the result back)."""
    context = multiprocessing.get_context()
    here, there = context.Pipe()
    child = context.Process(target=_echo, args=(there,), daemon=True)
    child.start()
    try:
        for _ in range(warmup):
            here.send(b"x")
            here.recv()
        times = np.empty(calls)
        for i in range(calls):
            t0 = CLOCK()
            here.send(b"x")
            here.recv()
            times[i] = CLOCK() - t0
    finally:
        here.send(None)
        child.join()
    return times
