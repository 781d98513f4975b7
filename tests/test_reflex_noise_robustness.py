"""The reflex controller under a noisy sensor: the raised hold force and the averaged lift angle."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import reflex_envs  # noqa: F401
from policies import ReflexParams
from policies.reflex.grip import HoldForce
from policies.reflex.modes import Mode, ReflexModes
from policies.reflex.variants import RAISED_HOLD, cfgd_grip_window, cfgd_paper_grip
from reflex_envs.evaluation import run_episode
from reflex_envs.geometry import grasp_angles

CENTRES = np.array([[0.0, 0.04, 0.0], [0.0, -0.04, 0.0]])
"""Fingertip sphere centres [m] of a converged (antipodal) pinch along world y."""
RADIUS = 0.01


def noisy_pinch_sample(rng: np.random.Generator | None, std_deg: float, tilt_deg: float = 0.0):
    """Contact points and normals of the pinch, both contacts' directions on their spheres turned
    by ``tilt_deg`` about world z (0: antipodal), then each by N(0, std_deg^2) toward a random
    tangent direction (the sensor's location noise)."""
    c, s = math.cos(math.radians(tilt_deg)), math.sin(math.radians(tilt_deg))
    turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    points, normals = np.empty((2, 3)), np.empty((2, 3))
    for i, inward in enumerate(([0.0, -1.0, 0.0], [0.0, 1.0, 0.0])):
        n = u = turn @ np.array(inward)
        if std_deg > 0.0:
            tangent = rng.standard_normal(3)
            tangent -= (tangent @ u) * u
            tangent /= np.linalg.norm(tangent)
            a = math.radians(std_deg) * rng.standard_normal()
            n = math.cos(a) * u + math.sin(a) * tangent
        points[i], normals[i] = CENTRES[i] + RADIUS * n, n
    return points, normals


def run_modes(params: ReflexParams, samples: int, std_deg: float, tilt_deg: float = 0.0):
    modes = ReflexModes(params)
    rng = np.random.default_rng(0)
    raw, decisions = [], []
    for _ in range(samples):
        points, normals = noisy_pinch_sample(rng, std_deg, tilt_deg)
        raw.append(grasp_angles(points, normals).mean())
        decisions.append(modes.update(np.ones(2), points, normals))
    return raw, decisions


def test_the_lift_request_fires_on_a_noisy_but_converged_stream() -> None:
    p = ReflexParams(lift_window=16)
    exact = math.degrees(grasp_angles(*noisy_pinch_sample(None, 0.0, tilt_deg=5.0)).mean())
    assert 6.0 < exact < 7.0
    # The "paper" noise at 4x: each sample alone measures this grasp at ~11 deg, above 10 deg.
    raw, decisions = run_modes(p, 200, std_deg=10.0, tilt_deg=5.0)
    assert math.degrees(np.median(raw)) > 10.0
    windowed = np.degrees([d.lift_angle for d in decisions if not math.isnan(d.lift_angle)])
    assert len(windowed) and np.abs(windowed - exact).max() < 2.5
    lift_at = next(k for k, d in enumerate(decisions) if d.mode is Mode.LIFTING)
    # Touching after contact_steps samples, the window full lift_window samples later.
    assert lift_at == p.contact_steps + p.lift_window + p.lift_steps - 3


def test_a_window_of_one_is_the_per_sample_criterion() -> None:
    _, single = run_modes(ReflexParams(lift_window=1), 30, std_deg=10.0)
    for d in single:
        if d.mode is not Mode.LIFTING and not math.isnan(d.mean_angle):
            assert d.lift_angle == d.mean_angle


def test_the_window_empties_when_a_contact_is_lost() -> None:
    p = ReflexParams(lift_window=8, adjust_timeout=math.inf, lift_angle=math.radians(0.01))
    modes = ReflexModes(p)
    rng = np.random.default_rng(1)
    for _ in range(20):
        d = modes.update(np.ones(2), *noisy_pinch_sample(rng, 10.0))
    assert not math.isnan(d.lift_angle)
    points, normals = noisy_pinch_sample(rng, 10.0)
    for _ in range(p.loss_steps):
        d = modes.update(np.array([1.0, 0.0]), points, normals)
    assert d.mode is Mode.CLOSING
    for k in range(p.contact_steps + p.lift_window - 1):
        d = modes.update(np.ones(2), *noisy_pinch_sample(rng, 10.0))
        assert math.isnan(d.lift_angle) == (k < p.contact_steps + p.lift_window - 2)


def feed(grip: HoldForce, sensed: list[bool], force: float) -> float:
    target = grip.target
    for s in sensed:
        target = grip.update(np.array([s, True]), np.array([force if s else 0.0, 1.0]))
    return target


def test_hold_force_rises_above_a_faded_contact_and_ignores_dropouts() -> None:
    p = ReflexParams(**RAISED_HOLD)
    grip = HoldForce(p)
    assert feed(grip, [True] * 5, 2.0) == p.squeeze_force
    # A gap shorter than loss_steps is a dropout, not the detection edge.
    assert feed(grip, [False] * (p.loss_steps - 1) + [True] * 3, 2.0) == p.squeeze_force
    assert feed(grip, [False] * p.loss_steps, 2.0) == pytest.approx(
        min(p.squeeze_force_max, p.squeeze_detect_margin * 2.0)
    )
    # The lowest edge seen counts; the raise is bounded by squeeze_force_max.
    assert feed(grip, [True] * 5 + [False] * p.loss_steps, 1.2) == pytest.approx(
        p.squeeze_detect_margin * 1.2
    )
    assert feed(grip, [True] * 5 + [False] * p.loss_steps, 3.0) == pytest.approx(
        p.squeeze_detect_margin * 1.2
    )
    grip.reset()
    assert grip.target == p.squeeze_force
    capped = HoldForce(ReflexParams(**{**RAISED_HOLD, "squeeze_force_max": 2.0}))
    assert feed(capped, [True] * 5 + [False] * p.loss_steps, 3.0) == 2.0
    fixed = HoldForce(ReflexParams())  # the default: a fixed squeeze_force
    assert feed(fixed, [True] * 5 + [False] * p.loss_steps, 3.0) == p.squeeze_force
    edge = HoldForce(ReflexParams(**RAISED_HOLD, squeeze_edge_ratio=1.5))
    assert feed(edge, [True] * 5 + [False] * p.loss_steps, 1.4) == p.squeeze_force  # a slip
    assert feed(edge, [True] * 5 + [False] * p.loss_steps, 1.6) == pytest.approx(3.2)


def test_new_params_are_checked() -> None:
    with pytest.raises(ValueError, match="squeeze_force_max"):
        ReflexParams(squeeze_force=3.0, squeeze_force_max=2.0)
    with pytest.raises(ValueError, match="squeeze_detect_margin"):
        ReflexParams(squeeze_detect_margin=-1.0)
    with pytest.raises(ValueError, match="lift_window"):
        ReflexParams(lift_window=0)


def test_the_raised_hold_lifts_under_four_times_the_paper_noise() -> None:
    """Seed 8 (an ellipsoid): with the default 1 N hold the sensor, which needs 2-2.4 N at 4x
    noise, keeps losing the contacts and the episode runs out without a lift request."""
    env = gym.make(
        "ReflexEnvs/Grasp-v0", tactile_noise="paper", tactile_noise_scale=4.0, disturbance="shake"
    )
    fixed = run_episode(env, cfgd_paper_grip(), seed=8).final_info
    raised = run_episode(env, cfgd_grip_window(), seed=8).final_info
    env.close()
    assert not fixed["lifting"] and not fixed["is_success"], fixed
    assert raised["is_success"] and raised["disturbance_survived"], raised
    assert raised["time_to_lift_s"] < 3.0


def chattering_lift_sample(params: ReflexParams, samples: int) -> int | None:
    """Index of the sample at which a wide grasp (40 deg) whose second contact fades out for
    ``loss_steps`` samples after every 6 gets the lift request; None if it never does."""
    modes = ReflexModes(params)
    points, normals = noisy_pinch_sample(None, 0.0, tilt_deg=40.0)
    for k in range(samples):
        prob = np.array([1.0, 1.0 if k % (6 + params.loss_steps) < 6 else 0.0])
        if modes.update(prob, points, normals).mode is Mode.LIFTING:
            return k
    return None


def test_the_lift_deadline_leaves_room_before_the_time_limit() -> None:
    """The Grasp envs end at 8 s (1600 samples) without a lift request; adjust_timeout counts
    only the time spent adjusting, which a chattering grasp never accumulates."""
    p = ReflexParams(adjust_timeout=math.inf)  # the default deadline, 7.5 s
    k = chattering_lift_sample(p, 1600)
    assert k is not None and p.lift_deadline <= k * p.control_period < 8.0
    never = ReflexParams(adjust_timeout=math.inf, lift_deadline=math.inf)  # the paper's rule
    assert chattering_lift_sample(never, 1600) is None
