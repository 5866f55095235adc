"""Solid shapes in their own frame: the one geometric vocabulary of the project.

Finger links, test objects and planner collision bodies are all described by
these shapes, so the sweeper, the simulator and the planner agree on one
geometry. Every shape is a closed solid with its frame at its centre
(a cylinder's and capsule's axis along z); a :class:`Mesh` keeps its file's own
frame. All lengths are in [m].

Each shape answers, for points in its own frame:

- :meth:`Shape.signed_distance`: Euclidean distance to the surface, negative
  inside (1-Lipschitz; exact for every shape here);
- :meth:`Shape.normals`: outward unit normal of the nearest surface point;
- :meth:`Shape.local_bounds`: the tight axis-aligned bounds of the solid.
"""

from __future__ import annotations

import dataclasses
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from robots.exceptions import InvalidShapeError
from robots.mesh_distance import mesh_closest_face_nb, mesh_signed_distance
from robots.mesh_repair import repair_mesh


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise InvalidShapeError(f"{name} must be a positive finite length in [m], got {value!r}")
    return v


def _positive_fields(shape: Shape, *names: str) -> None:
    """Check (and store as floats) the named dimensions of a frozen shape: finite, > 0 [m]."""
    for name in names:
        value = _positive(f"{shape.kind} {name}", getattr(shape, name))
        object.__setattr__(shape, name, value)


def _points(points: ArrayLike) -> NDArray[np.float64]:
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1:
        p = p.reshape(1, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {p.shape}")
    return p


class Shape(ABC):
    """A closed solid in its own frame."""

    kind: ClassVar[str]

    @abstractmethod
    def signed_distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance [m] of each point (n, 3) to the surface; negative inside."""

    @abstractmethod
    def local_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Lower and upper corners [m] of the solid's axis-aligned bounds."""

    @abstractmethod
    def to_trimesh(self) -> trimesh.Trimesh:
        """A triangle mesh of the surface (for simulators and pictures)."""

    def describe(self) -> dict[str, Any]:
        """JSON-ready description, e.g. ``{"kind": "box", "size": [...]}``.

        The kind and the dataclass fields of a primitive (a mesh says more of itself).
        """
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}  # type: ignore[arg-type]
        return {"kind": self.kind, **{k: list(v) if isinstance(v, tuple) else v
                                      for k, v in values.items()}}

    def normals(self, points: ArrayLike) -> NDArray[np.float64]:
        """Outward unit normals at the surface points nearest ``points`` (n, 3).

        Computed as the central-difference gradient of the signed distance
        (step 1e-6 m), which is exact away from edges and corners.
        """
        p = _points(points)
        eps = 1e-6
        g = np.empty_like(p)
        for axis in range(3):
            d = np.zeros(3)
            d[axis] = eps
            g[:, axis] = self.signed_distance(p + d) - self.signed_distance(p - d)
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        return g / np.where(norm > 0.0, norm, 1.0)

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True where a point is strictly inside the solid."""
        return self.signed_distance(points) < 0.0

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of a sphere about the frame origin that holds the solid."""
        lo, hi = self.local_bounds()
        return float(np.linalg.norm(np.maximum(np.abs(lo), np.abs(hi))))


@dataclass(frozen=True)
class Box(Shape):
    """Rectangular box centred on its frame; ``size`` = edge lengths (x, y, z) [m]."""

    size: tuple[float, float, float]
    kind: ClassVar[str] = "box"

    def __post_init__(self) -> None:
        if len(self.size) != 3:
            raise InvalidShapeError(f"box size needs 3 edge lengths, got {self.size!r}")
        object.__setattr__(
            self, "size", tuple(_positive(f"box size[{i}]", s) for i, s in enumerate(self.size))
        )

    @property
    def half_extents(self) -> NDArray[np.float64]:
        """Half edge lengths [m]."""
        return 0.5 * np.asarray(self.size)

    def signed_distance(self, points: ArrayLike) -> NDArray[np.float64]:  # noqa: D102
        q = np.abs(_points(points)) - self.half_extents
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        inside = np.minimum(q.max(axis=1), 0.0)
        return outside + inside

    def local_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # noqa: D102
        return -self.half_extents, self.half_extents.copy()

    def to_trimesh(self) -> trimesh.Trimesh:  # noqa: D102
        return trimesh.creation.box(extents=self.size)


