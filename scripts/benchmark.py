#!/usr/bin/env python
"""``reflex-benchmark`` from a checkout: :mod:`reflex_envs.jobs.benchmark`."""

import sys

from reflex_envs.jobs.benchmark import main

if __name__ == "__main__":
    sys.exit(main())
