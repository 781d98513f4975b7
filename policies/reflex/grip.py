"""The normal force a touching fingertip holds, raised above the sensor's detection level.

The force regulation of :class:`~policies.reflex.params.ReflexParams` (``squeeze_*``) holds
``squeeze_force`` on every touching fingertip. A sensor that needs more than that to report a
contact (a higher detection threshold, e.g. the "paper" noise at 4x: 2 N, 50 % at 2.4 N) then
loses the contact it is easing off to, the controller re-closes, touches, eases off again, and
never stays in grasp adjustment. :class:`HoldForce` learns the detection level from the
observation stream alone: each time a held contact fades out (``loss_steps`` samples without it
after at least ``contact_steps`` with it), the last normal force the sensor reported before it
faded is a reading at the detection edge (counted only where it exceeds ``squeeze_edge_ratio``
times the target then held: a contact lost while pressing harder than asked was lost to the
sensor, one lost near or below the target may have slipped off). The hold target becomes
``min(squeeze_force_max, max(squeeze_force, squeeze_detect_margin x lowest such force))``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from policies.reflex.modes import as_lists
from policies.reflex.params import ReflexParams


class HoldForce:
    """Per-episode hold target [N] from the sensed contacts and normal forces.

    Args:
        params: ``squeeze_force``, ``squeeze_detect_margin`` (0 keeps ``squeeze_force``),
            ``squeeze_edge_ratio``, ``squeeze_force_max``, ``contact_steps``, ``loss_steps``.
        n_fingertips: m.
    """

    def __init__(self, params: ReflexParams, n_fingertips: int = 2) -> None:
        self.params = params
        self.n_fingertips = n_fingertips
        self.reset()

    def reset(self) -> None:
        """Forget the episode: no detection edge seen, the target is ``squeeze_force``."""
        m = self.n_fingertips
        self._on = [0] * m
        self._off = [0] * m
        self._last_force = [0.0] * m
        self.edge_force = math.inf
        """Lowest sensed normal force [N] before a held contact faded out (inf: none yet)."""

    @property
    def target(self) -> float:
        """Normal force [N] a touching fingertip holds now."""
        p = self.params
        if not math.isfinite(self.edge_force) or p.squeeze_detect_margin == 0.0:
            return p.squeeze_force
        raised = max(p.squeeze_force, p.squeeze_detect_margin * self.edge_force)
        return min(p.squeeze_force_max, raised)

    def update(self, sensed: np.ndarray | Sequence[bool], force: np.ndarray | list) -> float:
        """Advance by one sample and return :attr:`target` [N].

        Args:
            sensed: Whether each fingertip senses a contact in this sample, bool (m,) (an array,
                a list or a tuple).
            force: Sensed normal force per fingertip [N], (m,).
        """
        p = self.params
        for i, (now, f) in enumerate(zip(as_lists(sensed), as_lists(force), strict=True)):
            if now:
                if self._off[i] > 0:
                    self._on[i] = 0
                self._on[i] += 1
                self._off[i] = 0
                self._last_force[i] = f
                continue
            self._off[i] += 1
            faded = self._off[i] == p.loss_steps and self._on[i] >= p.contact_steps
            if faded and self._last_force[i] > p.squeeze_edge_ratio * self.target:
                self.edge_force = min(self.edge_force, self._last_force[i])
        return self.target
