"""The ``explorer`` command line.

Progress goes to stderr, results to stdout (benchmarks print one JSON line).
Exit codes: 0 success, 2 bad input (one-line reason), 1 internal failure.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any

from explorer.exceptions import ExplorerError, InvalidInputError


def _progress(msg: str) -> None:
    print(f"explorer: {msg}", file=sys.stderr, flush=True)


def _bench(args: argparse.Namespace) -> dict[str, Any]:
    if args.what == "sweep":
        from explorer.bench import bench_sweep

        return bench_sweep(seed=args.seed, progress=_progress)
    if args.what == "memory":
        from explorer.bench import bench_memory

        return bench_memory(progress=_progress)
    if args.what == "sim":
        from sim.bench import run_sim_benchmark

        _progress("stepping the arm and finger against a box")
        return run_sim_benchmark(seed=args.seed)
    raise InvalidInputError(f"unknown benchmark {args.what!r}")


BENCHMARKS = ("sweep", "memory", "sim")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:
        # one line, exit 2 (argparse's default prints the whole usage first)
        print(f"explorer: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for tests and docs)."""
    p = _Parser(prog="explorer", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    b = sub.add_parser("bench", help="run a benchmark and print one JSON line")
    b.add_argument("what", choices=BENCHMARKS)
    b.add_argument("--seed", type=int, default=0)
    b.set_defaults(func=_bench)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``explorer`` console script."""
    args = build_parser().parse_args(argv)
    func: Callable[[argparse.Namespace], dict[str, Any]] = args.func
    try:
        result = func(args)
    except (InvalidInputError, FileNotFoundError) as exc:
        print(f"explorer: error: {exc}", file=sys.stderr)
        return 2
    except ExplorerError as exc:
        print(f"explorer: failed: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("explorer: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal failure: say what, exit 1
        print(f"explorer: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
