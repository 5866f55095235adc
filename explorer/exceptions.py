"""Exceptions raised by :mod:`explorer`; every one derives from :class:`ExplorerError`."""

from __future__ import annotations


class ExplorerError(Exception):
    """Root of every error raised by :mod:`explorer`."""


class InvalidInputError(ExplorerError, ValueError):
    """An argument is out of its domain (NaN, non-positive, wrong shape, ...)."""


class TargetVolumeError(InvalidInputError):
    """A target volume that cannot be discretized or held in memory."""


class MapFormatError(ExplorerError):
    """A map file is corrupt, of another schema, or holds data we refuse to load."""
