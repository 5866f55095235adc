"""``narrowing``: reward motions whose distal link sweeps voxels of open contact sets."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.costs.samples_in_mask import SamplesInMask


class Narrowing(SamplesInMask):
    """Density ``1 - min(1, n / saturation)``, ``n`` = distal samples in open-set voxels.

    Passing the compliant link through voxels of a contact set C is what narrows C
    (Algorithm 1, step 4): every such voxel the link empties is removed from C. The
    density is 1 away from open sets and falls to 0 once ``saturation`` volume
    samples of the distal link (about one per voxel) lie in open-set voxels.

    Args:
        saturation: number of distal samples in open-set voxels that earns the full reward.
    """

    name: ClassVar[str] = "narrowing"

    def mask(self) -> NDArray[np.bool_]:
        """Voxels of open contact sets."""
        return self.context.snapshot.open_mask
