"""Which voxels a finger link fills, and which its surface touches.

:class:`LinkVoxelizer` binds a :class:`robots.shapes.Shape` to a voxel size and
a safety margin. It holds the parameters the numba kernels need, and the two
predicates in plain numpy (the reference the kernels are tested against):

- :meth:`LinkVoxelizer.inside` — the voxel cube lies wholly inside the link
  shrunk by the margin (conservative: it may say False for a voxel that is
  inside, never True for one that is not);
- :meth:`LinkVoxelizer.touches` — the voxel cube may meet the shell of points
  within the margin of the link's surface, i.e. may hold the contact point when
  the link reports contact (conservative the other way: never False for a voxel
  that meets the shell). A voxel that is inside never touches.

The margin [m] stands for everything that makes the measured link differ from
the real one: sensor noise and the simulator's penetration of contacts.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import InvalidInputError
from explorer.map import kernels as K
from robots.shapes import Box, Capsule, Cylinder, Mesh, Shape, Sphere

_SQRT3_2 = 0.8660254037844386
#: Extra reach [m] of :meth:`LinkVoxelizer.touches`, so that a voxel meeting the
#: surface at a single point (a contact exactly on a voxel corner) is never lost
#: to rounding. Only ever adds candidates.
TOUCH_SLACK = 1e-9
_NO_GRID = np.zeros((1, 1, 1))


@dataclass(frozen=True, eq=False)
class LinkVoxelizer:
    """A link shape prepared for voxel predicates at one resolution and margin.

    Attributes:
        shape: the link's solid, in its own frame.
        resolution: voxel edge in [m].
        margin: safety margin in [m] by which the link is shrunk before emptying
            voxels and grown before collecting contact candidates.
        mesh_grid_spacing: sample spacing [m] of a mesh link's distance grid
            (default: a quarter of the voxel edge).
        edge_radius: a box link's edges and corners are rounded by this [m] (the
            link is the box shrunk by it, grown by a ball of it: what Bullet's
            collision margin makes of a box). :meth:`inside` (and a sweep of this
            voxelizer) takes the sharp box shrunk by :attr:`inside_margin`, which
            lies inside the rounded one shrunk by ``margin``; :meth:`touches`
            grows the sharp box (which holds the rounded one): both conservative.
            The sweeper collects candidates with this and empties, more tightly,
            the union of three sharp boxes (``Sweeper._emptying``).
    """

    shape: Shape
    resolution: float
    margin: float
    mesh_grid_spacing: float | None = None
    edge_radius: float = 0.0
    kind: int = field(init=False)
    params: NDArray[np.float64] = field(init=False, repr=False)
    grid: NDArray[np.float64] = field(init=False, repr=False)
    grid_origin: NDArray[np.float64] = field(init=False, repr=False)
    grid_spacing: float = field(init=False)
    bbox_center: NDArray[np.float64] = field(init=False, repr=False)
    bbox_half: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        res = float(self.resolution)
        margin = float(self.margin)
        if not np.isfinite(res) or res <= 0.0:
            raise InvalidInputError(f"resolution must be a positive length in [m], got {res!r}")
        if not np.isfinite(margin) or margin < 0.0:
            raise InvalidInputError(f"margin must be a finite length >= 0 in [m], got {margin!r}")
        rho = float(self.edge_radius)
        if not np.isfinite(rho) or rho < 0.0:
            raise InvalidInputError(f"edge_radius must be a finite length >= 0 in [m], got {rho!r}")
        object.__setattr__(self, "resolution", res)
        object.__setattr__(self, "margin", margin)
        object.__setattr__(self, "edge_radius", rho)
        s = self.shape
        grid, grid_origin, spacing = _NO_GRID, np.zeros(3), 1.0
        if isinstance(s, Box):
            kind, params = K.SHAPE_BOX, s.half_extents
        elif isinstance(s, Capsule):
            kind, params = K.SHAPE_CAPSULE, np.array([s.radius, 0.5 * s.length])
        elif isinstance(s, Cylinder):
            kind, params = K.SHAPE_CYLINDER, np.array([s.radius, 0.5 * s.height])
        elif isinstance(s, Sphere):
            kind, params = K.SHAPE_SPHERE, np.array([s.radius])
        elif isinstance(s, Mesh):
            kind, params = K.SHAPE_MESH, np.zeros(1)
            spacing = float(self.mesh_grid_spacing or 0.25 * res)
            grid_origin, spacing, grid = s.sdf_grid(spacing, pad=spacing)
        else:
            raise InvalidInputError(f"no voxel predicates for shape kind {type(s).__name__}")
        lo, hi = s.local_bounds()
        for name, value in (
            ("kind", kind),
            ("params", np.ascontiguousarray(params, dtype=np.float64)),
            ("grid", np.ascontiguousarray(grid, dtype=np.float64)),
            ("grid_origin", np.ascontiguousarray(grid_origin, dtype=np.float64)),
            ("grid_spacing", float(spacing)),
            ("bbox_center", 0.5 * (lo + hi)),
            ("bbox_half", 0.5 * (hi - lo)),
        ):
            object.__setattr__(self, name, value)

    # -- parameters shared by kernel and reference -------------------------------
    @property
    def inside_margin(self) -> float:
        """Box only: how far [m] the sharp box is shrunk for the voxels it empties.

        The sharp box shrunk by ``margin + (r - margin) (1 - 1/sqrt 3)`` (``r`` the edge
        radius, when above the margin) lies inside the rounded box shrunk by
        ``margin``: its corners, the farthest points, are then ``r - margin`` from
        the box of half sizes ``h - r``.
        """
        rho, m = self.edge_radius, self.margin
        return m + max(rho - m, 0.0) * (1.0 - 1.0 / np.sqrt(3.0))

    def box_shrunk_half_extents(self, R: NDArray[np.float64]) -> NDArray[np.float64]:
        """Box only: half-extents the voxel *centre* must satisfy, per box axis [m]."""
        a = (np.abs(R[0]) + np.abs(R[1])) + np.abs(R[2])
        return self.params - self.inside_margin - 0.5 * self.resolution * a

    @property
    def sdf_threshold(self) -> float:
        """Non-box shapes: a voxel is inside when its centre's distance is <= this [m]."""
        return -(self.margin + self.resolution * _SQRT3_2)

    # -- numpy predicates over voxel centres (world frame) -----------------------
    def local_coordinates(
        self, R: NDArray[np.float64], p: NDArray[np.float64], centers: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Centres (n, 3) in the link frame, with the kernels' order of operations."""
        dx = centers[:, 0] - p[0]
        dy = centers[:, 1] - p[1]
        dz = centers[:, 2] - p[2]
        return np.stack([R[0, a] * dx + R[1, a] * dy + R[2, a] * dz for a in range(3)], axis=1)

    def inside(
        self, R: NDArray[np.float64], p: NDArray[np.float64], centers: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """True where the voxel around each centre lies wholly in the shrunk link."""
        d = self.local_coordinates(R, p, centers)
        if self.kind == K.SHAPE_BOX:
            hs = self.box_shrunk_half_extents(R)
            if np.any(hs < 0.0):
                return np.zeros(len(d), dtype=bool)
            return np.all(np.abs(d) <= hs, axis=1)
        in_bbox = np.all(np.abs(d - self.bbox_center) <= self.bbox_half, axis=1)
        return in_bbox & (self._sdf_upper(d) <= self.sdf_threshold)

    def touches(
        self, R: NDArray[np.float64], p: NDArray[np.float64], centers: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """True where the voxel may meet the shell within the margin of the surface."""
        d = self.local_coordinates(R, p, centers)
        res, m = self.resolution, self.margin
        if self.kind == K.SHAPE_BOX:
            r = 0.5 * res * ((np.abs(R[0]) + np.abs(R[1])) + np.abs(R[2]))
            near = np.all(np.abs(d) <= self.params + m + r + TOUCH_SLACK, axis=1)
        else:
            near = self.shape.signed_distance(d) <= m + res * _SQRT3_2 + TOUCH_SLACK
        return near & ~self.inside(R, p, centers)

    def _sdf_upper(self, d: NDArray[np.float64]) -> NDArray[np.float64]:
        d0, d1, d2 = d[:, 0], d[:, 1], d[:, 2]
        pr = self.params
        if self.kind == K.SHAPE_CAPSULE:
            dz = d2 - np.minimum(np.maximum(d2, -pr[1]), pr[1])
            return np.sqrt(d0 * d0 + d1 * d1 + dz * dz) - pr[0]
        if self.kind == K.SHAPE_CYLINDER:
            dr = np.sqrt(d0 * d0 + d1 * d1) - pr[0]
            dz = np.abs(d2) - pr[1]
            er = np.maximum(dr, 0.0)
            ez = np.maximum(dz, 0.0)
            return np.sqrt(er * er + ez * ez) + np.minimum(np.maximum(dr, dz), 0.0)
        if self.kind == K.SHAPE_SPHERE:
            return np.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - pr[0]
        g, go, s = self.grid, self.grid_origin, self.grid_spacing
        idx = np.stack(
            [np.floor((d[:, a] - go[a]) / s + 0.5).astype(np.int64) for a in range(3)], axis=1
        )
        ok = np.all((idx >= 0) & (idx < np.array(g.shape)), axis=1)
        out = np.full(len(d), np.inf)
        ii = idx[ok]
        out[ok] = g[ii[:, 0], ii[:, 1], ii[:, 2]] + s * _SQRT3_2
        return out

    def world_extent(self, R: NDArray[np.float64], grow: float = 0.0) -> NDArray[np.float64]:
        """Half-size [m] of the world AABB of the link's bounds grown by ``grow``."""
        return np.abs(R) @ (self.bbox_half + grow)

    def world_center(self, R: NDArray[np.float64], p: NDArray[np.float64]) -> NDArray:
        """World position [m] of the centre of the link's bounds."""
        return p + R @ self.bbox_center
