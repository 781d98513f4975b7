#!/usr/bin/env python
"""The joint table of docs/hardware.md (names, limits, velocity limits, effort, home) from the MJCF.

    python scripts/hardware_joint_table.py            # print it
    python scripts/hardware_joint_table.py --write    # replace the table in docs/hardware.md
    python scripts/hardware_joint_table.py --check    # exit 1 if the doc's table differs
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from reflex_envs.hardware.joint_table import documented_block, joint_table_markdown, replace_block

DOC = Path(__file__).resolve().parents[1] / "docs" / "hardware.md"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    action = parser.add_mutually_exclusive_group()
    action.add_argument("--write", action="store_true", help=f"rewrite the table in {DOC.name}")
    action.add_argument("--check", action="store_true", help="exit 1 if the doc's table differs")
    parser.add_argument("--doc", type=Path, default=DOC, help="the markdown file (%(default)s)")
    args = parser.parse_args(argv)
    table = joint_table_markdown()
    if args.write:
        args.doc.write_text(replace_block(args.doc.read_text(), table))
    elif args.check:
        if documented_block(args.doc.read_text()) != table:
            print(f"{args.doc}: joint table differs from the MJCF; run --write", file=sys.stderr)
            return 1
    else:
        print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
