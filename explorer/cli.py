"""The ``explorer`` command line."""

from __future__ import annotations

import sys


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``explorer`` console script."""
    del argv
    print("explorer: not implemented yet", file=sys.stderr)
    return 1
