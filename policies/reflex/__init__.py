"""The paper's reflex controller: velocity fields and the policies built on them."""

from policies.reflex.antipodal_policy import AntipodalPolicy

__all__ = ["AntipodalPolicy"]
