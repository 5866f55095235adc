"""Checks of the command line's input that the library's own checks leave to the caller.

Each raises :class:`~explorer.exceptions.InvalidInputError` (exit 2, one line) before any
work: numbers in the range where they mean something, an object the arm can reach and the
finger can explore, a map the machine has the memory for, a mesh file that can be read.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from explorer.evaluation.batch import check_budget, check_resolution, check_seed
from explorer.exceptions import InvalidInputError

#: Smallest and largest object [m] (largest side of its box).
MIN_OBJECT, MAX_OBJECT = 0.005, 1.0
#: Farthest [m] the nearest point of an object's footprint may lie from the arm's base
#: axis: the Panda reaches 0.855 m from its shoulder, the finger about 0.1 m more.
MAX_REACH = 0.95
#: Peak bytes an episode holds per voxel of its target volume, and besides: measured on
#: the default box (random, 0.5 s) at 1, 0.5 and 0.3 mm: 292, 504 and 1358 MB peak for
#: 0.78, 6.2 and 28 M voxels, 39 B a voxel more; a 2 s episode at 0.2 mm took 6.5 GB, 68 B.
BYTES_PER_VOXEL, BASE_BYTES = 72.0, 0.4e9
MAX_WORKERS = 256
#: Largest mesh file read [bytes].
MAX_MESH_BYTES = 256 << 20


def seed(value: int, flag: str = "--seed") -> int:
    """A seed in [0, 2**32)."""
    return check_seed(value, flag)


def budget(value: float, flag: str = "--budget") -> float:
    """A budget in (0, MAX_BUDGET] simulated seconds."""
    return check_budget(value, flag)


def resolution(value: float, flag: str = "--resolution") -> float:
    """A voxel edge in [0.2 mm, MAX_RESOLUTION]."""
    return check_resolution(value, flag)


def workers(value: int) -> int:
    """A number of worker processes in [1, MAX_WORKERS]."""
    if not 1 <= value <= MAX_WORKERS:
        raise InvalidInputError(f"--workers must be in [1, {MAX_WORKERS}], got {value}")
    return value


def _read(path: str) -> str | None:
    try:
        with open(path) as f:
            return f.read()
    except OSError:
        return None


def available_memory() -> float:
    """Bytes this process can still take: the least of three limits.

    The machine's MemAvailable, its cgroup's memory.max less what the cgroup uses, and the
    process's address-space limit (``ulimit -v``) less its size.
    """
    have = [math.inf]
    meminfo = _read("/proc/meminfo") or ""
    for line in meminfo.splitlines():
        if line.startswith("MemAvailable:"):
            have.append(float(line.split()[1]) * 1024)
    limit, used = _read("/sys/fs/cgroup/memory.max"), _read("/sys/fs/cgroup/memory.current")
    if limit and used and limit.strip().isdigit() and used.strip().isdigit():
        have.append(float(limit) - float(used))
    import resource

    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        status = _read("/proc/self/status") or ""
        size = next((float(x.split()[1]) * 1024 for x in status.splitlines()
                     if x.startswith("VmSize:")), 0.0)
        have.append(float(soft) - size)
    return max(0.0, min(have))


def object_box(shape: Any, obj: dict[str, Any]) -> tuple[np.ndarray, np.ndarray] | None:
    """The world-frame box (lo, hi) of an object spec's solid as placed (None for a URDF)."""
    if shape is None:
        return None
    lo, hi = (np.asarray(v, dtype=np.float64) for v in shape.local_bounds())
    corners = np.array([[x, y] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])
    c, s = math.cos(float(obj.get("yaw", 0.0))), math.sin(float(obj.get("yaw", 0.0)))
    xy = corners @ np.array([[c, s], [-s, c]])
    pos = [float(v) for v in obj.get("position", [0.5, 0.0])]
    z0 = pos[2] + lo[2] if len(pos) == 3 else 0.0
    lo_w = np.array([*(xy.min(axis=0) + pos[:2]), z0])
    hi_w = np.array([*(xy.max(axis=0) + pos[:2]), z0 + float(hi[2] - lo[2])])
    return lo_w, hi_w


