"""Benchmark episodes: policies x env ids x seeds, each episode reduced to its metrics.

Every episode gets a fresh env and a fresh policy (resolved from its spec, or a deep copy of the
object given), so a record depends only on (policy, env id, env kwargs, seed): the same in any
order, in any process and on any machine. :mod:`~reflex_envs.benchmarking.runner` runs them.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from reflex_envs.benchmarking.policy_specs import resolve_policy
from reflex_envs.envs.grasp_interface import measured_mean_angle
from reflex_envs.evaluation import Policy, run_episode
from reflex_envs.registration import grasp_env_ids

N_PAPER_SIZES = 5
"""Sizes per paper family (box, cylinder, ellipsoid)."""

OUTCOMES = ("lift test", "time limit", "knocked away", "physics diverged")
"""How an episode ends: the lift test ran (success or drop), the time ran out without a lift
request, the object left the workspace, or the simulation diverged."""

PolicySource = str | Policy
"""A policy spec (:func:`resolve_policy`) or a policy object (deep-copied for each episode)."""


@dataclass(frozen=True)
class AngleTrace:
    """The grasp angle over one episode, one entry per observation (reset first), for Fig. 12."""

    t_s: np.ndarray
    """Simulated time of each observation [s]."""
    true_angle_deg: np.ndarray
    """True mean angle 0.5(phi_1 + phi_2) [deg]; NaN unless both fingertips truly touch."""
    measured_angle_deg: np.ndarray
    """The same from the observed contacts [deg]; NaN unless both fingertips sense contact."""
    both_contact: np.ndarray
    """Both fingertips truly touching the object (bool)."""


@dataclass(frozen=True)
class EpisodeRecord:
    """The metrics of one benchmark episode (NaN where undefined)."""

    policy: str
    env: str
    seed: int
    object_family: str
    object_size: int
    is_success: bool
    lifted: bool
    """The policy asked for the lift test."""
    angle_at_lift_deg: float
    """True mean angle at the lift request [deg]; NaN without a lift or without both contacts."""
    measured_angle_at_lift_deg: float
    time_to_lift_s: float
    """Simulated time of the lift request [s]; NaN without a lift."""
    displacement_m: float
    """Object displacement before the lift [m]: at the request, or at the end without one."""
    steps: int
    outcome: str
    """One of :data:`OUTCOMES`."""
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    """The regime the episode ran in: the benchmark's env kwargs (without size balancing)."""
    friction: float = math.nan
    """The episode's fingertip-object sliding friction (drawn when a range was given)."""
    mass_scale: float = math.nan
    """The episode's object mass factor (drawn when a range was given)."""
    hold_slip_mm: float = math.nan
    """Object motion relative to the fingertip midpoint over the lift test's hold [mm]."""
    disturbance_survived: bool | None = None
    """Still held after the disturbance; None without one."""
    resisted_force_n: float = math.nan
    """With "wrench": the downward force withstood [N] (0 if the lift failed)."""
    resisted_torque_nm: float = math.nan
    """With "wrench": the torque about the pinch axis withstood [N m]."""
    trace: AngleTrace | None = field(default=None, compare=False)

    def metrics(self) -> dict[str, Any]:
        """The record without its trace, JSON-ready (NaN as None)."""
        out = asdict(self)
        del out["trace"]
        return {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in out.items()}


@dataclass(frozen=True)
class EpisodeJob:
    """Everything one episode needs; picklable for worker processes."""

    policy: str
    source: PolicySource
    env: str
    env_kwargs: dict[str, Any]
    seed: int
    trace: bool = False
    regime: dict[str, Any] | None = None
    """The env kwargs the record reports and is grouped by: the id's registered kwargs updated
    by ``env_kwargs`` without the per-episode size balancing; None for ``env_kwargs`` itself."""


class _Collector:
    """``on_step`` callback gathering the privileged signals the final info does not hold."""

    def __init__(self, trace: bool) -> None:
        self.trace = trace
        self.first_pos: np.ndarray | None = None
        self.last_pos: np.ndarray | None = None
        self.true: list[float] = []
        self.measured: list[float] = []
        self.both: list[bool] = []

    def __call__(self, obs: dict[str, np.ndarray], info: dict[str, Any]) -> None:
        if "object_pos" in info:
            self.last_pos = np.array(info["object_pos"], dtype=float)
            if self.first_pos is None:
                self.first_pos = self.last_pos
        if not self.trace or "true_contact" not in info:
            return
        angle = info["true_grasp_angle_deg"]
        self.true.append(math.nan if angle is None else float(angle))
        self.both.append(bool(np.all(info["true_contact"])))
        self.measured.append(float(np.rad2deg(measured_mean_angle(obs))))

    def displacement(self) -> float:
        if self.first_pos is None or self.last_pos is None:
            return math.nan
        return float(np.linalg.norm(self.last_pos - self.first_pos))

    def angle_trace(self, dt: float) -> AngleTrace:
        return AngleTrace(
            t_s=dt * np.arange(len(self.true)),
            true_angle_deg=np.array(self.true),
            measured_angle_deg=np.array(self.measured),
            both_contact=np.array(self.both, dtype=bool),
        )


def make_policy(source: PolicySource) -> Policy:
    """A fresh policy: ``source`` resolved if it is a spec, else a deep copy of it."""
    return resolve_policy(source) if isinstance(source, str) else copy.deepcopy(source)


