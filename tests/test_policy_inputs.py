"""Every policy checks its observation up front (shapes, batches, numbers, finiteness) with a
clear error naming the entry, and can be deep-copied and pickled at any time."""

from __future__ import annotations

import copy
import pickle
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from policies import AntipodalPolicy, PinchClosePolicy, ReflexPolicy, learned

GRASP, ANTIPODAL = "ReflexEnvs/Grasp-v0", "ReflexEnvs/Antipodal-v0"


def _episode_start(env_id: str, steps: int, seed: int = 0) -> list[dict[str, np.ndarray]]:
    """Observations of ``steps`` steps of a closing hand (Grasp) or of zero motion."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=seed)
    policy = ReflexPolicy("cfgd") if env_id == GRASP else AntipodalPolicy()
    history = [obs]
    for _ in range(steps):
        obs, *_ = env.step(policy.predict(obs)[0])
        history.append(obs)
    env.close()
    return history


@pytest.fixture(scope="module")
def grasp_history() -> list[dict[str, np.ndarray]]:
    return _episode_start(GRASP, 80)


@pytest.fixture(scope="module")
def antipodal_obs() -> dict[str, np.ndarray]:
    return _episode_start(ANTIPODAL, 0)[0]


@pytest.fixture(scope="module")
def learned_antipodal() -> learned.LearnedPolicy:
    return learned.load("ppo_antipodal")


def _with(obs: dict[str, np.ndarray], key: str, value: Any) -> dict[str, Any]:
    return {**obs, key: value}


def _inf_at(value: np.ndarray, index: tuple[int, ...]) -> np.ndarray:
    value = np.array(value, dtype=np.float32)
    value[index] = np.inf
    return value


GRASP_CASES: list[tuple[str, Callable[[dict], Any], type[Exception], str]] = [
    (
        "tactile_prob (1,)",
        lambda o: _with(o, "tactile_prob", np.ones(1)),
        ValueError,
        r"observation\['tactile_prob'\] must have shape \(2,\) or \(n, 2\)",
    ),
    (
        "quaternion (2, 3)",
        lambda o: _with(o, "fingertip_quat", np.zeros((2, 3))),
        ValueError,
        r"fingertip_quat'\] must have shape \(2, 4\)",
    ),
    (
        "batch of 0",
        lambda o: {k: np.zeros((0, *np.shape(v))) for k, v in o.items()},
        ValueError,
        "batch of 0",
    ),
    (
        "inf fingertip_pos while closing",
        lambda o: _with(o, "fingertip_pos", _inf_at(o["fingertip_pos"], (1, 2))),
        ValueError,
        r"fingertip_pos'\] is not finite at index \(1, 2\)",
    ),
    (
        "NaN tactile_force",
        lambda o: _with(o, "tactile_force", np.full((2, 3), np.nan)),
        ValueError,
        "tactile_force'] is not finite",
    ),
    (
        "string qpos",
        lambda o: _with(o, "qpos", np.full(15, "0.1")),
        TypeError,
        r"qpos'\] must be a real numeric array",
    ),
    (
        "mixed batch",
        lambda o: _with(o, "tactile_prob", np.stack([o["tactile_prob"]] * 2)),
        ValueError,
        "is for a batch of 2 but observation\\['qpos'\\] for one observation",
    ),
    ("missing entry", lambda o: {k: v for k, v in o.items() if k != "qpos"}, ValueError, "lacks"),
    ("not a dict", lambda o: list(o.values()), TypeError, "dict observation"),
]

GRASP_POLICIES: dict[str, Callable[[], Any]] = {
    "reflex_cfgd": lambda: ReflexPolicy("cfgd"),
    "reflex_vanilla": lambda: ReflexPolicy("vanilla"),
    "pinch_close": PinchClosePolicy,
}
UNREAD = {"pinch_close": ("quaternion (2, 3)", "NaN tactile_force")}
"""Cases about entries a policy does not read (and so does not check)."""


@pytest.mark.parametrize(
    "name, make_obs, error, fragment",
    [
        pytest.param(name, *case[1:], id=f"{name}-{case[0]}")
        for name in GRASP_POLICIES
        for case in GRASP_CASES
        if case[0] not in UNREAD.get(name, ())
    ],
)
def test_grasp_policies_reject_bad_observations_and_keep_their_state(
    name: str, make_obs: Callable, error: type[Exception], fragment: str, grasp_history: list
) -> None:
    policy, twin = GRASP_POLICIES[name](), GRASP_POLICIES[name]()
    obs = grasp_history[0]
    policy.predict(obs), twin.predict(obs)
    with pytest.raises(error, match=fragment):
        policy.predict(make_obs(obs))
    for later in grasp_history[1:4]:  # the rejected call changed nothing
        np.testing.assert_array_equal(policy.predict(later)[0], twin.predict(later)[0])


def test_reflex_policy_checks_episode_start_against_the_batch(grasp_history: list) -> None:
    policy = ReflexPolicy("cfgd")
    batch = {k: np.stack([v, v]) for k, v in grasp_history[0].items()}
    with pytest.raises(
        ValueError, match=r"episode_start must have one entry per observation \(2\)"
    ):
        policy.predict(batch, episode_start=np.ones(3, bool))
    assert policy.predict(batch, episode_start=np.ones(2, bool))[0].shape == (2, 16)


def test_pinch_close_policy_takes_batches(grasp_history: list) -> None:
    obs = grasp_history[5]
    batch = {k: np.stack([v, v, v]) for k, v in obs.items()}
    single = PinchClosePolicy().predict(obs)[0]
    actions = PinchClosePolicy().predict(batch)[0]
    assert actions.shape == (3, 16)
    for row in actions:
        np.testing.assert_array_equal(row, single)


@pytest.mark.parametrize(
    "bad, error, fragment",
    [
        ({"contact_point": np.zeros((3, 3))}, ValueError, r"contact_point'\] must have shape"),
        ({"contact_normal": np.full((2, 3), np.nan)}, ValueError, "contact_normal'] is not finite"),
        ({"contact_point": np.zeros((0, 2, 3))}, ValueError, "is for a batch of 0"),
        ({"contact_point": np.ones((2, 3), bool)}, TypeError, "bool entries"),
    ],
)
def test_antipodal_policies_reject_bad_observations(
    bad: dict, error: type[Exception], fragment: str, antipodal_obs: dict, learned_antipodal: Any
) -> None:
    for policy in (AntipodalPolicy("pgd"), learned_antipodal):
        with pytest.raises(error, match=fragment):
            policy.predict({**antipodal_obs, **bad})
    both_empty = {k: np.zeros((0, 2, 3)) for k in ("contact_point", "contact_normal")}
    with pytest.raises(ValueError, match="batch of 0"):
        AntipodalPolicy().predict({**antipodal_obs, **both_empty})


def _round_trips(policy: Any) -> list[Any]:
    return [copy.deepcopy(policy), pickle.loads(pickle.dumps(policy))]


COPY_ATOL = {"reflex_cfgd": 1e-3, "reflex_vanilla": 1e-3, "pinch_close": None}
"""How close a copy's action stays to the original's [fraction of v_max]. piqp's persistent
solver carries state from one update to the next, and a copy sets up a fresh one: on the reflex
QP (damping 1e-5) both land close; on the pinch map's (damping 1e-6) the optimum can be flat
enough for them to differ by several percent, so only copy-to-copy equality is asserted."""


@pytest.mark.parametrize("name", list(GRASP_POLICIES))
def test_grasp_policies_copy_and_pickle_after_running(name: str, grasp_history: list) -> None:
    """A policy that has run (its QP solver set up) deep-copies and pickles; the copies keep its
    state (the reflex modes) and act exactly alike."""
    policy = GRASP_POLICIES[name]()
    for obs in grasp_history[:60]:
        policy.predict(obs)
    copies = _round_trips(policy)
    for obs in grasp_history[60:]:
        action = policy.predict(obs)[0]
        first, second = (c.predict(obs)[0] for c in copies)
        np.testing.assert_array_equal(first, second)
        if COPY_ATOL[name] is not None:
            np.testing.assert_allclose(first, action, atol=COPY_ATOL[name])
        if isinstance(policy, ReflexPolicy):
            modes = [d.mode for d in policy.last_decisions]
            assert [d.mode for d in copies[0].last_decisions] == modes


def test_antipodal_and_learned_policies_copy_and_pickle(
    antipodal_obs: dict, learned_antipodal: Any
) -> None:
    for policy in (AntipodalPolicy("cfgd"), learned_antipodal):
        action = policy.predict(antipodal_obs)[0]
        for clone in _round_trips(policy):
            np.testing.assert_array_equal(clone.predict(antipodal_obs)[0], action)
