"""Seeded test objects nobody tuned for: ``generate(family, seed)``, watertight and placed.

Five families, each built to break touch sensing in its own way (sizes in [m]):

- ``superquadric``: superellipsoids, exponents from round (1.0) to boxy (0.1);
- ``polyhedron``: convex hulls of a few random points, sharp edges at arbitrary angles,
  resting on their largest face;
- ``extrusion``: random convex polygons with rectangular notches cut in, extruded; every
  notch and every wall at least :data:`MIN_FEATURE` wide (a morphological opening and
  closing of the cross-section by a disc of that diameter makes sure);
- ``union``: the boolean union (manifold3d) of two or three boxes, cylinders and spheres;
- ``overhang``: a mushroom, a T-bracket or a block with a handle loop: at least
  :data:`MIN_FEATURE` of clearance under the overhang and through the handle.

Every object's largest dimension lies in [:data:`MIN_SIZE`, :data:`MAX_SIZE`], every
dimension of its bounds is at least :data:`MIN_FEATURE` (the finger's distal link is about
15 mm square), its frame is at the centre of its bounds, and its mesh is a single closed,
consistently wound body of fewer than :data:`MAX_TRIANGLES` triangles. The same
``(family, seed)`` gives the same mesh and placement on every run (the generator is seeded
from a CRC of the family name and the seed, never from Python's ``hash``). Seeds in
:data:`TUNING_SEEDS` are for tuning; figures are reported on :data:`TEST_SET`.

These objects are ground truth for the simulator and the metrics; the agent never reads them.
"""

from __future__ import annotations

import functools
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import manifold3d as mf
import numpy as np
import trimesh
from numpy.typing import NDArray

from robots.poses import rotation_about
from robots.shapes import Mesh, triangle_prisms

#: The families :func:`generate` knows, in the order of the test set.
FAMILIES = ("superquadric", "polyhedron", "extrusion", "union", "overhang")
#: Seeds for tuning; nothing reported comes from them.
TUNING_SEEDS = range(0, 100)
#: Seeds of the fixed test set.
TEST_SEEDS = range(100, 104)
#: The fixed test set: (family, seed), family-major.
TEST_SET = tuple((f, s) for f in FAMILIES for s in TEST_SEEDS)
#: Bounds [m] of an object's largest dimension.
MIN_SIZE, MAX_SIZE = 0.040, 0.120
#: Smallest dimension, wall, notch, clearance and handle opening [m].
MIN_FEATURE = 0.025
#: Most triangles a generated mesh has.
MAX_TRIANGLES = 5000
#: Window [m] (x, y) the footprint of a placed object stays in: within the arm's reach
#: about the default object position (0.5, 0).
REACH_X, REACH_Y = (0.42, 0.62), (-0.12, 0.12)
#: The shapes of the ``overhang`` family, taken in turn by seed.
OVERHANG_VARIANTS = ("mushroom", "bracket", "handle")
_SEGMENTS = 48  # facets around a generated cylinder or sphere
#: What a family's builder returns: the solid, its parameters, and convex pieces whose
#: union is exactly the solid (each as the points it is the hull of; None if convex).
_Built = tuple[trimesh.Trimesh, dict[str, Any], list[NDArray[np.float64]] | None]


@dataclass(frozen=True)
class GeneratedObject:
    """One generated object.

    Attributes:
        family: its family (one of :data:`FAMILIES`).
        seed: its seed.
        mesh: the solid in its own frame (centre of its bounds at the origin) [m].
        params: the numbers it was built from (dimensions in [m]), for tests and reports.
        position: where it is placed [m]: the frame's (x, y, z), resting on the table.
        yaw: its rotation about z [rad], uniform in [0, 2 pi).
    """

    family: str
    seed: int
    mesh: Mesh = field(repr=False)
    params: dict[str, Any]
    position: tuple[float, float, float]
    yaw: float

    def spec(self) -> dict[str, Any]:
        """The object spec (DESIGN.md's form) of this object as placed."""
        return {
            "kind": "generated",
            "family": self.family,
            "seed": self.seed,
            "position": list(self.position),
            "yaw": self.yaw,
        }


