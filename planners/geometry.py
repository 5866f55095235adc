"""The arm and finger as the planner checks them: batched forward kinematics and sphere covers.

Planning holds the compliant joint undeflected (finger angles zero), so every body,
the distal link included, is rigidly attached to one of the seven arm joints.
:class:`ArmGeometry` reads the joint placements from the Pinocchio model once and
then computes the world frames of many configurations at once in numpy
(:meth:`ArmGeometry.joint_frames`), which is what keeps motion checks fast; a test
checks it against :meth:`robots.kinematics.FingerArmKinematics.rigid_body_poses`.

Each body is covered by spheres (a superset of the solid, never a subset):

- :class:`~robots.shapes.Sphere`: itself;
- :class:`~robots.shapes.Cylinder` of radius ``R``: centres on the axis ``s`` apart
  (ends included), ``s`` at most ``cover_edge`` or ``R/4`` whichever is larger, radius
  ``sqrt(R^2 + (s/2)^2)``: at most 0.8 % over ``R`` (0.5 mm on the Panda's 6 cm links);
- :class:`~robots.shapes.Box`: a grid of cells no longer than ``cover_edge`` on a
  side, one circumscribed sphere per cell;
- :class:`~robots.shapes.Capsule`: centres on the segment ``s`` apart, radius ``r + s/2``.

For self-collision each cylinder is replaced by the capsule around it (the Panda's
collision model is cylinders capped by spheres of the same radius, i.e. capsules).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from planners import kernels as _kernels_module
from planners.exceptions import OptionsError
from robots.finger import FingerSpec
from robots.kinematics import N_ARM, FingerArmKinematics, RigidBody
from robots.kinematics import READY_Q as READY_POSE
from robots.shapes import Box, Capsule, Cylinder, Shape, Sphere

_kernels: Any = _kernels_module  # numba dispatchers are untyped

#: Chain order of the links; bodies on links one apart are never checked for self-collision.
LINK_ORDER: tuple[str, ...] = (
    *(f"panda_link{i}" for i in range(8)), FingerSpec.PROXIMAL, FingerSpec.DISTAL,
)
#: The ready pose [rad] as an array (:data:`robots.kinematics.READY_Q`): the collision model is
#: clear of itself there except on pairs that always touch; those pairs are not checked.
READY_Q = np.array(READY_POSE)
#: Links bolted to the base: they touch the table by construction and are not checked there.
BASE_LINKS = ("panda_link0", "panda_link1")


def sphere_cover(shape: Shape, cover_edge: float) -> tuple[NDArray[np.float64], NDArray]:
    """Centres (m, 3) [m] and radii (m,) [m] of spheres whose union contains ``shape``."""
    if isinstance(shape, Sphere):
        return np.zeros((1, 3)), np.array([shape.radius])
    if isinstance(shape, Cylinder | Capsule):
        r = shape.radius
        length = shape.height if isinstance(shape, Cylinder) else shape.length
        m = max(1, math.ceil(length / max(cover_edge, 0.25 * r)))
        s = length / m
        z = np.linspace(-0.5 * length, 0.5 * length, m + 1)
        rad = math.hypot(r, 0.5 * s) if isinstance(shape, Cylinder) else r + 0.5 * s
        return np.column_stack([np.zeros_like(z), np.zeros_like(z), z]), np.full(len(z), rad)
    if isinstance(shape, Box):
        size = np.asarray(shape.size)
        n = np.maximum(1, np.ceil(size / cover_edge)).astype(int)
        cell = size / n
        axes = [(np.arange(n[i]) + 0.5) * cell[i] - 0.5 * size[i] for i in range(3)]
        c = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        return c, np.full(len(c), 0.5 * float(np.linalg.norm(cell)))
    raise OptionsError("shape", shape.kind, "sphere, cylinder, capsule or box for planning")


def volume_samples(shape: Shape, spacing: float) -> NDArray[np.float64]:
    """Points (n, 3) [m] on a grid of ``spacing`` [m] inside ``shape`` (cell centres)."""
    lo, hi = shape.local_bounds()
    n = np.maximum(1, np.ceil((hi - lo) / spacing)).astype(int)
    axes = [lo[i] + (np.arange(n[i]) + 0.5) * (hi[i] - lo[i]) / n[i] for i in range(3)]
    p = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return p[shape.signed_distance(p) <= 0.0]


@dataclass(frozen=True, eq=False)
class Spheres:
    """Spheres attached to arm joints.

    Attributes:
        joint: index (m,) of the joint frame carrying each sphere (0 = base, 1..7).
        center: centre (m, 3) [m] in that joint frame.
        radius: radius (m,) [m].
        link: index (m,) into :data:`LINK_ORDER` of the link each sphere covers.
    """

    joint: NDArray[np.int64]
    center: NDArray[np.float64]
    radius: NDArray[np.float64]
    link: NDArray[np.int64]

    def world(self, frames: NDArray[np.float64]) -> NDArray[np.float64]:
        """World centres (n, m, 3) for joint frames (n, 8, 4, 4)."""
        R = frames[:, self.joint, :3, :3]
        t = frames[:, self.joint][:, :, :3, 3]
        return np.einsum("nmij,mj->nmi", R, self.center) + t


def _concat(parts: list[tuple[int, NDArray, NDArray, int]]) -> Spheres:
    return Spheres(
        np.concatenate([np.full(len(c), j) for j, c, _, _ in parts]).astype(np.int64),
        np.concatenate([c for _, c, _, _ in parts]),
        np.concatenate([r for _, _, r, _ in parts]),
        np.concatenate([np.full(len(c), k) for _, c, _, k in parts]).astype(np.int64),
    )


class ArmGeometry:
    """Batched kinematics and covers of the Panda + finger with the finger undeflected.

    Args:
        kinematics: the robot (its Pinocchio model and rigid bodies are read once).
        cover_edge: largest cell edge [m] of box covers and sphere spacing of cylinders.
        distal_spacing: spacing [m] of the distal link's volume samples (used by costs).
    """

    def __init__(self, kinematics: FingerArmKinematics, cover_edge: float = 0.01,
                 distal_spacing: float = 0.005) -> None:
        if not (cover_edge > 0.0 and distal_spacing > 0.0):
            raise OptionsError("cover_edge/distal_spacing", (cover_edge, distal_spacing), "> 0")
        self.kinematics = kinematics
        model = kinematics.model
        self.lower = kinematics.lower.copy()
        self.upper = kinematics.upper.copy()
        self._placements = np.ascontiguousarray([model.jointPlacements[i].homogeneous
                                                 for i in range(1, N_ARM + 1)])
        data = model.createData()
        q = np.zeros(model.nq)
        q[:N_ARM] = READY_Q
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        joint_world = [np.eye(4)] + [data.oMi[i].homogeneous for i in range(1, N_ARM + 1)]

        def attach(link: str, pose_in_link: NDArray) -> tuple[int, NDArray]:
            frame = model.frames[model.getFrameId(link)]
            world = data.oMf[model.getFrameId(link)].homogeneous @ pose_in_link
            j = min(int(frame.parentJoint), N_ARM)  # distal: joints 8, 9 held at zero
            return j, np.linalg.inv(joint_world[j]) @ world

        self.bodies: list[RigidBody] = kinematics.rigid_bodies()
        spec = kinematics.spec
        distal = RigidBody(spec.DISTAL, spec.distal, spec.distal_pose)
        self._body_attach = [attach(b.link, b.pose) for b in self.bodies]
        self._distal_attach = attach(distal.link, distal.pose)
        rigid_parts, capsule_parts = [], []
        for b, (j, T) in zip(self.bodies, self._body_attach, strict=True):
            c, r = sphere_cover(b.shape, cover_edge)
            rigid_parts.append((j, c @ T[:3, :3].T + T[:3, 3], r, LINK_ORDER.index(b.link)))
            capsule_parts.append(self._capsule(b.shape, T, LINK_ORDER.index(b.link), cover_edge))
        j, T = self._distal_attach
        c, r = sphere_cover(spec.distal, cover_edge)
        distal_link = LINK_ORDER.index(spec.DISTAL)
        #: spheres covering the rigid bodies (arm and proximal link)
        self.rigid = _concat(rigid_parts)
        #: which rigid spheres must keep clear of the table: all but those of the links
        #: bolted to the base (:data:`BASE_LINKS`), which stand on it by construction
        self.rigid_above_table = ~np.isin(self.rigid.link,
                                          [LINK_ORDER.index(b) for b in BASE_LINKS])
        #: the same rule for :attr:`bodies`
        self.body_above_table = np.array([b.link not in BASE_LINKS for b in self.bodies])
        #: spheres covering the compliant distal link
        self.distal = _concat([(j, c @ T[:3, :3].T + T[:3, 3], r, distal_link)])
        self.distal_joint = j
        samples = volume_samples(spec.distal, distal_spacing)
        #: volume samples (p, 3) of the distal link in its joint frame
        self.distal_samples = samples @ T[:3, :3].T + T[:3, 3]
        self.distal_shape_in_joint = T
        capsule_parts.append(self._capsule(spec.distal, T, distal_link, cover_edge))
        self._capsules = capsule_parts
        self._set_self_pairs()
        self.reach = self._joint_reach()

    @staticmethod
    def _capsule(shape: Shape, T: NDArray, link: int, cover_edge: float
                 ) -> list[tuple[NDArray, NDArray, float, int]]:
        """Segments (a, b in the joint frame) and radii whose capsules contain ``shape``."""
        if isinstance(shape, Cylinder | Capsule):
            half = 0.5 * (shape.height if isinstance(shape, Cylinder) else shape.length)
            a = T[:3, :3] @ np.array([0, 0, -half]) + T[:3, 3]
            b = T[:3, :3] @ np.array([0, 0, half]) + T[:3, 3]
            return [(a, b, shape.radius, link)]
        if isinstance(shape, Sphere):
            return [(T[:3, 3], T[:3, 3], shape.radius, link)]
        if isinstance(shape, Box):
            # along the longest edge; radius = half-diagonal of the cross-section
            h = 0.5 * np.asarray(shape.size)
            ax = int(np.argmax(h))
            u = np.zeros(3)
            u[ax] = h[ax]
            radius = float(np.linalg.norm(np.delete(h, ax)))
            return [(T[:3, :3] @ -u + T[:3, 3], T[:3, :3] @ u + T[:3, 3], radius, link)]
        raise OptionsError("shape", shape.kind, "sphere, cylinder, capsule or box for planning")

    def _set_self_pairs(self) -> None:
        attach = [*self._body_attach, self._distal_attach]
        pairs = [(c, j) for (j, _), part in zip(attach, self._capsules, strict=True)
                 for c in part]
        # The Panda's end spheres lie inside the capsule around their cylinder: drop them.
        pairs = [(c, j) for c, j in pairs
                 if not (np.array_equal(c[0], c[1]) and any(
                     o[3] == c[3] and o[2] >= c[2] and not np.array_equal(o[0], o[1])
                     and _segment_distance(o[0], o[1], c[0], c[0]) <= 1e-9 for o, _ in pairs))]
        caps = [c for c, _ in pairs]
        joints = [j for _, j in pairs]
        self._cap_joint = np.array(joints, dtype=np.int64)
        self._cap_a = np.array([c[0] for c in caps])
        self._cap_b = np.array([c[1] for c in caps])
        self._cap_r = np.array([c[2] for c in caps])
        self._cap_link = np.array([c[3] for c in caps], dtype=np.int64)
        i, k = np.triu_indices(len(caps), 1)
        keep = np.abs(self._cap_link[i] - self._cap_link[k]) > 1
        i, k = i[keep], k[keep]
        d = self.capsule_gaps(self.joint_frames(READY_Q[None]), i, k)[0]
        touching = {(int(a), int(b)) for a, b, g in zip(self._cap_link[i], self._cap_link[k], d,
                                                        strict=True) if g <= 0.0}
        ok = np.array([(int(a), int(b)) not in touching
                       for a, b in zip(self._cap_link[i], self._cap_link[k], strict=True)],
                      dtype=bool)
        self.self_pairs = (i[ok], k[ok])
        #: link pairs never checked: adjacent in the chain or touching at :data:`READY_Q`
        self.ignored_link_pairs = tuple(sorted(
            {(LINK_ORDER[a], LINK_ORDER[b]) for a, b in touching}
            | {(LINK_ORDER[n], LINK_ORDER[n + 1]) for n in range(len(LINK_ORDER) - 1)}))

    def _joint_reach(self) -> NDArray[np.float64]:
        """Per joint, a bound [m] on the distance of outboard checked points from its axis.

        The bound holds in every configuration.
        A point on a body carried by joint ``m >= j`` is at most ``sum_{i=j}^{m-1} L_i +
        |p|_m`` from joint ``j``'s origin (triangle inequality along the chain), where
        ``L_i`` is the fixed offset between consecutive joint origins and ``|p|_m`` the
        point's distance from joint ``m``'s origin (constant: rigid in frame m).
        """
        offsets = np.linalg.norm(self._placements[1:, :3, 3], axis=1)  # joint i -> i+1
        centers = np.concatenate([self.rigid.center, self.distal.center])
        rad = np.concatenate([self.rigid.radius, self.distal.radius])
        joint = np.concatenate([self.rigid.joint, self.distal.joint])
        local = np.linalg.norm(centers, axis=1) + rad
        reach = np.zeros(N_ARM)
        for j in range(1, N_ARM + 1):
            out = joint >= j
            if out.any():
                chain = np.array([offsets[j - 1:m - 1].sum() for m in joint[out]])
                reach[j - 1] = float((chain + local[out]).max())
        return reach

    # ------------------------------------------------------------------ kinematics
    def joint_frames(self, q: ArrayLike) -> NDArray[np.float64]:
        """World frames (n, 8, 4, 4) of the base (index 0) and joints 1..7 for q (n, 7).

        Compiled; :meth:`joint_frames_reference` is the numpy version it is tested against.
        """
        qa = np.ascontiguousarray(np.asarray(q, dtype=np.float64).reshape(-1, N_ARM))
        return _kernels.joint_frames(qa, self._placements)

    def joint_frames_reference(self, q: ArrayLike) -> NDArray[np.float64]:
        """:meth:`joint_frames` in numpy."""
        qa = np.asarray(q, dtype=np.float64).reshape(-1, N_ARM)
        n = len(qa)
        out = np.empty((n, N_ARM + 1, 4, 4))
        out[:, 0] = np.eye(4)
        T = np.broadcast_to(np.eye(4), (n, 4, 4))
        c, s = np.cos(qa), np.sin(qa)
        for i in range(N_ARM):
            T = T @ self._placements[i]
            col0 = T[:, :, 0] * c[:, i, None] + T[:, :, 1] * s[:, i, None]
            col1 = T[:, :, 1] * c[:, i, None] - T[:, :, 0] * s[:, i, None]
            T = T.copy()
            T[:, :, 0] = col0
            T[:, :, 1] = col1
            out[:, i + 1] = T
        return out

    def body_poses(self, q: ArrayLike) -> list[NDArray[np.float64]]:
        """World poses (4x4) of :attr:`bodies` at one configuration (same order)."""
        frames = self.joint_frames(q)[0]
        return [frames[j] @ T for j, T in self._body_attach]

    def distal_pose(self, q: ArrayLike) -> NDArray[np.float64]:
        """World pose (n, 4, 4) of the distal link's shape frame (finger undeflected)."""
        frames = self.joint_frames(q)
        return frames[:, self.distal_joint] @ self.distal_shape_in_joint

    def distal_points(self, frames: NDArray[np.float64]) -> NDArray[np.float64]:
        """World positions (n, p, 3) of the distal link's volume samples."""
        F = frames[:, self.distal_joint]
        return self.distal_samples @ F[:, :3, :3].transpose(0, 2, 1) + F[:, None, :3, 3]

    def motion_bound(self, dq: ArrayLike) -> NDArray[np.float64]:
        """Upper bound [m] on how far any checked point moves for joint steps dq (n, 7) [rad]."""
        return np.abs(np.asarray(dq, dtype=np.float64)).reshape(-1, N_ARM) @ self.reach

    # ------------------------------------------------------------------ self collision
    def capsule_gaps(self, frames: NDArray[np.float64], i: NDArray[np.int64],
                     k: NDArray[np.int64]) -> NDArray[np.float64]:
        """Surface gap [m] (n, len(i)) between capsules ``i`` and ``k`` (negative: overlap)."""
        Rj = frames[:, self._cap_joint, :3, :3]
        tj = frames[:, self._cap_joint][:, :, :3, 3]
        a = np.einsum("nmij,mj->nmi", Rj, self._cap_a) + tj
        b = np.einsum("nmij,mj->nmi", Rj, self._cap_b) + tj
        return _segment_distance(a[:, i], b[:, i], a[:, k], b[:, k]) - (
            self._cap_r[i] + self._cap_r[k])

    def self_collision_gap(self, frames: NDArray[np.float64]) -> NDArray[np.float64]:
        """Smallest gap [m] (n,) between bodies of links that are checked against each other.

        Compiled (numba); :meth:`capsule_gaps` is the numpy reference it is tested against.
        """
        i, k = self.self_pairs
        if len(i) == 0:
            return np.full(len(frames), np.inf)
        return _kernels.min_capsule_gap(np.ascontiguousarray(frames), self._cap_joint,
                                        self._cap_a, self._cap_b, self._cap_r, i, k)


