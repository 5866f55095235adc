"""The ``explorer`` command line.

Progress goes to stderr, results to stdout (benchmarks print one JSON line).
Exit codes: 0 success, 2 bad input (one-line reason), 1 internal failure.
"""

from __future__ import annotations

import faulthandler
import signal
import sys
from collections.abc import Sequence

from explorer.cli.parser import build_parser
from explorer.exceptions import ExplorerError, InvalidInputError, MapFormatError
from sim.quiet import import_pybullet_quietly


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``explorer`` console script."""
    if hasattr(signal, "SIGUSR1") and sys.__stderr__ is not None:
        try:  # `kill -USR1 PID` prints every thread's stack to the real stderr
            faulthandler.register(signal.SIGUSR1, file=sys.__stderr__, all_threads=True)
        except (OSError, ValueError):  # no file descriptor behind stderr: go without
            pass
    import_pybullet_quietly()
    from planners.exceptions import CostSpecError
    from planners.exceptions import OptionsError as PlannerOptionsError
    from planners.plugins import UnknownPluginError
    from sim.exceptions import ObjectPlacementError, ObjectSpecError

    bad_input = (
        InvalidInputError,
        MapFormatError,
        ObjectSpecError,
        ObjectPlacementError,
        UnknownPluginError,
        CostSpecError,
        PlannerOptionsError,
    )

    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # bad flags (2) or --help (0)
        return int(exc.code or 0)
    try:
        return int(args.func(args))
    except bad_input as exc:
        print(f"explorer: error: {exc}", file=sys.stderr)
        return 2
    except ExplorerError as exc:
        print(f"explorer: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(
            "explorer: interrupted; no files were written for the unfinished run", file=sys.stderr
        )
        return 130
    except Exception as exc:  # an internal failure: say what, exit 1
        print(f"explorer: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1

