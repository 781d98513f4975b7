"""Policies for reflex-envs: the paper's reflex controller, learned baselines and a scripted
reference (close the pinch, lift on the measured criterion).

Every policy has Stable-Baselines3's ``predict`` interface (:class:`Policy`).
"""

from policies.learned import LearnedPolicy
from policies.reflex import AntipodalPolicy, ReflexParams, ReflexPolicy
from policies.scripted import PinchClosePolicy
from reflex_envs.evaluation import Policy

__all__ = [
    "AntipodalPolicy",
    "LearnedPolicy",
    "PinchClosePolicy",
    "Policy",
    "ReflexParams",
    "ReflexPolicy",
]
