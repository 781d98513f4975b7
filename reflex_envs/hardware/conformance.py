"""Conformance of a live robot server to the protocol of docs/hardware.md.

    reflex-check-robot-server --endpoint tcp://127.0.0.1:5555 [--key KEY] [--json PATH]

Exercises the server as the spec says it must behave and prints a pass/fail table: handshake,
state rate and jitter, reset and enable, commands, the watchdog hold, NaN / ill-typed /
out-of-range commands and clamping, stale, replayed, foreign-session and non-controller
commands, the e-stop latch and enable, replayed and foreign requests, a displaced controller, a
10 kHz command flood, oversized and malformed frames on both channels, and (keyed) frames with a
bad tag. Exit status 0: every check passed; 1: a check failed; 2: no server answered.

It MOVES THE ROBOT: a reset, slow motion of the last joint (10 % of its velocity limit, toward
the middle of its range), three periods at its velocity limit, a flood of zero-velocity
commands. Run it against a robot only where those motions are safe, e-stop at hand.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import asdict
from pathlib import Path

from reflex_envs.hardware.conformance_checks import Check, Conformance
from reflex_envs.hardware.transport import DEFAULT_ENDPOINT

KEY_VARIABLE = "REFLEX_HARDWARE_KEY"


def table(checks: list[Check]) -> str:
    """The checks as a fixed-width pass/fail table."""
    width = max(len(c.name) for c in checks)
    lines = [f"{'check':<{width}}  result  detail"]
    for c in checks:
        result = {True: "PASS", False: "FAIL", None: "n/a"}[c.passed]
        lines.append(f"{c.name:<{width}}  {result:<6}  {c.detail}")
    failed = sum(c.passed is False for c in checks)
    passed = sum(c.passed is True for c in checks)
    lines.append(f"{passed} passed, {failed} failed, {len(checks) - passed - failed} n/a")
    return "\n".join(lines)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    first, rest = __doc__.split("\n\n", 1)
    parser = argparse.ArgumentParser(
        description=first, epilog=rest, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--endpoint", default=DEFAULT_ENDPOINT, help="tcp://HOST:N of the server")
    parser.add_argument(
        "--key", default=os.environ.get(KEY_VARIABLE), help=f"shared key (default ${KEY_VARIABLE})"
    )
    parser.add_argument("--json", type=Path, help="write the checks here")
    parser.add_argument("--flood-hz", type=float, default=10_000.0, help="command flood rate")
    parser.add_argument("--flood-seconds", type=float, default=1.0, help="command flood length")
    parser.add_argument("--timeout", type=float, default=1.0, help="longest wait for a reply [s]")
    parser.add_argument(
        "--slack-ms",
        type=float,
        default=0.0,
        help="added to every timing limit on a loaded host: state interval p99, watchdog, flood "
        "delay (and a tenth of it to the state rate's mean interval)",
    )
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Run the checks, print the table (and write --json); 0 pass, 1 fail, 2 no server."""
    args = parse_args(argv)
    checker = Conformance(
        args.endpoint, args.key, args.flood_hz, args.flood_seconds, args.timeout, args.slack_ms
    )
    checks = checker.run()
    slack = f", timing limits + {args.slack_ms:g} ms" if args.slack_ms else ""
    print(f"robot server {args.endpoint} ({'keyed' if args.key else 'no key'}{slack})")
    print(table(checks))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        report = {
            "endpoint": args.endpoint,
            "keyed": args.key is not None,
            "passed": all(c.passed is not False for c in checks),
            "checks": [asdict(c) for c in checks],
        }
        args.json.write_text(json.dumps(report, indent=2))
    if checks and checks[0].detail.startswith("error: no reply"):
        return 2
    return 0 if all(c.passed is not False for c in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
