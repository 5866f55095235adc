"""Exceptions raised by :mod:`sim`."""

from __future__ import annotations


class SimError(Exception):
    """Root of every error raised by :mod:`sim`."""


class ObjectSpecError(SimError, ValueError):
    """An object description is invalid: unknown kind, bad size or scale, unreadable file."""


class ObjectPlacementError(SimError, ValueError):
    """An object is placed where it cannot be: into the table or the arm's start pose."""


class CommandError(SimError, ValueError):
    """A control command is malformed (wrong shape, outside joint limits, bad speed)."""


class OptionsError(SimError, ValueError):
    """World options or a noise model hold an impossible value."""
