"""Step 6 of Algorithm 1: which contact sets are localized, which are outer bounds.

Two rules, chosen by :class:`~explorer.sweeping.sweeper.SweeperOptions`:

- the **span rule** (the paper's, ``contact_radius`` None): a set whose span is at most
  ``span_threshold`` (and, with ``thickness_threshold``, that is a sheet or a line on the
  surface) is localized, and all of its voxels become Contact. A 40 mm span admits a pad's
  patch laid over an edge, whose voxels lie up to the span off the object;
- the **radius rule** (``contact_radius``): a set localizes once one of its voxels lies
  within the radius of every other one, and only such voxels become Contact. The set
  keeps a voxel that holds the contact, so each Contact voxel is within the radius of
  one, on any object. A set that the span rule would have localized but this one does
  not (a pad's or an edge's patch) is closed as a bounding surface (step 7B: its voxels
  stay PossibleContact); it still localizes if later motion narrows it to the radius.

A localized set keeps narrowing if the finger passes through it again, and its span and
normal follow.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from explorer.map.voxel_map import State, VoxelMap
from explorer.sweeping.contact_sets import (
    ContactSet,
    SetStatus,
    radius_core,
    sheet_within,
    span_of,
    span_within,
)

#: Float slack: centres of whole voxels differ by whole voxels.
_SLACK = 1e-9
NormalOf = Callable[[ContactSet, NDArray[np.float64]], NDArray[np.float64]]


class Rules(Protocol):
    """The options :func:`classify` reads (``SweeperOptions`` has them)."""

    @property
    def margin(self) -> float: ...  # noqa: D102
    @property
    def span_threshold(self) -> float: ...  # noqa: D102
    @property
    def thickness_threshold(self) -> float | None: ...  # noqa: D102
    @property
    def contact_radius(self) -> float | None: ...  # noqa: D102


def is_patch(centers: NDArray[np.float64], normal: Callable[[], NDArray[np.float64]],
             rules: Rules, resolution: float) -> tuple[bool, float, NDArray[np.float64] | None]:
    """The span rule on a set's voxel ``centers``: ``(within, span, normal)``.

    ``normal()`` gives the set's normal estimate; it is called only when the thickness
    is to be checked (the span passed), and what it gave is returned (else None).
    """
    within, span = span_within(centers, rules.span_threshold)
    thick = rules.thickness_threshold
    n = None
    if within and thick is not None:
        n = normal()
        within = sheet_within(centers, n, thick + _SLACK, rules.margin, resolution)
    return within, span, n


def classify(sets: Sequence[ContactSet], vmap: VoxelMap, rules: Rules, normal_of: NormalOf,
             t: float) -> list[int]:
    """Classify the sets that changed (``dirty``) at time ``t``; returns the ids localized.

    Paints the new Contact voxels into ``vmap``; ``normal_of(set, centers)`` estimates a
    set's surface normal.
    """
    if rules.contact_radius is not None:
        return _by_radius(sets, vmap, rules, normal_of, t, rules.contact_radius + _SLACK)
    grid = vmap.grid
    localized = []
    for s in sets:
        if not s.dirty or s.status not in (SetStatus.OPEN, SetStatus.LOCALIZED):
            continue
        s.dirty = False
        centers = grid.centers(grid.unlinear(s.voxels))
        if s.status is SetStatus.LOCALIZED:
            s.span = span_within(centers, rules.span_threshold)[1]
            s.normal = normal_of(s, centers)
            continue
        within, span, n = is_patch(centers, lambda: normal_of(s, centers), rules,  # noqa: B023
                                   vmap.resolution)
        if within:
            s.status, s.span, s.t_closed = SetStatus.LOCALIZED, span, t
            s.normal = normal_of(s, centers) if n is None else n
            vmap.set_states(grid.unlinear(s.voxels), State.CONTACT)
            localized.append(s.id)
    return localized


def _by_radius(sets: Sequence[ContactSet], vmap: VoxelMap, rules: Rules, normal_of: NormalOf,
               t: float, r: float) -> list[int]:
    grid = vmap.grid
    localized = []
    for s in sets:
        if not s.dirty or s.status is SetStatus.FALSE:
            continue
        s.dirty = False
        # the index bounds give a lower bound of the span for free: most sets are far
        # too wide for either rule, and their voxel centres need not be computed
        side = float(np.max(s.hi - s.lo) - 1) * grid.resolution if s.size else 0.0
        if side > 2.0 * r and (s.span is None if s.status is SetStatus.BOUNDING
                               else side > rules.span_threshold):
            continue
        centers = grid.centers(grid.unlinear(s.voxels))
        core = radius_core(centers, r)
        if core is not None:
            s.span = span_of(centers)
            s.normal = normal_of(s, centers)
            if s.status is not SetStatus.LOCALIZED:
                s.status, s.t_closed = SetStatus.LOCALIZED, t
                localized.append(s.id)
            vmap.set_states(grid.unlinear(s.voxels[core]), State.CONTACT)
        elif s.status is SetStatus.OPEN:
            within, span, n = is_patch(centers, lambda: normal_of(s, centers),  # noqa: B023
                                       rules, vmap.resolution)
            if within:
                s.status, s.t_closed, s.span = SetStatus.BOUNDING, t, span
                s.normal = normal_of(s, centers) if n is None else n
        elif s.status is SetStatus.BOUNDING and s.span is not None:
            s.span = span_of(centers)  # a patch the sweeper closed, narrowed since
            s.normal = normal_of(s, centers)
    return localized