@dataclass(frozen=True)
class Cylinder(Shape):
    """Solid cylinder, axis along z, centred; ``radius`` and ``height`` [m]."""

    radius: float
    height: float
    kind: ClassVar[str] = "cylinder"

    def __post_init__(self) -> None:
        _positive_fields(self, "radius", "height")

    def signed_distance(self, points: ArrayLike) -> NDArray[np.float64]:  # noqa: D102
        p = _points(points)
        dr = np.hypot(p[:, 0], p[:, 1]) - self.radius
        dz = np.abs(p[:, 2]) - 0.5 * self.height
        outside = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
        return outside + np.minimum(np.maximum(dr, dz), 0.0)

    def local_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # noqa: D102
        h = np.array([self.radius, self.radius, 0.5 * self.height])
        return -h, h

    def to_trimesh(self) -> trimesh.Trimesh:  # noqa: D102
        return trimesh.creation.cylinder(radius=self.radius, height=self.height, sections=64)


@dataclass(frozen=True)
class Capsule(Shape):
    """Capsule: points within ``radius`` of the z segment of ``length`` [m] (centred)."""

    radius: float
    length: float
    kind: ClassVar[str] = "capsule"

    def __post_init__(self) -> None:
        _positive_fields(self, "radius", "length")

    def signed_distance(self, points: ArrayLike) -> NDArray[np.float64]:  # noqa: D102
        p = _points(points).copy()
        p[:, 2] -= np.clip(p[:, 2], -0.5 * self.length, 0.5 * self.length)
        return np.linalg.norm(p, axis=1) - self.radius

    def local_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # noqa: D102
        h = np.array([self.radius, self.radius, 0.5 * self.length + self.radius])
        return -h, h

    def to_trimesh(self) -> trimesh.Trimesh:  # noqa: D102
        return trimesh.creation.capsule(height=self.length, radius=self.radius, count=[32, 32])


@dataclass(frozen=True)
class Sphere(Shape):
    """Solid ball of ``radius`` [m] about the frame origin."""

    radius: float
    kind: ClassVar[str] = "sphere"

    def __post_init__(self) -> None:
        _positive_fields(self, "radius")

    def signed_distance(self, points: ArrayLike) -> NDArray[np.float64]:  # noqa: D102
        return np.linalg.norm(_points(points), axis=1) - self.radius

    def local_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # noqa: D102
        h = np.full(3, self.radius)
        return -h, h

    def to_trimesh(self) -> trimesh.Trimesh:  # noqa: D102
        return trimesh.creation.icosphere(subdivisions=4, radius=self.radius)


