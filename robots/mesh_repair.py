"""Make a closed solid of a triangle mesh from a scan or a CAD export, or say why not.

:func:`repair_mesh` does, in this order, only what the mesh needs:

1. merges coincident vertices, drops degenerate triangles and repeated ones; a triangle
   present twice with opposite windings is the wall between two solids that touch
   (a CAD export of an assembly) and both copies go;
2. splits the mesh at its non-manifold edges (edges of more than two triangles): each
   piece becomes a body of its own;
3. orients every body consistently, outward (positive volume);
4. fills each hole (a loop of boundary edges) with triangles: the loop is projected on
   its best-fitting plane and triangulated there by manifold3d's polygon triangulator,
   so flat or gently curved holes of any shape close (the open bottom of a scan);
5. drops flat closed sheets (what is left of an inner wall), and joins bodies that overlap
   or touch by a boolean union (manifold3d).

The result is checked as manifold3d checks its own solids (every edge shared by exactly
two triangles of opposite direction); what still fails is refused with the reason. The
note says in one line what was done, e.g. ``merged 12 vertices, filled 1 hole``.
"""

from __future__ import annotations

from collections import deque
from itertools import pairwise

import manifold3d as mf
import numpy as np
import trimesh
from numpy.typing import NDArray

from robots.exceptions import InvalidShapeError


def repair_mesh(
    vertices: NDArray, faces: NDArray, where: str = "mesh"
) -> tuple[trimesh.Trimesh, str | None]:
    """A closed, outward-wound mesh of ``vertices`` (n, 3) [m] and ``faces`` (m, 3).

    Returns:
        the mesh and a one-line note of what was repaired (None if nothing was).

    Raises:
        InvalidShapeError: the mesh cannot be made a closed solid (the reason, with
            ``where`` naming the mesh).
    """
    notes: list[str] = []
    tm = trimesh.Trimesh(
        np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=False
    )
    n = len(tm.vertices)
    tm.merge_vertices()
    tm.remove_unreferenced_vertices()
    _note(notes, n - len(tm.vertices), "merged {} vertices")
    merged = list(notes)
    f = np.asarray(tm.faces)
    keep = tm.nondegenerate_faces()
    _note(notes, int((~keep).sum()), "dropped {} degenerate triangles")
    f, repeated, walls = _drop_repeated(f[keep])
    _note(notes, repeated, "dropped {} repeated triangles")
    _note(notes, walls, "removed {} inner wall triangles")
    if len(f) < 4:
        raise InvalidShapeError(f"{where}: fewer than 4 triangles left after cleaning")
    bodies, split = _bodies(f)
    _note(notes, split, "split {} non-manifold edges")
    v = np.asarray(tm.vertices)
    pieces = []
    flipped = holes = sheets = 0
    size = float(np.ptp(v, axis=0).max())
    for body in bodies:
        fb, k = _orient(body)
        fb, h = _fill_holes(v, fb, where)
        holes += h
        piece = trimesh.Trimesh(v, fb, process=False)
        piece.remove_unreferenced_vertices()
        with np.errstate(invalid="ignore", divide="ignore"):  # trimesh divides by the volume
            volume = float(piece.volume)
        if abs(volume) <= 1e-9 * size**3:  # a flat sheet: an inner wall, no solid
            sheets += 1
            continue
        if volume < 0:
            piece.invert()
            k = len(body) - k  # the faces that kept their winding were the inverted ones
        flipped += k
        pieces.append(piece)
    _note(notes, flipped, "turned {} triangles outward")
    _note(notes, holes, "filled {} holes" if holes > 1 else "filled {} hole")
    _note(notes, sheets, "removed {} flat inner sheets")
    if not pieces:
        raise InvalidShapeError(f"{where}: cannot be made a closed solid (encloses no volume)")
    solids = [_manifold(p, where) for p in pieces]
    out: trimesh.Trimesh = trimesh.util.concatenate(pieces) if len(pieces) > 1 else pieces[0]  # type: ignore[assignment]
    if len(solids) > 1:
        union = mf.Manifold.batch_boolean(solids, mf.OpType.Add)
        fewer = len(union.decompose()) < len(solids)
        if fewer or union.volume() < sum(s.volume() for s in solids) * (1.0 - 1e-9):
            m = union.to_mesh64()
            out = trimesh.Trimesh(
                np.asarray(m.vert_properties)[:, :3], np.asarray(m.tri_verts), process=False
            )
            notes.append(f"joined {len(solids)} bodies by a union")
    if notes == merged:  # merging alone is how an indexed mesh is read from an STL
        return out, None
    return out, ", ".join(notes) or None


def _note(notes: list[str], count: int, text: str) -> None:
    if count:
        notes.append(text.format(count))


def _drop_repeated(faces: NDArray) -> tuple[NDArray, int, int]:
    """Faces without repeats (one copy kept) and without inner walls (opposite pairs)."""
    order = np.sort(faces, axis=1)
    _, group, counts = np.unique(order, axis=0, return_inverse=True, return_counts=True)
    group = group.reshape(-1)
    rot = np.argmin(faces, axis=1)  # the same cyclic order gives the same rotated triple
    canon = np.stack([faces[np.arange(len(faces)), (rot + i) % 3] for i in range(3)], axis=1)
    positive = canon[:, 1] < canon[:, 2]
    pos = np.bincount(group, weights=positive.astype(float)).astype(int)
    neg = counts - pos
    wall_group = (pos > 0) & (neg > 0)
    first = np.zeros(len(faces), bool)
    first[np.unique(group, return_index=True)[1]] = True
    keep = first & ~wall_group[group]
    walls = int(counts[wall_group].sum())
    return faces[keep], int(len(faces) - walls - keep.sum()), walls