def _segment_distance(p1: NDArray, q1: NDArray, p2: NDArray, q2: NDArray) -> NDArray:
    """Distance between segments p1-q1 and p2-q2 (broadcast over leading axes).

    Clamped closest points (Ericson, Real-Time Collision Detection, 5.1.9).
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = (d1 * d1).sum(axis=-1)
    e = (d2 * d2).sum(axis=-1)
    f = (d2 * r).sum(axis=-1)
    c = (d1 * r).sum(axis=-1)
    b = (d1 * d2).sum(axis=-1)
    eps = 1e-12
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > eps, np.clip((b * f - c * e) / np.where(denom > eps, denom, 1.0),
                                          0.0, 1.0), 0.0)
        s = np.where(a > eps, s, 0.0)
        t = np.where(e > eps, (b * s + f) / np.where(e > eps, e, 1.0), 0.0)
        s = np.where(t < 0.0, np.where(a > eps, np.clip(-c / np.where(a > eps, a, 1.0), 0, 1), 0),
                     np.where(t > 1.0, np.where(a > eps,
                                                np.clip((b - c) / np.where(a > eps, a, 1.0), 0, 1),
                                                0), s))
        t = np.clip(t, 0.0, 1.0)
        # the second a point: the first's point nearest it (denom is 0, so s was not)
        s = np.where((e <= eps) & (a > eps), np.clip(-c / np.where(a > eps, a, 1.0), 0, 1), s)
    c1 = p1 + d1 * s[..., None]
    c2 = p2 + d2 * t[..., None]
    return np.linalg.norm(c1 - c2, axis=-1)
