"""The simulator behind the hardware protocol, in real time (a SimDriver served on 127.0.0.1).

    reflex-robot-server --port 5555
    reflex-robot-server --port 5555 --tactile-noise none --objects box cylinder

Then, in another process: gym.make("ReflexEnvs/GraspHardware-v0", endpoint="tcp://127.0.0.1:5555").
Ports N (state), N+1 (commands), N+2 (control) are bound; --port 0 picks free ones (printed).
Binding another --host needs a shared --key (or $REFLEX_HARDWARE_KEY), or --insecure.
Stops on Ctrl-C, SIGTERM or after --duration seconds.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path
from urllib.parse import urlsplit

from reflex_envs.cli import check_extra, check_output
from reflex_envs.registration import HARDWARE_ENDPOINT
from reflex_envs.sensors import PRESETS
from reflex_envs.sim.objects import FAMILIES, PAPER_FAMILIES

KEY_VARIABLE = "REFLEX_HARDWARE_KEY"
DEFAULT_HOST, DEFAULT_PORT = urlsplit(HARDWARE_ENDPOINT).hostname, urlsplit(HARDWARE_ENDPOINT).port


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--host", default=DEFAULT_HOST, help="interface to bind (default %(default)s)"
    )
    parser.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help="base port N; 0 picks free ports"
    )
    parser.add_argument(
        "--key", default=os.environ.get(KEY_VARIABLE), help=f"shared key (default ${KEY_VARIABLE})"
    )
    parser.add_argument("--insecure", action="store_true", help="allow a non-loopback host, no key")
    parser.add_argument("--tactile-noise", default="paper", choices=sorted(PRESETS))
    parser.add_argument("--objects", nargs="+", default=list(PAPER_FAMILIES), choices=FAMILIES)
    parser.add_argument("--sizes", nargs="+", type=int, help="paper size indices 0-4 (all)")
    parser.add_argument("--pregrasp-error", type=float, default=1.0)
    parser.add_argument("--max-episode-seconds", type=float, default=8.0)
    parser.add_argument(
        "--seed", type=int, help="seed of the first episode (if the client sends none)"
    )
    parser.add_argument(
        "--watchdog-ms", type=float, help="hold without a fresh command (default: the server's)"
    )
    parser.add_argument(
        "--duration", type=float, default=0.0, help="stop after this many s (0: never)"
    )
    parser.add_argument("--json", type=Path, help="write the final status (counters, latency) here")
    args = parser.parse_args(argv)
    check_extra(parser, "hardware", "zmq", "msgspec", purpose="reflex-robot-server")
    check_output(parser, "--json", args.json)
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from reflex_envs.hardware import RobotServer, SimDriver  # the extra is checked

    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    driver = SimDriver(
        objects=tuple(args.objects),
        sizes=args.sizes,
        tactile_noise=args.tactile_noise,
        pregrasp_error=args.pregrasp_error,
        max_episode_seconds=args.max_episode_seconds,
        seed=args.seed,
    )
    try:
        server = RobotServer(
            driver,
            host=args.host,
            port=args.port,
            key=args.key,
            insecure=args.insecure,
            **({} if args.watchdog_ms is None else {"watchdog_s": args.watchdog_ms / 1000}),
        )
    except (ValueError, OSError) as exc:
        driver.close()
        print(f"error: {exc}", file=sys.stderr)
        return 2
    deadline = time.monotonic() + args.duration if args.duration > 0 else float("inf")
    with server:
        keyed = " (shared key required)" if args.key else ""
        print(f"serving the Grasp simulation on {server.endpoint}{keyed}", flush=True)
        try:
            while not stop.wait(0.2) and time.monotonic() < deadline:
                pass
        except KeyboardInterrupt:
            pass
    status = {
        "counters": dict(server.counters),
        "latency_ms": server.latency_summary_ms(),
        "last_error": server.last_error,
    }
    driver.close()
    print(f"stopped: {json.dumps(status['counters'])}", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(status, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