class UnknownFamilyError(ValueError):
    """A family :func:`generate` does not know (the message lists the known ones)."""


def check_family_seed(family: str, seed: object) -> int:
    """The seed as an int, after checking ``family`` and ``seed``.

    Raises:
        UnknownFamilyError: ``family`` is not in :data:`FAMILIES`.
        ValueError: ``seed`` is not an integer >= 0.
    """
    if family not in FAMILIES:
        raise UnknownFamilyError(
            f"unknown generated family {family!r}; families: {', '.join(FAMILIES)}"
        )
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"generated object seed must be an integer >= 0, got {seed!r}")
    return int(seed)


@functools.lru_cache(maxsize=64)
def generate(family: str, seed: int) -> GeneratedObject:
    """The object ``(family, seed)``: its mesh, parameters and placement (cached)."""
    seed = check_family_seed(family, seed)
    shape_seq, place_seq = np.random.SeedSequence([zlib.crc32(family.encode()), seed]).spawn(2)
    rng = np.random.default_rng(shape_seq)
    for _ in range(200):  # rejection: redraw until every bound holds
        tm, params, pieces = _BUILDERS[family](rng, seed)
        if _acceptable(tm):
            break
    else:  # pragma: no cover - the builders meet the bounds within a few draws
        raise RuntimeError(f"no acceptable {family} object for seed {seed}")
    lo, hi = tm.bounds
    centre = 0.5 * (lo + hi)
    tm.apply_translation(-centre)
    mesh = Mesh(np.asarray(tm.vertices), np.asarray(tm.faces), source=f"gen:{family}:{seed}",
                pieces=None if pieces is None else tuple(p - centre for p in pieces))
    position, yaw = _placement(mesh, np.random.default_rng(place_seq))
    return GeneratedObject(family, seed, mesh, params, position, yaw)


def _acceptable(tm: trimesh.Trimesh) -> bool:
    if len(tm.faces) < 4:
        return False
    ext = tm.extents
    return bool(
        MIN_SIZE <= ext.max() <= MAX_SIZE
        and ext.min() >= MIN_FEATURE
        and len(tm.faces) < MAX_TRIANGLES
        and tm.is_watertight
        and body_count(tm) == 1
        and tm.volume > 0
    )


def body_count(tm: trimesh.Trimesh) -> int:
    """How many separate solids a closed mesh holds (0 if manifold3d finds it not closed)."""
    mesh = mf.Mesh64(np.asarray(tm.vertices, np.float64), np.asarray(tm.faces, np.uint64))
    solid = mf.Manifold(mesh)
    return 0 if solid.status() != mf.Error.NoError else len(solid.decompose())


def _placement(mesh: Mesh, rng: np.random.Generator) -> tuple[tuple[float, float, float], float]:
    """A yaw uniform in [0, 2 pi) and a position keeping the footprint in the reach window."""
    yaw = float(rng.uniform(0.0, 2.0 * math.pi))
    R = rotation_about([0.0, 0.0, 1.0], yaw)
    v = np.asarray(mesh.vertices) @ R.T
    lo, hi = v.min(axis=0), v.max(axis=0)
    xy = []
    for axis, (a, b) in enumerate((REACH_X, REACH_Y)):
        first, last = a - lo[axis], b - hi[axis]
        xy.append(float(rng.uniform(first, last)) if last > first else 0.5 * (a + b))
    return (xy[0], xy[1], float(-lo[2])), yaw


# --- the families ----------------------------------------------------------------------------


