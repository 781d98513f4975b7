"""ReflexEnvs/Antipodal-v0: m contacts (two by default) slide on an analytic surface (the paper's
Table I, and its open problem of more than two contacts)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from reflex_envs.checks import (
    as_real_array,
    check_int,
    check_non_negative,
    check_number,
    check_positive,
)
from reflex_envs.envs.validation import validate_action
from reflex_envs.geometry import (
    SURFACE_FAMILIES,
    Surface,
    grasp_angles,
    min_pair_distance,
    random_surface,
)

SHAPE_CHOICES = (*SURFACE_FAMILIES, "mixed")
"""Valid string values of the ``shape`` kwarg."""

MAX_STEP_LENGTH = 0.01
"""Largest ``step_length`` [m]: 1 cm per 5 ms step, a fingertip sliding at 2 m/s."""

_START_SEPARATION = 0.1
"""Initial contact points are pairwise at least this fraction of the surface's bounding radius
apart."""

MAX_CONTACTS = 16
"""Largest ``n_contacts``."""

DEFAULT_MIN_SEPARATION = 0.2
"""Default ``min_separation``, as a fraction of the surface's bounding radius (docs/geometry.md
gives the reasons: about a 10 mm fingertip on a 5 cm object, and below every two-contact
antipodal grasp of the Table I surfaces)."""


class AntipodalEnv(gym.Env[dict[str, np.ndarray], np.ndarray], EzPickle):
    """m contact points on a random analytic surface; the task is an equilibrium grasp.

    This is the robot-free setting of Section IV-B and Table I of Lee et al., "High-Bandwidth
    Tactile-Reactive Control for Grasp Adjustment": a fingertip contact point moves in its
    tangent plane and is projected back onto the object, with no robot in the loop. With
    ``n_contacts=2`` (the default) it is the paper's antipodal task; with m >= 3 contacts it poses
    the paper's open problem (its conclusion): an equilibrium grasp of m contacts that stay apart.

    At reset a surface is drawn from ``env.np_random`` (a family, then its parameters; see the
    ranges on :class:`~reflex_envs.geometry.Ellipsoid`, :class:`~reflex_envs.geometry.Superquadric`
    and :class:`~reflex_envs.geometry.Torus`), centred at the world origin, and m contact points
    are drawn uniformly by area, pairwise at least 10 % of the bounding radius apart.

    Observation (``Dict``, float32, world frame):

    ==================  ======  ==========================================================
    key                 shape   meaning
    ==================  ======  ==========================================================
    ``contact_point``   (m, 3)  contact points c_i [m]
    ``contact_normal``  (m, 3)  unit contact normals n_i, pointing into the object
    ``grasp_angle``     (m,)    phi_i = angle(n_i, cbar - c_i) [rad], cbar the contacts'
                                centroid; for m = 2 phi_1 = angle(n_1, c_2 - c_1),
                                phi_2 = angle(n_2, c_1 - c_2), eq. (7)
    ==================  ======  ==========================================================

    Action: ``Box(-1, 1, (m, 3), float32)``, the desired velocity of each contact point in the
    world frame as a fraction of ``step_length`` per step. The env keeps the tangent part
    (I - n_i n_i^T) a_i, moves the point by ``step_length`` times it and projects it back onto the
    surface (closest point). Values outside [-1, 1] are clipped; NaN, inf, overflow or another
    shape raise ValueError, bool, complex, string or object entries TypeError. With the default
    1 mm per step, a step is 5 ms of a fingertip at 0.2 m/s.

    Reward: the decrease of f = sum_i phi_i [rad] over the step, so an episode's return is
    f(start) - f(end).

    Termination: f below the tolerance, ``tolerance_deg`` for two contacts and
    ``tolerance_deg * m / 2`` for m (the same mean angle per contact): the normal force lines meet
    at the centroid, an equilibrium grasp. ``info["is_success"]`` is True when, in addition, every
    pair of contacts is at least ``min_separation`` apart; an equilibrium with two contacts closer
    than that is ``info["is_degenerate"]`` (for m >= 3 typically two contacts merged into one, a
    doubled two-finger grasp that fingertips of finite size cannot form). Truncation: after 1000
    steps (the registered ``max_episode_steps``).

    ``info``: ``f`` [rad], ``f_deg``, ``grasp_angle_deg`` (phi_i in degrees), ``shape`` (family
    name), ``shape_params`` (dict, metres), ``min_pair_distance`` [m] (the smallest distance between
    two contacts), ``separation`` [m] (``min_separation`` times the bounding radius),
    ``is_degenerate`` (some pair closer than ``separation``), ``is_success``.

    Args:
        shape: ``"ellipsoid"``, ``"superquadric"``, ``"torus"``, ``"mixed"`` (a family drawn
            uniformly each reset), or a :class:`~reflex_envs.geometry.Surface` to use every reset.
        step_length: displacement [m] of a contact point per step at unit tangent action, in
            (0, 0.01].
        tolerance_deg: success threshold on f = phi_1 + phi_2 [deg] for two contacts, in
            (0, 360); m contacts use ``tolerance_deg * m / 2``.
        n_contacts: m, the number of contacts, an integer in [2, 16].
        min_separation: the smallest distance between two contacts of a successful grasp, as a
            fraction of the surface's bounding radius, >= 0 (the analogue of the fingertips'
            size; the default 0.2 is about a 10 mm fingertip on a 5 cm object and is met by every
            converged two-contact grasp of Table I, docs/geometry.md).
        render_mode: no rendering modes; must be None.

    ``reset(options={"contact_points": array (m, 3)})`` starts from the closest surface points to
    the given ones instead of random ones.

    Version history: v0, initial release; ``n_contacts`` and ``min_separation`` added (the
    defaults give the same episodes from the same seeds as before).
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        shape: str | Surface = "mixed",
        step_length: float = 1e-3,
        tolerance_deg: float = 5.0,
        render_mode: str | None = None,
        n_contacts: int = 2,
        min_separation: float = DEFAULT_MIN_SEPARATION,
    ) -> None:
        EzPickle.__init__(
            self, shape, step_length, tolerance_deg, render_mode, n_contacts, min_separation
        )
        if isinstance(shape, Surface):
            self._families: tuple[str, ...] = ()
            self._fixed_surface: Surface | None = shape
            extent = shape.bounding_radius
        elif shape in SHAPE_CHOICES:
            self._families = tuple(SURFACE_FAMILIES) if shape == "mixed" else (shape,)
            self._fixed_surface = None
            extent = max(SURFACE_FAMILIES[f].max_extent() for f in self._families)
        elif isinstance(shape, str):
            raise ValueError(
                f"unknown shape {shape!r}; valid: {', '.join(SHAPE_CHOICES)} or a Surface"
            )
        else:
            raise TypeError(f"shape must be a family name or a Surface, got {shape!r}")
        self.step_length = check_positive("step_length", step_length, high=MAX_STEP_LENGTH)
        tolerance_deg = check_number(
            "tolerance_deg", tolerance_deg, low=0.0, high=360.0, low_open=True, high_open=True
        )
        self.n_contacts = m = check_int("n_contacts", n_contacts, low=2, high=MAX_CONTACTS)
        self.min_separation = check_non_negative("min_separation", min_separation)
        if render_mode is not None:
            raise ValueError(f"AntipodalEnv has no render modes, got render_mode={render_mode!r}")
        self.render_mode = render_mode
        self.tolerance = float(np.deg2rad(tolerance_deg)) * m / 2
        """Threshold on f [rad] for m contacts."""

        bound = np.float32(1.01 * extent)
        self.observation_space = spaces.Dict(
            {
                "contact_point": spaces.Box(-bound, bound, (m, 3), np.float32),
                "contact_normal": spaces.Box(-1.0, 1.0, (m, 3), np.float32),
                "grasp_angle": spaces.Box(0.0, np.pi, (m,), np.float32),
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (m, 3), np.float32)

        self.surface: Surface | None = None
        self._points = np.zeros((m, 3))
        self._outward = np.zeros((m, 3))
        self._angles = np.zeros(m)
        self._f = 0.0
        """f = sum of the grasp angles [rad] of the current contacts."""

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        start = options.pop("contact_points", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; valid: contact_points")
        shape = (self.n_contacts, 3)
        if start is not None:
            start = as_real_array("contact_points", start)
            if start.shape != shape or not np.all(np.isfinite(start)):
                raise ValueError(f"contact_points must be a finite {shape} array, got {start!r}")
        rng = self.np_random
        if self._fixed_surface is not None:
            self.surface = self._fixed_surface
        else:
            family = self._families[rng.integers(len(self._families))]
            self.surface = random_surface(family, rng)
        points = self._sample_start(rng) if start is None else start
        self._points, self._outward = self.surface.project_with_normal(points)
        self._params = self.surface.params()
        self._separation = self.min_separation * self.surface.bounding_radius
        self._angles = grasp_angles(self._points, -self._outward)
        self._f = float(self._angles.sum())
        return self._obs(), self._info()

    def _sample_start(self, rng: np.random.Generator) -> np.ndarray:
        min_gap = _START_SEPARATION * self.surface.bounding_radius
        while True:
            points = self.surface.sample(rng, self.n_contacts)
            if min_pair_distance(points) >= min_gap:
                return points

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self.surface is None:
            raise RuntimeError("call reset() before step()")
        a = validate_action(action, self.action_space)
        n = self._outward
        tangent = a - (a * n).sum(axis=1, keepdims=True) * n
        points, outward = self.surface.project_with_normal(
            self._points + self.step_length * tangent
        )
        if not np.isfinite(points).all():
            raise RuntimeError(
                f"projection onto {self.surface!r} failed from {self._points!r} (action {a!r})"
            )
        f_before = self._f
        self._points, self._outward = points, outward
        self._angles = grasp_angles(points, -outward)
        self._f = f = float(self._angles.sum())
        return self._obs(), f_before - f, f < self.tolerance, False, self._info()

    def _obs(self) -> dict[str, np.ndarray]:
        return {
            "contact_point": self._points.astype(np.float32),
            "contact_normal": (-self._outward).astype(np.float32),
            "grasp_angle": self._angles.astype(np.float32),
        }

    def _info(self) -> dict[str, Any]:
        f = self._f
        gap = min_pair_distance(self._points)
        degenerate = gap < self._separation
        return {
            "f": f,
            "f_deg": float(np.rad2deg(f)),
            "grasp_angle_deg": np.rad2deg(self._angles),
            "shape": self.surface.family,
            "shape_params": dict(self._params),
            "min_pair_distance": gap,
            "separation": self._separation,
            "is_degenerate": degenerate,
            "is_success": f < self.tolerance and not degenerate,
        }
