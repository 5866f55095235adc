"""Hand poses on antipodal pairs of surface points, and the grasp candidate type.

Step 2 of grasp planning: two surface points ``a``, ``b`` whose normals point
away from each other along the line ``u = (b - a) / |b - a|`` (each within
``friction_angle`` of it) and whose distance plus twice ``jaw_clearance`` fits
the hand's 80 mm opening. The grasp centre (the TCP) is their midpoint, shifted
by ``depth_offsets`` along the approach; the closing direction (hand y) is
``u``; the approach (hand z) is perpendicular to it, turned from straight down
towards the horizontal by each of ``approach_angles``.

Grasp poses follow the Panda hand convention (:mod:`robots.hand`): ``position``
is the TCP (centre between the finger pads, 103.4 mm along z from the hand
frame), ``quaternion_xyzw`` the hand frame's orientation, z the approach, y the
closing direction.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from explorer.grasping.options import GraspOptions
from explorer.grasping.surface import SurfacePoint
from robots.hand import PandaHandGeometry, panda_hand_geometry

#: World up (z).
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class GraspCandidate:
    """A parallel-jaw grasp that passed every free-space check.

    Attributes:
        position: grasp centre = TCP [m] (world).
        quaternion_xyzw: hand orientation (z approach, y closing).
        width: jaw opening before closing [m].
        score: ranking score in [0, 1] (higher is better).
        reason: why it was kept.
        contacts: the two surface points' set ids.
        contact_separation: distance [m] between the two contacts along the closing axis.
        approach: unit approach direction (hand z, world).
        closing: unit closing direction (hand y, world).
        checked_voxels: voxels tested free for it.
    """

    position: tuple[float, float, float]
    quaternion_xyzw: tuple[float, float, float, float]
    width: float
    score: float
    reason: str
    contacts: tuple[int, int]
    contact_separation: float
    approach: tuple[float, float, float]
    closing: tuple[float, float, float]
    checked_voxels: int = 0

    @property
    def rotation(self) -> NDArray[np.float64]:
        """Hand orientation as a 3x3 rotation matrix (columns x, y, z of the hand)."""
        y = np.asarray(self.closing)
        z = np.asarray(self.approach)
        return np.column_stack([np.cross(y, z), y, z])

    def hand_origin(self, tcp: float | None = None) -> NDArray[np.float64]:
        """World position [m] of the hand frame (``tcp`` [m] behind the TCP along z)."""
        d = panda_hand_geometry().tcp if tcp is None else tcp
        return np.asarray(self.position) - d * np.asarray(self.approach)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready form (the grasps.json entry)."""
        d = asdict(self)
        d["contacts"] = list(self.contacts)
        for k in ("position", "quaternion_xyzw", "approach", "closing"):
            d[k] = [float(v) for v in d[k]]
        return d


def quaternion_xyzw(R: ArrayLike) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) with w >= 0 of a rotation matrix (Pinocchio's)."""
    a = np.asarray(pin.Quaternion(np.asarray(R, dtype=np.float64)).coeffs(), dtype=np.float64)
    a = a / np.linalg.norm(a)
    if a[3] < 0:
        a = -a
    return (float(a[0]), float(a[1]), float(a[2]), float(a[3]))


def approach_frames(u: NDArray, angles: Sequence[float]) -> list[NDArray]:
    """Hand rotations with y = ``u`` and z turned from straight down by each angle [rad]."""
    down = -UP - (-UP @ u) * u
    if np.linalg.norm(down) < 0.2:  # closing axis (nearly) vertical: no top/side approach
        return []
    down /= np.linalg.norm(down)
    side = np.cross(u, down)
    out = []
    for a in angles:
        z = np.cos(a) * down + np.sin(a) * side
        out.append(np.column_stack([np.cross(u, z), u, z]))
    return out


@dataclass(frozen=True)
class HandPose:
    """A hand pose on an antipodal pair of surface points, before any free-space check.

    Attributes:
        contacts: indices of the two surface points (in the list given).
        rotation: hand orientation (columns x, y = closing, z = approach).
        tcp: grasp centre [m] (world).
        width: jaw opening before closing [m].
        separation: distance [m] between the two surface points.
        antipodality: how far inside the friction cone both normals are, in [0, 1].
        centring: one less the contacts' offset across the pads over the pad's half width.
        line_cos: cosine of the larger angle between a normal and the grasp line.
    """

    contacts: tuple[int, int]
    rotation: NDArray[np.float64]
    tcp: NDArray[np.float64]
    width: float
    separation: float
    antipodality: float
    centring: float
    line_cos: float


def hand_poses(
    surface: Sequence[SurfacePoint],
    options: GraspOptions,
    geometry: PandaHandGeometry,
    rejected: dict[str, int] | None = None,
) -> Iterator[HandPose]:
    """Every hand pose on an antipodal pair whose contacts lie on the pads, pair by pair.

    Pairs too wide for the hand, and poses whose contacts miss the pads, are
    counted in ``rejected`` (by reason). Nothing here reads the map: the
    free-space checks are :func:`~explorer.grasping.planning.plan`'s.
    """
    opt = options
    rejected = {} if rejected is None else rejected
    cos_f = np.cos(opt.friction_angle)
    pad_half_x = float(geometry.pad_half[0])
    pad_half_z = float(geometry.pad_half[2])
    pos = np.array([s.position for s in surface]).reshape(-1, 3)
    nrm = np.array([s.normal for s in surface]).reshape(-1, 3)
    for i in range(len(surface)):
        for j in range(i + 1, len(surface)):
            d = pos[j] - pos[i]
            dist = float(np.linalg.norm(d))
            if dist < 1e-9:
                continue
            u = d / dist
            qa, qb = float(-nrm[i] @ u), float(nrm[j] @ u)
            if min(qa, qb) < cos_f:
                continue
            width = dist + 2 * opt.jaw_clearance
            if width > geometry.max_opening:
                rejected["too wide"] = rejected.get("too wide", 0) + 1
                continue
            antipodal = (min(qa, qb) - cos_f) / (1.0 - cos_f)
            mid = (pos[i] + pos[j]) / 2.0
            for R in approach_frames(u, opt.approach_angles):
                for depth in opt.depth_offsets:
                    tcp = mid + depth * R[:, 2]
                    # the contacts must lie on the pads: offsets across them in x and z
                    off = (np.stack([pos[i], pos[j]]) - tcp) @ R
                    cx = float(np.abs(off[:, 0]).max())
                    if cx > pad_half_x or float(np.abs(off[:, 2]).max()) > pad_half_z:
                        rejected["contacts off the pads"] = rejected.get(
                            "contacts off the pads", 0) + 1
                        continue
                    yield HandPose((i, j), R, tcp, float(width), dist, float(antipodal),
                                   1.0 - cx / pad_half_x, min(qa, qb))
