"""How the planners see the voxel map: a small protocol and a frozen per-query snapshot.

:mod:`planners` never imports :mod:`explorer`. Any object with the five members
of :class:`MapView` can be planned against; explorer's ``VoxelMap`` satisfies it
through an adapter. Voxel ``(i, j, k)`` has its centre at ``origin + (i + 0.5,
j + 0.5, k + 0.5) * resolution`` (the ``map.npz`` convention) and the grid is
the target volume: points outside it are Unexplored by definition, but rigid
links may go there (the target volume is where the object is).

States: 0 Unexplored, 1 Empty, 2 PossibleContact, 3 Contact.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.exceptions import MapViewError

UNEXPLORED = 0
EMPTY = 1
POSSIBLE_CONTACT = 2
CONTACT = 3


@runtime_checkable
class MapView(Protocol):
    """The voxel map as the planners need it (read-only)."""

    @property
    def resolution(self) -> float:
        """Voxel edge [m]."""
        ...

    @property
    def origin(self) -> NDArray[np.float64]:
        """World coordinates [m] of the outer corner of voxel (0, 0, 0), shape (3,)."""
        ...

    @property
    def shape(self) -> tuple[int, int, int]:
        """Voxels along x, y, z of the target volume."""
        ...

    def dense_states(self) -> NDArray[np.uint8]:
        """States of every voxel of the target volume, shape ``shape``."""
        ...

    def open_set_points(self) -> NDArray[np.float64]:
        """Centres [m] (n, 3) of the voxels of every open (still narrowable) contact set."""
        ...


def _frozen(a: NDArray) -> NDArray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class MapSnapshot:
    """The map frozen for one planning query (arrays are read-only copies).

    Attributes:
        origin: corner [m] of voxel (0, 0, 0), shape (3,).
        resolution: voxel edge [m].
        states: dense voxel states, shape (nx, ny, nz).
        open_mask: True at voxels of open contact sets (from ``open_set_points``).
    """

    origin: NDArray[np.float64]
    resolution: float
    states: NDArray[np.uint8]
    open_mask: NDArray[np.bool_]

    @classmethod
    def of(cls, view: MapView) -> MapSnapshot:
        """Copy what a query needs out of ``view``.

        Raises:
            MapViewError: non-positive resolution, a non-finite origin, states of the
                wrong shape or values above 3.
        """
        res = float(view.resolution)
        if not np.isfinite(res) or res <= 0.0:
            raise MapViewError(f"resolution must be a positive length [m], got {res!r}")
        origin = np.array(view.origin, dtype=np.float64).reshape(-1)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise MapViewError(f"origin must be 3 finite coordinates [m], got {origin!r}")
        shape = tuple(int(n) for n in view.shape)
        states = np.array(view.dense_states(), dtype=np.uint8, copy=True)
        if len(shape) != 3 or min(shape) < 1 or states.shape != shape:
            raise MapViewError(f"dense_states() has shape {states.shape}, shape says {shape}")
        if states.size and int(states.max()) > CONTACT:
            raise MapViewError(f"voxel states must be 0..3, found {int(states.max())}")
        open_mask = np.zeros(shape, dtype=bool)
        pts = np.asarray(view.open_set_points(), dtype=np.float64).reshape(-1, 3)
        if len(pts):
            ijk = np.floor((pts - origin) / res).astype(np.int64)
            ok = np.all((ijk >= 0) & (ijk < np.array(shape)), axis=1)
            open_mask[tuple(ijk[ok].T)] = True
        return cls(_frozen(origin), res, _frozen(states), _frozen(open_mask))

    @property
    def shape(self) -> tuple[int, int, int]:
        """Voxels along x, y, z."""
        s = self.states.shape
        return (int(s[0]), int(s[1]), int(s[2]))

    @property
    def upper(self) -> NDArray[np.float64]:
        """Far corner [m] of the target volume."""
        return self.origin + np.array(self.shape) * self.resolution

    def index_of(self, points: ArrayLike) -> NDArray[np.int64]:
        """Voxel index (n, 3) holding each point (may lie outside the grid)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.floor((p - self.origin) / self.resolution).astype(np.int64)

    def states_at_points(self, points: ArrayLike) -> NDArray[np.uint8]:
        """State of the voxel holding each point (n, 3); Unexplored outside the grid."""
        return _lookup(self.states, self.index_of(points), UNEXPLORED)

    def centers(self, ijk: ArrayLike) -> NDArray[np.float64]:
        """Centres [m] of voxels ``ijk`` (n, 3)."""
        return self.origin + (np.asarray(ijk, dtype=np.float64) + 0.5) * self.resolution

    def open_points(self) -> NDArray[np.float64]:
        """Centres [m] of the voxels of open contact sets (n, 3)."""
        return self.centers(np.argwhere(self.open_mask))

    def frontier_mask(self) -> NDArray[np.bool_]:
        """Unexplored voxels face-adjacent to an Empty voxel (the exploration frontier)."""
        return frontier_mask(self.states)

    def frontier_points(self) -> NDArray[np.float64]:
        """Centres [m] of frontier voxels (n, 3)."""
        return self.centers(np.argwhere(self.frontier_mask()))


def _lookup(grid: NDArray, ijk: NDArray[np.int64], outside: int) -> NDArray:
    """``grid[ijk]`` with ``outside`` for indices off the grid."""
    out = np.full(len(ijk), outside, dtype=grid.dtype)
    ok = np.all((ijk >= 0) & (ijk < np.array(grid.shape)), axis=1)
    out[ok] = grid[tuple(ijk[ok].T)]
    return out


def frontier_mask(states: NDArray[np.uint8]) -> NDArray[np.bool_]:
    """Unexplored voxels with an Empty face neighbour (inside the grid only)."""
    empty = states == EMPTY
    near = np.zeros_like(empty)
    for axis in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis] = slice(0, -1)
        hi[axis] = slice(1, None)
        near[tuple(lo)] |= empty[tuple(hi)]
        near[tuple(hi)] |= empty[tuple(lo)]
    return near & (states == UNEXPLORED)
