"""Contact sets: the voxels that may hold one detected contact (Algorithm 1, step 3).

A set opens when the finger reports contact, holding every voxel that touches
the sensing link's surface and is not yet Empty. Later motion removes the
voxels that come inside the finger (step 4). It ends (step 5) as

- ``LOCALIZED`` when its extent — the largest distance between two of its voxel
  centres — falls to the span threshold (6A; its voxels become Contact), or, under
  the radius rule, when one of its voxels lies within the contact radius of all the
  others (only such voxels become Contact: each is then within that radius of the
  voxel that holds the contact),
- ``BOUNDING`` when the caller closes it because no motion can narrow it (7B;
  its voxels stay PossibleContact and bound the object from outside), or, under
  the radius rule, when the sweeper finds it a sheet or a line on the surface that
  the span rule would have localized (a pad's or an edge's patch: an outer bound,
  with its span; such a set still localizes if it narrows on to the radius), or
- ``FALSE`` when it empties entirely: there was no contact in it after all.

A localized set keeps narrowing if the finger passes through it again.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numba as nb
import numpy as np
from numpy.typing import NDArray

from explorer.map.voxel_map import Grid


class SetStatus(StrEnum):
    """Where a contact set stands in Algorithm 1."""

    OPEN = "open"
    LOCALIZED = "localized"
    BOUNDING = "bounding"
    FALSE = "false"


@dataclass
class ContactSet:
    """One contact set.

    Attributes:
        id: number of the set, in order of opening (from 0).
        t_opened: time [s] of the observation that opened it.
        link: name of the sensing link that reported the contact.
        link_pose: world pose (4x4, read-only) of that link's shape frame then.
        voxels: sorted linear keys (see :meth:`Grid.linear`) of its voxels (read-only).
        initial_size: voxels it opened with.
        status: where it stands.
        span: largest distance [m] between two of its voxel centres, once localized or
            closed by the sweeper as a patch (a bounding set the caller closed has none).
        normal: estimated outward unit normal of the object's surface (the finger's
            surface normal at the contact, reversed), once localized or closed as a
            bounding surface (paper V-D).
        t_closed: time [s] it was localized, closed or found false.
        dirty: its voxels changed since the sweeper last classified it.
        lo, hi: index bounds (hi exclusive) of its voxels.
    """

    id: int
    t_opened: float
    link: str
    link_pose: NDArray[np.float64]
    voxels: NDArray[np.int64]
    initial_size: int
    status: SetStatus = SetStatus.OPEN
    span: float | None = None
    normal: NDArray[np.float64] | None = None
    t_closed: float | None = None
    dirty: bool = field(default=True, repr=False)
    lo: NDArray[np.int64] = field(default_factory=lambda: np.zeros(3, np.int64), repr=False)
    hi: NDArray[np.int64] = field(default_factory=lambda: np.zeros(3, np.int64), repr=False)

    def set_voxels(self, keys: NDArray[np.int64], grid: Grid) -> None:
        """Replace the voxels (sorted linear keys) and their index bounds (lo, hi exclusive)."""
        self.voxels = freeze(keys)
        self.dirty = True
        if len(keys):
            ijk = grid.unlinear(keys)
            self.lo, self.hi = ijk.min(axis=0), ijk.max(axis=0) + 1
        else:
            self.lo, self.hi = np.zeros(3, np.int64), np.zeros(3, np.int64)

    @property
    def size(self) -> int:
        """Voxels left in the set."""
        return len(self.voxels)

    @property
    def active(self) -> bool:
        """True while motion can still narrow it (open or localized)."""
        return self.status in (SetStatus.OPEN, SetStatus.LOCALIZED)


def freeze(a: NDArray) -> NDArray:
    """Read-only copy of ``a``."""
    out = np.array(a, copy=True)
    out.setflags(write=False)
    return out


@nb.njit(cache=True)
def _max_pair_distance(points, stop_above):
    """Largest pairwise distance, or the first one found above ``stop_above``."""
    best = 0.0
    stop2 = stop_above * stop_above
    n = points.shape[0]
    for a in range(n):
        for b in range(a + 1, n):
            dx = points[a, 0] - points[b, 0]
            dy = points[a, 1] - points[b, 1]
            dz = points[a, 2] - points[b, 2]
            d = dx * dx + dy * dy + dz * dz
            if d > best:
                best = d
                if best > stop2:
                    return np.sqrt(best)
    return np.sqrt(best)


def span_within(centers: NDArray[np.float64], threshold: float) -> tuple[bool, float]:
    """Whether the largest distance between ``centers`` is <= ``threshold`` [m].

    Returns ``(within, span)``: ``span`` is the exact largest distance when
    ``within``; otherwise a distance above the threshold that proves it.
    """
    if len(centers) <= 1:
        return True, 0.0
    lo, hi = centers.min(axis=0), centers.max(axis=0)
    side = float(np.max(hi - lo))
    if side > threshold:
        return False, side
    d = _max_pair_distance(np.ascontiguousarray(centers), threshold)
    return bool(d <= threshold), float(d)


@nb.njit(cache=True)
def _eccentricities(points):
    n = points.shape[0]
    out = np.zeros(n)
    for a in range(n):
        best = 0.0
        for b in range(n):
            dx = points[a, 0] - points[b, 0]
            dy = points[a, 1] - points[b, 1]
            dz = points[a, 2] - points[b, 2]
            d = dx * dx + dy * dy + dz * dz
            if d > best:
                best = d
        out[a] = np.sqrt(best)
    return out


def eccentricities(centers: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each of ``centers``' (n, 3) largest distance [m] to another of them (0 for one)."""
    if len(centers) == 0:
        return np.empty(0)
    return _eccentricities(np.ascontiguousarray(centers, dtype=np.float64))


