"""``path_length``: the joint-space length of the path [rad]."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostFunction, StateBatch


class PathLength(CostFunction):
    """Density 1: the cost of a motion is its Euclidean joint-space length [rad]."""

    name: ClassVar[str] = "path_length"
    lower_bound: ClassVar[float] = 1.0

    @property
    def constant_density(self) -> float | None:  # noqa: D102
        return 1.0

    def density(self, batch: StateBatch) -> NDArray[np.float64]:  # noqa: D102
        return np.ones(len(batch))
