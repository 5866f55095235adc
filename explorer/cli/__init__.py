"""The ``explorer`` command line."""

from explorer.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
