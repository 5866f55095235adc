"""The compliant two-link finger of Jentoft & Howe (section II, Fig. 4), as data.

The **proximal** link is rigid and bolted to the arm's flange; the **distal**
link hangs on a compliant joint that bends both ways perpendicular to the
finger axis (the proximal z axis): first about the proximal x axis
(``finger_joint_x``), then about the rotated y axis (``finger_joint_y``). The
joint is a torsional spring-damper; its deflection is what senses contact, so
the **distal link is the only sensing link** and the proximal link is rigid
(a contact on it is a catastrophic, unsensed collision).

Default sizes (all in [m]): proximal Box 20x20x40 mm from the flange, a 12 mm
gap with the joint at its middle, distal Box 20x20x60 mm, so the tip is 66 mm
from the joint and 112 mm from the flange. The gap keeps the links apart for
every deflection within the joint limits (``tests/robots/test_finger.py``).

Stiffness from the paper's relation ``J K theta = x cross F``: for a force
``F`` perpendicular to the distal link at distance ``r`` from the joint,
``K theta = r F``, so the tip force at the contact threshold is
``F = K theta_c / r``. With ``K = 0.1 N m/rad``, ``theta_c = 15 deg`` and
``r = 0.066 m``: ``F = 0.1 * 0.2618 / 0.066 = 0.397 N`` (well under 1 N); a
contact halfway along the distal link needs about 0.6 N. Gravity on the 10 g
distal link (centre 36 mm from the joint) sags it by at most
``m g r_c / K = 0.0035 / 0.1 rad = 2.0 deg``, under a quarter of the threshold
in any orientation. Damping ``1.8e-3 N m s/rad`` is about 0.7 of critical for
the distal link's inertia about the joint (natural frequency about 12 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robots.exceptions import RobotsError
from robots.poses import as_pose, make_pose
from robots.shapes import Box, Shape


class FingerSpecError(RobotsError, ValueError):
    """A finger description is inconsistent (non-positive stiffness, bad limits, ...)."""


def _frozen_pose(pose: ArrayLike, name: str) -> NDArray[np.float64]:
    T = as_pose(pose, name)
    T.setflags(write=False)
    return T


@dataclass(frozen=True, eq=False)
class FingerSpec:
    """Geometry and compliance of the two-link finger.

    Attributes:
        proximal: shape of the rigid proximal link (in its shape frame).
        proximal_pose: pose (4x4) of the proximal shape frame in the proximal
            link frame, which coincides with the arm's flange frame.
        distal: shape of the compliant, contact-sensing distal link.
        distal_pose: pose (4x4) of the distal shape frame in the distal link
            frame (whose origin is the compliant joint, z along the finger).
        joint_offset: position [m] of the compliant joint in the proximal link frame.
        joint_limits: ``((lo_x, hi_x), (lo_y, hi_y))`` deflection limits [rad].
        stiffness: torsional stiffness of each compliant axis [N m/rad].
        damping: viscous damping of each compliant axis [N m s/rad].
        proximal_mass: mass [kg] of the proximal link (rigid, on the flange).
        distal_mass: mass [kg] of the distal link (uniform density).
        contact_threshold: deflection magnitude [rad] the finger is sized for
            (the paper's 15 deg); the detector may use its own.
        edge_radius: the links' box edges and corners are rounded by this [m]: the
            solid is the box shrunk by it and grown by a ball of it. 1 mm is what
            Bullet's collision margin makes of a URDF box (measured: a sharp edge
            0.414 mm, a corner 0.732 mm outside the simulated link; see
            tests/sim/test_world.py); a real finger's edges are rounded too. The
            sweeper empties voxels only inside the rounded links.

    """

    proximal: Shape = field(default_factory=lambda: Box((0.02, 0.02, 0.04)))
    proximal_pose: NDArray[np.float64] = field(
        default_factory=lambda: make_pose(translation=(0.0, 0.0, 0.02))
    )
    distal: Shape = field(default_factory=lambda: Box((0.02, 0.02, 0.06)))
    distal_pose: NDArray[np.float64] = field(
        default_factory=lambda: make_pose(translation=(0.0, 0.0, 0.036))
    )
    joint_offset: tuple[float, float, float] = (0.0, 0.0, 0.046)
    joint_limits: tuple[tuple[float, float], tuple[float, float]] = ((-0.5, 0.5), (-0.5, 0.5))
    stiffness: float = 0.1
    damping: float = 1.8e-3
    proximal_mass: float = 0.02
    distal_mass: float = 0.01
    contact_threshold: float = math.radians(15.0)
    edge_radius: float = 0.001

    #: Link names, as in the generated URDF and in kinematics results.
    PROXIMAL: ClassVar[str] = "finger_proximal"
    DISTAL: ClassVar[str] = "finger_distal"
    #: The two compliant joints, in chain order (about proximal x, then about y).
    JOINTS: ClassVar[tuple[str, str]] = ("finger_joint_x", "finger_joint_y")
    #: Links whose contacts are not sensed: catastrophic if they touch anything.
    RIGID_LINKS: ClassVar[tuple[str, ...]] = ("finger_proximal",)
    #: The link whose contact deflects the compliant joint.
    SENSING_LINKS: ClassVar[tuple[str, ...]] = ("finger_distal",)

    def __post_init__(self) -> None:
        object.__setattr__(self, "proximal_pose", _frozen_pose(self.proximal_pose, "proximal_pose"))
        object.__setattr__(self, "distal_pose", _frozen_pose(self.distal_pose, "distal_pose"))
        off = tuple(float(v) for v in self.joint_offset)
        if len(off) != 3 or not all(math.isfinite(v) for v in off):
            raise FingerSpecError(f"joint_offset must be 3 finite lengths [m], got {off!r}")
        object.__setattr__(self, "joint_offset", off)
        limits = tuple((float(lo), float(hi)) for lo, hi in self.joint_limits)
        if len(limits) != 2 or any(not (-math.pi / 2 < lo < 0.0 < hi < math.pi / 2)
                                   for lo, hi in limits):
            raise FingerSpecError(
                f"joint_limits must be two (lo < 0 < hi) pairs within +-pi/2 [rad], got {limits!r}"
            )
        object.__setattr__(self, "joint_limits", limits)
        for name in ("stiffness", "damping", "proximal_mass", "distal_mass", "contact_threshold"):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value <= 0.0:
                raise FingerSpecError(f"{name} must be positive and finite, got {value!r}")
            object.__setattr__(self, name, value)
        rho = float(self.edge_radius)
        if not math.isfinite(rho) or rho < 0.0:
            raise FingerSpecError(f"edge_radius must be a finite length >= 0 [m], got {rho!r}")
        object.__setattr__(self, "edge_radius", rho)

    @property
    def shapes(self) -> dict[str, Shape]:
        """Link name -> its shape."""
        return {self.PROXIMAL: self.proximal, self.DISTAL: self.distal}

    @property
    def shape_poses(self) -> dict[str, NDArray[np.float64]]:
        """Link name -> pose (4x4, read-only) of its shape frame in its link frame."""
        return {self.PROXIMAL: self.proximal_pose, self.DISTAL: self.distal_pose}

    @property
    def tip_distance(self) -> float:
        """Farthest extent [m] of the distal shape along the finger axis from the joint."""
        lo, hi = self.distal.local_bounds()
        corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                            for z in (lo[2], hi[2])])
        return float(np.max(corners @ self.distal_pose[:3, :3].T[:, 2] + self.distal_pose[2, 3]))

    def tip_force_at(self, deflection: float, lever_arm: float | None = None) -> float:
        """Contact force [N] that holds the joint at ``deflection`` [rad].

        From ``J K theta = x cross F`` for a force perpendicular to the distal
        link at ``lever_arm`` [m] from the joint (default: the tip), ``F = K theta / r``.
        """
        r = self.tip_distance if lever_arm is None else float(lever_arm)
        if r <= 0.0:
            raise FingerSpecError(f"lever_arm must be positive [m], got {r!r}")
        return self.stiffness * float(deflection) / r

    @property
    def threshold_tip_force(self) -> float:
        """Tip force [N] at the contact threshold (about 0.40 N for the defaults)."""
        return self.tip_force_at(self.contact_threshold)

    def describe(self) -> dict[str, Any]:
        """JSON-ready description (also the key of the generated URDF's cache)."""
        return {
            "proximal": self.proximal.describe(),
            "proximal_pose": np.round(self.proximal_pose, 12).tolist(),
            "distal": self.distal.describe(),
            "distal_pose": np.round(self.distal_pose, 12).tolist(),
            "joint_offset": list(self.joint_offset),
            "joint_limits": [list(lim) for lim in self.joint_limits],
            "stiffness": self.stiffness,
            "damping": self.damping,
            "proximal_mass": self.proximal_mass,
            "distal_mass": self.distal_mass,
            "contact_threshold": self.contact_threshold,
        }


def deflection_angle(finger_angles: ArrayLike) -> float:
    """Magnitude [rad] of the distal link's rotation relative to the proximal link.

    This is the angle of ``R = Rx(a) Ry(b)``, the paper's "angle between the
    distal and proximal trackers": ``cos(angle) = (trace(R) - 1) / 2`` with
    ``trace(R) = cos(a) + cos(b) + cos(a) cos(b)``. (The bend of the finger axis
    alone, ``arccos(cos(a) cos(b))``, is never larger.)
    """
    if type(finger_angles) is np.ndarray and finger_angles.shape == (2,):
        a, b = finger_angles.tolist()  # fast path: called on every observation
    else:
        a, b = (float(v) for v in np.asarray(finger_angles, dtype=np.float64).reshape(2))
    ca, cb = math.cos(a), math.cos(b)
    return math.acos(min(1.0, max(-1.0, (ca + cb + ca * cb - 1.0) / 2.0)))
