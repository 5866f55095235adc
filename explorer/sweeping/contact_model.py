"""Where on the sensing link a contact can be, given which way the joint bends.

Algorithm 1 puts every non-Empty voxel on the sensing link's surface into a new
contact set. A two-axis compliant joint measures more than "contact": the
direction of the deflection is the direction of the contact's torque about the
joint. The paper (section V-B, Fig. 6) names the criterion that uses it: *a
single contact does not exert forces outside the friction cone*. A surface
point ``x`` with outward normal ``n`` can only have produced the measured
torque if some force ``F`` in the friction cone about ``-n`` gives a torque
``(x - pivot) x F`` whose components on the joint axes point the measured way.

:class:`FrictionCone` applies that test to the candidate voxels of a set. It
assumes one contact (or several on the same side), Coulomb friction of at most
``friction`` and a direction error of at most ``tolerance_deg``; under those
assumptions the true contact always stays in the set, so the set's claim ("some
voxel here is occupied") still holds. It never empties a voxel, so it cannot
cost soundness: the voxels it drops keep their state.

:func:`finger_torque` turns the measured deflections of a
:class:`robots.finger.FingerSpec` joint into the :class:`TorqueReading` the test
needs (spring torque minus the distal link's own weight).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from explorer.exceptions import InvalidInputError
from robots.shapes import Box, Shape

_SQRT3_2 = 0.8660254037844386
#: Normals tried strictly between the two faces' at an edge of a box link
#: (every 3 degrees).
EDGE_NORMALS = 29
#: Steps of the grid of normals over a box corner's octant (about 6 degrees apart).
CORNER_STEPS = 16


@dataclass(frozen=True, eq=False)
class TorqueReading:
    """The contact torque about a compliant joint, in the sensing link's shape frame.

    Attributes:
        pivot: the joint's centre (3,) [m].
        axes: unit joint axes (k, 3); the joint measures the torque along each.
        torque: measured contact torque along each axis (k,) [N m].
        earlier: optional pose (4x4) of the link a short while ago, expressed in
            its present shape frame, over a stretch in which the contact held
            throughout; enables the motion criterion (see :class:`FrictionCone`).
        motion_tolerance: how far [m] a point's measured motion along the link's
            normal may differ from zero and still be the contact (pose error of
            both readings plus the change of the simulator's penetration).
    """

    pivot: NDArray[np.float64]
    axes: NDArray[np.float64]
    torque: NDArray[np.float64]
    earlier: NDArray[np.float64] | None = None
    motion_tolerance: float = 0.0

    @property
    def magnitude(self) -> float:
        """Norm of the measured torque components [N m]."""
        return float(np.linalg.norm(self.torque))


@dataclass(frozen=True)
class FrictionCone:
    """The single-contact tests of the paper's Fig. 6 on contact candidates.

    Force: the measured torque must come from a force inside the friction cone
    (:meth:`admits`). Motion, when the reading carries an ``earlier`` pose: a
    static rigid object does not let the finger's surface move along its normal
    at the contact (``N . V = 0``), so a point whose measured displacement along
    the normal over that stretch exceeds ``motion_tolerance`` is not the contact.
    The motion test is what tells a contact on the side of the tip from one on
    the tip face when the finger moves partly along its axis.

    Attributes:
        friction: largest Coulomb friction coefficient assumed between finger and
            object [-]. Larger keeps more candidates (1.0 covers rubber on wood).
        tolerance_deg: largest error [deg] of the measured torque direction (sensor
            noise, damping while moving, model error).
        rays: edges of the polygon that stands in for the cone (it circumscribes it).
    """

    friction: float = 1.0
    tolerance_deg: float = 15.0
    rays: int = 16

    def __post_init__(self) -> None:
        if not (np.isfinite(self.friction) and self.friction >= 0.0):
            raise InvalidInputError(f"friction must be >= 0, got {self.friction!r}")
        if not (np.isfinite(self.tolerance_deg) and 0.0 <= self.tolerance_deg < 90.0):
            raise InvalidInputError(
                f"tolerance_deg must be in [0, 90) degrees, got {self.tolerance_deg!r}"
            )
        if self.rays < 3:
            raise InvalidInputError(f"rays must be >= 3, got {self.rays!r}")

    # -- the test on surface points -------------------------------------------
    def admits(
        self, points: ArrayLike, normals: ArrayLike, reading: TorqueReading
    ) -> NDArray[np.bool_]:
        """True where a force in the friction cone at the point explains ``reading``.

        Compiled; :meth:`admits_reference` is its numpy twin.

        Args:
            points: surface points (n, 3) [m], in the frame of ``reading``.
            normals: outward unit normals of the link there (n, 3).
            reading: the measured torque.
        """
        x = np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        n = np.ascontiguousarray(np.asarray(normals, dtype=np.float64).reshape(-1, 3))
        tau = np.asarray(reading.torque, dtype=np.float64)
        norm = float(np.linalg.norm(tau))
        if len(x) == 0 or norm <= 0.0 or tau.shape != (2,):
            return np.ones(len(x), dtype=bool)
        return _admits(
            x, n, np.asarray(reading.pivot, dtype=np.float64),
            np.ascontiguousarray(reading.axes, dtype=np.float64), tau / norm,
            self.friction / math.cos(math.pi / self.rays), self.rays,
            math.cos(math.radians(self.tolerance_deg)),
        )  # fmt: skip

    def admits_reference(
        self, points: ArrayLike, normals: ArrayLike, reading: TorqueReading
    ) -> NDArray[np.bool_]:
        """Numpy twin of :meth:`admits` (same arithmetic, vectorised over points and rays)."""
        x = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        tau = np.asarray(reading.torque, dtype=np.float64)
        norm = float(np.linalg.norm(tau))
        if len(x) == 0 or norm <= 0.0 or tau.shape != (2,):
            # no direction measured (or not a two-axis joint): nothing to exclude
            return np.ones(len(x), dtype=bool)
        u = tau / norm
        forces = self._cone_rays(n)  # (n, rays, 3); ray 0 is the normal force
        r = x - reading.pivot
        moments = np.cross(r[:, None, :], forces)  # (n, rays, 3)
        t2 = moments @ np.asarray(reading.axes, dtype=np.float64).T  # (n, rays, 2)
        # angle of each image ray from the measured direction
        along = t2 @ u
        across = t2[..., 1] * u[0] - t2[..., 0] * u[1]
        length = np.hypot(along, across)
        scale = np.linalg.norm(r, axis=1)
        degenerate = length.max(axis=1) <= 1e-9 * np.maximum(scale, 1e-9)
        cos_tol = math.cos(math.radians(self.tolerance_deg))
        near_ray = np.any(along >= cos_tol * length, axis=1) & ~degenerate
        # inside the image cone: some boundary edge crosses the ray along u
        a0, c0 = along[:, 1:], across[:, 1:]
        a1, c1 = np.roll(a0, -1, axis=1), np.roll(c0, -1, axis=1)
        crosses = (c0 <= 0.0) != (c1 <= 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = c0 / (c0 - c1)
            hit_along = a0 + s * (a1 - a0)
        inside = np.any(crosses & (hit_along > 0.0), axis=1)
        return near_ray | inside | degenerate

    def _cone_rays(self, n: NDArray[np.float64]) -> NDArray[np.float64]:
        """Force directions: the inward normal, then the circumscribing polygon's corners."""
        k = self.rays
        # an orthonormal tangent basis per normal
        helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        t1 = np.cross(n, helper)
        t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
        t2 = np.cross(n, t1)
        mu = self.friction / math.cos(math.pi / k)  # polygon circumscribes the cone
        ang = 2.0 * math.pi * np.arange(k) / k
        c, s = np.cos(ang)[None, :, None], np.sin(ang)[None, :, None]
        tang = c * t1[:, None, :] + s * t2[:, None, :]
        corners = -n[:, None, :] + mu * tang
        return np.concatenate([-n[:, None, :], corners], axis=1)

    # -- the test on voxels ----------------------------------------------------
    def admits_voxels(
        self,
        shape: Shape,
        local_centers: ArrayLike,
        resolution: float,
        margin: float,
        reading: TorqueReading,
        to_reading: NDArray[np.float64] | None = None,
    ) -> NDArray[np.bool_]:
        """True for voxels (centres in the link's shape frame) that may hold the contact.

        ``to_reading`` (4x4) maps the link's shape frame into the frame of
        ``reading`` when they differ (another link beyond the same joint).

        A voxel is kept when any of nine sample points (its centre and its corners,
        pushed out by the margin), projected to the nearest point of the link's
        surface, passes :meth:`admits`. Near an edge or a corner the samples fall
        on the different faces, so each face's cone is tried.
        """
        c = np.asarray(local_centers, dtype=np.float64).reshape(-1, 3)
        if len(c) == 0:
            return np.zeros(0, dtype=bool)
        if isinstance(shape, Box):
            return self._admits_box_voxels(shape, c, resolution, margin, reading, to_reading)
        h = 0.5 * float(resolution) + float(margin)
        offsets = np.array(
            [[0.0, 0.0, 0.0]] + [[sx, sy, sz] for sx in (-h, h) for sy in (-h, h) for sz in (-h, h)]
        )
        samples = (c[:, None, :] + offsets[None, :, :]).reshape(-1, 3)
        sd = shape.signed_distance(samples)
        nrm = shape.normals(samples)
        surface, nrm = _into(to_reading, samples - sd[:, None] * nrm, nrm)
        ok = self.admits(surface, nrm, reading)
        if reading.earlier is not None:
            ok &= steady(surface, nrm, reading.earlier, reading.motion_tolerance)
        return np.asarray(ok.reshape(len(c), len(offsets)).any(axis=1))

    def _admits_box_voxels(
        self,
        shape: Box,
        c: NDArray[np.float64],
        resolution: float,
        margin: float,
        reading: TorqueReading,
        to_reading: NDArray[np.float64] | None,
    ) -> NDArray[np.bool_]:
        """:meth:`admits_voxels` for a box, with the normal cones of its edges and corners.

        A voxel may hold a contact on every face whose shell it touches. Where it
        touches two faces (an edge) the contact normal may be any direction between
        theirs, and three (a corner) any direction between the three. The normals
        tried are the faces', :data:`EDGE_NORMALS` between each pair and a grid over
        a corner's octant; the voxel is kept when one of them passes both the force
        test and (with an earlier pose) the motion test.
        """
        half = shape.half_extents
        reach = float(margin) + float(resolution) * _SQRT3_2
        near = np.abs(c) >= half - reach  # (n, 3): the voxel touches a face of that axis
        sign = np.where(c >= 0.0, 1.0, -1.0)
        point = np.clip(c, -half, half)
        point = np.where(near, sign * half, point)  # nearest point of the faces it touches
        n_near = near.sum(axis=1)
        idx_list, nrm_list = [], []
        eye = np.eye(3)
        for k in range(3):  # faces
            v = np.flatnonzero(near[:, k])
            idx_list.append(v)
            nrm_list.append(sign[v, k, None] * eye[k])
        for k, j in ((0, 1), (0, 2), (1, 2)):  # edges: the arc between the two normals
            v = np.flatnonzero(near[:, k] & near[:, j])
            if len(v) == 0:
                continue
            for t in np.linspace(0.0, 1.0, EDGE_NORMALS + 2)[1:-1]:
                nv = np.zeros((len(v), 3))
                nv[:, k] = sign[v, k] * math.cos(0.5 * math.pi * t)
                nv[:, j] = sign[v, j] * math.sin(0.5 * math.pi * t)
                idx_list.append(v)
                nrm_list.append(nv)
        v = np.flatnonzero(n_near == 3)  # corners: a grid over the octant of normals
        if len(v):
            m = CORNER_STEPS
            for a in range(1, m):
                for b in range(1, m - a):
                    w = np.array([a, b, m - a - b], dtype=np.float64)
                    idx_list.append(v)
                    nrm_list.append(sign[v] * (w / np.linalg.norm(w)))
        idx = np.concatenate(idx_list)
        nrm = np.concatenate(nrm_list)
        pts, nrm = _into(to_reading, point[idx], nrm)
        ok = self.admits(pts, nrm, reading)
        if reading.earlier is not None:
            # the same normal must also see no motion: |D . n| within the tolerance,
            # widened at edges and corners by what the spacing of the sampled
            # normals can miss
            M = np.asarray(reading.earlier, dtype=np.float64)
            moved = pts - (pts @ M[:3, :3].T + M[:3, 3])
            dn = np.abs(np.einsum("ij,ij->i", moved, nrm))
            # half the angle between neighbouring sampled normals (on an octant grid
            # of m steps the farthest normal from the grid is under 0.75 x 90/m deg)
            edge_gap = 0.25 * math.pi / (EDGE_NORMALS + 1)
            corner_gap = 0.75 * 0.5 * math.pi / CORNER_STEPS
            gap = np.where(n_near[idx] == 3, corner_gap, edge_gap)
            slack = np.where(n_near[idx] >= 2, np.linalg.norm(moved, axis=1) * np.sin(gap), 0.0)
            ok &= dn <= reading.motion_tolerance + slack
        out = np.zeros(len(c), dtype=bool)
        out[idx[ok]] = True
        return out


def _into(T: NDArray[np.float64] | None, points: NDArray[np.float64],
          normals: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points and normals mapped by the transform ``T`` (4x4; None: unchanged)."""
    if T is None:
        return points, normals
    M = np.asarray(T, dtype=np.float64)
    return points @ M[:3, :3].T + M[:3, 3], normals @ M[:3, :3].T


@nb.njit(cache=True)
def _admits(x, n, pivot, axes, u, mu, k, cos_tol):  # pragma: no cover - compiled
    out = np.zeros(x.shape[0], dtype=np.bool_)
    along = np.empty(k + 1)
    across = np.empty(k + 1)
    # the polygon's corner directions, once (the same math.cos/sin of the same angles)
    cos_j = np.empty(k + 1)
    sin_j = np.empty(k + 1)
    for j in range(1, k + 1):
        ang = 2.0 * math.pi * (j - 1) / k
        cos_j[j], sin_j[j] = math.cos(ang), math.sin(ang)
    for i in range(x.shape[0]):
        nx, ny, nz = n[i, 0], n[i, 1], n[i, 2]
        # tangent basis, as the reference builds it
        if abs(nx) < 0.9:
            hx, hy, hz = 1.0, 0.0, 0.0
        else:
            hx, hy, hz = 0.0, 1.0, 0.0
        ax, ay, az = ny * hz - nz * hy, nz * hx - nx * hz, nx * hy - ny * hx
        m = math.sqrt(ax * ax + ay * ay + az * az)
        ax, ay, az = ax / m, ay / m, az / m
        bx, by, bz = ny * az - nz * ay, nz * ax - nx * az, nx * ay - ny * ax
        rx, ry, rz = x[i, 0] - pivot[0], x[i, 1] - pivot[1], x[i, 2] - pivot[2]
        longest = 0.0
        near = False
        for j in range(k + 1):
            fx, fy, fz = -nx, -ny, -nz
            if j > 0:
                c, s = cos_j[j], sin_j[j]
                fx += mu * (c * ax + s * bx)
                fy += mu * (c * ay + s * by)
                fz += mu * (c * az + s * bz)
            mx, my, mz = ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx
            t0 = mx * axes[0, 0] + my * axes[0, 1] + mz * axes[0, 2]
            t1 = mx * axes[1, 0] + my * axes[1, 1] + mz * axes[1, 2]
            a = t0 * u[0] + t1 * u[1]
            b = t1 * u[0] - t0 * u[1]
            along[j] = a
            across[j] = b
            length = math.hypot(a, b)
            longest = max(longest, length)
            if a >= cos_tol * length:
                near = True  # admitted whatever the other rays give
                break
        if near:
            out[i] = True
            continue
        scale = math.sqrt(rx * rx + ry * ry + rz * rz)
        if longest <= 1e-9 * max(scale, 1e-9):
            out[i] = True
            continue
        for j in range(1, k + 1):
            j1 = j + 1 if j < k else 1
            c0, c1 = across[j], across[j1]
            if (c0 <= 0.0) != (c1 <= 0.0):
                s = c0 / (c0 - c1)
                if along[j] + s * (along[j1] - along[j]) > 0.0:
                    out[i] = True
                    break
    return out


def steady(
    points: ArrayLike, normals: ArrayLike, earlier: NDArray[np.float64], tolerance: float
) -> NDArray[np.bool_]:
    """True where a surface point's displacement along its normal is within ``tolerance``.

    Args:
        points: surface points (n, 3) [m] in the link's present frame.
        normals: outward unit normals there (n, 3).
        earlier: the link's earlier pose (4x4) in its present frame.
        tolerance: [m].
    """
    x = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    M = np.asarray(earlier, dtype=np.float64)
    moved = x - (x @ M[:3, :3].T + M[:3, 3])
    return np.asarray(np.abs(np.einsum("ij,ij->i", moved, n)) <= tolerance)


def finger_torque(
    finger_angles: ArrayLike,
    stiffness: float,
    distal_pose: NDArray[np.float64],
    shape_pose: NDArray[np.float64],
    distal_mass: float = 0.0,
    gravity: float = 9.81,
) -> TorqueReading:
    """The contact torque a deflected two-axis finger joint measures.

    The joint turns the distal link by ``Rx(a) Ry(b)`` relative to the proximal
    one, so in the distal link frame the axes are ``Ry(-b) x`` and ``y``. In
    static balance the spring torque ``K (a, b)`` equals the contact torque plus
    the distal link's weight (centred on its shape frame), which is subtracted.

    Args:
        finger_angles: measured deflections ``(a, b)`` [rad].
        stiffness: torsional stiffness of each axis [N m/rad].
        distal_pose: world pose (4x4) of the distal link's shape frame.
        shape_pose: pose (4x4) of the distal shape frame in the distal link frame
            (whose origin is the joint).
        distal_mass: mass [kg] of the distal link.
        gravity: gravitational acceleration [m/s^2], along world -z.

    Returns:
        The reading in the distal shape frame.
    """
    a, b = (float(v) for v in np.asarray(finger_angles, dtype=np.float64).reshape(2))
    S = np.asarray(shape_pose, dtype=np.float64)
    Rs, ps = S[:3, :3], S[:3, 3]
    # joint axes and pivot in the distal link frame, then in the shape frame
    axes_link = np.array([[math.cos(b), 0.0, math.sin(b)], [0.0, 1.0, 0.0]])
    axes = axes_link @ Rs  # rows: Rs^T @ axis
    pivot = Rs.T @ (-ps)
    torque = float(stiffness) * np.array([a, b])
    if distal_mass > 0.0:
        R = np.asarray(distal_pose, dtype=np.float64)[:3, :3]
        weight = R.T @ np.array([0.0, 0.0, -float(distal_mass) * float(gravity)])
        tau_g = np.cross(-pivot, weight)  # weight acts at the shape frame's origin
        torque = torque - axes @ tau_g
    return TorqueReading(pivot=pivot, axes=axes, torque=torque)

