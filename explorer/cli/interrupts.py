"""SIGINT and SIGTERM as exceptions, remembered so that code swallowing them cannot lose them."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Python runs, as SIGINT raises KeyboardInterrupt."""


def raise_for(signum: int) -> None:
    """Raise the exception that stands for signal ``signum``."""
    raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt


@contextlib.contextmanager
def interrupts_raise() -> Iterator[Callable[[], None]]:
    """SIGINT raises KeyboardInterrupt, SIGTERM :class:`Terminated`, inside the block.

    Yields ``check()``, which raises again a signal that came (for a loop's progress
    callback: a JIT compiling at that moment may have swallowed the first raise).
    Outside the main thread, only ``check`` is given (signals go to the main thread).
    """
    seen: list[int] = []

    def handler(signum: int, frame: object) -> None:
        seen.append(signum)
        raise_for(signum)

    def check() -> None:
        if seen:
            raise_for(seen[0])

    if threading.current_thread() is not threading.main_thread():
        yield check
        return
    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield check
    finally:
        for s, h in old.items():
            signal.signal(s, h)
