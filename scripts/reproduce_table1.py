#!/usr/bin/env python
"""``reflex-table1`` from a checkout: :mod:`reflex_envs.jobs.reproduce_table1`."""

import sys

from reflex_envs.jobs.reproduce_table1 import main

if __name__ == "__main__":
    sys.exit(main())
