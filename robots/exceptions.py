"""Exceptions raised by :mod:`robots`."""

from __future__ import annotations


class RobotsError(Exception):
    """Root of every error raised by :mod:`robots`."""


class InvalidShapeError(RobotsError, ValueError):
    """A shape was given dimensions or data that do not describe a solid."""


class InvalidPoseError(RobotsError, ValueError):
    """A pose is not a finite rigid transform (orthonormal rotation, det = +1)."""


class KinematicsError(RobotsError):
    """A kinematic query failed (bad configuration, unreachable target, ...)."""
