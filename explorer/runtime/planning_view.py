"""The voxel map as :mod:`planners` sees it (its :class:`planners.map_view.MapView`)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from explorer.sweeping.contact_sets import SetStatus
from explorer.sweeping.sweeper import Sweeper


class SweeperMapView:
    """Adapter: a sweeper's map and open contact sets behind the planners' protocol.

    Args:
        sweeper: the sweeper whose map and sets are read at each call (not copied).
    """

    def __init__(self, sweeper: Sweeper) -> None:
        self._sweeper = sweeper

    @property
    def resolution(self) -> float:
        """Voxel edge [m]."""
        return self._sweeper.map.resolution

    @property
    def origin(self) -> NDArray[np.float64]:
        """World corner [m] of voxel (0, 0, 0)."""
        return self._sweeper.map.grid.origin_array

    @property
    def shape(self) -> tuple[int, int, int]:
        """Voxels along x, y, z of the target volume."""
        return self._sweeper.map.grid.shape

    def dense_states(self) -> NDArray[np.uint8]:
        """States of every voxel of the target volume."""
        return self._sweeper.map.dense()

    def open_set_points(self) -> NDArray[np.float64]:
        """Centres [m] of the voxels of every open contact set."""
        sets = self._sweeper.sets_with(SetStatus.OPEN)
        if not sets:
            return np.empty((0, 3))
        g = self._sweeper.map.grid
        keys = np.unique(np.concatenate([s.voxels for s in sets]))
        return g.centers(g.unlinear(keys))
