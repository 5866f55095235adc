"""The cost-function plug-in interface: a density over states, evaluated for a batch at once.

A cost function returns, for each state of a batch, a **cost density** ``c(q) >= 0`` per
unit of joint-space path length [1/rad]; the cost of a motion is the integral
``int c(q(s)) ds`` along it (``s``: Euclidean arc length in joint space [rad]), so
``path_length`` is the density 1 and a *reward* is a density that drops towards 0
where the motion does what we want. Densities stay non-negative: that keeps costs
additive and monotone, which RRT*, BIT* and AORRTC need for their guarantees.

One batch holds the states that sample one motion; the geometry every cost needs
(joint frames, the distal link's volume samples, the rigid spheres' clearances) is
computed once per batch, lazily, in :class:`StateBatch`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.exceptions import CostValueError, OptionsError
from planners.geometry import ArmGeometry
from planners.map_view import MapSnapshot
from planners.validity import ValidityChecker


@dataclass(frozen=True, eq=False)
class CostContext:
    """What a cost function may look at during one query (read-only).

    Attributes:
        geometry: the arm's batched kinematics and covers.
        snapshot: the map of this query.
        checker: the validity checker (its distance fields are shared with costs).
        frontier: boolean grid of frontier voxels (Unexplored next to Empty).
    """

    geometry: ArmGeometry
    snapshot: MapSnapshot
    checker: ValidityChecker
    frontier: NDArray[np.bool_]

    @classmethod
    def of(cls, checker: ValidityChecker) -> CostContext:
        """The context of a checker's query."""
        f = checker.snapshot.frontier_mask()
        f.setflags(write=False)
        return cls(checker.geometry, checker.snapshot, checker, f)


def positive_option(name: str, value: float, unit: str = "") -> float:
    """``value`` as a float, checked ``> 0`` (NaN refused): a cost's argument.

    Args:
        name: the argument's name, for the error.
        value: the value given.
        unit: its unit for the error, e.g. ``"[m]"``.

    Raises:
        OptionsError: ``value`` is not a number > 0 (carries ``name`` and ``value``).
    """
    if not value > 0.0:
        raise OptionsError(name, value, f"a number > 0 {unit}".rstrip())
    return float(value)


class StateBatch:
    """States (n, 7) [rad] with their geometry computed on first use.

    Args:
        q: arm configurations (n, 7) [rad].
        context: the query's context.
    """

    def __init__(self, q: NDArray[np.float64], context: CostContext) -> None:
        self.q = np.asarray(q, dtype=np.float64).reshape(-1, 7)
        self.context = context

    def __len__(self) -> int:
        return len(self.q)

    @cached_property
    def frames(self) -> NDArray[np.float64]:
        """Joint frames (n, 8, 4, 4)."""
        return self.context.geometry.joint_frames(self.q)

    @cached_property
    def distal_points(self) -> NDArray[np.float64]:
        """World positions (n, p, 3) [m] of the distal link's volume samples."""
        return self.context.geometry.distal_points(self.frames)

    @cached_property
    def distal_voxels(self) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        """Voxel indices (n, p, 3) of the distal samples and whether each is in the grid."""
        snap = self.context.snapshot
        ijk = np.floor((self.distal_points - snap.origin) / snap.resolution).astype(np.int64)
        inside = np.all((ijk >= 0) & (ijk < np.array(snap.shape)), axis=-1)
        return ijk, inside

    def distal_count(self, mask: NDArray[np.bool_]) -> NDArray[np.float64]:
        """How many distal samples of each state lie in voxels where ``mask`` is True (n,)."""
        ijk, inside = self.distal_voxels
        c = np.where(inside[..., None], ijk, 0)
        hit = mask[c[..., 0], c[..., 1], c[..., 2]] & inside
        return hit.sum(axis=1).astype(np.float64)

    @cached_property
    def rigid_clearance(self) -> NDArray[np.float64]:
        """Lower bound [m] (n, m) on each rigid sphere's gap to non-Empty target voxels."""
        g = self.context.geometry
        lb = self.context.checker.rigid_field.lower_bound(g.rigid.world(self.frames))
        return lb - g.rigid.radius


class CostFunction(ABC):
    """A cost density over arm configurations; subclasses set :attr:`name`.

    Subclasses implement :meth:`density`; they may override :meth:`bind` to
    precompute per-query data, and set :attr:`lower_bound` when the density is
    known to stay above a positive value (it makes the planners' heuristics sharper).
    """

    #: registry name, e.g. ``"path_length"``
    name: ClassVar[str] = ""
    #: a value the density never goes below [1/rad]
    lower_bound: ClassVar[float] = 0.0

    @property
    def constant_density(self) -> float | None:
        """The density when it is the same everywhere (motion costs skip sampling), else None."""
        return None

    def bind(self, context: CostContext) -> None:
        """Attach the query's context (called once per query, before any density)."""
        self.context = context

    @abstractmethod
    def density(self, batch: StateBatch) -> NDArray[np.float64]:
        """Cost density (n,) [1/rad] of each state of ``batch``; finite and >= 0."""

    def checked_density(self, batch: StateBatch) -> NDArray[np.float64]:
        """:meth:`density`, validated.

        Raises:
            CostValueError: a value is NaN, infinite or negative (names this cost).
        """
        d = np.asarray(self.density(batch), dtype=np.float64).reshape(-1)
        if d.shape != (len(batch),):
            raise CostValueError(self.name or type(self).__name__, float("nan"), batch.q[0])
        bad = ~np.isfinite(d) | (d < 0.0)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise CostValueError(self.name or type(self).__name__, float(d[i]), batch.q[i])
        return d

    def describe(self) -> str:
        """Short human-readable description (for logs and ``episode.json``)."""
        return self.name or type(self).__name__
