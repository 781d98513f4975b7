"""ReflexEnvs/Antipodal-v0: two contacts slide on an analytic surface (the paper's Table I)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle

from reflex_envs.checks import as_real_array, check_number, check_positive
from reflex_envs.envs.validation import validate_action
from reflex_envs.geometry import SURFACE_FAMILIES, Surface, grasp_angles, random_surface

SHAPE_CHOICES = (*SURFACE_FAMILIES, "mixed")
"""Valid string values of the ``shape`` kwarg."""

MAX_STEP_LENGTH = 0.01
"""Largest ``step_length`` [m]: 1 cm per 5 ms step, a fingertip sliding at 2 m/s."""

_MIN_SEPARATION = 0.1
"""Initial contact points are at least this fraction of the surface's bounding radius apart."""


class AntipodalEnv(gym.Env[dict[str, np.ndarray], np.ndarray], EzPickle):
    """Two contact points on a random analytic surface; the task is an antipodal grasp.

    This is the robot-free setting of Section IV-B and Table I of Lee et al., "High-Bandwidth
    Tactile-Reactive Control for Grasp Adjustment": a fingertip contact point moves in its
    tangent plane and is projected back onto the object, with no robot in the loop.

    At reset a surface is drawn from ``env.np_random`` (a family, then its parameters; see the
    ranges on :class:`~reflex_envs.geometry.Ellipsoid`, :class:`~reflex_envs.geometry.Superquadric`
    and :class:`~reflex_envs.geometry.Torus`), centred at the world origin, and two contact points
    are drawn uniformly by area, at least 10 % of the bounding radius apart.

    Observation (``Dict``, float32, world frame):

    ==================  ======  ==========================================================
    key                 shape   meaning
    ==================  ======  ==========================================================
    ``contact_point``   (2, 3)  contact points c_1, c_2 [m]
    ``contact_normal``  (2, 3)  unit contact normals n_1, n_2, pointing into the object
    ``grasp_angle``     (2,)    phi_1 = angle(n_1, c_2 - c_1), phi_2 = angle(n_2, c_1 - c_2)
                                [rad], eq. (7)
    ==================  ======  ==========================================================

    Action: ``Box(-1, 1, (2, 3), float32)``, the desired velocity of each contact point in the
    world frame as a fraction of ``step_length`` per step. The env keeps the tangent part
    (I - n_i n_i^T) a_i, moves the point by ``step_length`` times it and projects it back onto the
    surface (closest point). Values outside [-1, 1] are clipped; NaN, inf, overflow or another
    shape raise ValueError, bool, complex, string or object entries TypeError. With the default
    1 mm per step, a step is 5 ms of a fingertip at 0.2 m/s.

    Reward: the decrease of f = phi_1 + phi_2 [rad] over the step, so an episode's return is
    f(start) - f(end).

    Termination: f < ``tolerance_deg`` (``info["is_success"]`` is then True). Truncation: after
    1000 steps (the registered ``max_episode_steps``).

    ``info``: ``f`` [rad], ``f_deg``, ``grasp_angle_deg`` (phi_1, phi_2 in degrees), ``shape``
    (family name), ``shape_params`` (dict, metres), ``is_success``.

    Args:
        shape: ``"ellipsoid"``, ``"superquadric"``, ``"torus"``, ``"mixed"`` (a family drawn
            uniformly each reset), or a :class:`~reflex_envs.geometry.Surface` to use every reset.
        step_length: displacement [m] of a contact point per step at unit tangent action, in
            (0, 0.01].
        tolerance_deg: success threshold on f = phi_1 + phi_2 [deg], in (0, 360).
        render_mode: no rendering modes; must be None.

    ``reset(options={"contact_points": array (2, 3)})`` starts from the closest surface points to
    the given ones instead of random ones.

    Version history: v0, initial release.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        shape: str | Surface = "mixed",
        step_length: float = 1e-3,
        tolerance_deg: float = 5.0,
        render_mode: str | None = None,
    ) -> None:
        EzPickle.__init__(self, shape, step_length, tolerance_deg, render_mode)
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
        if render_mode is not None:
            raise ValueError(f"AntipodalEnv has no render modes, got render_mode={render_mode!r}")
        self.render_mode = render_mode
        self.tolerance = float(np.deg2rad(tolerance_deg))

        bound = np.float32(1.01 * extent)
        self.observation_space = spaces.Dict(
            {
                "contact_point": spaces.Box(-bound, bound, (2, 3), np.float32),
                "contact_normal": spaces.Box(-1.0, 1.0, (2, 3), np.float32),
                "grasp_angle": spaces.Box(0.0, np.pi, (2,), np.float32),
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (2, 3), np.float32)

        self.surface: Surface | None = None
        self._points = np.zeros((2, 3))
        self._outward = np.zeros((2, 3))
        self._angles = np.zeros(2)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        start = options.pop("contact_points", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}; valid: contact_points")
        rng = self.np_random
        if self._fixed_surface is not None:
            self.surface = self._fixed_surface
        else:
            family = self._families[rng.integers(len(self._families))]
            self.surface = random_surface(family, rng)
        if start is None:
            points = self._sample_start(rng)
        else:
            points = as_real_array("contact_points", start)
            if points.shape != (2, 3) or not np.all(np.isfinite(points)):
                raise ValueError(f"contact_points must be a finite (2, 3) array, got {points!r}")
        self._points, self._outward = self.surface.project_with_normal(points)
        self._params = self.surface.params()
        self._angles = grasp_angles(self._points, -self._outward)
        return self._obs(), self._info()

    def _sample_start(self, rng: np.random.Generator) -> np.ndarray:
        min_gap = _MIN_SEPARATION * self.surface.bounding_radius
        while True:
            points = self.surface.sample(rng, 2)
            if np.linalg.norm(points[0] - points[1]) >= min_gap:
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
        f_before = self._angles.sum()
        self._points, self._outward = points, outward
        self._angles = grasp_angles(points, -outward)
        f = self._angles.sum()
        return self._obs(), float(f_before - f), bool(f < self.tolerance), False, self._info()

    def _obs(self) -> dict[str, np.ndarray]:
        return {
            "contact_point": self._points.astype(np.float32),
            "contact_normal": (-self._outward).astype(np.float32),
            "grasp_angle": self._angles.astype(np.float32),
        }

    def _info(self) -> dict[str, Any]:
        f = float(self._angles.sum())
        return {
            "f": f,
            "f_deg": float(np.rad2deg(f)),
            "grasp_angle_deg": np.rad2deg(self._angles),
            "shape": self.surface.family,
            "shape_params": dict(self._params),
            "is_success": f < self.tolerance,
        }