def _superquadric(rng: np.random.Generator, seed: int) -> _Built:
    """Superellipsoid of semi-axes (a, b, c), exponents e1 (latitude) and e2 (longitude)."""
    axes = rng.uniform(0.5 * MIN_FEATURE + 0.003, 0.5 * MAX_SIZE, 3)
    e1, e2 = rng.uniform(0.1, 1.0, 2)

    def f(w: NDArray, e: float) -> NDArray:
        return np.sign(w) * np.abs(w) ** e

    eta = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 25)
    omega = np.linspace(-math.pi, math.pi, 48, endpoint=False)
    E, W = np.meshgrid(eta, omega, indexing="ij")
    pts = np.stack(
        [
            axes[0] * f(np.cos(E), e1) * f(np.cos(W), e2),
            axes[1] * f(np.cos(E), e1) * f(np.sin(W), e2),
            axes[2] * f(np.sin(E), e1),
        ],
        axis=-1,
    ).reshape(-1, 3)
    tm = _to_trimesh(mf.Manifold.hull_points(pts))  # e1, e2 <= 1: the solid is convex
    return tm, {"semi_axes": axes.tolist(), "exponents": [float(e1), float(e2)]}, None


def _polyhedron(rng: np.random.Generator, seed: int) -> _Built:
    """Hull of 6-16 random directions, turned onto its largest face, stretched to a size."""
    n = int(rng.integers(6, 17))
    d = rng.normal(size=(n, 3))
    hull = _to_trimesh(mf.Manifold.hull_points(d / np.linalg.norm(d, axis=1, keepdims=True)))
    down = hull.face_normals[np.argmax(hull.area_faces)]
    T = trimesh.geometry.align_vectors(down, [0.0, 0.0, -1.0])
    hull.apply_transform(T)
    size = rng.uniform(MIN_FEATURE + 0.01, MAX_SIZE, 3)
    hull.apply_scale(size / hull.extents)
    width = _min_width(hull)
    if width < MIN_FEATURE:
        hull.apply_scale(0.0)  # rejected: _acceptable refuses a flat mesh
    return hull, {"points": n, "size": size.tolist(), "min_width": width}, None


def _min_width(hull: trimesh.Trimesh) -> float:
    """Smallest width [m] of a convex mesh over its face normals and 500 fixed directions."""
    d = np.random.default_rng(0).normal(size=(500, 3))
    dirs = np.vstack([hull.face_normals, d / np.linalg.norm(d, axis=1, keepdims=True)])
    proj = np.asarray(hull.vertices) @ dirs.T
    return float((proj.max(axis=0) - proj.min(axis=0)).min())


def _extrusion(rng: np.random.Generator, seed: int) -> _Built:
    """A random convex polygon with 1-3 notches, opened and closed by MIN_FEATURE, extruded."""
    size = rng.uniform(0.07, MAX_SIZE, 2)
    k = int(rng.integers(5, 10))
    ang = np.sort(rng.uniform(0.0, 2.0 * math.pi, k))
    poly = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    base = mf.CrossSection.hull_points(poly.tolist())
    lo, hi = np.asarray(base.bounds()[:2]), np.asarray(base.bounds()[2:])
    base = base.translate((-0.5 * (lo + hi)).tolist()).scale((size / (hi - lo)).tolist())
    notches = []
    section = base
    for _ in range(int(rng.integers(1, 4))):
        width = float(rng.uniform(MIN_FEATURE + 0.002, 0.04))
        depth = float(rng.uniform(0.015, 0.35 * size.min() + 0.01))
        theta = float(rng.uniform(0.0, 2.0 * math.pi))
        # a slot from outside the polygon towards its centre, ``depth`` past the boundary
        reach = _boundary_distance(section, theta)
        slot = mf.CrossSection.square((reach + 1.0, width), center=True)
        slot = slot.translate((0.5 * (reach + 1.0) + reach - depth, 0.0)).rotate(
            math.degrees(theta)
        )
        section = section - slot
        notches.append({"width": width, "depth": depth, "angle": theta})
    r = 0.5 * MIN_FEATURE
    miter = mf.JoinType.Miter
    section = section.offset(-r, miter, 4.0).offset(r, miter, 4.0)  # opening: walls >= 2r
    section = section.offset(r, miter, 4.0).offset(-r, miter, 4.0)  # closing: notches >= 2r
    section = section.simplify(1e-5)
    cut = float(section.hull().area() - section.area())
    if cut < MIN_FEATURE * 0.015:  # no notch survived: redraw
        return trimesh.Trimesh(), {}, None
    height = float(rng.uniform(MIN_FEATURE + 0.005, MAX_SIZE))
    solid = mf.Manifold.extrude(section, height)
    params = {
        "size": size.tolist(),
        "height": height,
        "notches": notches,
        "open_close_radius": r,
        "notch_area": cut,
    }
    return _to_trimesh(solid), params, _prisms(section, height)


