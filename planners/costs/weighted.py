"""A weighted sum of cost functions (what ``--cost narrowing=5,path_length=1`` builds)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostContext, CostFunction, StateBatch
from planners.exceptions import OptionsError


class WeightedSum(CostFunction):
    """``sum_i w_i c_i(q)``; each term is validated on its own, so errors name it.

    Args:
        terms: ``(weight, cost function)`` pairs; weights finite and >= 0.

    Raises:
        OptionsError: no term, or a weight that is not finite and >= 0.
    """

    name: ClassVar[str] = "weighted_sum"

    def __init__(self, terms: Sequence[tuple[float, CostFunction]]) -> None:
        if not terms:
            raise OptionsError("terms", terms, "at least one (weight, cost function) pair")
        for w, c in terms:
            if not (np.isfinite(w) and w >= 0.0):
                raise OptionsError(f"weight of {c.name or type(c).__name__}", w,
                                   "a finite number >= 0")
        self.terms = tuple((float(w), c) for w, c in terms)

    def bind(self, context: CostContext) -> None:  # noqa: D102
        super().bind(context)
        for _, c in self.terms:
            c.bind(context)

    @property
    def floor(self) -> float:
        """Lower bound [1/rad] of the summed density."""
        return sum(w * c.lower_bound for w, c in self.terms)

    @property
    def constant_density(self) -> float | None:  # noqa: D102
        values = [c.constant_density for w, c in self.terms if w]
        if any(v is None for v in values):
            return None
        return sum(w * (c.constant_density or 0.0) for w, c in self.terms if w)

    def density(self, batch: StateBatch) -> NDArray[np.float64]:  # noqa: D102
        out = np.zeros(len(batch))
        for w, c in self.terms:
            if w:
                out += w * c.checked_density(batch)
        return out

    def describe(self) -> str:  # noqa: D102
        return ",".join(f"{c.describe()}={w:g}" for w, c in self.terms)
