"""Command-line forms of the Grasp regime kwargs: ``0.4``, ``0.3:0.6``, ``friction=0.3,0.5``,
the regime flags every job that builds Grasp envs shares (:func:`add_regime_arguments`), and the
``--policy`` / ``--env`` pair of the jobs that run one policy on one env id, and the
``--workers`` / ``--backend`` / ``--ray-address`` flags of the jobs that run cells on a backend."""

from __future__ import annotations

import argparse
from typing import Any

from reflex_envs.benchmarking.backends import BACKENDS
from reflex_envs.cli import check_extra

SWEEP_AXES = ("friction", "mass_scale", "tactile_noise_scale", "disturbance", "pregrasp_error")
"""The env kwargs ``--sweep`` can vary."""
RANGE_AXES = ("friction", "mass_scale")
"""Those that also take a LOW:HIGH range, drawn per episode."""


def parse_regime_value(text: str) -> float | tuple[float, float]:
    """``"0.4"`` -> 0.4; ``"0.3:0.6"`` -> (0.3, 0.6) (argparse type; the env checks bounds)."""
    try:
        if ":" in text:
            low, high = text.split(":")
            return (float(low), float(high))
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or LOW:HIGH, got {text!r}"
        ) from None


def parse_sweep(text: str) -> tuple[str, tuple[Any, ...]]:
    """``"friction=0.3,0.5"`` -> ("friction", (0.3, 0.5)) (argparse type).

    AXIS is one of :data:`SWEEP_AXES` (dashes allowed: ``mass-scale``); values are numbers,
    LOW:HIGH ranges for :data:`RANGE_AXES`, or disturbance names.
    """
    axis, sep, values = text.partition("=")
    axis = axis.strip().replace("-", "_")
    if not sep or axis not in SWEEP_AXES:
        raise argparse.ArgumentTypeError(
            f"expected AXIS=V1,V2,... with AXIS one of {', '.join(SWEEP_AXES)}, got {text!r}"
        )
    items = [v.strip() for v in values.split(",") if v.strip()]
    if not items:
        raise argparse.ArgumentTypeError(f"the sweep over {axis} has no values: {text!r}")
    if axis == "disturbance":
        return axis, tuple(items)
    parsed = tuple(parse_regime_value(v) for v in items)
    if axis not in RANGE_AXES and any(isinstance(v, tuple) for v in parsed):
        raise argparse.ArgumentTypeError(f"{axis} takes numbers only, got {text!r}")
    return axis, parsed


REGIME_FLAGS = ("friction", "mass_scale", "tactile_noise_scale", "disturbance")
"""The env kwargs of :func:`add_regime_arguments`' flags that default to the env id's own."""


def add_regime_arguments(parser: argparse.ArgumentParser) -> None:
    """``--tactile-noise``, ``--pregrasp-error`` and the regime flags ``--friction``,
    ``--mass-scale``, ``--tactile-noise-scale``, ``--disturbance`` (see :func:`regime_kwargs`)."""
    from reflex_envs.sensors import PRESETS

    parser.add_argument(
        "--tactile-noise", default="paper", choices=sorted(PRESETS), help="sensor noise preset"
    )
    parser.add_argument("--pregrasp-error", type=float, default=1.0, help="0: perfect pre-grasp")
    parser.add_argument("--friction", type=parse_regime_value,
                        help="fingertip-object sliding friction: a number or LOW:HIGH "
                             "(default: the env id's, 1.0 for most)")  # fmt: skip
    parser.add_argument("--mass-scale", type=parse_regime_value,
                        help="object mass (and inertia) factor: a number or LOW:HIGH")
    parser.add_argument("--tactile-noise-scale", type=float,
                        help="factor on the noise preset's magnitudes (0: ideal sensor)")
    parser.add_argument("--disturbance", choices=("none", "shake", "wrench"),
                        help="after the lift test's hold")


def regime_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """The ``gym.make`` kwargs of :func:`add_regime_arguments`' flags: the noise preset and the
    pre-grasp error always, the regime flags only where set (else each env id keeps its own)."""
    kwargs: dict[str, Any] = {
        "tactile_noise": args.tactile_noise, "pregrasp_error": args.pregrasp_error
    }  # fmt: skip
    kwargs.update({k: getattr(args, k) for k in REGIME_FLAGS if getattr(args, k) is not None})
    return kwargs


def add_policy_and_env_arguments(parser: argparse.ArgumentParser, default_env: str) -> None:
    """``--policy`` (a benchmark spec, default cfgd) and ``--env`` (a simulated Grasp id)."""
    from reflex_envs.benchmarking.policy_specs import valid_specs
    from reflex_envs.registration import grasp_env_ids

    parser.add_argument("--policy", default="cfgd", help=f"one of: {', '.join(valid_specs())}")
    parser.add_argument("--env", default=default_env, help=f"one of: {', '.join(grasp_env_ids())}")


def add_backend_arguments(parser: argparse.ArgumentParser) -> None:
    """``--workers``, ``--backend`` and ``--ray-address`` (check with
    :func:`check_backend_arguments`)."""
    parser.add_argument(
        "--workers", type=int, default=1,
        help="cells run at a time (capped at the CPUs of the machine or the Ray cluster)",
    )  # fmt: skip
    parser.add_argument(
        "--backend", default="local", choices=BACKENDS,
        help="local: this process or a process pool; ray: one Ray task per cell",
    )  # fmt: skip
    parser.add_argument(
        "--ray-address", metavar="ADDR",
        help="Ray instance to join: HOST:PORT, or auto (the running cluster of this node); "
        "unset: the one RAY_ADDRESS names, else a new local one for the run",
    )  # fmt: skip


def check_backend_arguments(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exit with a usage error for ``--ray-address`` without the Ray backend, or the Ray backend
    without its extra."""
    if args.ray_address and args.backend != "ray":
        parser.error("--ray-address needs --backend ray")
    if args.backend == "ray":
        check_extra(parser, "ray", "ray", purpose="--backend ray")
