"""The Space-Sweeping algorithm (Jentoft & Howe, Algorithm 1, steps 1-7).

Each :meth:`Sweeper.update` takes the world poses of the finger's links and the
contact flag of one instant and

1. empties every voxel wholly inside a link shrunk by the margin (step 2), and out of
   contact by ``tip_margin`` more at the sensing links' tips;
2. removes those voxels from every active contact set (step 4), finds the sets
   that emptied entirely (false contacts), and localizes the sets whose extent
   fell to the span threshold (step 6A: their voxels become Contact), or, under
   ``SweeperOptions.contact_radius``, the sets with a voxel within that radius of
   all the others (only those voxels become Contact);
3. on contact onset — and, while contact lasts, each time the sensing link has
   moved ``reopen_distance`` since the last set opened — opens a new set of the
   non-Empty voxels touching the sensing link's surface (step 3).

Step 7B is the caller's: :meth:`Sweeper.close_bounding` ends a set that no
remaining motion can narrow, leaving its voxels PossibleContact.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import InvalidInputError
from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.voxel_map import State, VoxelMap, candidate_box
from explorer.sweeping.classify import classify
from explorer.sweeping.contact_model import TorqueReading
from explorer.sweeping.contact_sets import ContactSet, SetStatus, freeze
from explorer.sweeping.options import SweeperOptions as SweeperOptions  # re-exported
from robots.poses import as_pose_fast, invert
from robots.shapes import Box, Shape


@dataclass(frozen=True)
class UpdateResult:
    """What one :meth:`Sweeper.update` did.

    Attributes:
        emptied: voxels that became Empty.
        opened: id of the set opened, or None.
        localized: ids of sets localized in this update.
        falsified: ids of sets that emptied entirely in this update.
    """

    emptied: int
    opened: int | None
    localized: tuple[int, ...]
    falsified: tuple[int, ...]


class Sweeper:
    """Algorithm 1 over a :class:`VoxelMap`.

    Args:
        vmap: the map to update (Unexplored where nothing is known yet).
        links: the finger's link shapes by name, each in its own shape frame.
        sensing: names of the links whose contact the finger senses (the links
            beyond the compliant joint).
        options: margins and thresholds.
    """

    def __init__(
        self,
        vmap: VoxelMap,
        links: Mapping[str, Shape],
        sensing: Sequence[str],
        options: SweeperOptions | None = None,
    ) -> None:
        self.options = options or SweeperOptions()
        if not links:
            raise InvalidInputError("a finger needs at least one link")
        unknown = [s for s in sensing if s not in links]
        if not sensing or unknown:
            raise InvalidInputError(
                f"sensing links {list(sensing)} must be a non-empty subset of {sorted(links)}"
            )
        self.map = vmap
        # prepared at the map's resolution, so the map's own check can be skipped
        self._links = {
            name: LinkVoxelizer(shape, vmap.resolution, self.options.margin,
                                edge_radius=self.options.edge_radius)
            for name, shape in links.items()
        }
        self._sensing = tuple(sensing)
        # per link (this loop runs every tick): its voxelizer and, for a sensing box
        # link with a tip margin, the one without the tip's last tip_margin (emptying
        # only) with the shift [m] of that shorter box's centre along the link's z
        tip = self.options.tip_margin
        self._sweep_links: list[tuple[str, list[LinkVoxelizer],
                                      tuple[list[LinkVoxelizer], float] | None]] = []
        for name in self._links:
            shape, tipless = links[name], None
            if tip > 0 and name in self._sensing and isinstance(shape, Box):
                sx, sy, sz = shape.size
                if tip >= sz:
                    raise InvalidInputError(
                        f"tip_margin {tip!r} m must be shorter than link {name!r} ({sz!r} m)"
                    )
                tipless = (self._emptying(Box((sx, sy, sz - tip)), vmap.resolution), -0.5 * tip)
            self._sweep_links.append((name, self._emptying(shape, vmap.resolution), tipless))
        self._sets: list[ContactSet] = []
        # index bounds of every set by id, and whether it can still narrow (not
        # FALSE): _narrow tests them against the swept boxes at once, not set by set
        self._set_lo = np.zeros((0, 3), np.int64)
        self._set_hi = np.zeros((0, 3), np.int64)
        self._set_live = np.zeros(0, bool)
        self._dirty: set[int] = set()  # sets whose voxels changed since _classify
        self._in_contact = False
        self._last_open_corners: NDArray[np.float64] | None = None
        self.updates = 0
        #: candidate voxels the contact model dropped, over all sets opened
        self.candidates_dropped = 0
        #: sets opened with every candidate because the model admitted none of them
        self.model_fallbacks = 0

    # -- read access ----------------------------------------------------------------
    @property
    def sets(self) -> tuple[ContactSet, ...]:
        """Every contact set opened so far, in order."""
        return tuple(self._sets)

    def sets_with(self, status: SetStatus) -> list[ContactSet]:
        """The sets in ``status``."""
        return [s for s in self._sets if s.status is status]

    @property
    def link_names(self) -> tuple[str, ...]:
        """Names of the finger links the sweeper expects poses for."""
        return tuple(self._links)

    def stats(self) -> dict[str, int]:
        """Counts for ``episode.json``: contacts detected, false, localized, bounding."""
        by = {st: 0 for st in SetStatus}
        for s in self._sets:
            by[s.status] += 1
        return {
            "contact_candidates_dropped": self.candidates_dropped,
            "contact_model_fallbacks": self.model_fallbacks,
            "contacts_detected": len(self._sets),
            "false_contacts": by[SetStatus.FALSE],
            "contact_sets_localized": by[SetStatus.LOCALIZED],
            "contact_sets_bounding": by[SetStatus.BOUNDING],
            "contact_sets_open": by[SetStatus.OPEN],
        }

    # -- the algorithm ------------------------------------------------------------------
    def _emptying(self, shape: Shape, resolution: float) -> list[LinkVoxelizer]:
        """The voxelizers whose inside voxels a link at a pose empties.

        A box with edges rounded by ``r`` (``options.edge_radius``) above the margin
        ``m`` empties the union of three sharp boxes, each the box cut by ``r - m``
        on every side but those across one axis: shrunk by ``m``, each lies inside the
        rounded box shrunk by ``m`` (a point of it is at most ``r - m`` out from the
        box of half sizes ``h - r``, along that one axis). Faces keep the margin,
        edges and corners lose the rounding.
        """
        m, rho = self.options.margin, self.options.edge_radius
        if not isinstance(shape, Box) or rho <= m:
            return [LinkVoxelizer(shape, resolution, m)]
        cut = 2.0 * (rho - m)
        size = np.asarray(shape.size, dtype=np.float64)
        parts = []
        for axis in range(3):
            s = size - cut
            s[axis] = size[axis]
            if np.all(s > 0):
                sx, sy, sz = (float(v) for v in s)
                parts.append(LinkVoxelizer(Box((sx, sy, sz)), resolution, m))
        return parts

    def update(
        self,
        poses: Mapping[str, ArrayLike],
        in_contact: bool,
        t: float = 0.0,
        torque: TorqueReading | None = None,
    ) -> UpdateResult:
        """Apply one instant: link world poses (4x4 each) and the contact flag.

        ``torque`` is the measured contact torque, in the shape frame of the
        first sensing link; it is used only with ``options.contact_model``.

        Raises:
            InvalidInputError: a link's pose is missing.
            robots.exceptions.InvalidPoseError: a pose is not a rigid transform.
        """
        missing = [n for n in self._links if n not in poses]
        if missing:
            raise InvalidInputError(f"no pose given for finger links {missing}")
        checked = {n: as_pose_fast(poses[n], f"pose of link {n!r}") for n in self._links}
        self.updates += 1
        emptied = contact_emptied = 0
        swept = []
        for name, parts, tipless in self._sweep_links:
            T = checked[name]
            if tipless is not None and not in_contact:
                parts, dz = tipless
                T = T.copy()
                T[:3, 3] += dz * T[:3, 2]
            for link in parts:
                r = self.map.sweep_checked(link, T)
                emptied += r.emptied
                contact_emptied += r.contact_emptied
                if r.contact_emptied:
                    swept.append(candidate_box(self.map.grid, link, T))
        falsified: list[int] = []
        if contact_emptied:
            falsified = self._narrow(swept, t)
        opened = None
        if in_contact and self._should_open(checked):
            opened = self._open(checked, t, torque)
        self._in_contact = bool(in_contact)
        localized = self._classify(t)
        return UpdateResult(emptied, opened, tuple(localized), tuple(falsified))

    def close_bounding(self, set_id: int, t: float = 0.0) -> None:
        """Step 7B: end open set ``set_id`` as a bounding surface.

        Raises:
            InvalidInputError: no such set, or it is not open.
        """
        if not 0 <= set_id < len(self._sets):
            raise InvalidInputError(f"no contact set {set_id} (there are {len(self._sets)})")
        s = self._sets[set_id]
        if s.status is not SetStatus.OPEN:
            raise InvalidInputError(f"contact set {set_id} is {s.status.value}, not open")
        s.status = SetStatus.BOUNDING
        s.t_closed = t
        if s.size:
            g = self.map.grid
            s.normal = self._normal(s, g.centers(g.unlinear(s.voxels)))

    # -- steps ------------------------------------------------------------------------
    def _track(self, s: ContactSet) -> None:
        """Record set ``s``'s index bounds and liveness (after it opened or narrowed)."""
        n = len(self._set_live)
        if s.id >= n:
            grow = max(64, 2 * n, s.id + 1)
            self._set_lo = np.concatenate([self._set_lo, np.zeros((grow - n, 3), np.int64)])
            self._set_hi = np.concatenate([self._set_hi, np.zeros((grow - n, 3), np.int64)])
            self._set_live = np.concatenate([self._set_live, np.zeros(grow - n, bool)])
        self._set_lo[s.id] = s.lo
        self._set_hi[s.id] = s.hi
        self._set_live[s.id] = s.status is not SetStatus.FALSE
        if s.dirty:
            self._dirty.add(s.id)

    def _narrow(self, swept: list[tuple[NDArray, NDArray]], t: float) -> list[int]:
        grid = self.map.grid
        falsified: list[int] = []
        n = len(self._sets)
        lo_all, hi_all = self._set_lo[:n], self._set_hi[:n]
        meets = np.zeros(n, bool)
        for lo, hi in swept:
            meets |= np.all(lo_all < hi, axis=1) & np.all(lo < hi_all, axis=1)
        hit = [self._sets[i] for i in np.flatnonzero(meets & self._set_live[:n])]
        if not hit:
            return falsified
        # one lookup for the voxels of every set the swept boxes meet
        keys = np.concatenate([s.voxels for s in hit])
        still = self.map.states_at(grid.unlinear(keys)) != State.EMPTY
        ends = np.cumsum([s.size for s in hit])
        for s, keep in zip(hit, np.split(still, ends[:-1]), strict=True):
            if keep.all():
                continue
            s.set_voxels(s.voxels[keep], grid)
            if s.size == 0:
                s.status = SetStatus.FALSE
                s.t_closed = t
                falsified.append(s.id)
            self._track(s)
        return falsified

    def _corners(self, poses: Mapping[str, NDArray[np.float64]]) -> NDArray[np.float64]:
        out = []
        for name in self._sensing:
            link = self._links[name]
            T = poses[name]
            c = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * link.bbox_half
            out.append((c + link.bbox_center) @ T[:3, :3].T + T[:3, 3])
        return np.concatenate(out)

    def _should_open(self, poses: Mapping[str, NDArray[np.float64]]) -> bool:
        if not self._in_contact:
            return True
        r = self.options.reopen_distance
        if r is None or self._last_open_corners is None:
            return False
        moved = np.linalg.norm(self._corners(poses) - self._last_open_corners, axis=1).max()
        return bool(moved >= r)

    def _open(
        self,
        poses: Mapping[str, NDArray[np.float64]],
        t: float,
        torque: TorqueReading | None = None,
    ) -> int | None:
        grid = self.map.grid
        keys = []
        admitted = []
        model = self.options.contact_model if torque is not None else None
        T0 = poses[self._sensing[0]]
        for name in self._sensing:
            link = self._links[name]
            T = poses[name]
            lo, hi = candidate_box(grid, link, T, grow=link.margin + grid.resolution)
            if np.any(hi <= lo):
                continue
            # only voxels not yet Empty can join the set: test just those
            ijk = np.argwhere(self.map.dense(lo, hi) != State.EMPTY).astype(np.int64) + lo
            if len(ijk) == 0:
                continue
            R = np.ascontiguousarray(T[:3, :3])
            p = np.ascontiguousarray(T[:3, 3])
            centers = grid.centers(ijk)
            touching = link.touches(R, p, centers)
            keys.append(grid.linear(ijk[touching]))
            if model is not None and torque is not None:
                local = link.local_coordinates(R, p, centers[touching])
                to_reading = None if name == self._sensing[0] else invert(T0) @ T
                ok = model.admits_voxels(
                    link.shape, local, grid.resolution, link.margin, torque, to_reading
                )
                admitted.append(keys[-1][ok])
        self._last_open_corners = self._corners(poses)
        voxels = np.unique(np.concatenate(keys)) if keys else np.empty(0, np.int64)
        if model is not None and len(voxels):
            kept = np.unique(np.concatenate(admitted))
            if len(kept):
                self.candidates_dropped += len(voxels) - len(kept)
                voxels = kept
            else:  # the single-contact model explains none: keep them all (sound)
                self.model_fallbacks += 1
        if len(voxels) == 0:
            # Every candidate is already known Empty: the contact contradicts the map
            # (a false reading); record it as a set that is false from the start.
            s = ContactSet(
                len(self._sets),
                t,
                self._sensing[0],
                freeze(poses[self._sensing[0]]),
                freeze(voxels),
                0,
                SetStatus.FALSE,
                t_closed=t,
            )
            self._sets.append(s)
            self._track(s)
            return s.id
        ijk = grid.unlinear(voxels)
        current = self.map.states_at(ijk)
        self.map.set_states(ijk, np.maximum(current, State.POSSIBLE_CONTACT))
        name = self._sensing[0]
        s = ContactSet(len(self._sets), t, name, freeze(poses[name]), freeze(voxels), len(voxels))
        s.set_voxels(voxels, grid)
        self._sets.append(s)
        self._track(s)
        return s.id

    def _classify(self, t: float) -> list[int]:
        if not self._dirty:
            return []
        dirty = [self._sets[i] for i in sorted(self._dirty)]
        self._dirty.clear()
        return classify(dirty, self.map, self.options, self._normal, t)

    def _normal(self, s: ContactSet, centers: NDArray[np.float64]) -> NDArray[np.float64]:
        """Object surface normal: the finger's outward surface normal there, reversed.

        The mean of the finger's outward normals at the surface points nearest each
        of the set's voxels, in the link's pose when the set opened (the centroid
        alone can lie inside the link, nearest the wrong face).
        """
        T = s.link_pose
        local = (centers - T[:3, 3]) @ T[:3, :3]
        n_local = self._links[s.link].shape.normals(local).mean(axis=0)
        norm = float(np.linalg.norm(n_local))
        if norm < 1e-9:  # opposite faces cancel: no direction can be claimed
            return freeze(np.full(3, np.nan))
        return freeze(-(T[:3, :3] @ (n_local / norm)))
