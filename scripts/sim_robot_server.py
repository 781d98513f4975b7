#!/usr/bin/env python
"""``reflex-robot-server`` from a checkout: :mod:`reflex_envs.jobs.sim_robot_server`."""

import sys

from reflex_envs.jobs.sim_robot_server import main

if __name__ == "__main__":
    sys.exit(main())
