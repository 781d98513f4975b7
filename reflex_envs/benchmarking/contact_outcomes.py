"""How an episode of ReflexEnvs/Antipodal-v0 ended, from its recorded trajectory.

For m >= 3 contacts a failure to converge has distinct causes; each episode gets exactly one of
:data:`OUTCOMES`:

- ``converged``: the env's success (f below the tolerance, every pair at least the separation
  apart);
- ``degenerate``: f below the tolerance with two contacts closer than the separation (merged);
- ``stationary``: the time limit with the contacts at rest: over the last ``window`` steps the
  fastest contact travelled less than ``STATIONARY_FRACTION`` of the distance it could have
  (``window`` times the step length), a stationary point of the field (or a slow crawl to one);
- ``cycle``: the time limit with the contacts moving but not getting anywhere: the fastest
  contact's net displacement over the window is below ``CYCLE_FRACTION`` of its path length (a
  limit cycle, typically the fixed-length steps chattering around a stationary point);
- ``drifting``: the time limit while the contacts still make headway (would need more steps).
"""

from __future__ import annotations

import numpy as np

from reflex_envs.evaluation import EpisodeResult

OUTCOMES = ("converged", "degenerate", "stationary", "cycle", "drifting")
WINDOW = 100
"""Steps at the end of a timed-out episode that decide stationary / cycle / drifting."""
STATIONARY_FRACTION = 0.1
"""Path below this fraction of ``WINDOW`` full steps: stationary."""
CYCLE_FRACTION = 0.25
"""Net displacement below this fraction of the path: a limit cycle."""


def classify_outcome(result: EpisodeResult, step_length: float, window: int = WINDOW) -> str:
    """One of :data:`OUTCOMES` for a recorded episode (``record=True``) of step ``step_length``
    [m]; the last ``window`` steps decide between the three time-limit outcomes."""
    if result.is_success:
        return "converged"
    if result.terminated:  # f below the tolerance without success: two contacts too close
        return "degenerate"
    if len(result.observations) < 2:
        raise ValueError("classify_outcome needs a recorded episode (run_episode(record=True))")
    traj = np.array([o["contact_point"] for o in result.observations[-window - 1 :]], float)
    path = np.linalg.norm(np.diff(traj, axis=0), axis=-1).sum(axis=0)  # per contact [m]
    fastest = int(np.argmax(path))
    net = float(np.linalg.norm(traj[-1, fastest] - traj[0, fastest]))
    if path[fastest] < STATIONARY_FRACTION * (len(traj) - 1) * step_length:
        return "stationary"
    if net < CYCLE_FRACTION * path[fastest]:
        return "cycle"
    return "drifting"
