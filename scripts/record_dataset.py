#!/usr/bin/env python
"""``reflex-record-dataset`` from a checkout: :mod:`reflex_envs.jobs.record_dataset`."""

import sys

from reflex_envs.jobs.record_dataset import main

if __name__ == "__main__":
    sys.exit(main())
