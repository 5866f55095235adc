"""``clearance``: penalise rigid links near non-Empty voxels of the target volume."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostFunction, StateBatch


class Clearance(CostFunction):
    """Density ``max(0, 1 - d / distance)``, ``d`` = the smallest rigid-sphere clearance [m].

    Validity already keeps rigid links out of non-Empty voxels; this keeps them a
    margin away, where map and kinematic errors cannot bring them into contact.

    Args:
        distance: clearance [m] beyond which there is no penalty.
    """

    name: ClassVar[str] = "clearance"

    def __init__(self, distance: float = 0.03) -> None:
        if not distance > 0.0:
            raise ValueError(f"distance must be > 0 [m], got {distance!r}")
        self.distance = float(distance)

    def density(self, batch: StateBatch) -> NDArray[np.float64]:  # noqa: D102
        d = batch.rigid_clearance.min(axis=1)
        return np.maximum(0.0, 1.0 - np.maximum(d, 0.0) / self.distance)
