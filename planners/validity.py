"""State and motion validity under the voxel map, the table and self-collision.

Rules (DESIGN.md, section V-D of the paper):

- rigid links (arm, proximal finger link) only in Empty voxels or outside the
  target volume: never through Unexplored, PossibleContact or Contact voxels;
- the compliant distal link may enter Unexplored and PossibleContact voxels (at a
  capped speed, see :func:`planners.timing.time_parametrize`) but never meets a
  Contact voxel;
- nothing below the table plane (bodies bolted to the base excepted), no self-collision;
- joint limits.

How it stays conservative. Every body is covered by spheres
(:mod:`planners.geometry`). For a map rule, the voxels a body must avoid are
pooled into cells of ``cell`` [m] (a cell is blocked when any of its voxels is), and
an exact Euclidean distance transform gives ``D``, the distance from each cell centre
to the nearest blocked cell centre. For a sphere centre ``c`` whose projection onto
the grid box is ``p`` (``p = c`` inside), lying in the cell of centre ``v``, the
distance from ``c`` to any point of a blocked cell is at least::

    lb(c) = sqrt(|c - p|^2 + max(0, D - |p - v| - h)^2),   h = sqrt(3)/2 * cell

(projection onto a convex box, then the triangle inequality twice). A sphere of
radius ``r`` is clear when ``lb(c) > r + delta/2``, where ``delta`` is the motion
resolution: between two checked states no checked point moves farther than ``delta``
(:meth:`planners.geometry.ArmGeometry.motion_bound` bounds it from joint steps),
so every intermediate position is within ``delta/2`` of a checked one and a whole
motion checked at that resolution is valid continuously, not only at its samples.
Self-collision uses capsules with a gap above ``delta`` (both bodies move). These
checks are analytic numpy (batched over states); python-fcl on the exact primitives
is the reference the tests hold them to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners import kernels as _kernels_module
from planners.edt import distance_to_mask
from planners.exceptions import OptionsError
from planners.geometry import LINK_ORDER, ArmGeometry
from planners.map_view import CONTACT, EMPTY, MapSnapshot

_kernels: Any = _kernels_module  # numba dispatchers are untyped


@dataclass(frozen=True)
class ValidityOptions:
    """Options of :class:`ValidityChecker`.

    Attributes:
        motion_resolution: largest displacement [m] of any point of any link between
            two checked states of a motion (also the inflation, see module doc).
        rigid_cell: cell edge [m] of the pooled grid the rigid links are checked on
            (rounded up to whole voxels; adds at most ``sqrt(3) * rigid_cell`` of margin).
        distal_cell: cell edge [m] for the distal link against Contact voxels
            (None: the map resolution).
        table_height: z [m] of the table plane.
        table_clearance: smallest gap [m] between any moving body and the table.
        self_clearance: smallest gap [m] between bodies of non-adjacent links.
        object_box: optional ``((x0, y0, z0), (x1, y1, z1))`` [m], a box known to hold
            the object (a vision system's bound): voxels whose centres lie outside
            it count as free for the rigid links, as space outside the target
            volume does. None: only Empty voxels are free.
    """

    motion_resolution: float = 0.005
    rigid_cell: float = 0.005
    distal_cell: float | None = None
    table_height: float = 0.0
    table_clearance: float = 0.002
    self_clearance: float = 0.0
    object_box: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None

    def __post_init__(self) -> None:
        for name in ("motion_resolution", "rigid_cell"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise OptionsError(name, v, "a positive length [m]")
        if self.distal_cell is not None and not self.distal_cell > 0.0:
            raise OptionsError("distal_cell", self.distal_cell, "None or a positive length [m]")
        if not (self.table_clearance >= 0.0 and self.self_clearance >= 0.0):
            raise OptionsError("clearances", (self.table_clearance, self.self_clearance), ">= 0")


@dataclass(frozen=True, eq=False)
class DistanceField:
    """Lower bounds on the distance to a set of voxels (see the module doc).

    Attributes:
        origin: corner [m] of cell (0, 0, 0).
        cell: cell edge [m].
        distance: distance [m] from each cell centre to the nearest blocked centre.
    """

    origin: NDArray[np.float64]
    cell: float
    distance: NDArray[np.float64]

    @classmethod
    def of(cls, snapshot: MapSnapshot, blocked: NDArray[np.bool_], cell: float) -> DistanceField:
        """Pool ``blocked`` voxels into cells of about ``cell`` [m] and transform them."""
        f = max(1, math.ceil(cell / snapshot.resolution - 1e-9))
        shape = np.array(blocked.shape)
        n = -(-shape // f)
        padded = np.zeros(tuple(n * f), dtype=bool)
        padded[: shape[0], : shape[1], : shape[2]] = blocked
        pooled = np.asarray(padded.reshape(n[0], f, n[1], f, n[2], f).any(axis=(1, 3, 5)))
        d = distance_to_mask(pooled, snapshot.resolution * f)
        d.setflags(write=False)
        return cls(snapshot.origin, snapshot.resolution * f, d)

    def lower_bound(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Lower bound [m] (shape of points[..., 0]) on the distance to any blocked cell."""
        shape = np.array(self.distance.shape)
        hi = self.origin + shape * self.cell
        p = np.minimum(np.maximum(points, self.origin), hi)
        idx = np.clip(np.floor((p - self.origin) / self.cell).astype(np.int64), 0, shape - 1)
        v = self.origin + (idx + 0.5) * self.cell
        D = self.distance[idx[..., 0], idx[..., 1], idx[..., 2]]
        inner = np.maximum(0.0, D - np.linalg.norm(p - v, axis=-1) - 0.5 * math.sqrt(3) * self.cell)
        with np.errstate(invalid="ignore"):
            out = np.sqrt(((points - p) ** 2).sum(axis=-1) + inner**2)
        return np.where(np.isinf(D), np.inf, out)


def _inside_box_mask(snapshot: MapSnapshot, box: tuple[tuple[float, float, float],
                                                      tuple[float, float, float]]) -> NDArray:
    """True at voxels whose centres lie in ``box`` (closed)."""
    lo, hi = (np.asarray(v, dtype=np.float64) for v in box)
    axes = [snapshot.origin[a] + (np.arange(n) + 0.5) * snapshot.resolution
            for a, n in enumerate(snapshot.states.shape)]
    m = [(x >= lo[a]) & (x <= hi[a]) for a, x in enumerate(axes)]
    return m[0][:, None, None] & m[1][None, :, None] & m[2][None, None, :]


class ValidityChecker:
    """Validity of arm configurations (n, 7) [rad] and of straight joint-space motions.

    Args:
        geometry: the arm's batched kinematics and covers.
        snapshot: the map of this query.
        options: resolutions and clearances.
    """

    def __init__(self, geometry: ArmGeometry, snapshot: MapSnapshot,
                 options: ValidityOptions | None = None) -> None:
        self.geometry = geometry
        self.snapshot = snapshot
        self.options = ValidityOptions() if options is None else options
        o = self.options
        blocked = snapshot.states != EMPTY
        if o.object_box is not None:
            blocked = blocked & _inside_box_mask(snapshot, o.object_box)
        self.rigid_field = DistanceField.of(snapshot, blocked,
                                            max(o.rigid_cell, snapshot.resolution))
        self.contact_field = DistanceField.of(
            snapshot, snapshot.states == CONTACT,
            snapshot.resolution if o.distal_cell is None else o.distal_cell)
        half = 0.5 * o.motion_resolution
        self._rigid_need = geometry.rigid.radius + half
        self._distal_need = geometry.distal.radius + half
        self._table_rigid = geometry.rigid_above_table
        self._table_distal = np.ones(len(geometry.distal.radius), dtype=bool)
        self._table_z = o.table_height + o.table_clearance
        self.checked_states = 0

    # ------------------------------------------------------------------ states
    def check_states(self, q: ArrayLike) -> NDArray[np.bool_]:
        """True for each valid configuration of q (n, 7)."""
        valid, _ = self._check(np.asarray(q, dtype=np.float64).reshape(-1, 7), explain=False)
        return valid

    def is_valid(self, q: ArrayLike) -> bool:
        """Whether one configuration (7,) is valid."""
        return bool(self.check_states(q)[0])

    def explain(self, q: ArrayLike) -> list[str]:
        """Why one configuration (7,) is invalid (empty when it is valid)."""
        return self._check(np.asarray(q, dtype=np.float64).reshape(1, 7), explain=True)[1]

    def _check(self, q: NDArray[np.float64], explain: bool) -> tuple[NDArray[np.bool_], list[str]]:
        if not explain:
            return self._check_fast(q), []
        return self._check_reference(q, explain)

    def _check_fast(self, q: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Compiled :meth:`_check_reference` (a test holds them equal)."""
        g, o = self.geometry, self.options
        self.checked_states += len(q)
        ok = np.all((q >= g.lower) & (q <= g.upper), axis=1)
        frames = np.ascontiguousarray(g.joint_frames(q))
        rf, cf = self.rigid_field, self.contact_field
        _kernels.spheres_clear(frames, g.rigid.joint, g.rigid.center, self._rigid_need,
                               self._table_rigid, self._table_z, rf.origin, rf.cell,
                               rf.distance, ok)
        _kernels.spheres_clear(frames, g.distal.joint, g.distal.center, self._distal_need,
                               self._table_distal, self._table_z, cf.origin, cf.cell,
                               cf.distance, ok)
        if ok.any():
            idx = np.flatnonzero(ok)
            gap = g.self_collision_gap(frames[idx])
            ok[idx] = gap > o.self_clearance + o.motion_resolution
        return ok

    def _check_reference(self, q: NDArray[np.float64], explain: bool
                         ) -> tuple[NDArray[np.bool_], list[str]]:
        g, o = self.geometry, self.options
        self.checked_states += len(q)
        reasons: list[str] = []
        ok = np.all((q >= g.lower) & (q <= g.upper), axis=1)
        if explain and not ok[0]:
            bad = np.flatnonzero((q[0] < g.lower) | (q[0] > g.upper))
            reasons.append(f"joints {(bad + 1).tolist()} outside their limits")
        frames = g.joint_frames(q)
        rc = g.rigid.world(frames)
        rigid_ok = self.rigid_field.lower_bound(rc) > self._rigid_need
        dc = g.distal.world(frames)
        distal_ok = self.contact_field.lower_bound(dc) > self._distal_need
        half = 0.5 * o.motion_resolution
        table_ok = ((rc[..., 2] - self._rigid_need) >= self._table_z) | ~self._table_rigid
        distal_table = (dc[..., 2] - self._distal_need) >= self._table_z
        gap = g.self_collision_gap(frames)
        self_ok = gap > o.self_clearance + 2.0 * half
        ok &= rigid_ok.all(axis=1) & distal_ok.all(axis=1) & table_ok.all(axis=1)
        ok &= distal_table.all(axis=1) & self_ok
        if explain:
            links = sorted({LINK_ORDER[k] for k in g.rigid.link[~rigid_ok[0]]})
            if links:
                reasons.append(f"rigid links {links} meet non-Empty voxels of the target volume")
            if not distal_ok[0].all():
                reasons.append("the distal link meets a Contact voxel")
            links = sorted({LINK_ORDER[k] for k in g.rigid.link[~table_ok[0]]})
            if links or not distal_table[0].all():
                reasons.append(f"{links + ([] if distal_table[0].all() else ['finger_distal'])}"
                               f" below the table clearance")
            if not self_ok[0]:
                reasons.append(f"self-collision (gap {gap[0]:.4f} m)")
        return ok, reasons

    # ------------------------------------------------------------------ motions
    def motion_states(self, q0: ArrayLike, q1: ArrayLike) -> NDArray[np.float64]:
        """States (k, 7) along q0 -> q1, ends included, at the motion resolution."""
        a = np.asarray(q0, dtype=np.float64).reshape(7)
        b = np.asarray(q1, dtype=np.float64).reshape(7)
        bound = float(self.geometry.motion_bound(b - a)[0])
        n = max(1, math.ceil(bound / self.options.motion_resolution))
        t = np.linspace(0.0, 1.0, n + 1)[:, None]
        return a + (b - a) * t

    def check_motion(self, q0: ArrayLike, q1: ArrayLike, chunk: int = 64) -> bool:
        """Whether the straight joint-space motion q0 -> q1 is valid (continuously).

        The ends are checked too; the interior is checked in chunks so an early
        collision stops the work.
        """
        states = self.motion_states(q0, q1)
        for s in range(0, len(states), chunk):
            if not self.check_states(states[s : s + chunk]).all():
                return False
        return True

    def check_path(self, path: ArrayLike) -> bool:
        """Whether every segment of a path (n, 7) is a valid motion."""
        p = np.asarray(path, dtype=np.float64).reshape(-1, 7)
        if len(p) == 1:
            return self.is_valid(p[0])
        return all(self.check_motion(p[i], p[i + 1]) for i in range(len(p) - 1))

    def distal_in_unknown(self, q: ArrayLike) -> NDArray[np.bool_]:
        """True where the distal link may overlap a non-Empty voxel (it must go slowly)."""
        g = self.geometry
        frames = g.joint_frames(np.asarray(q, dtype=np.float64).reshape(-1, 7))
        lb = self.rigid_field.lower_bound(g.distal.world(frames))
        return np.any(lb <= self._distal_need, axis=1)
