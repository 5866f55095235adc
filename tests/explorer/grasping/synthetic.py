"""Synthetic maps for the grasp tests, and a free-space check that shares no code with the planner.

Maps come from a synthetic sweep (:func:`synthetic_map`): the compliant finger's
distal link (a 20 x 20 x 60 mm box) is placed by exact geometry at poses that
do not penetrate the object or the table — hugging every side and the top at
0.5 mm, and on a coarse grid elsewhere — and run through the real
:class:`~explorer.sweeping.sweeper.Sweeper`; then it pokes the faces with its tip (a
contact) at a few points, which opens contact sets that localize at once
(their normals come from the sweeper, as in an episode). :func:`independent_check`
tests a candidate's jaws against the map's states.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from typing import Any

import numpy as np

from explorer.grasping import GraspCandidate, GraspOptions
from explorer.io.map_io import save_map
from explorer.map.voxel_map import State, VoxelMap
from explorer.sweeping.sweeper import Sweeper, SweeperOptions
from robots.hand import panda_hand_geometry
from robots.poses import make_pose, rotation_about
from robots.shapes import Box
from sim.objects import build_shape
from tests.explorer.helpers import separation

LINK = Box((0.02, 0.02, 0.06))
HALF = 0.01, 0.03  # link half width, half length [m]
SEP = 0.0005  # how far [m] hugging poses stay off the object
BOX_SPEC: dict[str, Any] = {"kind": "box", "size": [0.06, 0.04, 0.08], "position": [0.5, 0.0, 0.04],
                            "yaw": 0.0}
CYL_SPEC: dict[str, Any] = {"kind": "cylinder", "radius": 0.025, "height": 0.08,
                            "position": [0.5, 0.0, 0.04], "yaw": 0.0}


def _object_pose(spec: dict[str, Any]) -> np.ndarray:
    return make_pose(rotation_about([0, 0, 1], float(spec.get("yaw", 0.0))), spec["position"])


def _vertical(p: np.ndarray, yaw: float = 0.0) -> np.ndarray:
    return make_pose(rotation_about([0, 0, 1], yaw), p)


def _horizontal(p: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Link with its axis (z) along ``direction`` (horizontal unit vector)."""
    z = direction / np.linalg.norm(direction)
    x = np.array([0.0, 0.0, 1.0])
    return make_pose(np.column_stack([x, np.cross(z, x), z]), p)


