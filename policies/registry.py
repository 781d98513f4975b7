"""The named policies of this package, one factory ``() -> Policy`` per name.

pyproject.toml declares each in the entry-point group ``reflex_envs.policies``, through which
the benchmark finds them by name (:mod:`reflex_envs.benchmarking.policy_specs`); another
package adds its own policies to the benchmark the same way. A name prefixed with an env's
lower-case name (``antipodal_cfgd``) is that env's variant of the plain name.
"""

from __future__ import annotations

from policies import learned
from policies.reflex import AntipodalPolicy, ReflexPolicy
from policies.scripted import PinchClosePolicy


def vanilla() -> ReflexPolicy:
    """The reflex controller without grasp adjustment (the paper's baseline)."""
    return ReflexPolicy("vanilla")


def pgd() -> ReflexPolicy:
    """The reflex controller adjusting along the projected gradient, eq. (4)."""
    return ReflexPolicy("pgd")


def cfgd() -> ReflexPolicy:
    """The reflex controller adjusting along the circular field, eq. (8)."""
    return ReflexPolicy("cfgd")


def close25() -> PinchClosePolicy:
    """The scripted pinch closer, lifting below a measured mean angle of 25 deg."""
    return PinchClosePolicy(lift_angle_deg=25.0)


def close10() -> PinchClosePolicy:
    """The scripted pinch closer, lifting below a measured mean angle of 10 deg."""
    return PinchClosePolicy(lift_angle_deg=10.0)


def antipodal_pgd() -> AntipodalPolicy:
    """PGD on ReflexEnvs/Antipodal-v0's contact points."""
    return AntipodalPolicy("pgd")


def antipodal_cfgd() -> AntipodalPolicy:
    """CFGD on ReflexEnvs/Antipodal-v0's contact points."""
    return AntipodalPolicy("cfgd")


def antipodal_cfgd_spread() -> AntipodalPolicy:
    """CFGD plus the contacts' spread energy on ReflexEnvs/Antipodal-v0 (m >= 3 contacts;
    :func:`~policies.reflex.fields.spread_cfgd_velocity`)."""
    return AntipodalPolicy("cfgd_spread")


def antipodal_cfgd_nullspread() -> AntipodalPolicy:
    """CFGD with the spread in the null space of grad f on ReflexEnvs/Antipodal-v0
    (:func:`~policies.reflex.fields.null_space_spread_cfgd_velocity`)."""
    return AntipodalPolicy("cfgd_nullspread")


def antipodal_cfgd_barrier() -> AntipodalPolicy:
    """CFGD with the separation barrier on ReflexEnvs/Antipodal-v0
    (:func:`~policies.reflex.fields.barrier_cfgd_velocity`)."""
    return AntipodalPolicy("cfgd_barrier")


def ppo_antipodal() -> learned.LearnedPolicy:
    """The shipped PPO model of ReflexEnvs/Antipodal-v0."""
    return learned.load("ppo_antipodal")


def ppo_grasp() -> learned.LearnedPolicy:
    """The shipped PPO model of ReflexEnvs/Grasp-v0 after 70 min of training."""
    return learned.load("ppo_grasp")


def ppo_grasp_22min() -> learned.LearnedPolicy:
    """The shipped PPO model of ReflexEnvs/Grasp-v0 after 22 min of training."""
    return learned.load("ppo_grasp_22min")


def ppo_grasp_slippery() -> learned.LearnedPolicy:
    """The shipped PPO model of ReflexEnvs/GraspSlippery-v0 after 55 min of training."""
    return learned.load("ppo_grasp_slippery")


def bc_grasp() -> learned.LearnedPolicy:
    """The shipped behaviour-cloning model of CFGD on ReflexEnvs/GraspSlippery-v0."""
    return learned.load("bc_grasp")


def bc_grasp_dagger() -> learned.LearnedPolicy:
    """bc_grasp after DAgger rounds relabelled by CFGD on ReflexEnvs/GraspSlippery-v0."""
    return learned.load("bc_grasp_dagger")
