"""The voxel map and its contact sets in a Rerun recording, logging only what changed.

The map is cut into cubic chunks of :data:`CHUNK` voxels a side. Each chunk has three
entities, ``world/map/contact/<chunk>`` (Contact voxels as boxes),
``world/map/possible_contact/<chunk>`` (PossibleContact voxels as boxes) and
``world/map/empty/<chunk>`` (Empty voxels as points, one in 8: those whose indices are
all even), and a chunk is logged again only when its states changed since it was last
logged; an entity whose voxels are all gone is logged with none, so the latest row of
every entity is what the map holds. Each contact set is ``world/sets/<id>``: its voxels
as points coloured by its status (open, localized, bounding, false), logged again when
its size or status changed.

:class:`MapLogger` does not know when the map changed: its caller marks index boxes
dirty (:meth:`MapLogger.mark`) and asks it to log them (:meth:`MapLogger.log_dirty`);
:meth:`MapLogger.log_all` compares every explored chunk and says how many it had to fix.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.map.voxel_map import Grid, State, VoxelMap
from explorer.sweeping.contact_sets import ContactSet, SetStatus

#: Voxels along each side of a chunk.
CHUNK = 16
#: RGBA colours (packed 0xRRGGBBAA, what Rerun takes without converting) of the map's
#: states and of the sets by status.
STATE_COLORS = {
    State.CONTACT: 0xDC2828FF,
    State.POSSIBLE_CONTACT: 0xF5AA1EC8,
    State.EMPTY: 0x5096E65A,
}
SET_COLORS = {
    SetStatus.OPEN: 0xFADC28FF,
    SetStatus.LOCALIZED: 0x28C850FF,
    SetStatus.BOUNDING: 0x3C6EF0FF,
    SetStatus.FALSE: 0x969696FF,
}
_LAYERS = ((State.CONTACT, "contact"), (State.POSSIBLE_CONTACT, "possible_contact"),
           (State.EMPTY, "empty"))


class MapLogger:
    """Logs a :class:`VoxelMap`'s chunks and contact sets to a Rerun stream when they change.

    Args:
        rec: the ``rerun.RecordingStream`` (its time is set by the caller).
        grid: the map's grid.
    """

    def __init__(self, rec: Any, grid: Grid) -> None:
        import rerun as rr

        self._rr = rr
        self.rec = rec
        self.grid = grid
        self._shape = np.asarray(grid.shape, dtype=np.int64)
        self._logged: dict[tuple[int, int, int], NDArray[np.uint8]] = {}
        self._dirty_lo: NDArray[np.int64] | None = None
        self._dirty_hi = np.zeros(3, np.int64)
        self._sets: dict[int, tuple[str, int]] = {}
        #: voxels of each state in the chunks as last logged
        self.logged_counts = {state: 0 for state, _ in _LAYERS}
        self.chunks_logged = 0

    # ------------------------------------------------------------------ the voxels
    def mark(self, lo: ArrayLike, hi: ArrayLike) -> None:
        """Mark the voxels ``lo <= ijk < hi`` as possibly changed."""
        lo_a = np.asarray(lo, dtype=np.int64)
        hi_a = np.asarray(hi, dtype=np.int64)
        if np.any(hi_a <= lo_a):
            return
        if self._dirty_lo is None:
            self._dirty_lo, self._dirty_hi = lo_a.copy(), hi_a.copy()
        else:
            self._dirty_lo = np.minimum(self._dirty_lo, lo_a)
            self._dirty_hi = np.maximum(self._dirty_hi, hi_a)

    def log_dirty(self, vmap: VoxelMap) -> int:
        """Log the chunks of the dirty box whose states changed; returns how many."""
        if self._dirty_lo is None:
            return 0
        lo = np.clip(self._dirty_lo, 0, self._shape) // CHUNK
        hi = -(-np.clip(self._dirty_hi, 0, self._shape) // CHUNK)
        self._dirty_lo = None
        return self._log_range(vmap, lo, hi)

    def log_all(self, vmap: VoxelMap) -> int:
        """Compare every chunk that holds an explored voxel; log (and count) those that differ."""
        self._dirty_lo = None
        bounds = vmap.explored_bounds()
        changed = 0
        if bounds is not None:
            changed += self._log_range(vmap, bounds[0] // CHUNK, -(-bounds[1] // CHUNK))
        for key in [k for k in self._logged if not _inside(k, bounds)]:
            c_lo = np.asarray(key, dtype=np.int64) * CHUNK  # explored once, Unexplored now
            changed += self._log_chunk(key, vmap.dense(c_lo, c_lo + CHUNK))
        return changed

    def _log_range(self, vmap: VoxelMap, lo: NDArray[np.int64], hi: NDArray[np.int64]) -> int:
        """Log the chunks ``lo <= key < hi`` that changed (one dense copy of them all)."""
        if np.any(hi <= lo):
            return 0
        v_lo = lo * CHUNK
        block = vmap.dense(v_lo, hi * CHUNK)
        changed = 0
        for i in range(int(lo[0]), int(hi[0])):
            for j in range(int(lo[1]), int(hi[1])):
                for k in range(int(lo[2]), int(hi[2])):
                    a = np.array([i, j, k]) * CHUNK - v_lo
                    states = block[a[0]:a[0] + CHUNK, a[1]:a[1] + CHUNK, a[2]:a[2] + CHUNK]
                    changed += self._log_chunk((i, j, k), states)
        return changed

    def _log_chunk(self, key: tuple[int, int, int], states: NDArray[np.uint8]) -> int:
        """Log chunk ``key`` if its ``states`` differ from those last logged; 1 if it did."""
        c_lo = np.asarray(key, dtype=np.int64) * CHUNK
        before = self._logged.get(key)
        if before is None:
            if not states.any():
                return 0
            before = np.zeros_like(states)
        elif np.array_equal(before, states):
            return 0
        rr, res = self._rr, self.grid.resolution
        name = f"c{key[0]}_{key[1]}_{key[2]}"
        for state, layer in _LAYERS:
            was, now = before == state, states == state
            if not (was.any() or now.any()) or np.array_equal(was, now):
                continue
            self.logged_counts[state] += int(now.sum()) - int(was.sum())
            ijk = np.argwhere(now) + c_lo
            if state == State.EMPTY:
                ijk = ijk[np.all(ijk % 2 == 0, axis=1)]
                arch = rr.Points3D(self.grid.centers(ijk), radii=0.3 * res,
                                   colors=STATE_COLORS[state])
            else:
                arch = rr.Boxes3D(centers=self.grid.centers(ijk),
                                  half_sizes=np.full((len(ijk), 3), 0.5 * res),
                                  colors=STATE_COLORS[state], fill_mode="solid")
            self.rec.log(f"world/map/{layer}/{name}", arch)
        self._logged[key] = states.copy()
        self.chunks_logged += 1
        return 1

    # ------------------------------------------------------------------ the sets
    def log_sets(self, sets: Sequence[ContactSet]) -> int:
        """Log every set whose size or status changed since it was last logged; how many."""
        rr, grid = self._rr, self.grid
        changed = 0
        for s in sets:
            now = (s.status.value, s.size)
            if self._sets.get(s.id) == now:
                continue
            self._sets[s.id] = now
            centres = grid.centers(grid.unlinear(np.asarray(s.voxels)))
            self.rec.log(f"world/sets/{s.id}", rr.Points3D(
                centres, radii=0.25 * grid.resolution, colors=SET_COLORS[s.status]))
            changed += 1
        return changed


def _inside(key: tuple[int, int, int],
            bounds: tuple[NDArray[np.int64], NDArray[np.int64]] | None) -> bool:
    """Whether chunk ``key`` meets the index box ``bounds`` (None: nothing explored)."""
    if bounds is None:
        return False
    lo = np.asarray(key) * CHUNK
    return bool(np.all(lo < bounds[1]) and np.all(bounds[0] < lo + CHUNK))
