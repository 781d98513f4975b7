"""Command-line helpers shared by the scripts in ``scripts/``."""

from __future__ import annotations

import argparse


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