def _prisms(section: mf.CrossSection, height: float) -> list[NDArray[np.float64]]:
    """The triangles of ``section``, each extruded from z = 0 to ``height``: convex pieces."""
    polygons = [np.asarray(p, dtype=np.float64) for p in section.to_polygons()]
    return list(triangle_prisms(np.concatenate(polygons), mf.triangulate(polygons), 0.0, height))


def _points(solid: mf.Manifold) -> NDArray[np.float64]:
    return np.asarray(solid.to_mesh64().vert_properties, dtype=np.float64)[:, :3]


def _boundary_distance(section: mf.CrossSection, theta: float) -> float:
    """Distance [m] from the origin to the far boundary of ``section`` along angle ``theta``."""
    lo = section.bounds()
    reach = float(np.hypot(lo[2] - lo[0], lo[3] - lo[1]))
    ray = (
        mf.CrossSection.square((reach, 1e-4)).translate((0.0, -0.5e-4)).rotate(math.degrees(theta))
    )
    hit = ray ^ section
    if hit.is_empty():
        return 0.0
    b = np.asarray(hit.bounds())
    corners = np.array([[b[0], b[1]], [b[2], b[3]], [b[0], b[3]], [b[2], b[1]]])
    return float(np.linalg.norm(corners, axis=1).max())


def _union(rng: np.random.Generator, seed: int) -> _Built:
    """Two or three primitives, each centred inside the one before, joined by a union."""
    parts: list[mf.Manifold] = []
    params: list[dict[str, Any]] = []
    centre = np.zeros(3)
    half = np.zeros(3)
    for i in range(int(rng.integers(2, 4))):
        kind = str(rng.choice(["box", "cylinder", "sphere"]))
        if kind == "box":
            dims = rng.uniform(MIN_FEATURE + 0.005, 0.08, 3)
            m = mf.Manifold.cube(dims.tolist(), center=True)
        elif kind == "cylinder":
            r, h = rng.uniform(0.5 * MIN_FEATURE + 0.003, 0.035), rng.uniform(0.03, 0.09)
            dims = np.array([2 * r, 2 * r, h])
            m = mf.Manifold.cylinder(h, r, r, _SEGMENTS, center=True)
        else:
            r = rng.uniform(0.5 * MIN_FEATURE + 0.003, 0.035)
            dims = np.full(3, 2 * r)
            m = mf.Manifold.sphere(r, _SEGMENTS)
        euler = rng.uniform(0.0, 360.0, 3) if i else np.array([0.0, 0.0, 0.0])
        offset = centre + rng.uniform(-0.8, 0.8, 3) * half if i else np.zeros(3)
        parts.append(m.rotate(euler.tolist()).translate(offset.tolist()))
        params.append(
            {
                "kind": kind,
                "dims": dims.tolist(),
                "euler_deg": euler.tolist(),
                "centre": offset.tolist(),
            }
        )
        centre, half = offset, 0.5 * dims.min() * np.ones(3)  # next centre inside this one
    solid = mf.Manifold.batch_boolean(parts, mf.OpType.Add)
    return _to_trimesh(solid), {"parts": params}, [_points(m) for m in parts]


