"""ReflexEnvs/Antipodal-v0 with m >= 3 contacts: spaces, separation, degeneracy, validation, and
AntipodalPolicy reading m from the observation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import reflex_envs  # noqa: F401
from policies import AntipodalPolicy
from policies.reflex.fields import cfgd_velocity, spread_cfgd_velocity
from reflex_envs.envs.antipodal import AntipodalEnv
from reflex_envs.geometry import Ellipsoid, min_pair_distance

ENV_ID = "ReflexEnvs/Antipodal-v0"
SPHERE = Ellipsoid((0.04, 0.04, 0.04))


def _equilateral(radius: float = 0.04) -> np.ndarray:
    a = 2 * np.pi * np.arange(3) / 3
    return radius * np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=1)


@pytest.mark.parametrize("m", [3, 4])
def test_env_checker_passes_with_m_contacts(m: int) -> None:
    env = gym.make(ENV_ID, n_contacts=m)
    check_env(env.unwrapped, skip_render_check=True)
    assert env.observation_space["contact_point"].shape == (m, 3)
    assert env.observation_space["grasp_angle"].shape == (m,)
    assert env.action_space.shape == (m, 3)


# Seeded two-contact episodes of the env before it took n_contacts: (seed, contact points at
# reset [m], f after 20 steps of TWO_CONTACT_ACTION [rad], contact points then [m]).
TWO_CONTACT_ACTION = np.array([[0.5, -0.25, 0.1], [-0.3, 0.2, 0.4]], dtype=np.float32)
TWO_CONTACT_EPISODES = [
    (0, [[0.027287667617, 0.002843950875, 0.00562714925],
         [0.019340360537, -0.04606000334, 0.002133280039]],
     2.8672154318553096,
     [[0.033357296139, -0.00229913299, 0.011116269045],
      [0.013651309535, -0.042749796063, 0.009962553158]]),
    (1, [[-0.022571142763, 0.02442763932, 0.015325014479],
         [-0.049340590835, -0.016229543835, 0.000513794133]],
     1.105295981544544,
     [[-0.013087132014, 0.02514786087, 0.017599025741],
      [-0.054486565292, -0.011387264356, 0.008497540839]]),
]  # fmt: skip


def test_default_is_two_contacts_and_same_seed_same_episode() -> None:
    a = gym.make(ENV_ID).unwrapped
    assert a.n_contacts == 2 and a.action_space.shape == (2, 3)
    for seed, start, f_after, points_after in TWO_CONTACT_EPISODES:
        obs, _ = a.reset(seed=seed)
        np.testing.assert_allclose(obs["contact_point"], start, rtol=0, atol=1e-12)
        for _ in range(20):
            obs, _, _, _, info = a.step(TWO_CONTACT_ACTION)
        assert info["f"] == f_after
        np.testing.assert_allclose(obs["contact_point"], points_after, rtol=0, atol=1e-12)
    c = gym.make(ENV_ID, n_contacts=3)
    d = gym.make(ENV_ID, n_contacts=3)
    c.action_space.seed(1)
    obs_c, _ = c.reset(seed=7)
    obs_d, _ = d.reset(seed=7)
    for _ in range(20):
        act = c.action_space.sample()
        obs_c, *_ = c.step(act)
        obs_d, *_ = d.step(act)
    np.testing.assert_array_equal(obs_c["contact_point"], obs_d["contact_point"])


def test_random_starts_are_pairwise_apart() -> None:
    env = gym.make(ENV_ID, n_contacts=4).unwrapped
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        gap = min_pair_distance(obs["contact_point"])
        assert gap >= 0.1 * env.surface.bounding_radius - 1e-6
        assert info["min_pair_distance"] == pytest.approx(gap, rel=1e-6)
        assert info["separation"] == pytest.approx(0.2 * env.surface.bounding_radius)


def test_equilibrium_with_separated_contacts_is_a_success() -> None:
    env = gym.make(ENV_ID, shape=SPHERE, n_contacts=3)
    obs, info = env.reset(seed=0, options={"contact_points": _equilateral()})
    assert info["f_deg"] < 1e-6 and info["is_success"] and not info["is_degenerate"]
    *_, terminated, truncated, info = env.step(np.zeros((3, 3), np.float32))
    assert terminated and info["is_success"]


def test_merged_contacts_end_the_episode_without_success() -> None:
    """A doubled antipodal grasp meets f = 0 but two contacts are 1 mm apart: degenerate."""
    start = np.array([[0.04, 0.0, 0.0], [0.04, 0.001, 0.0], [-0.04, 0.0, 0.0]])
    env = gym.make(ENV_ID, shape=SPHERE, n_contacts=3)
    obs, info = env.reset(seed=0, options={"contact_points": start})
    assert info["f_deg"] < 7.5 and info["is_degenerate"] and not info["is_success"]
    *_, terminated, truncated, info = env.step(np.zeros((3, 3), np.float32))
    assert terminated and not info["is_success"]
    # With no separation required the same grasp counts.
    env = gym.make(ENV_ID, shape=SPHERE, n_contacts=3, min_separation=0.0)
    assert env.reset(seed=0, options={"contact_points": start})[1]["is_success"]


def test_tolerance_is_per_contact() -> None:
    assert AntipodalEnv(n_contacts=4, tolerance_deg=5.0).tolerance == pytest.approx(
        np.deg2rad(10.0)
    )
    assert AntipodalEnv(tolerance_deg=5.0).tolerance == np.deg2rad(5.0)


@pytest.mark.parametrize(
    "kwargs, error, message",
    [
        ({"n_contacts": 1}, ValueError, "n_contacts must be an integer in"),
        ({"n_contacts": 17}, ValueError, "n_contacts"),
        ({"n_contacts": 3.0}, TypeError, "n_contacts must be an integer"),
        ({"n_contacts": True}, TypeError, "n_contacts must be an integer"),
        ({"min_separation": -0.1}, ValueError, "min_separation"),
        ({"min_separation": float("nan")}, ValueError, "min_separation"),
        ({"min_separation": "big"}, TypeError, "min_separation"),
    ],
)
def test_bad_contact_kwargs_raise_clear_errors(kwargs, error, message) -> None:
    with pytest.raises(error, match=message):
        gym.make(ENV_ID, **kwargs)


def test_reset_contact_points_must_have_m_rows() -> None:
    env = gym.make(ENV_ID, n_contacts=3)
    with pytest.raises(ValueError, match=r"finite \(3, 3\) array"):
        env.reset(seed=0, options={"contact_points": np.zeros((2, 3))})
    with pytest.raises(ValueError, match=r"action must have shape \(3, 3\)"):
        env.reset(seed=0)
        env.step(np.zeros((2, 3)))


@pytest.mark.parametrize(
    "method, field", [("cfgd", cfgd_velocity), ("cfgd_spread", spread_cfgd_velocity)]
)
def test_policy_reads_m_from_the_observation(method: str, field) -> None:
    env = gym.make(ENV_ID, n_contacts=3)
    policy = AntipodalPolicy(method)
    obs, _ = env.reset(seed=3)
    action, _ = policy.predict(obs)
    v = field(obs["contact_point"].astype(float), obs["contact_normal"].astype(float), 0.05)
    assert action.shape == (3, 3)
    np.testing.assert_allclose(action, v / max(1.0, np.abs(v).max()), rtol=1e-6, atol=1e-7)
    two, _ = policy.predict(gym.make(ENV_ID).reset(seed=3)[0])  # the same policy, m = 2
    assert two.shape == (2, 3)
    with pytest.raises(ValueError, match=r"contact_point'\] must have shape \(2, 3\)"):
        policy.predict({"contact_point": obs["contact_point"], "contact_normal": np.zeros((2, 3))})


def test_policy_acts_on_a_batch_of_three_contact_observations() -> None:
    envs = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="sync", n_contacts=3)
    obs, _ = envs.reset(seed=0)
    actions, _ = AntipodalPolicy("cfgd_nullspread").predict(obs)
    assert actions.shape == (2, 3, 3)
    envs.step(actions)
    envs.close()


def _final_info(method: str, seed: int) -> dict:
    env = gym.make(ENV_ID, shape=SPHERE, n_contacts=3)
    obs, info = env.reset(seed=seed)
    policy = AntipodalPolicy(method)
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
    return info


def test_on_a_sphere_direct_cfgd_merges_contacts_and_the_spread_variant_does_not() -> None:
    """Ten random starts of three contacts on a sphere: direct CFGD ends several of them in a
    doubled antipodal grasp; the spread variant reaches a separated equilibrium from all."""
    direct = [_final_info("cfgd", seed) for seed in range(10)]
    spread = [_final_info("cfgd_spread", seed) for seed in range(10)]
    assert sum(i["is_degenerate"] for i in direct) >= 3
    assert all(i["is_success"] for i in spread)
    assert min(i["min_pair_distance"] for i in spread) > 0.2 * 0.04


@pytest.mark.parametrize("shape", ["ellipsoid", "superquadric", "torus"])
def test_default_separation_is_far_below_two_contact_grasps(shape: str) -> None:
    """Converged two-contact CFGD grasps end with their contacts at least 0.4 bounding radii
    apart, twice the default separation: the separation changes no two-contact result."""
    env = gym.make(ENV_ID, shape=shape)
    policy = AntipodalPolicy("cfgd")
    for seed in range(8):
        obs, info = env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        assert terminated and info["is_success"]
        assert info["min_pair_distance"] >= 0.4 * env.unwrapped.surface.bounding_radius
