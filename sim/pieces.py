"""Concave meshes as solids: convex pieces whose union holds the true solid.

Bullet collides a concave triangle mesh as a shell with nothing inside it: a finger
link that gets through the shell is free in there, and nothing pushes it back or bends
the finger (``gen:extrusion:0`` at 300 s: 2.5 mm deep, unsensed, 658 unsound voxels).
So the simulator collides a concave mesh as a compound of convex hulls instead:

- the pieces its maker knows (:attr:`robots.shapes.Mesh.pieces`: the generated
  families, the L-block and the U-channel), whose union is exactly the solid;
- otherwise (a mesh file) CoACD's approximate convex decomposition. Each of its pieces is
  the hull of a part of the solid, so their union holds the solid, and lies outside it
  by up to a few mm in concave places (1.8 mm measured on ``gen:union:0``'s neck at
  :data:`COACD_THRESHOLD`): sound, but an error in contacts there. The result is cached on
  disk (it takes seconds to a minute).

The pieces reach pybullet as one ``.obj`` file of hulls, one object each (pybullet makes
a compound of convex hulls of such a file), written once per content to the cache.
"""

from __future__ import annotations

import hashlib
import io
import os
import tempfile
from pathlib import Path

import manifold3d as mf
import numpy as np
from numpy.typing import NDArray

from robots.shapes import Mesh

#: CoACD's concavity threshold for meshes whose pieces are not known (its default).
COACD_THRESHOLD = 0.05
#: Environment variable naming the cache directory (default: the user's cache).
CACHE_ENV = "EXPLORER_CACHE_DIR"


def cache_dir() -> Path:
    """The directory decompositions and hull files are kept in.

    ``$EXPLORER_CACHE_DIR``, else ``$XDG_CACHE_HOME/explorer`` or ``~/.cache/explorer``;
    the temporary directory if that cannot be made.
    """
    env = os.environ.get(CACHE_ENV)
    if env:
        path = Path(env)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        path = Path(base) / "explorer"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        path = Path(tempfile.gettempdir()) / "explorer-cache"
        path.mkdir(parents=True, exist_ok=True)
    return path


def _digest(*arrays: NDArray, extra: str = "") -> str:
    h = hashlib.sha256(extra.encode())
    for a in arrays:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        h.update(str(a.shape).encode())
    return h.hexdigest()[:24]


def _write_atomic(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".part")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def convex_pieces(mesh: Mesh) -> tuple[NDArray[np.float64], ...]:
    """Convex pieces (each as the points it is the hull of) whose union holds ``mesh``."""
    if mesh.pieces is not None:
        return mesh.pieces
    return coacd_pieces(mesh)


def coacd_pieces(mesh: Mesh, threshold: float = COACD_THRESHOLD
                 ) -> tuple[NDArray[np.float64], ...]:
    """CoACD's decomposition of ``mesh`` (seeded, so the same every run), cached on disk."""
    from importlib.metadata import version

    import coacd

    v, f = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    tag = f"npz arr_i; coacd {version('coacd')} {threshold!r}"
    key = _digest(v, f.astype(np.float64), extra=tag)
    path = cache_dir() / f"pieces-{key}.npz"
    if path.is_file():
        with np.load(path) as data:
            return tuple(data[f"arr_{i}"] for i in range(len(data.files)))
    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(v, f), threshold=threshold, preprocess_mode="off",
                            seed=0)
    pieces = tuple(np.asarray(pv, dtype=np.float64) for pv, _ in parts)
    buf = io.BytesIO()
    np.savez(buf, *pieces)  # arr_0, arr_1, ...
    _write_atomic(path, buf.getvalue())
    return pieces


def hull_file(pieces: tuple[NDArray[np.float64], ...]) -> Path:
    """An ``.obj`` file with each piece's convex hull as one object (cached by content)."""
    path = cache_dir() / f"hulls-{_digest(*pieces)}.obj"
    if path.is_file():
        return path
    lines, offset = [], 1
    for i, piece in enumerate(pieces):
        hull = mf.Manifold.hull_points(np.asarray(piece, dtype=np.float64)).to_mesh64()
        verts = np.asarray(hull.vert_properties)[:, :3]
        if len(verts) < 4:  # a flat sliver: no volume to collide with
            continue
        lines.append(f"o piece{i}")
        lines.extend(f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in verts)
        lines.extend(f"f {a + offset} {b + offset} {c + offset}"
                     for a, b, c in np.asarray(hull.tri_verts))
        offset += len(verts)
    _write_atomic(path, ("\n".join(lines) + "\n").encode())
    return path
