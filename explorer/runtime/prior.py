"""The target volume: the one thing the agent is told about the object (a camera's box).

The paper's target volume comes from a vision system: a box that contains the
object, not its bounds. Here the episode plays the camera. By default
(:func:`camera_prior`) it takes the object's true axis-aligned bounding box and
grows each of its six sides by an independent amount drawn uniformly from
``margin_range`` (10 to 40 mm) with the episode's seed, then clips the bottom at
the table top: the **prior's error model** is "a box that holds the object, each
face 10-40 mm off". An explicit box (``--target``, :func:`explicit_prior`) is
taken as given; the episode checks, as ground truth an experimenter has, that it
holds the object.

The drawing uses its own random stream (``seed`` and :data:`PRIOR_STREAM`), so the
prior does not shift any other seeded draw of the episode. The true bounds are
read here, in the runtime that simulates the camera, and never reach a strategy:
a strategy sees only :attr:`TargetPrior.lo` and :attr:`TargetPrior.hi`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import InvalidInputError

#: Default range [m] of the growth of each side of the object's box.
PRIOR_MARGIN_RANGE = (0.010, 0.040)
#: Second word of the seed of the prior's random stream.
PRIOR_STREAM = 0x7A26E7
#: Slack [m] by which an explicit target may cut into the object's box before it is refused.
CONTAINS_TOLERANCE = 1e-4


@dataclass(frozen=True)
class TargetPrior:
    """A target volume and how it was made.

    Attributes:
        lo, hi: corners [m] of the box (world).
        model: ``"camera"`` (drawn by :func:`camera_prior`) or ``"explicit"``.
        margin_range: for ``"camera"``, the range [m] each side's growth was drawn from.
        margins: for ``"camera"``, the growths [m] drawn: ``(-x, -y, -z, +x, +y, +z)``
            sides (the ``-z`` one before clipping at the table).
    """

    lo: NDArray[np.float64]
    hi: NDArray[np.float64]
    model: str
    margin_range: tuple[float, float] | None = None
    margins: tuple[float, ...] | None = None

    def to_json(self) -> dict[str, Any]:
        """``episode.json``'s ``target_prior``."""
        out: dict[str, Any] = {"model": self.model}
        if self.model == "camera":
            out["error_model"] = (
                "the object's axis-aligned bounding box, each side grown by an independent "
                "uniform draw from margin_range_m, clipped at the table top"
            )
            out["margin_range_m"] = list(self.margin_range or ())
            out["margins_m"] = list(self.margins or ())
        return out


def check_margin_range(margin_range: Sequence[float]) -> tuple[float, float]:
    """``(low, high)`` [m] with ``0 <= low <= high``, finite.

    Raises:
        InvalidInputError: anything else.
    """
    try:
        a, b = (float(v) for v in margin_range)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(
            f"target_prior must be two lengths (low, high) [m], got {margin_range!r}"
        ) from exc
    if not (np.isfinite(a) and np.isfinite(b) and 0.0 <= a <= b):
        raise InvalidInputError(
            f"target_prior must be two lengths 0 <= low <= high [m], got {margin_range!r}"
        )
    return a, b


def check_box(lo: ArrayLike, hi: ArrayLike, what: str = "--target"
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Corners of a box with ``lo < hi`` on every axis, finite.

    Raises:
        InvalidInputError: anything else.
    """
    try:
        a = np.asarray(lo, dtype=np.float64).reshape(3)
        b = np.asarray(hi, dtype=np.float64).reshape(3)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{what} takes X0 Y0 Z0 X1 Y1 Z1 in [m], got {lo!r}, {hi!r}") \
            from exc
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(a < b)):
        raise InvalidInputError(
            f"{what} takes X0 Y0 Z0 X1 Y1 Z1 in [m] with X0 < X1, Y0 < Y1, Z0 < Z1; "
            f"got {a.tolist()} {b.tolist()}"
        )
    return a, b


def camera_prior(object_lo: ArrayLike, object_hi: ArrayLike, seed: int,
                 margin_range: Sequence[float] = PRIOR_MARGIN_RANGE,
                 table_z: float = 0.0) -> TargetPrior:
    """The object's box [m] grown on each side by a seeded uniform draw (see the module doc)."""
    a, b = check_margin_range(margin_range)
    rng = np.random.default_rng([int(seed), PRIOR_STREAM])
    m = rng.uniform(a, b, size=6)
    lo = np.asarray(object_lo, dtype=np.float64) - m[:3]
    hi = np.asarray(object_hi, dtype=np.float64) + m[3:]
    lo[2] = max(float(lo[2]), float(table_z))
    return TargetPrior(lo, hi, "camera", (a, b), tuple(float(v) for v in m))


def explicit_prior(lo: ArrayLike, hi: ArrayLike, object_lo: ArrayLike | None = None,
                   object_hi: ArrayLike | None = None) -> TargetPrior:
    """A given box; with the object's box, refuse a target that does not hold the object.

    Raises:
        InvalidInputError: a malformed box, or one that cuts into the object's box.
    """
    a, b = check_box(lo, hi)
    if object_lo is not None and object_hi is not None:
        olo = np.asarray(object_lo, dtype=np.float64)
        ohi = np.asarray(object_hi, dtype=np.float64)
        if np.any(olo < a - CONTAINS_TOLERANCE) or np.any(ohi > b + CONTAINS_TOLERANCE):
            raise InvalidInputError(
                f"--target {a.tolist()} {b.tolist()} does not hold the object "
                f"(its box is {np.round(olo, 4).tolist()} {np.round(ohi, 4).tolist()}): the "
                f"target volume must contain the whole object"
            )
    return TargetPrior(a, b, "explicit")
