"""The reward shared by ``narrowing`` and ``frontier``: distal samples in a voxel mask."""

from __future__ import annotations

from abc import abstractmethod

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostFunction, StateBatch, positive_option


class SamplesInMask(CostFunction):
    """Density ``1 - min(1, n / saturation)``, ``n`` = distal samples in voxels of :meth:`mask`.

    The density is 1 where the distal link holds none of the mask's voxels and falls
    linearly to 0 once ``saturation`` of its volume samples (about one per voxel)
    lie in them. Subclasses say which voxels earn the reward.

    Args:
        saturation: number of distal samples in mask voxels that earns the full reward.

    Raises:
        OptionsError: ``saturation`` is not > 0.
    """

    def __init__(self, saturation: float = 8.0) -> None:
        self.saturation = positive_option("saturation", saturation)

    @abstractmethod
    def mask(self) -> NDArray[np.bool_]:
        """Boolean grid (the bound snapshot's shape) of the voxels that earn the reward."""

    def density(self, batch: StateBatch) -> NDArray[np.float64]:  # noqa: D102
        n = batch.distal_count(self.mask())
        return 1.0 - np.minimum(1.0, n / self.saturation)
