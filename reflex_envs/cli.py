"""Command-line helpers shared by the jobs (:mod:`reflex_envs.jobs`) and scripts: the docstring
parser, the checks every job makes before its first episode (extras, output paths, env ids), and
the seed ranges of the scripts that read benchmark JSON."""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from reflex_envs.extras import MissingExtraError, require_extra


class DocstringHelpFormatter(
    argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter
):
    """The docstring's layout kept, every option's default shown."""


def docstring_parser(doc: str) -> argparse.ArgumentParser:
    """A parser whose description is the first paragraph of ``doc`` (a script's ``__doc__``)
    and whose epilog is the rest, layout kept, with every option's default in ``--help``."""
    first, *rest = doc.split("\n\n")
    return argparse.ArgumentParser(
        description=first, epilog="\n\n".join(rest), formatter_class=DocstringHelpFormatter
    )


def check_extra(
    parser: argparse.ArgumentParser, extra: str, *modules: str, purpose: str
) -> None:
    """``parser.error`` (exit 2) naming the extra to install if one of ``modules`` is missing."""
    try:
        require_extra(extra, *modules, purpose=purpose)
    except MissingExtraError as exc:
        parser.error(str(exc))


def unwritable_reason(path: Path, directory: bool = False) -> str | None:
    """Why the file (or, with ``directory``, the folder) ``path`` cannot be written, or None.

    Nothing is created: the nearest existing folder on the way must be a writable folder."""
    if path.exists() and path.is_dir() != directory:
        return f"{path} exists and is {'not ' if directory else ''}a folder"
    if path.exists():
        return None if os.access(path, os.W_OK) else f"{path} is not writable"
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"{ancestor} is not a folder"
    if not os.access(ancestor, os.W_OK | os.X_OK):
        return f"cannot create {path}: {ancestor} is not writable"
    return None


def check_output(
    parser: argparse.ArgumentParser, option: str, path: Path | None, directory: bool = False
) -> None:
    """``parser.error`` if the output ``path`` of ``option`` (None: not asked for) is unwritable."""
    reason = None if path is None else unwritable_reason(path, directory)
    if reason:
        parser.error(f"{option} {path}: {reason}")


def check_env_ids(
    parser: argparse.ArgumentParser, option: str, env_ids: Iterable[str], valid: Iterable[str]
) -> None:
    """``parser.error`` listing the ``valid`` ids if any of ``env_ids`` is not one of them."""
    valid = list(valid)
    unknown = [e for e in env_ids if e not in valid]
    if unknown:
        parser.error(f"{option}: unsupported env ids {unknown}; valid: {', '.join(valid)}")


SEED_RANGES = "FIRST-LAST,..."
"""The metavar of a ``--seeds`` option parsed by :func:`seed_ranges`."""


@dataclass(frozen=True)
class SeedRanges:
    """Seeds as inclusive ``(first, last)`` ranges; membership is tested without listing them."""

    ranges: tuple[tuple[int, int], ...]

    def __contains__(self, seed: int) -> bool:
        return any(first <= seed <= last for first, last in self.ranges)


def seed_ranges(text: str) -> SeedRanges:
    """The seeds of ``FIRST-LAST[,FIRST-LAST...]``, each range inclusive (``SEED`` alone is one
    seed; ``FIRST:LAST`` reads as ``FIRST-LAST``): an argparse ``type`` whose error names the
    part that is no range."""
    ranges = []
    for part in text.split(","):
        first, dash, last = part.strip().replace(":", "-").partition("-")
        last = last if dash else first
        if not (first.isdigit() and last.isdigit()) or int(first) > int(last):
            raise argparse.ArgumentTypeError(
                f"{part!r} is no seed range: give {SEED_RANGES} (non-negative integers, "
                f"FIRST <= LAST), got {text!r}"
            )
        ranges.append((int(first), int(last)))
    return SeedRanges(tuple(ranges))
