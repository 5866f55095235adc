"""``frontier``: reward sweeping Unexplored voxels next to Empty ones in the target volume."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostFunction, StateBatch


class Frontier(CostFunction):
    """Density ``1 - min(1, n / saturation)``, ``n`` = distal samples in frontier voxels.

    Frontier voxels are Unexplored voxels face-adjacent to Empty ones: the distal
    link may enter them (it is compliant) and empties them when nothing is there.

    Args:
        saturation: number of distal samples in frontier voxels that earns the full reward.
    """

    name: ClassVar[str] = "frontier"

    def __init__(self, saturation: float = 8.0) -> None:
        if not saturation > 0.0:
            raise ValueError(f"saturation must be > 0, got {saturation!r}")
        self.saturation = float(saturation)

    def density(self, batch: StateBatch) -> NDArray[np.float64]:  # noqa: D102
        n = batch.distal_count(self.context.frontier)
        return 1.0 - np.minimum(1.0, n / self.saturation)