def _faces(spec: dict[str, Any]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Points on the object's sides (x, y, z of each point, outward horizontal normal)."""
    c = np.asarray(spec["position"], dtype=float)
    pts = []
    if spec["kind"] == "box":
        sx, sy, _ = spec["size"]
        for axis, half, other in ((0, sx / 2, sy / 2), (1, sy / 2, sx / 2)):
            for sign in (-1.0, 1.0):
                n = np.zeros(3)
                n[axis] = sign
                t = np.zeros(3)
                t[1 - axis] = 1.0
                for s in np.arange(-other - 0.02, other + 0.0201, 0.004):
                    pts.append((c + n * half + t * s, n))
    else:
        r = spec["radius"]
        for a in np.arange(0.0, 2 * np.pi, 0.004 / (r + HALF[0])):
            n = np.array([math.cos(a), math.sin(a), 0.0])
            pts.append((c + n * r, n))
    return pts


def synthetic_map(spec: dict[str, Any], resolution: float = 0.001) -> tuple[VoxelMap, Sweeper]:
    """A map of ``spec`` from exact non-penetrating finger poses (see the module docstring)."""
    shape = build_shape(spec)
    T_obj = _object_pose(spec)
    top = float(spec["position"][2]) + (spec["size"][2] if spec["kind"] == "box"
                                        else spec["height"]) / 2
    lo = np.asarray(spec["position"]) - 0.07
    hi = np.asarray(spec["position"]) + 0.07
    lo[2], hi[2] = 0.0, top + 0.04
    vmap = VoxelMap.from_bounds(lo, hi, resolution)
    sw = Sweeper(vmap, {"distal": LINK}, ["distal"], SweeperOptions(margin=0.0005))
    slab = Box((1.0, 1.0, 0.1))
    T_table = make_pose(None, [0.5, 0.0, -0.05])

    def clear(T: np.ndarray, sep: float = 0.9 * SEP) -> bool:
        return separation(LINK, T, shape, T_obj) >= sep and separation(LINK, T, slab, T_table) > 0

    poses = []
    for p, n in _faces(spec):  # hug the sides: vertical and horizontal (tangent) links
        yaw = math.atan2(n[1], n[0])
        for z in np.arange(HALF[1] + 0.001, top + HALF[1], 0.006):
            poses.append(_vertical(np.array([*(p + n * (HALF[0] + SEP))[:2], z]), yaw))
        for z in np.arange(HALF[0] + 0.001, top + HALF[0], 0.006):
            q = p + n * (HALF[0] + SEP)
            poses.append(_horizontal(np.array([q[0], q[1], z]), np.cross(n, [0.0, 0.0, 1.0])))
    c = np.asarray(spec["position"])
    for x in np.arange(lo[0], hi[0] + 1e-9, 0.004):  # hug the top
        for y in np.arange(lo[1], hi[1] + 1e-9, 0.004):
            poses.append(_vertical(np.array([x, y, top + HALF[1] + SEP])))
    for x in np.arange(lo[0], hi[0] + 1e-9, 0.012):  # coarse grid everywhere else
        for y in np.arange(lo[1], hi[1] + 1e-9, 0.012):
            for z in np.arange(HALF[1] + 0.001, hi[2], 0.012):
                poses.append(_vertical(np.array([x, y, z])))
    for T in poses:
        if clear(T):
            sw.update({"distal": T}, False)
    # pokes: the tip face flush on a side, then away
    away = _vertical(np.array([c[0], c[1], hi[2] + 0.2]))
    pokes = []
    if spec["kind"] == "box":
        sx, sy, _ = spec["size"]
        for axis, half in ((0, sx / 2), (1, sy / 2)):
            for sign in (-1.0, 1.0):
                n = np.zeros(3)
                n[axis] = sign
                t = np.zeros(3)
                t[1 - axis] = 1.0
                for s in (-0.008, 0.0, 0.008):
                    for z in (0.03, 0.045, 0.06):
                        pokes.append((c + n * half + t * s + [0, 0, z - c[2]], n))
    else:
        for a in np.arange(0.0, 2 * np.pi - 1e-9, np.pi / 6):
            n = np.array([math.cos(a), math.sin(a), 0.0])
            for z in (0.03, 0.045, 0.06):
                pokes.append((c + n * spec["radius"] + [0, 0, z - c[2]], n))
    for p, n in pokes:
        T = _horizontal(p + n * (HALF[1] + 0.0002), -n)
        sw.update({"distal": T}, True)
        sw.update({"distal": away}, False)
    return vmap, sw


@functools.cache
def cached_map(kind: str) -> tuple[VoxelMap, Sweeper]:
    """The synthetic map of the box or the cylinder (built once per test session)."""
    return synthetic_map(BOX_SPEC if kind == "box" else CYL_SPEC)


def saved_map(tmp_path: Path, vmap: VoxelMap, sw: Sweeper) -> Path:
    """``vmap`` and the sweeper's contact sets written to ``tmp_path / "map.npz"``."""
    return save_map(tmp_path / "map.npz", vmap, sw.sets)


def _points_in_box(R, p, center, half, spacing):
    axes = [np.linspace(-h, h, max(2, math.ceil(2 * h / spacing) + 1)) for h in half]
    local = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3) + center
    return local @ R.T + p


def independent_check(vmap: VoxelMap, cand: GraspCandidate, opt: GraspOptions,
                      dense: np.ndarray | None = None) -> tuple[int, int]:
    """Points of the jaws not in Empty voxels, and points checked.

    Each finger box (from the URDF), at the candidate's pose and width, is swept
    continuously along the approach (``opt.approach_distance`` back) and along
    the closing direction to ``opt.stop_margin`` short of the contacts, and the
    swept box is sampled at half a voxel. Uses only the map's states, the hand's
    URDF boxes and the candidate's pose, width and contact separation.
    """
    geo = panda_hand_geometry()
    R = cand.rotation
    p = np.asarray(cand.position)
    g = vmap.grid
    bad = total = 0
    stop = cand.contact_separation + 2 * opt.stop_margin
    approach = opt.approach_distance
    dense = vmap.dense() if dense is None else dense
    for box in geo.boxes:
        if not box.side:
            continue
        c, h = box.at(cand.width)
        c = c - [0.0, 0.0, geo.tcp]
        travel = (cand.width - stop) / 2
        sweeps = (
            (c - [0.0, 0.0, opt.approach_distance / 2], h + np.array([0, 0, approach / 2])),
            (c - [0.0, box.side * travel / 2, 0.0], h + np.array([0.0, travel / 2, 0.0])),
        )
        for sc, sh in sweeps:
            pts = _points_in_box(R, p, sc, sh, vmap.resolution / 2)
            ijk = g.index_of(pts)
            inside = g.in_grid(ijk)
            st = dense[tuple(ijk[inside].T)]
            bad += int(np.sum(st != State.EMPTY))
            total += len(st)
            assert np.all(pts[~inside][:, 2] > 0.0), "a jaw beyond the target hits the table"
    return bad, total
