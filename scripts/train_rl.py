#!/usr/bin/env python
"""Train Stable-Baselines3 PPO or SAC on any reflex-envs id: ``reflex_envs.training.cli``
(the ``reflex-train`` command); ``--help`` lists the flags."""

import sys

from reflex_envs.training.cli import main

if __name__ == "__main__":
    sys.exit(main())
