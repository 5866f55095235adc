"""``narrowing``: reward motions whose distal link sweeps voxels of open contact sets."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostFunction, StateBatch


class Narrowing(CostFunction):
    """Density ``1 - min(1, n / saturation)``, ``n`` = distal samples in open-set voxels.

    Passing the compliant link through voxels of a contact set C is what narrows C
    (Algorithm 1, step 4): every such voxel the link empties is removed from C. The
    density is 1 away from open sets and falls to 0 once ``saturation`` volume
    samples of the distal link (about one per voxel) lie in open-set voxels.

    Args:
        saturation: number of distal samples in open-set voxels that earns the full reward.
    """

    name: ClassVar[str] = "narrowing"

    def __init__(self, saturation: float = 8.0) -> None:
        if not saturation > 0.0:
            raise ValueError(f"saturation must be > 0, got {saturation!r}")
        self.saturation = float(saturation)

    def density(self, batch: StateBatch) -> NDArray[np.float64]:  # noqa: D102
        n = batch.distal_count(self.context.snapshot.open_mask)
        return 1.0 - np.minimum(1.0, n / self.saturation)
