"""The voxel map of Algorithm 1: four states over a target volume, stored sparsely.

Memory grows with the explored region, not with the target volume: regions of
one state are single tree entries (see :mod:`explorer.map.kernels` for the layout),
so a 1 m^3 target at 1 mm (10^9 voxels) costs a 16 KiB top table until the
finger sweeps it.

Voxel ``(i, j, k)`` has its centre at ``origin + (i + 0.5, j + 0.5, k + 0.5) *
resolution``, as in the ``map.npz`` contract of DESIGN.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import InvalidInputError, TargetVolumeError
from explorer.map import kernels as _kernels
from explorer.map import sdf_kernel as _sdf_kernel
from explorer.map import tree as _tree
from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.octree import count_region_leaves, count_region_leaves_dense
from robots.poses import as_pose_fast

# numba dispatchers are untyped; mypy's view of their __call__ is wrong
K: Any = _kernels
SDF: Any = _sdf_kernel
TREE: Any = _tree

#: Largest number of voxels a target volume may hold (int64 keys stay exact far above).
MAX_VOXELS = 1 << 42
#: Largest top table [bytes] we allocate (cells of 64^3 voxels).
MAX_TOP_BYTES = 256 << 20


class State(IntEnum):
    """Voxel states of the Space-Sweeping algorithm."""

    UNEXPLORED = _tree.UNEXPLORED
    EMPTY = _tree.EMPTY
    POSSIBLE_CONTACT = _tree.POSSIBLE_CONTACT
    CONTACT = _tree.CONTACT


@dataclass(frozen=True)
class Grid:
    """Geometry of the discretized target volume.

    Attributes:
        origin: world coordinates [m] of the outer corner of voxel (0, 0, 0).
        resolution: voxel edge [m].
        shape: voxels along x, y, z.
    """

    origin: tuple[float, float, float]
    resolution: float
    shape: tuple[int, int, int]

    @classmethod
    def from_bounds(
        cls, lo: ArrayLike, hi: ArrayLike, resolution: float, snap: bool = True
    ) -> Grid:
        """Grid covering the box ``lo``..``hi`` [m] with voxels of ``resolution`` [m].

        The box is rounded outwards to whole voxels; with ``snap`` (the default)
        the origin is first moved down onto a multiple of the resolution.

        Raises:
            InvalidInputError: resolution not a positive finite number, or bounds
                not finite with ``lo < hi``.
            TargetVolumeError: the volume has more voxels than a map can hold.
        """
        res = _check_resolution(resolution)
        lo_a = np.asarray(lo, dtype=np.float64).reshape(-1)
        hi_a = np.asarray(hi, dtype=np.float64).reshape(-1)
        if lo_a.shape != (3,) or hi_a.shape != (3,):
            raise InvalidInputError(f"target bounds need 3 coordinates each, got {lo!r}, {hi!r}")
        if not (np.all(np.isfinite(lo_a)) and np.all(np.isfinite(hi_a))):
            raise InvalidInputError(f"target bounds must be finite, got {lo!r}, {hi!r}")
        if np.any(hi_a <= lo_a):
            raise InvalidInputError(f"target bounds need lo < hi on every axis, got {lo!r}, {hi!r}")
        extent = (hi_a - lo_a) / res
        if np.any(extent > 2.0**40):
            raise TargetVolumeError(f"target {extent.tolist()} voxels per axis cannot be held")
        if snap:
            # voxel faces on multiples of the resolution: the map's voxels are then exactly
            # the leaves of an OctoMap of that resolution (see explorer.io.export)
            lo_a = np.floor(lo_a / res + 1e-9) * res
            extent = (hi_a - lo_a) / res
        n = np.maximum(np.ceil(extent - 1e-9), 1).astype(np.int64)
        return cls(tuple(lo_a.tolist()), res, tuple(int(v) for v in n))  # type: ignore[arg-type]

    @property
    def origin_array(self) -> NDArray[np.float64]:
        """Origin as an array [m]."""
        return np.asarray(self.origin, dtype=np.float64)

    @property
    def upper(self) -> NDArray[np.float64]:
        """World coordinates [m] of the far corner of the grid."""
        return self.origin_array + np.asarray(self.shape) * self.resolution

    def centers(self, ijk: ArrayLike) -> NDArray[np.float64]:
        """World centres [m] of voxels ``ijk`` (n, 3)."""
        idx = np.asarray(ijk, dtype=np.int64).reshape(-1, 3)
        o = self.origin_array
        r = self.resolution
        return np.stack([o[a] + (idx[:, a] + 0.5) * r for a in range(3)], axis=1)

    def index_of(self, points: ArrayLike) -> NDArray[np.int64]:
        """Index of the voxel holding each point (may lie outside the grid)."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return np.floor((p - self.origin_array) / self.resolution).astype(np.int64)

    def in_grid(self, ijk: NDArray[np.int64]) -> NDArray[np.bool_]:
        """True where an index lies inside the grid."""
        return np.all((ijk >= 0) & (ijk < np.asarray(self.shape)), axis=1)

    def linear(self, ijk: NDArray[np.int64]) -> NDArray[np.int64]:
        """Linear keys ``(i * ny + j) * nz + k`` of in-grid indices."""
        _, ny, nz = self.shape
        return (ijk[:, 0] * ny + ijk[:, 1]) * nz + ijk[:, 2]

    def unlinear(self, keys: NDArray[np.int64]) -> NDArray[np.int64]:
        """Indices (n, 3) of linear keys."""
        _, ny, nz = self.shape
        keys = np.asarray(keys, dtype=np.int64)
        return np.stack([keys // (ny * nz), (keys // nz) % ny, keys % nz], axis=1)


def _check_resolution(resolution: float) -> float:
    try:
        res = float(resolution)
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"resolution must be a number in [m], got {resolution!r}") from exc
    if not np.isfinite(res) or res <= 0.0:
        raise InvalidInputError(f"resolution must be a positive finite length in [m], got {res!r}")
    return res


class SweepResult(NamedTuple):
    """What one link update changed (a named tuple: built once per link per tick).

    Attributes:
        emptied: voxels that became Empty.
        contact_emptied: of those, voxels that were PossibleContact or Contact.
    """

    emptied: int
    contact_emptied: int


class VoxelMap:
    """Sparse four-state voxel map over a target volume.

    Args:
        grid: the discretized target volume.
    """

    def __init__(self, grid: Grid) -> None:
        n_vox = int(np.prod(np.asarray(grid.shape, dtype=np.float64)))
        if n_vox > MAX_VOXELS:
            raise TargetVolumeError(
                f"target of {grid.shape} voxels ({n_vox:.3g}) exceeds the "
                f"{MAX_VOXELS:.3g} a map holds"
            )
        top_shape = tuple(int(-(-s // 64)) for s in grid.shape)
        top_bytes = 4 * int(np.prod(top_shape))
        if top_bytes > MAX_TOP_BYTES:
            raise TargetVolumeError(
                f"target of {grid.shape} voxels needs a {top_bytes / 2**20:.0f} MiB top table "
                f"(limit {MAX_TOP_BYTES >> 20} MiB); use a coarser resolution or a smaller volume"
            )
        self._grid = grid
        self._shape = np.asarray(grid.shape, dtype=np.int64)
        self._origin = grid.origin_array
        self._top = np.full(top_shape, TREE.code(TREE.UNEXPLORED), dtype=np.int32)
        self._mids = np.empty((0, 8, 8, 8), dtype=np.int32)
        self._leaves = np.empty((0, 8, 8, 8), dtype=np.uint8)
        self._mid_free = np.empty(0, dtype=np.int32)
        self._leaf_free = np.empty(0, dtype=np.int32)
        self._meta = np.zeros(4, dtype=np.int64)  # mid hwm, leaf hwm, free mids, free leaves
        self._grow(8, 64)

    @classmethod
    def from_bounds(
        cls, lo: ArrayLike, hi: ArrayLike, resolution: float = 0.001, snap: bool = True
    ) -> VoxelMap:
        """Map over the box ``lo``..``hi`` [m] at ``resolution`` [m] (default 1 mm).

        See :meth:`Grid.from_bounds` for ``snap``.
        """
        return cls(Grid.from_bounds(lo, hi, resolution, snap))

    # -- basic properties --------------------------------------------------------
    @property
    def grid(self) -> Grid:
        """The discretized target volume."""
        return self._grid

    @property
    def resolution(self) -> float:
        """Voxel edge [m]."""
        return self._grid.resolution

    @property
    def nbytes(self) -> int:
        """Bytes the map's arrays really hold (pool capacity included)."""
        return int(
            self._top.nbytes
            + self._mids.nbytes
            + self._leaves.nbytes
            + self._mid_free.nbytes
            + self._leaf_free.nbytes
            + self._meta.nbytes
        )

    @property
    def leaf_blocks(self) -> int:
        """Leaf blocks (8^3 voxels) in use."""
        return int(self._meta[1] - self._meta[3])

    # -- pools --------------------------------------------------------------------
    def _grow(self, mids: int, leaves: int) -> None:
        def grown(a: NDArray, n: int) -> NDArray:
            out = np.empty((n, *a.shape[1:]), dtype=a.dtype)
            out[: len(a)] = a
            return out

        if mids > len(self._mids):
            self._mids = grown(self._mids, mids)
            self._mid_free = grown(self._mid_free, mids)
        if leaves > len(self._leaves):
            self._leaves = grown(self._leaves, leaves)
            self._leaf_free = grown(self._leaf_free, leaves)

    def _grow_after_overflow(self) -> None:
        self._grow(
            max(8, int(len(self._mids) * 1.5)) if self._meta[0] >= len(self._mids) else 0,
            max(64, int(len(self._leaves) * 1.25)) if self._meta[1] >= len(self._leaves) else 0,
        )

    def _pools(self) -> tuple[NDArray, ...]:
        return (self._top, self._mids, self._leaves, self._mid_free, self._leaf_free, self._meta)

    # -- updates -------------------------------------------------------------------
    def sweep(self, link: LinkVoxelizer, pose: ArrayLike) -> SweepResult:
        """Set Empty every voxel wholly inside ``link`` (shrunk by its margin) at ``pose``.

        Args:
            link: the link shape prepared at this map's resolution.
            pose: 4x4 world pose of the link's shape frame.

        Raises:
            InvalidInputError: the link was prepared for another resolution.
            InvalidPoseError: the pose is not a finite rigid transform.
        """
        if link.resolution != self.resolution:
            raise InvalidInputError(
                f"link prepared for resolution {link.resolution} m, map has {self.resolution} m"
            )
        return self.sweep_checked(link, as_pose_fast(pose, "link pose"))

    def sweep_checked(self, link: LinkVoxelizer, T: NDArray[np.float64]) -> SweepResult:
        """:meth:`sweep` for a caller that has checked ``T`` (4x4 float64 rigid) and the link."""
        emptied = contact = 0
        while True:
            if link.kind == K.SHAPE_BOX:
                status, e, c = K.sweep_box(
                    *self._pools(),
                    self._shape,
                    self._origin,
                    self.resolution,
                    T,
                    link.params,
                    link.inside_margin,
                )
            else:
                status, e, c = SDF.sweep_sdf(
                    *self._pools(),
                    self._shape,
                    self._origin,
                    self.resolution,
                    T,
                    link.kind,
                    link.params,
                    link.grid,
                    link.grid_origin,
                    link.grid_spacing,
                    link.bbox_center,
                    link.bbox_half,
                    link.sdf_threshold,
                )
            emptied += e
            contact += c
            if status != TREE.OVERFLOW:
                return SweepResult(emptied, contact)
            self._grow_after_overflow()

    def set_states(self, ijk: ArrayLike, states: ArrayLike) -> None:
        """Write ``states`` (one per voxel, or one for all) into voxels ``ijk`` (n, 3)."""
        idx = self._checked_indices(ijk)
        st = np.broadcast_to(np.asarray(states, dtype=np.uint8), (len(idx),)).copy()
        if np.any(st > TREE.CONTACT):
            raise InvalidInputError(f"states must be 0..3, got max {int(st.max())}")
        while TREE.set_states(*self._pools(), idx, st) == TREE.OVERFLOW:
            self._grow_after_overflow()

    def compact(self) -> None:
        """Merge uniform blocks (after bulk :meth:`set_states`)."""
        TREE.collapse_all(*self._pools())

    # -- queries -------------------------------------------------------------------
    def states_at(self, ijk: ArrayLike) -> NDArray[np.uint8]:
        """States of voxels ``ijk`` (n, 3), all inside the grid."""
        return TREE.get_states(self._top, self._mids, self._leaves, self._checked_indices(ijk))

    def states_at_points(self, points: ArrayLike) -> NDArray[np.uint8]:
        """State of the voxel holding each world point; Unexplored outside the grid."""
        idx = self._grid.index_of(points)
        out = np.zeros(len(idx), dtype=np.uint8)
        ok = self._grid.in_grid(idx)
        if np.any(ok):
            out[ok] = TREE.get_states(self._top, self._mids, self._leaves, idx[ok])
        return out

    def dense(self, lo: ArrayLike | None = None, hi: ArrayLike | None = None) -> NDArray[np.uint8]:
        """Dense copy of voxels ``lo <= ijk < hi`` (default: the whole grid)."""
        lo_a = np.zeros(3, np.int64) if lo is None else np.asarray(lo, dtype=np.int64)
        hi_a = self._shape.copy() if hi is None else np.asarray(hi, dtype=np.int64)
        lo_a = np.clip(lo_a, 0, self._shape)
        hi_a = np.clip(hi_a, lo_a, self._shape)
        n = int(np.prod(hi_a - lo_a))
        if n > (1 << 31):
            raise TargetVolumeError(f"a dense copy of {n:.3g} voxels is too large")
        return TREE.dense_box(self._top, self._mids, self._leaves, lo_a, hi_a)

    def explored_bounds(self) -> tuple[NDArray[np.int64], NDArray[np.int64]] | None:
        """Index bounds (lo, hi exclusive) of every voxel that is not Unexplored, or None."""
        lo, hi = TREE.explored_bounds(self._top, self._mids, self._leaves)
        if hi[0] <= 0:
            return None
        return np.minimum(lo, self._shape), np.minimum(hi, self._shape)

    def voxels_in_state(self, state: int) -> NDArray[np.int64]:
        """Indices (n, 3) of every voxel in ``state`` (Unexplored not allowed)."""
        if state == TREE.UNEXPLORED:
            raise InvalidInputError("listing Unexplored voxels would enumerate the target volume")
        bounds = self.explored_bounds()
        if bounds is None:
            return np.empty((0, 3), dtype=np.int64)
        lo, hi = bounds
        return np.argwhere(self.dense(lo, hi) == state).astype(np.int64) + lo

    def counts(self) -> dict[State, int]:
        """Number of voxels in each state (Unexplored by difference)."""
        bounds = self.explored_bounds()
        total = int(np.prod(self._shape))
        out = {s: 0 for s in State}
        if bounds is not None:
            d = self.dense(*bounds)
            c = np.bincount(d.reshape(-1), minlength=4)
            for s in (State.EMPTY, State.POSSIBLE_CONTACT, State.CONTACT):
                out[s] = int(c[s])
        out[State.UNEXPLORED] = total - sum(out.values())
        return out

    def _checked_indices(self, ijk: ArrayLike) -> NDArray[np.int64]:
        idx = np.ascontiguousarray(np.asarray(ijk, dtype=np.int64).reshape(-1, 3))
        if len(idx) and not np.all(self._grid.in_grid(idx)):
            bad = idx[~self._grid.in_grid(idx)][0].tolist()
            raise InvalidInputError(f"voxel index {bad} lies outside the grid {self._grid.shape}")
        return idx

    def node_count(self) -> int:
        """Leaves of the minimal region octree over the map (quadtree if one layer thick).

        The tree's root is the smallest power-of-two cube (square) of voxels
        anchored at voxel (0, 0, 0) that covers the grid; space beyond the grid
        counts as Unexplored. Eight (four) children merge when all are leaves of
        one state.
        """
        if self.grid.shape[2] == 1:
            return count_region_leaves_dense(self.dense()[:, :, 0])
        return count_region_leaves(self._top, self._mids, self._leaves, int(self._meta[0]),
                                   int(self._meta[1]))

    def copy(self) -> VoxelMap:
        """Deep copy."""
        other = VoxelMap.__new__(VoxelMap)
        other.__dict__.update(
            {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in self.__dict__.items()}
        )
        return other


def candidate_box(
    grid: Grid, link: LinkVoxelizer, T: NDArray[np.float64], grow: float = 0.0
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Index bounds (lo, hi exclusive) of voxels whose centres may lie near the link."""
    R, p = T[:3, :3], T[:3, 3]
    c = link.world_center(R, p)
    e = link.world_extent(R, grow) + grid.resolution
    lo = np.floor((c - e - grid.origin_array) / grid.resolution - 0.5).astype(np.int64)
    hi = np.ceil((c + e - grid.origin_array) / grid.resolution - 0.5).astype(np.int64) + 1
    shape = np.asarray(grid.shape)
    return np.clip(lo, 0, shape), np.clip(hi, 0, shape)