def episode(cfg: Any, shape: Any) -> None:
    """An episode the arm can do and this machine can hold."""
    seed(cfg.seed)
    budget(cfg.budget)
    resolution(cfg.resolution)
    box = object_box(shape, cfg.object)
    if box is None:  # a URDF: nothing known of its size before pybullet loads it
        return
    lo, hi = box
    size = float(np.max(hi - lo))
    if not MIN_OBJECT <= size <= MAX_OBJECT:
        raise InvalidInputError(
            f"the object is {size:.3g} m across; objects from {MIN_OBJECT} m to {MAX_OBJECT} m "
            "can be explored (check --scale)"
        )
    centre = 0.5 * (lo[:2] + hi[:2])
    near = float(np.hypot(*centre)) - 0.5 * float(np.max(hi[:2] - lo[:2]))
    if near > MAX_REACH:
        raise InvalidInputError(
            f"the object at ({centre[0]:.3g}, {centre[1]:.3g}) m is {near:.3g} m from the arm's "
            f"base at its nearest; the finger reaches {MAX_REACH} m (check --position)"
        )
    if cfg.target is not None:
        extent = np.asarray(cfg.target[1]) - np.asarray(cfg.target[0])
    else:  # the camera prior's own draw from the seed, as the episode will make it
        from explorer.runtime.prior import camera_prior

        prior = camera_prior(lo, hi, cfg.seed, cfg.target_prior)
        extent = np.asarray(prior.hi) - np.asarray(prior.lo)
    memory(extent, cfg.resolution)


def memory(extent: np.ndarray, res: float) -> None:
    """Refuse a target of ``extent`` [m] at ``res`` whose episode would not fit in memory."""
    voxels = float(np.prod(np.ceil(np.asarray(extent, dtype=np.float64) / res)))
    need = BASE_BYTES + voxels * BYTES_PER_VOXEL
    have = available_memory()
    if need > have:
        room = max(have - BASE_BYTES, 1.0) / BYTES_PER_VOXEL  # voxels that would fit
        fit = res * (voxels / room) ** (1 / 3)
        raise InvalidInputError(
            f"--resolution {res:g} m over a {' x '.join(f'{v:.3g}' for v in extent)} m target "
            f"is {voxels:.3g} voxels, about {need / 1e9:.3g} GB of memory; "
            f"{have / 1e9:.3g} GB is available here: {fit:.2g} m or coarser would fit"
        )


def mesh_file(obj: dict[str, Any]) -> Any:
    """The solid of a mesh spec, or one line saying why the file cannot be one.

    The file is parsed once without repair first, so that an unreadable file gets a plain
    message and a mesh over the simulator's size limit is refused before a long repair.
    """
    import trimesh

    from sim.objects import MAX_MESH_FACES, MAX_MESH_VERTICES, build_shape

    path = Path(str(obj["path"]))
    kind = path.suffix.lower()[1:].upper()
    if path.stat().st_size > MAX_MESH_BYTES:
        raise InvalidInputError(
            f"object file {path} is over {MAX_MESH_BYTES >> 20} MiB; the simulator takes at "
            f"most {MAX_MESH_FACES} faces"
        )
    try:
        tm: Any = trimesh.load(path, force="mesh", process=False)
        faces, verts = len(tm.faces), len(tm.vertices)
    except MemoryError as exc:
        raise InvalidInputError(f"object file {path} is too large to load") from exc
    except Exception as exc:  # trimesh raises what its parsers raise
        raise InvalidInputError(f"object file {path} is not a readable {kind} mesh") from exc
    if faces == 0:
        raise InvalidInputError(f"object file {path} holds no triangles")
    if faces > MAX_MESH_FACES or verts > MAX_MESH_VERTICES:
        raise InvalidInputError(
            f"object file {path}: {faces} faces and {verts} vertices; the simulator takes at "
            f"most {MAX_MESH_FACES} faces and {MAX_MESH_VERTICES} vertices (simplify the mesh)"
        )
    return build_shape(obj)
