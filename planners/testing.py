"""A dense numpy :class:`~planners.map_view.MapView` for tests and benchmarks.

It is the smallest thing that satisfies the protocol; open contact sets are
simply all PossibleContact voxels.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.map_view import CONTACT, EMPTY, POSSIBLE_CONTACT, UNEXPLORED


class DenseMapView:
    """Voxel states in one numpy array over the box ``lo``..``hi`` [m].

    Args:
        lo: lower corner [m] of the target volume.
        hi: upper corner [m] (rounded up to whole voxels).
        resolution: voxel edge [m].
        fill: initial state of every voxel.
    """

    def __init__(self, lo: ArrayLike, hi: ArrayLike, resolution: float,
                 fill: int = UNEXPLORED) -> None:
        self._origin = np.array(lo, dtype=np.float64).reshape(3)
        self._res = float(resolution)
        n = np.ceil((np.asarray(hi, dtype=np.float64) - self._origin) / self._res - 1e-9)
        self.states = np.full(tuple(int(v) for v in n), fill, dtype=np.uint8)

    @property
    def resolution(self) -> float:
        """Voxel edge [m]."""
        return self._res

    @property
    def origin(self) -> NDArray[np.float64]:
        """Corner [m] of voxel (0, 0, 0)."""
        return self._origin.copy()

    @property
    def shape(self) -> tuple[int, int, int]:
        """Voxels along x, y, z."""
        s = self.states.shape
        return (int(s[0]), int(s[1]), int(s[2]))

    def dense_states(self) -> NDArray[np.uint8]:
        """A copy of the states."""
        return self.states.copy()

    def open_set_points(self) -> NDArray[np.float64]:
        """Centres [m] of every PossibleContact voxel."""
        ijk = np.argwhere(self.states == POSSIBLE_CONTACT)
        return self._origin + (ijk + 0.5) * self._res

    def _box(self, lo: ArrayLike, hi: ArrayLike) -> tuple[slice, ...]:
        a = np.floor((np.asarray(lo, dtype=np.float64) - self._origin) / self._res).astype(int)
        b = np.ceil((np.asarray(hi, dtype=np.float64) - self._origin) / self._res).astype(int)
        a = np.clip(a, 0, self.shape)
        b = np.clip(b, 0, self.shape)
        return tuple(slice(int(i), int(j)) for i, j in zip(a, b, strict=True))

    def set_box(self, lo: ArrayLike, hi: ArrayLike, state: int) -> None:
        """Set every voxel that meets the box ``lo``..``hi`` [m] to ``state``."""
        self.states[self._box(lo, hi)] = state

    @classmethod
    def object_scene(cls, resolution: float = 0.005) -> DenseMapView:
        """A representative map: target 0.3 x 0.3 x 0.25 m around a box object at x = 0.5.

        Everything above 0.11 m and the space around the object is Empty; the object
        (0.06 x 0.06 x 0.08 m on the table) is Unexplored, wrapped in a shell of
        PossibleContact voxels on its top and a Contact patch on one side.
        """
        m = cls((0.35, -0.15, 0.0), (0.65, 0.15, 0.25), resolution, fill=EMPTY)
        m.set_box((0.47, -0.03, 0.0), (0.53, 0.03, 0.08), UNEXPLORED)
        m.set_box((0.465, -0.035, 0.08), (0.535, 0.035, 0.085), POSSIBLE_CONTACT)
        m.set_box((0.465, -0.035, 0.02), (0.47, -0.02, 0.04), CONTACT)
        m.set_box((0.35, -0.15, 0.0), (0.40, 0.15, 0.05), UNEXPLORED)
        return m
