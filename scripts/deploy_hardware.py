#!/usr/bin/env python
"""``reflex-deploy`` from a checkout: :mod:`reflex_envs.jobs.deploy_hardware`."""

import sys

from reflex_envs.jobs.deploy_hardware import main

if __name__ == "__main__":
    sys.exit(main())
