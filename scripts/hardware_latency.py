#!/usr/bin/env python
"""Loopback state-to-command latency of the hardware path beside a bare pyzmq round trip.

    python scripts/hardware_latency.py --seconds 10 --busy 0 1

One markdown row per path and number of busy processes (each spins on a core while measured):
reflex_envs.hardware.latency.measure_loopback_latency and measure_zmq_round_trip.
"""

from __future__ import annotations

import sys

from reflex_envs.hardware.latency import main

if __name__ == "__main__":
    sys.exit(main())
