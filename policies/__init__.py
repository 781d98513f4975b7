"""Policies for reflex-envs: the paper's reflex controller and learned baselines.

Every policy has Stable-Baselines3's ``predict`` interface (:class:`Policy`).
"""

from policies.reflex import AntipodalPolicy, ReflexParams, ReflexPolicy
from reflex_envs.evaluation import Policy

__all__ = ["AntipodalPolicy", "Policy", "ReflexParams", "ReflexPolicy"]
