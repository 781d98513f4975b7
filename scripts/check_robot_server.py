#!/usr/bin/env python
"""Conformance of a live robot server to the protocol (reflex_envs.hardware.conformance).

    python scripts/check_robot_server.py --endpoint tcp://127.0.0.1:5555 [--key KEY] [--json PATH]

Prints a pass/fail table; exit status 0 when every check passed. It moves the robot: see --help.
"""

from __future__ import annotations

import sys

from reflex_envs.hardware.conformance import main

if __name__ == "__main__":
    sys.exit(main())
