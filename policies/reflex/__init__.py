"""The paper's reflex controller: velocity fields and the policies built on them."""

from policies.reflex.antipodal_policy import AntipodalPolicy
from policies.reflex.modes import Mode, ModeDecision, ReflexModes
from policies.reflex.params import ReflexParams
from policies.reflex.policy import ReflexPolicy

__all__ = ["AntipodalPolicy", "Mode", "ModeDecision", "ReflexModes", "ReflexParams", "ReflexPolicy"]
