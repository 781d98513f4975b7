#!/usr/bin/env python
"""``reflex-bench-speed`` from a checkout: :mod:`reflex_envs.jobs.bench_speed`."""

import sys

from reflex_envs.jobs.bench_speed import main

if __name__ == "__main__":
    sys.exit(main())
