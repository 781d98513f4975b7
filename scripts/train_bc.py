#!/usr/bin/env python
"""``reflex-train-bc`` from a checkout: :mod:`reflex_envs.training.bc_cli`."""

import sys

from reflex_envs.training.bc_cli import main

if __name__ == "__main__":
    sys.exit(main())
