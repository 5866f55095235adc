"""Static test objects: parse DESIGN.md's placement form and build them in pybullet.

A spec is a mapping (units: m, rad)::

    {"kind": "box", "size": [sx, sy, sz], "position": [x, y, z], "yaw": a}
    {"kind": "cylinder", "radius": r, "height": h, ...}
    {"kind": "sphere", "radius": r, ...}
    {"kind": "l_block" | "u_channel", "scale": s, ...}
    {"kind": "mesh" | "urdf", "path": "...", "scale": s, ...}
    {"kind": "generated", "family": F, "seed": n, "scale": s, ...}

A ``generated`` object is :func:`sim.generated.generate`'s seeded solid (its frame at
the centre of its bounds); ``position`` and ``yaw`` are given like any other's
(:meth:`~sim.generated.GeneratedObject.spec` holds the generator's own placement).
A primitive's frame is at its centre (a cylinder's axis along z); a mesh's or
URDF's frame is the file's own origin. The frame is placed at ``position``,
rotated by ``yaw`` about z, coordinates multiplied by ``scale``; a position
of two numbers lifts the object to rest on the table. Every object is static
(mass 0: it cannot move). A convex mesh collides as its hull; a concave one as convex
pieces whose union holds it (:mod:`sim.pieces`: exactly the solid where the mesh's
maker knows its pieces), never as Bullet's triangle mesh, which is a shell a finger
can slip through, and never as its convex hull.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as pb
from numpy.typing import NDArray

from robots.exceptions import InvalidShapeError
from robots.poses import make_pose, rotation_about
from robots.shapes import Box, Cylinder, Mesh, Shape, Sphere, l_block, u_channel
from sim.exceptions import ObjectPlacementError, ObjectSpecError
from sim.generated import check_family_seed, generate
from sim.pieces import convex_pieces, hull_file
from sim.world_options import OBJECT_SKIN

#: Object kinds :func:`build_shape` understands.
KINDS = ("box", "cylinder", "sphere", "l_block", "u_channel", "generated", "mesh", "urdf")
#: Most faces and vertices of a mesh object: pybullet's shared-memory limits are 524288
#: indices (174762 triangles) and 131072 vertices per shape.
MAX_MESH_FACES, MAX_MESH_VERTICES = 174_762, 131_072
#: How far [m] an object may reach below the table plane before it "intersects" it.
TABLE_TOLERANCE = 1e-6


#: Sides of the prism whose hull stands for a cylinder (it lies inside the true one by
#: ``radius * (1 - cos(pi / CYLINDER_SIDES))``, which the skin's correction allows for).
CYLINDER_SIDES = 128


def collision_margin(obj: PlacedObject) -> float:
    """How far [m] ``obj``'s collision surface lies outside its true solid.

    The margin it was made with (:attr:`PlacedObject.margin`): :data:`OBJECT_SKIN`
    for a box, a sphere and a mesh (a cylinder: less the hull's shortfall), 0 for a
    URDF (whose links are not looked into: its depths are reported as pybullet gives
    them). A depth into the collision surface less this is the depth into the true
    solid (exact for a hull grown by a ball; at most that for the cylinder, and for a
    mesh whose pieces came from CoACD, which may reach further out in concave places).
    """
    return obj.margin


@dataclass(frozen=True, eq=False)
class PlacedObject:
    """An object in the world (ground truth: for metrics and tests, never the agent).

    Attributes:
        name: a readable name (kind or file name).
        body: pybullet body id.
        placement: the placement actually used, in DESIGN.md's form (z filled in).
        shape: the solid in its own frame, scaled (None for a URDF).
        pose: world pose (4x4) of the object frame.
        margin: how far [m] pybullet's collision surface lies outside the true solid
            (see :func:`collision_margin`).

    """

    name: str
    body: int
    placement: dict[str, Any]
    shape: Shape | None
    pose: NDArray[np.float64] = field(repr=False)
    margin: float = 0.0


def _num(spec: Mapping[str, Any], key: str, default: float | None = None) -> float:
    if key not in spec:
        if default is None:
            raise ObjectSpecError(f"{spec.get('kind')!r} object needs {key!r}; got {dict(spec)}")
        return default
    try:
        v = float(spec[key])
    except (TypeError, ValueError) as exc:
        raise ObjectSpecError(f"{key} must be a number, got {spec[key]!r}") from exc
    if not math.isfinite(v):
        raise ObjectSpecError(f"{key} must be finite, got {v!r}")
    return v


def _scale(spec: Mapping[str, Any], where: str) -> float:
    s = _num(spec, "scale", 1.0)
    if s <= 0.0:
        raise ObjectSpecError(f"{where}: scale must be positive, got {s!r}")
    return s


def _file(spec: Mapping[str, Any], suffixes: tuple[str, ...]) -> Path:
    if "path" not in spec:
        raise ObjectSpecError(f"{spec.get('kind')!r} object needs a 'path'; got {dict(spec)}")
    path = Path(str(spec["path"])).expanduser()
    if not path.is_file():
        raise ObjectSpecError(f"object file {path} does not exist")
    if path.suffix.lower() not in suffixes:
        raise ObjectSpecError(
            f"object file {path}: expected one of {suffixes}, got {path.suffix!r}"
        )
    return path


def build_shape(spec: Mapping[str, Any]) -> Shape | None:
    """Build the solid of a spec in its own frame, scaled (None for ``"urdf"``)."""
    kind = spec.get("kind")
    try:
        if kind == "box":
            size = spec.get("size")
            if not isinstance(size, (list, tuple)) or len(size) != 3:
                raise ObjectSpecError(f"box needs 'size': [sx, sy, sz] in [m], got {size!r}")
            s = _scale(spec, "box")
            return Box(tuple(float(v) * s for v in size))  # type: ignore[arg-type]
        if kind == "cylinder":
            s = _scale(spec, "cylinder")
            return Cylinder(_num(spec, "radius") * s, _num(spec, "height") * s)
        if kind == "sphere":
            return Sphere(_num(spec, "radius") * _scale(spec, "sphere"))
        if kind in ("l_block", "u_channel"):
            s = _scale(spec, str(kind))
            base = l_block() if kind == "l_block" else u_channel()
            return base.scaled(s)
        if kind == "generated":
            return _generated(spec)
        if kind == "mesh":
            path = _file(spec, (".obj", ".stl"))
            return _face_count_checked(Mesh.from_file(path, _scale(spec, str(path))), path)
        if kind == "urdf":
            _file(spec, (".urdf",))
            _scale(spec, str(spec["path"]))
            return None
    except InvalidShapeError as exc:
        raise ObjectSpecError(str(exc)) from exc
    raise ObjectSpecError(f"unknown object kind {kind!r}; known kinds: {', '.join(KINDS)}")


def _face_count_checked(mesh: Mesh, path: Path) -> Mesh:
    """``mesh`` if pybullet can take it (its shared-memory limits on vertices and indices)."""
    nv, nf = len(mesh.vertices), len(mesh.faces)
    if nv > MAX_MESH_VERTICES or nf > MAX_MESH_FACES:
        raise ObjectSpecError(
            f"object file {path}: {nf} faces and {nv} vertices; the simulator takes at most "
            f"{MAX_MESH_FACES} faces and {MAX_MESH_VERTICES} vertices (simplify the mesh)"
        )
    return mesh


def _generated(spec: Mapping[str, Any]) -> Mesh:
    family, seed = spec.get("family"), spec.get("seed")
    try:
        seed = check_family_seed(str(family), seed)
    except ValueError as exc:
        raise ObjectSpecError(str(exc)) from exc
    mesh = generate(str(family), seed).mesh
    s = _scale(spec, f"gen:{family}:{seed}")
    if s == 1.0:
        return mesh  # shared: its signed-distance grids are cached once
    return mesh.scaled(s)


def _position(spec: Mapping[str, Any]) -> list[float] | None:
    pos = spec.get("position", [0.5, 0.0])
    try:
        values = [float(v) for v in pos]
    except (TypeError, ValueError) as exc:
        raise ObjectSpecError(f"position must be [x, y] or [x, y, z] in [m], got {pos!r}") from exc
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise ObjectSpecError(f"position must be [x, y] or [x, y, z] in [m], got {pos!r}")
    return values


def create_object(spec: Mapping[str, Any], client: int,
                  skin: float = OBJECT_SKIN) -> PlacedObject:
    """Build a static object in pybullet ``client``, clear of the table plane z = 0.

    Raises:
        ObjectSpecError: bad kind, dimensions, scale, missing or unreadable file.
        ObjectPlacementError: the object reaches below the table plane.

    """
    shape = build_shape(spec)
    kind = str(spec["kind"])
    yaw = _num(spec, "yaw", 0.0)
    pos = _position(spec)
    assert pos is not None
    R = rotation_about([0.0, 0.0, 1.0], yaw)
    quat = [0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)]
    name = Path(str(spec["path"])).name if "path" in spec else kind
    if kind == "generated":
        name = f"gen:{spec['family']}:{spec['seed']}"
    if shape is not None:
        verts = np.asarray(shape.to_trimesh().vertices) @ R.T
        lowest = float(verts[:, 2].min())
        z = -lowest if len(pos) == 2 else pos[2]
        if z + lowest < -TABLE_TOLERANCE:
            raise ObjectPlacementError(
                f"object {name} at z = {z:.4g} m reaches {-(z + lowest):.4g} m below the table"
            )
        body, margin = _create_shape_body(shape, [pos[0], pos[1], z], quat, client, skin)
    else:
        margin = 0.0
        path = Path(str(spec["path"]))
        try:
            body = pb.loadURDF(str(path), [pos[0], pos[1], 0.0], quat, useFixedBase=True,
                               globalScaling=_scale(spec, str(path)), physicsClientId=client)
        except pb.error as exc:
            raise ObjectSpecError(f"object file {path} could not be loaded by pybullet: {exc}") \
                from exc
        lowest = _lowest_point(body, client)
        z = -lowest if len(pos) == 2 else pos[2]
        pb.resetBasePositionAndOrientation(body, [pos[0], pos[1], z], quat,
                                           physicsClientId=client)
        if z + lowest < -1e-4:  # the AABB is slightly conservative
            pb.removeBody(body, physicsClientId=client)
            raise ObjectPlacementError(
                f"object {path} at z = {z:.4g} m reaches {-(z + lowest):.4g} m below the table"
            )
    placement = {k: v for k, v in spec.items() if k not in ("position", "yaw")}
    placement.update({"kind": kind, "position": [pos[0], pos[1], z], "yaw": yaw})
    if kind in ("mesh", "urdf", "l_block", "u_channel", "generated"):
        placement["scale"] = _scale(spec, name)
    return PlacedObject(name, body, placement, shape, make_pose(R, [pos[0], pos[1], z]),
                        margin)


def _create_shape_body(shape: Shape, position: list[float], quat: list[float],
                       client: int, skin: float) -> tuple[int, float]:
    """The body of ``shape`` and how far [m] its collision surface lies outside it."""
    hull: NDArray[np.float64] | None = None  # the convex solid, as its hull's points
    compound = False  # a concave mesh's convex pieces
    margin = skin
    if isinstance(shape, Box):
        h = np.asarray(shape.half_extents)
        hull = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                         for sz in (-1, 1)]) * h
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=list(shape.half_extents),
                                   rgbaColor=[0.2, 0.5, 0.8, 1], physicsClientId=client)
    elif isinstance(shape, Cylinder):
        a = np.linspace(0.0, 2.0 * np.pi, CYLINDER_SIDES, endpoint=False)
        ring = np.stack([shape.radius * np.cos(a), shape.radius * np.sin(a)], axis=1)
        hull = np.concatenate([np.column_stack([ring, np.full(len(a), z)])
                               for z in (-0.5 * shape.height, 0.5 * shape.height)])
        margin -= shape.radius * (1.0 - math.cos(math.pi / CYLINDER_SIDES))
        vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=shape.radius, length=shape.height,
                                   rgbaColor=[0.2, 0.5, 0.8, 1], physicsClientId=client)
    elif isinstance(shape, Sphere):  # Bullet's sphere is its margin: grown by the skin
        col = pb.createCollisionShape(pb.GEOM_SPHERE, radius=shape.radius + skin,
                                      physicsClientId=client)
        vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=shape.radius,
                                   rgbaColor=[0.2, 0.5, 0.8, 1], physicsClientId=client)
    elif isinstance(shape, Mesh):
        verts = np.asarray(shape.vertices).tolist()
        idx = np.asarray(shape.faces).reshape(-1).tolist()
        if _is_convex(shape):
            hull = np.asarray(shape.vertices)
        else:  # a compound of hulls: a solid (a triangle mesh collides as a shell)
            col = pb.createCollisionShape(pb.GEOM_MESH,
                                          fileName=str(hull_file(convex_pieces(shape))),
                                          physicsClientId=client)
            compound = True
        vis = pb.createVisualShape(pb.GEOM_MESH, vertices=verts, indices=idx,
                                   rgbaColor=[0.2, 0.5, 0.8, 1], physicsClientId=client)
    else:  # pragma: no cover - build_shape only makes the kinds above
        raise ObjectSpecError(f"no pybullet form for {type(shape).__name__}")
    if hull is not None:
        col = pb.createCollisionShape(pb.GEOM_MESH, vertices=hull.tolist(),
                                      physicsClientId=client)
    if col < 0:
        raise ObjectSpecError(f"pybullet could not create a collision shape for {shape.describe()}")
    body = int(pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col,
                                  baseVisualShapeIndex=vis, basePosition=position,
                                  baseOrientation=quat, physicsClientId=client))
    if hull is not None or compound:  # Bullet grows a hull by its margin (by default 1 mm)
        pb.changeDynamics(body, -1, collisionMargin=skin, physicsClientId=client)
    return body, margin


def _lowest_point(body: int, client: int) -> float:
    lows = [pb.getAABB(body, -1, physicsClientId=client)[0][2]]
    for link in range(pb.getNumJoints(body, physicsClientId=client)):
        lows.append(pb.getAABB(body, link, physicsClientId=client)[0][2])
    return float(min(lows))


def check_clear_of(obj: PlacedObject, robot: int, client: int) -> None:
    """Raise :class:`ObjectPlacementError` if ``obj`` penetrates the robot's current pose."""
    pb.performCollisionDetection(physicsClientId=client)
    pts = pb.getClosestPoints(obj.body, robot, 0.0, physicsClientId=client)
    if pts:
        depth = -min(p[8] for p in pts)
        if depth > 0.0:
            raise ObjectPlacementError(
                f"object {obj.name} at {obj.placement['position']} intersects the arm's start "
                f"pose (penetration {depth:.4g} m)"
            )


def _is_convex(shape: Mesh) -> bool:
    """Whether a mesh is convex: one closed surface of a ball whose every edge bends inwards.

    :class:`~robots.shapes.Mesh` is watertight with outward winding by
    construction; trimesh tells whether each pair of adjacent faces is locally
    convex, and the Euler characteristic 2 rules out several bodies (each
    convex on its own) and holes.
    """
    tm = shape.to_trimesh()
    return bool(tm.euler_number == 2 and np.all(tm.face_adjacency_convex))
