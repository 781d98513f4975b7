"""AntipodalPolicy: SB3's predict interface, acting on the observation alone."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import reflex_envs  # noqa: F401
from policies import AntipodalPolicy, Policy
from policies.reflex.fields import cfgd_velocity, pgd_velocity


def test_is_a_policy_with_sb3_predict() -> None:
    policy = AntipodalPolicy("pgd")
    assert isinstance(policy, Policy)
    obs, _ = gym.make("ReflexEnvs/Antipodal-v0").reset(seed=0)
    action, state = policy.predict(obs, state=None, episode_start=np.ones(1, bool))
    assert action.shape == (2, 3) and action.dtype == np.float32 and state is None
    assert np.all(np.abs(action) <= 1.0)


@pytest.mark.parametrize("method, field", [("pgd", pgd_velocity), ("cfgd", cfgd_velocity)])
def test_action_is_the_field_scaled_into_the_action_box(method: str, field) -> None:
    env = gym.make("ReflexEnvs/Antipodal-v0")
    policy = AntipodalPolicy(method, speed=0.05)
    for seed in range(10):
        obs, _ = env.reset(seed=seed)
        v = field(obs["contact_point"].astype(float), obs["contact_normal"].astype(float), 0.05)
        action, _ = policy.predict(obs)
        expected = v / max(1.0, np.abs(v).max())
        np.testing.assert_allclose(action, expected, rtol=1e-6, atol=1e-7)


def test_reads_only_contact_points_and_normals() -> None:
    """The observation is all it gets: privileged keys or info are never needed."""
    obs, info = gym.make("ReflexEnvs/Antipodal-v0").reset(seed=1)
    minimal = {"contact_point": obs["contact_point"], "contact_normal": obs["contact_normal"]}
    np.testing.assert_array_equal(
        AntipodalPolicy().predict(minimal)[0], AntipodalPolicy().predict(obs)[0]
    )


def test_unknown_method_is_rejected() -> None:
    with pytest.raises(ValueError, match="valid: pgd, cfgd"):
        AntipodalPolicy("newton")
    with pytest.raises(ValueError, match="speed"):
        AntipodalPolicy("cfgd", speed=0.0)