def _edges(faces: NDArray) -> tuple[NDArray, NDArray]:
    """Directed edges (3m, 2) of the faces and the undirected group of each edge."""
    e = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, group = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True)
    return e, group.reshape(-1)


def _bodies(faces: NDArray) -> tuple[list[NDArray], int]:
    """Faces in groups connected across manifold edges, and how many edges had > 2 faces."""
    _, group = _edges(faces)
    counts = np.bincount(group)
    parent = np.arange(len(faces))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return int(i)

    owners = np.argsort(group, kind="stable")
    g_sorted = group[owners]
    starts = np.searchsorted(g_sorted, np.flatnonzero(counts == 2))
    for s in starts:
        a, b = find(owners[s] // 3), find(owners[s + 1] // 3)
        parent[max(a, b)] = min(a, b)
    roots = np.array([find(i) for i in range(len(faces))])
    bodies = [faces[roots == r] for r in np.unique(roots)]
    return bodies, int((counts > 2).sum())


def _orient(faces: NDArray) -> tuple[NDArray, int]:
    """The faces of one connected body wound like its first face; how many were flipped."""
    f = faces.copy()
    e, group = _edges(f)
    order = np.argsort(group, kind="stable")
    pairs: dict[int, list[tuple[int, int, int]]] = {}
    for a, b in pairwise(order):
        if group[a] == group[b]:
            u, w = int(e[a, 0]), int(e[a, 1])
            pairs.setdefault(a // 3, []).append((b // 3, u, w))
            pairs.setdefault(b // 3, []).append((a // 3, u, w))
    done = np.zeros(len(f), bool)
    done[0] = True
    queue = deque([0])
    flipped = 0
    while queue:
        i = queue.popleft()
        for j, u, w in pairs.get(i, []):
            if done[j]:
                continue
            # consistent neighbours run their shared edge in opposite directions
            if _runs(f[i], u, w) == _runs(f[j], u, w):
                f[j] = f[j][::-1]
                flipped += 1
            done[j] = True
            queue.append(j)
    return f, flipped


def _runs(face: NDArray, u: int, w: int) -> bool:
    """Whether the face's edges run from vertex ``u`` to vertex ``w``."""
    k = int(np.flatnonzero(face == u)[0])
    return bool(face[(k + 1) % 3] == w)


def _fill_holes(v: NDArray, faces: NDArray, where: str) -> tuple[NDArray, int]:
    """Faces with each boundary loop triangulated, the new faces wound to match."""
    e, group = _edges(faces)
    boundary = e[np.bincount(group)[group] == 1]
    if len(boundary) == 0:
        return faces, 0
    nxt: dict[int, int] = {}
    for a, b in boundary:
        if a in nxt:
            raise InvalidShapeError(f"{where}: a hole's boundary touches itself at a vertex")
        nxt[int(a)] = int(b)
    new = []
    holes = 0
    while nxt:
        start = next(iter(nxt))
        loop = [start]
        while (b := nxt.pop(loop[-1], None)) is not None and b != start:
            loop.append(b)
        if b != start or len(loop) < 3:
            raise InvalidShapeError(f"{where}: an open boundary that is not a closed loop")
        new.append(_cap(v, np.array(loop), where))
        holes += 1
    return np.vstack([faces, *new]), holes


def _cap(v: NDArray, loop: NDArray, where: str) -> NDArray:
    """Triangles closing a boundary loop (its vertex indices in the direction its faces run)."""
    p = v[loop]
    centred = p - p.mean(axis=0)
    normal = np.linalg.svd(centred)[2][2]
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    w = np.cross(normal, u)
    flat = np.stack([centred @ u, centred @ w], axis=1)
    tris = np.asarray(mf.triangulate([flat], 1e-9), dtype=np.int64).reshape(-1, 3)
    if len(tris) != len(loop) - 2:
        raise InvalidShapeError(f"{where}: a hole of {len(loop)} edges could not be closed")
    cap = loop[tris]
    # the cap runs each boundary edge opposite to the faces beside it
    first = {(int(a), int(b)) for a, b in zip(loop, np.roll(loop, -1), strict=True)}
    edges = {(int(t[k]), int(t[(k + 1) % 3])) for t in cap for k in range(3)}
    return cap[:, ::-1] if edges & first else cap


def _manifold(piece: trimesh.Trimesh, where: str) -> mf.Manifold:
    """The body as a manifold3d solid; refused if it is not a closed, oriented surface."""
    mesh = mf.Mesh64(np.asarray(piece.vertices, np.float64), np.asarray(piece.faces, np.uint64))
    solid = mf.Manifold(mesh)
    if solid.status() != mf.Error.NoError or solid.volume() <= 0.0:
        raise InvalidShapeError(
            f"{where}: cannot be made a closed solid ({solid.status().name} after repair)"
        )
    return solid
