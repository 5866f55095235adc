"""Import pybullet without its build-time banner on stdout."""

from __future__ import annotations

import os
import sys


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
