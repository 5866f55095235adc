"""Exceptions raised by :mod:`explorer`; every one derives from :class:`ExplorerError`."""

from __future__ import annotations

from collections.abc import Sequence

from planners.plugins import PluginCheckError, UnknownPluginError


class ExplorerError(Exception):
    """Root of every error raised by :mod:`explorer`."""


class InvalidInputError(ExplorerError, ValueError):
    """An argument is out of its domain (NaN, non-positive, wrong shape, ...)."""


class TargetVolumeError(InvalidInputError):
    """A target volume that cannot be discretized or held in memory."""


class MapFormatError(ExplorerError):
    """A map file is corrupt, of another schema, or holds data we refuse to load."""


class UnknownStrategyError(InvalidInputError, UnknownPluginError):
    """No strategy answers to a name, ``module:Class`` or entry point.

    The message lists the available names and the closest one, as for planners
    and cost functions (:class:`planners.plugins.UnknownPluginError`).
    """

    def __init__(self, name: str, available: Sequence[str], hint: str = "") -> None:
        UnknownPluginError.__init__(self, "strategy", name, available, hint)


class StrategyCheckError(ExplorerError, PluginCheckError):
    """A strategy failed :func:`explorer.strategies.check_strategy` (every problem listed)."""


class ResetNeededError(ExplorerError, RuntimeError):
    """An environment was stepped before ``reset`` (or after ``close``)."""
