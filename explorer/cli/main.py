"""The ``explorer`` command line: its one error boundary.

Progress goes to stderr, results to stdout (benchmarks print one JSON line).
Exit codes: 0 success, 2 bad input (one line on stderr, nothing written), 1 internal
failure (one line; the traceback too under ``--debug``), 130 SIGINT and 143 SIGTERM (the
output folder as it was). Third-party banners, C-level output on file descriptor 1 and
warnings are silenced unless ``--debug``.
"""

from __future__ import annotations

import contextlib
import faulthandler
import io
import os
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Iterator, Sequence

from explorer.cli.interrupts import Terminated
from explorer.cli.parser import build_parser, one_line
from explorer.exceptions import ExplorerError, InvalidInputError, MapFormatError
from explorer.io.quiet import flush_c_stdio


def _say(kind: str, msg: str) -> None:
    sys.stderr.write(f"explorer: {kind}: {one_line(msg)}\n")
    sys.stderr.flush()


@contextlib.contextmanager
def _quiet(debug: bool) -> Iterator[None]:
    """Silence warnings and C-level stdout; Python's ``print`` still reaches stdout."""
    with warnings.catch_warnings():
        if not debug:
            warnings.simplefilter("ignore")
            os.environ.setdefault("PYTHONWARNINGS", "ignore")  # worker processes too
        real = sys.stdout is sys.__stdout__ and _fd(sys.stdout) == 1
        if not real:  # called in-process with stdout captured: leave the descriptors alone
            yield
            return
        sys.stdout.flush()
        saved = os.dup(1)
        sink = os.open(os.devnull, os.O_WRONLY) if not debug else os.dup(2)
        os.dup2(sink, 1)
        os.close(sink)
        stdout = sys.stdout
        sys.stdout = io.TextIOWrapper(
            os.fdopen(os.dup(saved), "wb", buffering=0), encoding=stdout.encoding,
            errors="backslashreplace", line_buffering=True, write_through=True,
        )  # fmt: skip
        try:
            yield
        finally:
            with contextlib.suppress(OSError, ValueError):
                sys.stdout.flush()
            flush_c_stdio()  # C code's buffered output goes where fd 1 pointed meanwhile
            sys.stdout.close()
            sys.stdout = stdout
            os.dup2(saved, 1)
            os.close(saved)


def _fd(stream: object) -> int:
    try:
        return int(stream.fileno())  # type: ignore[attr-defined]
    except (AttributeError, OSError, ValueError):
        return -1


def _on_sigterm(signum: int, frame: object) -> None:
    raise Terminated


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``explorer`` console script."""
    raw = list(sys.argv[1:] if argv is None else argv)
    from explorer.io.safe_write import COMMITTED

    COMMITTED.clear()
    debug = "--debug" in raw or os.environ.get("EXPLORER_DEBUG") == "1"
    if hasattr(signal, "SIGUSR1") and sys.__stderr__ is not None:
        try:  # `kill -USR1 PID` prints every thread's stack to the real stderr
            faulthandler.register(signal.SIGUSR1, file=sys.__stderr__, all_threads=True)
        except (OSError, ValueError, io.UnsupportedOperation):  # no descriptor: go without
            pass
    if not debug:  # e.g. a zip writer cut short by an interrupt, closing itself when collected
        sys.unraisablehook = lambda unraisable: None
    main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if main_thread else None
    try:
        with _quiet(debug):
            return _main(raw, debug)
    except KeyboardInterrupt as exc:  # before or after the command's own handler
        return _interrupted(exc)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _interrupted(exc: BaseException) -> int:
    from explorer.io.safe_write import COMMITTED

    name, code = ("SIGTERM", 143) if isinstance(exc, Terminated) else ("SIGINT", 130)
    if COMMITTED:
        _say("interrupted", f"{name} after {len(COMMITTED)} files were written (last: "
             f"{COMMITTED[-1]}); a batch resumes from the episodes it finished")
    else:
        _say("interrupted", f"{name}; nothing was written, the output folder is as it was")
    return code


def bad_input_errors() -> tuple[type[BaseException], ...]:
    """The exceptions that are bad input (exit 2): the user's to fix, said in one line."""
    from planners.exceptions import CostSpecError
    from planners.exceptions import OptionsError as PlannerOptionsError
    from planners.plugins import UnknownPluginError
    from sim.exceptions import ObjectPlacementError, ObjectSpecError

    return (InvalidInputError, MapFormatError, ObjectSpecError, ObjectPlacementError,
            UnknownPluginError, CostSpecError, PlannerOptionsError)


def _main(argv: list[str], debug: bool) -> int:
    if not debug:
        from explorer.io.quiet import quiet_worker

        quiet_worker()  # pybullet's banner discarded
    bad_input = bad_input_errors()
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as exc:  # bad flags (2) or --help (0)
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    try:
        return int(args.func(args))
    except bad_input as exc:
        _say("error", str(exc))
        return 2
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    except SystemExit as exc:  # a plug-in ending the process mid-run is a failure of the run
        _debug(debug)
        _say("failed", f"the run called sys.exit({exc.code!r}) before it finished (a plug-in?); "
             "no files were written")
        return 1
    except MemoryError:
        _debug(debug)
        _say("failed", "out of memory")
        return 1
    except ExplorerError as exc:
        _debug(debug)
        _say("failed", str(exc))
        return 1
    except Exception as exc:  # an internal failure: say what, exit 1
        cause = _interrupt_behind(exc)
        if cause is not None:  # cleanup code that failed on its way out of an interrupt
            _debug(debug)
            return _interrupted(cause)
        _debug(debug)
        hint = "" if debug else " (rerun with --debug for the traceback)"
        _say("internal error", f"{type(exc).__name__}: {exc}{hint}")
        return 1


def _interrupt_behind(exc: BaseException) -> BaseException | None:
    """The KeyboardInterrupt (or SIGTERM) that ``exc`` was raised while handling, if any."""
    seen = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


def _debug(debug: bool) -> None:
    if debug:
        traceback.print_exc(file=sys.stderr)
