"""``clearance``: penalise rigid links near non-Empty voxels of the target volume."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostFunction, StateBatch, positive_option


class Clearance(CostFunction):
    """Density ``max(0, 1 - d / distance)``, ``d`` = the smallest rigid-sphere clearance [m].

    Validity already keeps rigid links out of non-Empty voxels; this keeps them a
    margin away, where map and kinematic errors cannot bring them into contact.

    Args:
        distance: clearance [m] beyond which there is no penalty.

    Raises:
        OptionsError: ``distance`` is not > 0.
    """

    name: ClassVar[str] = "clearance"

    def __init__(self, distance: float = 0.03) -> None:
        self.distance = positive_option("distance", distance, "[m]")

    def density(self, batch: StateBatch) -> NDArray[np.float64]:  # noqa: D102
        d = batch.rigid_clearance.min(axis=1)
        return np.maximum(0.0, 1.0 - np.maximum(d, 0.0) / self.distance)