def _overhang(rng: np.random.Generator, seed: int) -> _Built:
    """A mushroom, a T-bracket or a block with a handle loop (clearances >= MIN_FEATURE)."""
    variant = OVERHANG_VARIANTS[seed % len(OVERHANG_VARIANTS)]  # each in every 3 seeds
    c = MIN_FEATURE
    params: dict[str, Any]
    if variant == "mushroom":
        r_stem = rng.uniform(0.5 * c + 0.002, 0.022)
        r_cap = rng.uniform(r_stem + c + 0.002, 0.058)
        h_stem, t_cap = rng.uniform(c + 0.005, 0.06), rng.uniform(c, 0.04)
        stem = mf.Manifold.cylinder(h_stem + 1e-3, r_stem, r_stem, _SEGMENTS)
        cap = mf.Manifold.cylinder(t_cap, r_cap, r_cap, _SEGMENTS).translate((0, 0, h_stem))
        params = {
            "clearance": h_stem,
            "overhang": r_cap - r_stem,
            "stem_radius": r_stem,
            "cap_radius": r_cap,
            "cap_thickness": t_cap,
        }
        pieces = [stem, cap]
        solid = stem + cap
    elif variant == "bracket":
        stem = rng.uniform(c + 0.005, 0.045, 2)
        over = rng.uniform(c + 0.002, 0.04, 2)  # beyond the stem on -x and +x
        h_stem, t_cap = rng.uniform(c + 0.005, 0.06), rng.uniform(c, 0.04)
        depth = rng.uniform(c + 0.005, 0.06)
        post = mf.Manifold.cube((stem[0], stem[1], h_stem + 1e-3))
        cap_w = over[0] + stem[0] + over[1]
        cap = mf.Manifold.cube((cap_w, max(depth, stem[1]), t_cap)).translate(
            (-over[0], 0.0, h_stem)
        )
        params = {
            "clearance": h_stem,
            "overhang": over.tolist(),
            "stem": stem.tolist(),
            "cap_thickness": t_cap,
        }
        pieces = [post, cap]
        solid = post + cap
    else:
        block = rng.uniform([c + 0.005, c + 0.01, 0.1], [0.05, 0.06, MAX_SIZE])
        bar = rng.uniform(c, 0.03)
        gap_x = rng.uniform(c + 0.005, 0.035)
        gap_z = rng.uniform(c + 0.005, block[2] - 2 * bar)
        z0 = rng.uniform(0.0, block[2] - 2 * bar - gap_z)
        reach = gap_x + bar
        body = mf.Manifold.cube(block.tolist())
        y0 = 0.5 * (block[1] - bar)
        lower = mf.Manifold.cube((reach + 1e-3, bar, bar)).translate((block[0] - 1e-3, y0, z0))
        upper = lower.translate((0.0, 0.0, bar + gap_z))
        outer = mf.Manifold.cube((bar, bar, 2 * bar + gap_z)).translate((block[0] + gap_x, y0, z0))
        params = {
            "clearance": gap_x,
            "opening": [gap_x, gap_z],
            "bar": bar,
            "block": block.tolist(),
        }
        pieces = [body, lower, upper, outer]
        solid = mf.Manifold.batch_boolean(pieces, mf.OpType.Add)
    params["variant"] = variant
    return _to_trimesh(solid), params, [_points(m) for m in pieces]


def _to_trimesh(solid: mf.Manifold) -> trimesh.Trimesh:
    m = solid.to_mesh64()
    return trimesh.Trimesh(np.asarray(m.vert_properties)[:, :3], np.asarray(m.tri_verts))


_BUILDERS: dict[str, Callable[[np.random.Generator, int], _Built]] = {
    "superquadric": _superquadric,
    "polyhedron": _polyhedron,
    "extrusion": _extrusion,
    "union": _union,
    "overhang": _overhang,
}
