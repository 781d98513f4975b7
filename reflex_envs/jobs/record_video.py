"""Record one episode of any policy on any env id to an MP4 or GIF (by the extension of --out).

Frames are taken every 1/--fps s of simulated time, so the video plays in real time. MP4 needs
imageio-ffmpeg; without it an .mp4 request is written as a GIF beside it (with a warning).
Policy specs as in reflex-benchmark: vanilla, pgd, cfgd, PATH.zip, ALGO:PATH.zip,
MODULE:ATTR, or a model name of ``policies.learned``.

    reflex-record-video                                  # cfgd on Grasp-v0, seed 0
    reflex-record-video --policy pgd --env ReflexEnvs/GraspBox-v0 --seed 3 \\
        --out videos/pgd_box.gif --fps 25 --width 480 --height 360
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from reflex_envs.benchmarking import PolicySpecError, resolve_policy
from reflex_envs.benchmarking.regime_args import add_policy_and_env_arguments
from reflex_envs.cli import check_env_ids, check_extra, check_output, docstring_parser
from reflex_envs.extras import MissingExtraError
from reflex_envs.registration import grasp_env_ids
from reflex_envs.rendering import RenderingUnavailableError, check_offscreen_rendering
from reflex_envs.sensors import PRESETS


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = docstring_parser(__doc__)
    add_policy_and_env_arguments(parser, "ReflexEnvs/Grasp-v0")
    parser.add_argument("--seed", type=int, default=0, help="episode seed")
    parser.add_argument("--out", type=Path, default=Path("episode.mp4"), help="an .mp4 or .gif")
    parser.add_argument("--fps", type=float, default=25.0, help="frames per second (real time)")
    parser.add_argument("--width", type=int, default=640, help="frame width [px]")
    parser.add_argument("--height", type=int, default=480, help="frame height [px]")
    parser.add_argument(
        "--tactile-noise", default="paper", choices=sorted(PRESETS), help="sensor noise preset"
    )
    parser.add_argument("--pregrasp-error", type=float, default=1.0, help="0: perfect pre-grasp")
    parser.add_argument("--smoke", action="store_true", help="tiny frames at a low frame rate")
    args = parser.parse_args(argv)
    check_extra(parser, "plots", "imageio", purpose="reflex-record-video")
    from reflex_envs.benchmarking.frames import VIDEO_FORMATS  # needs imageio

    if args.out.suffix.lower() not in VIDEO_FORMATS:
        parser.error(f"--out must end in one of {', '.join(VIDEO_FORMATS)}, got {args.out}")
    check_output(parser, "--out", args.out)
    check_env_ids(parser, "--env", [args.env], grasp_env_ids())
    try:
        check_offscreen_rendering()
    except RenderingUnavailableError as exc:
        parser.error(str(exc))
    if args.fps <= 0 or args.width < 16 or args.height < 16:
        parser.error("--fps must be > 0 and --width, --height at least 16")
    if args.smoke:
        args.width, args.height, args.fps = 192, 144, 10.0
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    from reflex_envs.benchmarking.frames import record_frames, write_video  # needs imageio

    try:
        resolve_policy(args.policy)  # fail before rendering anything
    except (PolicySpecError, MissingExtraError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    env_kwargs = {"tactile_noise": args.tactile_noise, "pregrasp_error": args.pregrasp_error}
    frames = record_frames(args.env, args.policy, args.seed, args.fps, env_kwargs,
                           args.width, args.height)  # fmt: skip
    path = write_video(frames, args.out, args.fps)
    print(f"{path}: {len(frames)} frames at {args.fps:g} fps ({args.policy} on {args.env})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