@dataclass(frozen=True, eq=False)
class Mesh(Shape):
    """A closed (watertight), consistently oriented triangle mesh [m], concave allowed.

    Arrays are copied and made read-only, so callers cannot change the shape
    after construction. Coincident vertices are merged unless merging them would
    open the surface (two bodies touching along an edge keep their own vertices).
    ``repaired`` is a one-line note of what :func:`robots.mesh_repair.repair_mesh`
    did to make a file a solid (None if the file was one). ``pieces``, where the
    mesh's maker knows them, are convex parts whose union is exactly the solid, each
    as the points it is the hull of (a simulator collides a concave mesh as them;
    None: not known).
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    source: str | None = None
    repaired: str | None = None
    pieces: tuple[NDArray[np.float64], ...] | None = field(default=None, repr=False,
                                                           compare=False)
    _cache: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    kind: ClassVar[str] = "mesh"

    def __post_init__(self) -> None:
        v = np.array(self.vertices, dtype=np.float64, copy=True)
        f = np.array(self.faces, dtype=np.int64, copy=True)
        where = f" ({self.source})" if self.source else ""
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4:
            raise InvalidShapeError(f"mesh{where}: vertices must be (n>=4, 3), got {v.shape}")
        if f.ndim != 2 or f.shape[1] != 3 or len(f) < 4:
            raise InvalidShapeError(f"mesh{where}: faces must be (m>=4, 3), got {f.shape}")
        if not np.all(np.isfinite(v)):
            raise InvalidShapeError(f"mesh{where}: vertices contain NaN or infinity")
        if f.min() < 0 or f.max() >= len(v):
            raise InvalidShapeError(f"mesh{where}: face indices out of range 0..{len(v) - 1}")
        tm = trimesh.Trimesh(vertices=v, faces=f, process=True)
        if not tm.is_watertight:
            unmerged = trimesh.Trimesh(vertices=v, faces=f, process=False)
            unmerged.remove_unreferenced_vertices()
            tm = unmerged if unmerged.is_watertight else tm
        if not tm.is_watertight:
            raise InvalidShapeError(f"mesh{where}: not watertight (a closed solid is needed)")
        if tm.volume < 0:
            tm.invert()
        if not tm.is_winding_consistent or tm.volume <= 0:
            raise InvalidShapeError(f"mesh{where}: inconsistent winding or zero volume")
        v = np.ascontiguousarray(tm.vertices, dtype=np.float64)
        f = np.ascontiguousarray(tm.faces, dtype=np.int64)
        v.setflags(write=False)
        f.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        if self.pieces is not None:
            object.__setattr__(self, "pieces", _checked_pieces(self.pieces, where))

    def scaled(self, factor: float) -> Mesh:
        """A copy with every coordinate (of the mesh and its pieces) times ``factor``."""
        pieces = None if self.pieces is None else tuple(p * factor for p in self.pieces)
        return Mesh(self.vertices * factor, self.faces, source=self.source,
                    repaired=self.repaired, pieces=pieces)

    @classmethod
    def from_trimesh(cls, tm: trimesh.Trimesh, source: str | None = None) -> Mesh:
        """Wrap a trimesh mesh."""
        return cls(np.asarray(tm.vertices), np.asarray(tm.faces), source=source)

    @classmethod
    def from_file(cls, path: str | Path, scale: float = 1.0) -> Mesh:
        """Load an ``.obj``/``.stl`` (or any format trimesh reads), coordinates times ``scale``.

        A file that is not a closed solid is repaired where it can be
        (:func:`robots.mesh_repair.repair_mesh`); ``repaired`` says what was done.

        Raises:
            InvalidShapeError: no such file, unreadable, or not repairable into a solid.
        """
        p = Path(path)
        scale = _positive(f"scale for {p}", scale)
        if not p.is_file():
            raise InvalidShapeError(f"mesh file {p} does not exist")
        try:
            tm = trimesh.load(p, force="mesh", process=False)
        except Exception as exc:  # trimesh raises many kinds
            raise InvalidShapeError(f"mesh file {p} could not be read: {exc}") from exc
        if not isinstance(tm, trimesh.Trimesh) or len(tm.faces) == 0:
            raise InvalidShapeError(f"mesh file {p} holds no triangles")
        fixed, note = repair_mesh(np.asarray(tm.vertices) * scale, np.asarray(tm.faces),
                                  f"mesh file {p}")
        return cls(np.asarray(fixed.vertices), np.asarray(fixed.faces), source=str(p),
                   repaired=note)

    def signed_distance(self, points: ArrayLike, cap: float | None = None
                        ) -> NDArray[np.float64]:
        """Signed distance [m] (negative inside); beyond ``cap`` [m] reported as ``cap``."""
        return mesh_signed_distance(_points(points), self.vertices, self.faces, cap)

    def normals(self, points: ArrayLike) -> NDArray[np.float64]:
        """Outward normal of the triangle nearest each point."""
        p = np.ascontiguousarray(_points(points))
        idx = mesh_closest_face_nb(p, np.ascontiguousarray(self.vertices[self.faces]))
        tri = self.vertices[self.faces[idx]]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    def local_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # noqa: D102
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def to_trimesh(self) -> trimesh.Trimesh:  # noqa: D102
        # as they are: bodies touching along an edge keep their own vertices there
        return trimesh.Trimesh(vertices=self.vertices.copy(), faces=self.faces.copy(),
                               process=False)

    def describe(self) -> dict[str, Any]:  # noqa: D102
        out: dict[str, Any] = {"kind": "mesh", "triangles": len(self.faces)}
        if self.source:
            out["path"] = self.source
        if self.repaired:
            out["repaired"] = self.repaired
        return out

    def sdf_grid(self, spacing: float, pad: float) -> tuple[NDArray, float, NDArray]:
        """Signed distances sampled on a regular grid over the bounds grown by ``pad``.

        Returns ``(origin, spacing, values)``: sample (i, j, k) lies at
        ``origin + (i, j, k) * spacing``. Cached per (spacing, pad).
        """
        key = f"{spacing:.9g}/{pad:.9g}"
        if key not in self._cache:
            lo, hi = self.local_bounds()
            lo = lo - pad
            n = np.ceil((hi + pad - lo) / spacing).astype(int) + 1
            axes = [lo[i] + spacing * np.arange(n[i]) for i in range(3)]
            grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
            values = self.signed_distance(grid).reshape(tuple(n))
            values.setflags(write=False)
            self._cache[key] = (lo, float(spacing), values)
        return self._cache[key]


def _checked_pieces(pieces: tuple[ArrayLike, ...], where: str
                    ) -> tuple[NDArray[np.float64], ...]:
    out = []
    for piece in pieces:
        a = np.array(piece, dtype=np.float64, copy=True)
        if a.ndim != 2 or a.shape[1] != 3 or len(a) < 4 or not np.all(np.isfinite(a)):
            raise InvalidShapeError(f"mesh{where}: a convex piece must be (n>=4, 3) finite "
                                    f"points, got {a.shape}")
        a.setflags(write=False)
        out.append(a)
    if not out:
        raise InvalidShapeError(f"mesh{where}: pieces, if given, are at least one")
    return tuple(out)


def l_block(
    leg_x: float = 0.06, leg_y: float = 0.06, width: float = 0.025, height: float = 0.08
) -> Mesh:
    """A concave L-shaped prism: two legs of ``width`` meeting at a right angle, centred."""
    a, b, w = leg_x, leg_y, width
    pts = np.array([[0, 0], [a, 0], [a, w], [w, w], [w, b], [0, b]], dtype=np.float64)
    tris = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    return _prism(pts - [a / 2, b / 2], tris, height, "l_block")


def u_channel(
    width: float = 0.07, depth: float = 0.05, wall: float = 0.015, height: float = 0.06
) -> Mesh:
    """A concave U-shaped prism (open towards +y): a base and two walls, centred."""
    W, D, t = width, depth, wall
    pts = np.array(
        [[0, 0], [W, 0], [W, D], [W - t, D], [W - t, t], [t, t], [t, D], [0, D]], dtype=np.float64
    )
    tris = np.array([[0, 1, 4], [1, 2, 3], [1, 3, 4], [0, 4, 5], [0, 5, 6], [0, 6, 7]])
    return _prism(pts - [W / 2, D / 2], tris, height, "u_channel")


def _prism(polygon: NDArray, triangles: NDArray, height: float, name: str) -> Mesh:
    h = _positive("height", height)
    tm = trimesh.creation.extrude_triangulation(polygon, triangles, h)
    tm.apply_translation([0.0, 0.0, -0.5 * h])
    pieces = triangle_prisms(polygon, triangles, -0.5 * h, 0.5 * h)
    return Mesh(np.asarray(tm.vertices), np.asarray(tm.faces), source=name, pieces=pieces)


def triangle_prisms(points: ArrayLike, triangles: ArrayLike, z0: float, z1: float
                    ) -> tuple[NDArray[np.float64], ...]:
    """Each triangle of a 2-D triangulation extruded from ``z0`` to ``z1`` [m].

    The prisms are convex and together the extruded section: a prism mesh's
    :attr:`Mesh.pieces`. Each is its 6 corners (6, 3).
    """
    p = np.asarray(points, dtype=np.float64)
    return tuple(np.concatenate([np.column_stack([p[t], np.full(3, z)]) for z in (z0, z1)])
                 for t in np.asarray(triangles))
