"""Import pybullet without its build-time banner on stdout."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager


def import_pybullet_quietly() -> None:
    """Import pybullet with its banner ("pybullet build time: ...") sent to stderr.

    pybullet's C code prints the banner on file descriptor 1 when it is first
    imported; programs whose stdout carries results (one JSON line) call this
    before anything else imports pybullet.
    """
    if "pybullet" in sys.modules:
        return
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        import pybullet  # noqa: F401
    finally:
        os.dup2(saved, 1)
        os.close(saved)


@contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send file descriptor 1 to stderr inside the block.

    pybullet's C code prints some messages (e.g. "Constraint Solver: MLCP + Dantzig")
    on it, which would otherwise land in a JSON result.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
