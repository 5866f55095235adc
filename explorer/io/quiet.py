"""A process's (or a worker's) start without pybullet's banner (this module imports nothing heavy).

A ``spawn`` pool unpickles its initializer before running it, importing the initializer's
module: that module must not import pybullet itself, or the banner is out first.
"""

from __future__ import annotations

import os
import sys


def flush_c_stdio() -> None:
    """Flush the C library's stdio buffers (C code's printf) to where they point now."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except Exception:  # no C library to ask: its buffers go where they go
        pass


def quiet_worker() -> None:
    """Import pybullet with its build-time banner (printed on stderr) discarded.

    Warnings stay as the parent set them (``PYTHONWARNINGS``, which the command line sets).
    """
    if "pybullet" in sys.modules:
        return
    saved = [os.dup(1), os.dup(2)]
    sink = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(sink, 1)
        os.dup2(sink, 2)
        import pybullet  # noqa: F401

        flush_c_stdio()
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, sink):
            os.close(fd)
