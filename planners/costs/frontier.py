"""``frontier``: reward sweeping Unexplored voxels next to Empty ones in the target volume."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.costs.samples_in_mask import SamplesInMask


class Frontier(SamplesInMask):
    """Density ``1 - min(1, n / saturation)``, ``n`` = distal samples in frontier voxels.

    Frontier voxels are Unexplored voxels face-adjacent to Empty ones: the distal
    link may enter them (it is compliant) and empties them when nothing is there.

    Args:
        saturation: number of distal samples in frontier voxels that earns the full reward.
    """

    name: ClassVar[str] = "frontier"

    def mask(self) -> NDArray[np.bool_]:
        """Frontier voxels (Unexplored next to Empty)."""
        return self.context.frontier