def eccentricities_reference(centers: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pure-numpy twin of :func:`eccentricities` (quadratic memory; small sets only)."""
    if len(centers) == 0:
        return np.empty(0)
    d = centers[:, None, :] - centers[None, :, :]
    return np.sqrt((d * d).sum(axis=2).max(axis=1))


def radius_core(centers: NDArray[np.float64], radius: float) -> NDArray[np.bool_] | None:
    """Which of voxel ``centers`` lie within ``radius`` [m] of every other one.

    Those are the radius rule's Contact voxels; None when there are none (the span alone
    shows it for a large set: no point is within less than half the span of all).
    """
    within, _ = span_within(centers, 2.0 * radius)
    if not within:
        return None
    core = eccentricities(centers) <= radius
    return core if core.any() else None


def span_of(centers: NDArray[np.float64]) -> float:
    """Exact largest distance [m] between two of ``centers``."""
    if len(centers) <= 1:
        return 0.0
    return float(_max_pair_distance(np.ascontiguousarray(centers), np.inf))


def span_reference(centers: NDArray[np.float64]) -> float:
    """Pure-numpy twin of :func:`span_of` (quadratic memory; small sets only)."""
    if len(centers) <= 1:
        return 0.0
    return float(eccentricities_reference(centers).max())


def thickness(centers: NDArray[np.float64], normal: NDArray[np.float64]) -> float:
    """Extent [m] of voxel ``centers`` (n, 3) along the unit ``normal``: 0 for one layer."""
    if len(centers) == 0:
        return 0.0
    d = np.asarray(centers, dtype=np.float64) @ np.asarray(normal, dtype=np.float64)
    return float(d.max() - d.min())


def sheet_within(centers: NDArray[np.float64], normal: NDArray[np.float64], threshold: float,
                 margin: float, resolution: float) -> bool:
    """Whether voxel ``centers`` are a sheet or a line, ``threshold`` [m] thick beyond flat.

    Their extent along the unit ``normal`` must be at most ``threshold`` plus what a
    flat contact adds to one layer of voxels (whose centres differ by nothing along an
    axis-aligned normal): two ``margin`` (the band the sweeper keeps on either side of
    a link's face) and, along a tilted normal, ``resolution (|normal|_1 - 1)`` (a plane
    passes through a staircase of voxels whose centres spread over up to
    ``|normal|_1`` voxels along it). False for a normal that is not finite.
    """
    n = np.asarray(normal, dtype=np.float64)
    if not np.all(np.isfinite(n)):
        return False
    flat = 2.0 * margin + resolution * (float(np.abs(n).sum()) - 1.0)
    return thickness(centers, n) <= threshold + flat