def run_job(
    job: EpisodeJob, wrap_env: Callable[[gym.Env], gym.Env] | None = None
) -> EpisodeRecord:
    """Run one benchmark episode in a fresh env with a fresh policy.

    ``wrap_env``, if given, wraps the fresh env before the episode (a recorder of its steps,
    say); it must leave observations, actions and rewards as they are.
    """
    env = gym.make(job.env, **job.env_kwargs)
    if wrap_env is not None:
        env = wrap_env(env)
    collector = _Collector(job.trace)
    try:
        result = run_episode(env, make_policy(job.source), seed=job.seed, on_step=collector)
        dt = float(getattr(env.unwrapped, "dt", math.nan))
    finally:
        env.close()
    info = result.final_info
    nan = math.nan
    lift_time = float(info.get("time_to_lift_s", nan))
    lifted = math.isfinite(lift_time)
    if result.terminated:
        outcome = OUTCOMES[0]
    elif info.get("physics_diverged"):
        outcome = OUTCOMES[3]
    elif info.get("knocked_away"):
        outcome = OUTCOMES[2]
    else:
        outcome = OUTCOMES[1]
    return EpisodeRecord(
        policy=job.policy,
        env=job.env,
        seed=job.seed,
        object_family=str(info.get("object_family", "unknown")),
        object_size=int(info.get("object_size", -1)),
        is_success=bool(info.get("is_success", False)),
        lifted=lifted,
        angle_at_lift_deg=float(info.get("grasp_angle_at_lift_deg", nan)),
        measured_angle_at_lift_deg=float(info.get("measured_grasp_angle_at_lift_deg", nan)),
        time_to_lift_s=lift_time,
        displacement_m=(
            float(info["object_displacement_m"]) if lifted else collector.displacement()
        ),
        steps=result.steps,
        outcome=outcome,
        env_kwargs=plain_kwargs(job.env_kwargs if job.regime is None else job.regime),
        friction=_number(info.get("friction")),
        mass_scale=_number(info.get("mass_scale")),
        hold_slip_mm=_number(info.get("hold_slip_mm")),
        disturbance_survived=(
            None if info.get("disturbance_survived") is None else bool(info["disturbance_survived"])
        ),
        resisted_force_n=_number(info.get("resisted_force_n")),
        resisted_torque_nm=_number(info.get("resisted_torque_nm")),
        trace=collector.angle_trace(dt) if job.trace else None,
    )


def plain_kwargs(kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """``kwargs`` in JSON form, as a record keeps them: sequences as lists, objects other than
    str, bool, int, float and None as their repr (so a record read back from JSON is equal)."""

    def plain(value: Any) -> Any:
        if isinstance(value, Mapping):
            return {str(k): plain(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [plain(v) for v in value]
        if value is None or isinstance(value, str | bool | int | float):
            return value
        return repr(value)

    return plain(dict(kwargs))


def _number(value: Any) -> float:
    """``value`` as a float; NaN for None."""
    return math.nan if value is None else float(value)


def episode_env_kwargs(
    env_kwargs: Mapping[str, Any], k: int, balance_sizes: bool
) -> dict[str, Any]:
    """The ``gym.make`` kwargs of a benchmark's episode k (``sizes=(k % 5,)`` when balanced)."""
    return {**env_kwargs, "sizes": (k % N_PAPER_SIZES,)} if balance_sizes else dict(env_kwargs)


def benchmark_jobs(
    policies: Sequence[str] | Mapping[str, PolicySource],
    envs: Sequence[str],
    episodes: int,
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    trace_episodes: int = 0,
    balance_sizes: bool = False,
) -> list[EpisodeJob]:
    """The episodes of a benchmark, policy-major: episode k of every env uses seed ``seed + k``.

    With ``balance_sizes``, episode k draws its paper object from size ``k % 5`` only
    (``sizes=(k % 5,)``), so every size gets the same number of episodes.

    Raises ValueError for an env id that is not a simulated Grasp id or ``episodes < 1``, and
    :class:`~reflex_envs.benchmarking.PolicySpecError` for a spec that does not resolve.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    grasp = grasp_env_ids()
    unknown = [e for e in envs if e not in grasp]
    if not envs or unknown:
        raise ValueError(f"unsupported env ids {unknown}; valid: {', '.join(grasp)}")
    sources = dict(policies) if isinstance(policies, Mapping) else {p: p for p in policies}
    if not sources:
        raise ValueError("no policies given")
    for source in sources.values():
        if isinstance(source, str):
            resolve_policy(source)  # fail before any episode runs
    kwargs = dict(env_kwargs or {})
    return [
        EpisodeJob(
            name, source, env_id, episode_env_kwargs(kwargs, k, balance_sizes), seed + k,
            trace=k < trace_episodes, regime={**gym.spec(env_id).kwargs, **kwargs},
        )  # fmt: skip
        for name, source in sources.items()
        for env_id in envs
        for k in range(episodes)
    ]


def sweep_jobs(
    policies: Sequence[str] | Mapping[str, PolicySource],
    envs: Sequence[str],
    episodes: int,
    axis: str,
    values: Sequence[Any],
    seed: int = 0,
    env_kwargs: Mapping[str, Any] | None = None,
    trace_episodes: int = 0,
    balance_sizes: bool = False,
) -> list[EpisodeJob]:
    """:func:`benchmark_jobs` for each value of the env kwarg ``axis``: every policy x env x
    value x seed, value-major; each job carries its regime, so any backend runs it unchanged."""
    if not values:
        raise ValueError(f"the sweep over {axis} has no values")
    base = dict(env_kwargs or {})
    return [
        job
        for value in values
        for job in benchmark_jobs(policies, envs, episodes, seed, {**base, axis: value},
                                  trace_episodes, balance_sizes)  # fmt: skip
    ]
