"""Goal poses for the ``planned`` strategy: probes into the unknown and narrowing poses.

:func:`planners.goals.candidate_poses` builds pad and tip poses around voxels of open
contact sets (Algorithm 1, step 4). Before any contact there is nothing to narrow and
the planners' frontier (Unexplored voxels next to Empty ones *inside* the grid) is
empty too, because nothing is Empty yet. :func:`probe_poses` therefore treats the
space outside the target volume as free (it is: the target volume stands for the
vision system's bound on the object) except below the table, and builds **probes**:
finger poses whose tip reaches ``depth`` [m] past a frontier voxel along the finger
axis, the axis tilted down from the voxel's inward normal. Reaching such a pose
sweeps the distal link into the unknown (slowly, see :func:`planners.timing.time_parametrize`)
and either empties what it passes or touches the object.

Goals are ranked by the cost function's density at the goal state, so a cost plug-in
steers not only the path but also where the finger goes.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from planners.costs.base import CostContext, CostFunction, StateBatch
from planners.goals import FingerPose
from planners.map_view import EMPTY, UNEXPLORED, MapSnapshot
from robots.shapes import Box

_DOWN = np.array([0.0, 0.0, -1.0])


def frontier_with_outside(states: NDArray[np.uint8]) -> tuple[NDArray[np.int64], NDArray]:
    """Unexplored voxels next to free space, and their inward normals (unit, (n, 3)).

    Free space is Empty voxels and everything outside the grid but below it (the
    table). The inward normal points away from the free neighbours.
    """
    free = np.pad(states == EMPTY, 1, constant_values=True)
    free[:, :, 0] = False  # below the grid: the table
    unexplored = states == UNEXPLORED
    normal = np.zeros((*states.shape, 3))
    core = (slice(1, -1),) * 3
    for axis in range(3):
        for sign in (-1, 1):
            sl = list(core)
            sl[axis] = slice(1 + sign, free.shape[axis] - 1 + sign)
            nb = free[tuple(sl)]
            normal[..., axis] -= sign * nb
    ijk = np.argwhere(unexplored & np.any(normal != 0.0, axis=-1))
    n = normal[tuple(ijk.T)]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return ijk.astype(np.int64), n


def _frame(axis: NDArray[np.float64], toward: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation with z = ``axis`` and x as close as possible to ``toward``."""
    z = axis / np.linalg.norm(axis)
    x = toward - (toward @ z) * z
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, [0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0.0, 0.0])
    x = x / np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def probe_poses(snapshot: MapSnapshot, distal: Box, rng: np.random.Generator,
                centre: NDArray[np.float64], targets: int = 12, axes: int = 3,
                depth: float = 0.025, tilts: tuple[float, float] = (0.35, 0.95),
                focus: float = 0.04) -> list[FingerPose]:
    """Probe poses of the distal shape frame into the unknown (see the module doc).

    Args:
        snapshot: the map of this query.
        distal: the distal link's box.
        rng: seeded generator of the draws.
        centre: the target volume's centre [m]; frontier voxels near its vertical
            axis are drawn more often (the object is inside the target volume).
        targets: frontier voxels drawn.
        axes: finger axes tried per voxel.
        depth: how far [m] past the frontier voxel the tip goes, along the finger axis.
        tilts: range [rad] of the finger axis' angle from straight down.
        focus: length scale [m] of the preference for voxels near the centre.
    """
    ijk, normals = frontier_with_outside(snapshot.states)
    if len(ijk) == 0:
        return []
    pts = snapshot.centers(ijk)
    horizontal = np.linalg.norm((pts - centre)[:, :2], axis=1)
    w = np.exp(-horizontal / focus)
    w /= w.sum()
    k = min(targets, len(pts))
    pick = rng.choice(len(pts), size=k, replace=False, p=w)
    hz = 0.5 * distal.size[2]
    out: list[FingerPose] = []
    for i in pick:
        p, n = pts[i], normals[i]
        h = n.copy()
        h[2] = 0.0
        if np.linalg.norm(h) < 0.3:  # a top face: any azimuth, leaning outwards
            h = pts[i] - centre
            h[2] = 0.0
            h = -h if np.linalg.norm(h) > 1e-6 else rng.normal(size=3) * [1, 1, 0]
        h /= np.linalg.norm(h)
        for _ in range(axes):
            beta = rng.uniform(*tilts)
            phi = rng.normal(0.0, 0.4)
            hr = np.array([h[0] * math.cos(phi) - h[1] * math.sin(phi),
                           h[0] * math.sin(phi) + h[1] * math.cos(phi), 0.0])
            a = math.cos(beta) * _DOWN + math.sin(beta) * hr
            R = _frame(a, np.cross(a, [0.0, 0.0, 1.0]) + 1e-3 * rng.normal(size=3))
            tip = p + depth * a
            T = np.eye(4)
            T[:3, :3] = R
            T[:3, 3] = tip - R @ np.array([0.0, 0.0, hz])
            out.append(FingerPose("probe", p.copy(), T))
    return out


def rank_goals(cost: CostFunction, context: CostContext, q: NDArray[np.float64],
               keep: int) -> NDArray[np.int64]:
    """Indices of the ``keep`` goals (k, 7) of lowest cost density, best first."""
    if len(q) == 0:
        return np.zeros(0, np.int64)
    cost.bind(context)
    d = cost.checked_density(StateBatch(q, context))
    return np.argsort(d, kind="stable")[:keep].astype(np.int64)


__all__ = ["frontier_with_outside", "probe_poses", "rank_goals"]
