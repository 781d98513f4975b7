#!/usr/bin/env python
"""``reflex-record-video`` from a checkout: :mod:`reflex_envs.jobs.record_video`."""

import sys

from reflex_envs.jobs.record_video import main

if __name__ == "__main__":
    sys.exit(main())
