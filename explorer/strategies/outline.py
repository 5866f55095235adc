"""The experimenter's strokes and rolls along a planar outline, as contact poses.

The planar strategy (:mod:`explorer.strategies.planar`) is told roughly where the
object is: ``guide``, a rectangle or a circle in the plane ``z = plane_z``. Here
that outline becomes **passes** of :class:`ContactPose`: each puts the distal link
against the outline at contact point ``c`` (outward normal ``n``, stroke
direction ``t``) so that the point of the distal link's object-side face at
``s`` [m] from its tip touches ``c``, with the finger axis tilted ``alpha``
[rad] into the surface (``s = 0``: the tip corner touches; ``alpha = 0``: the
face lies along the tangent). On flat faces the tip corner touches and
``alpha`` swings between 0 and ``alpha_max``; at a convex corner the face rolls
about the corner through the corner's angle; on a circle the face rolls
tangentially with ``s`` swinging between ``s_min`` and ``s_max``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.runtime.options import Options
from explorer.strategies.sites import Z_AXIS
from robots.finger import FingerSpec
from robots.poses import make_pose

#: The guide when none is given: the default box's outline.
DEFAULT_GUIDE = {"kind": "rectangle", "center": [0.5, 0.0], "size": [0.06, 0.04]}


@dataclass(frozen=True)
class ContactPose:
    """Where the distal link touches the outline (all in the plane, world frame).

    Attributes:
        c: contact point (2,) [m].
        n: outward unit normal of the outline at ``c`` (2,).
        t: unit stroke direction (tangent, ``n`` rotated by +-90 deg) (2,).
        alpha: tilt [rad] of the finger axis from ``t`` into the surface.
        s: distance [m] of the touching point of the face from the tip.
    """

    c: NDArray[np.float64]
    n: NDArray[np.float64]
    t: NDArray[np.float64]
    alpha: float = 0.0
    s: float = 0.0


def _unit(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v)


def _rot(v: NDArray[np.float64], a: float) -> NDArray[np.float64]:
    c, s = np.cos(a), np.sin(a)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _tri(u: float) -> float:
    """Triangle wave of period 1: 0 at integers, 1 at half-integers."""
    f = u - np.floor(u)
    return float(2.0 * f if f <= 0.5 else 2.0 * (1.0 - f))


def arange(length: float, step: float) -> NDArray[np.float64]:
    """``0..length`` [m] in equal steps of at most ``step`` [m], both ends included."""
    n = max(1, int(np.ceil(length / step)))
    return np.linspace(0.0, length, n + 1)


@dataclass(frozen=True)
class PlanarOptions(Options):
    """Options of the planar stroking strategy (each documented where it is declared)."""

    guide: Mapping[str, Any] = field(default_factory=lambda: dict(DEFAULT_GUIDE))
    """the experimenter's view of the object: ``{"kind": "rectangle", "center": [x, y], "size":
    [sx, sy]}`` or ``{"kind": "circle", "center": [x, y], "radius": r}`` [m] (axis-aligned
    rectangle), with ``"height"`` [m] of the solid (default 0.16), to keep the arm clear.
    """
    plane_z: float = 0.12
    """height [m] of the plane of the finger."""
    deflection: float = 0.30
    """deflection [rad] the contact poses are planned for (between the detector's threshold and
    the joint limit). 0.30 rad (17 deg): at 20 deg the spring pressed the block's face hard
    enough near the joint that pybullet let the link sink 0.7 mm into it, past the sweeper's
    0.2 mm margin (7 soundness violations); at 0.30 rad there were none.
    """
    press: float = 0.0002
    """how much further [m] the hand presses in than that (small: the spring's preload, not the
    hand, should hold the finger on the object; near the joint 1 mm would add about 10 deg).
    """
    standoff: float = 0.002
    """distance [m] of the out-of-contact pass from the surface."""
    alpha_max: float = float(np.deg2rad(20.0))
    """largest tilt [rad] of the finger into a flat face."""
    wave: float = 0.012
    """stroke length [m] of one rolling cycle."""
    step: float = 0.0015
    """spacing [m] of contact poses along the outline."""
    roll_step: float = float(np.deg2rad(3.0))
    """angle step [rad] of rolls about corners."""
    corner_s: float = 0.008
    """where [m] from the tip the face touches a corner it rolls about."""
    s_min: float = 0.004
    """nearest [m] to the tip the face touches a circle it rolls along."""
    s_max: float = 0.045
    """farthest [m] from the tip the face touches a circle it rolls along."""
    arc_alpha: tuple[float, float] = (float(np.deg2rad(15.0)), float(np.deg2rad(45.0)))
    """range [rad] of the tilt where the tip corner strokes a circle (used where the arm cannot
    roll the face along it).
    """
    lift: float = 0.07
    """height [m] above ``plane_z`` for moves over the object."""
    max_velocity: float | None = None
    """joint speed limit [rad/s] near and in contact (default: the context's); moves out of
    contact go twice as fast.
    """
    max_acceleration: float = 3.0
    """joint acceleration limit [rad/s^2] (doubled likewise)."""
    seeds: int = 16
    """random arm configurations tried per pass and roll (after the starts of the passes planned
    before).
    """
    max_joint_step: float = 0.15
    """largest joint change [rad] between consecutive poses."""
    centring: float = 0.1
    """gain [-] of the IK's null-space pull to mid-range joints."""
    good_clearance: float = 0.02
    """a pass plan whose arm keeps this far [m] from the table and the guide's solid is taken
    without trying further seeds.
    """
    min_clearance: float = 0.0
    """plans whose arm comes closer than this [m] are refused."""

    def validate(self) -> None:  # noqa: D102
        guide = dict(self.guide)
        object.__setattr__(self, "guide", guide)  # a copy: the caller's dict stays theirs
        if guide.get("kind") not in ("rectangle", "circle"):
            raise self._fail("guide", "a rectangle or a circle")
        self.require_finite("plane_z", "alpha_max", "arc_alpha", "min_clearance")
        self.require_positive("deflection", "wave", "step", "roll_step", "lift",
                              "max_acceleration", "max_joint_step")
        self.require_at_least(0.0, "press", "standoff", "corner_s", "s_min", "s_max",
                              "centring", "good_clearance")
        self.require_positive("max_velocity", optional=True)
        self.require_at_least(1, "seeds")


class PlanarOutline:
    """The guide's outline as passes of contact poses, and the finger poses they ask for.

    Args:
        options: the planar strategy's options (guide, plane, strokes and rolls).
        spec: the finger (its distal link's size).
    """

    def __init__(self, options: PlanarOptions, spec: FingerSpec) -> None:
        self.o = options
        self.spec = spec

    def passes(self) -> list[list[list[ContactPose]]]:
        """The passes in order, each as alternatives (contact poses) in preferred order.

        Every pass is short enough that the arm can follow it without running
        into a joint limit. The first alternative runs in the sense that keeps
        the hand on the robot's side of the object (stroke direction with x >= 0
        where it can); the second runs the other way round.
        """
        g = self.o.guide
        center = np.asarray(g["center"], dtype=np.float64)
        if g["kind"] == "circle":
            r = float(g["radius"])
            arc, over = np.deg2rad(60.0), np.deg2rad(8.0)
            out = []
            for k in range(6):
                a0, a1 = np.pi + k * arc - over, np.pi + (k + 1) * arc + over
                ccw = [self._arc(center, r, a0, a1, +1, tip) for tip in (False, True)]
                cw = [self._arc(center, r, a1, a0, -1, tip) for tip in (False, True)]
                # lower half (y < 0): counter-clockwise first; upper half: clockwise
                out.append([*ccw, *cw] if np.sin(0.5 * (a0 + a1)) < 0 else [*cw, *ccw])
            return out
        hx, hy = 0.5 * np.asarray(g["size"], dtype=np.float64)
        nl, nr = center + np.array([-hx, hy]), center + np.array([-hx, -hy])
        fr, fl = center + np.array([hx, -hy]), center + np.array([hx, hy])
        faces = [(nl, nr, +1), (nr, fr, +1), (fr, fl, +1), (nl, fl, -1)]
        corners = [(nl, nr, fr, +1), (nr, fr, fl, +1), (nl, fl, fr, -1), (nr, nl, fl, -1)]
        out = []
        for (fa, fb, fs), (ca, cb, cc, cs) in zip(faces, corners, strict=True):
            out.append([self._face(fa, fb, fs), self._face(fb, fa, -fs)])
            out.append([self._corner(ca, cb, cc, cs), self._corner(cc, cb, ca, -cs)])
        return out

    def _arc(self, center: NDArray, r: float, a0: float, a1: float, sense: int,
             tip: bool = False) -> list[ContactPose]:  # fmt: skip
        """Roll the face along the circle from angle ``a0`` to ``a1`` [rad].

        With ``tip`` the tip corner touches instead, rocking between ``arc_alpha``.
        """
        out = []
        lo, hi = self.o.arc_alpha
        for u in arange(abs(a1 - a0) * r, self.o.step):
            a = a0 + sense * u / r
            n = np.array([np.cos(a), np.sin(a)])
            t = _rot(n, sense * np.pi / 2)
            w = _tri(u / self.o.wave)
            if tip:
                out.append(ContactPose(center + r * n, n, t, lo + (hi - lo) * w, 0.0))
            else:
                s = self.o.s_min + (self.o.s_max - self.o.s_min) * w
                out.append(ContactPose(center + r * n, n, t, 0.0, s))
        return out

    def _face(self, a: NDArray, b: NDArray, sense: int) -> list[ContactPose]:
        """Stroke the tip corner from ``a`` to ``b``, rocking it (0 to ``alpha_max``).

        The object is on the left for sense +1.
        """
        t = _unit(b - a)
        n = _rot(t, -sense * np.pi / 2)
        length = float(np.linalg.norm(b - a))
        cycles = max(1, round(length / self.o.wave))
        top = self.o.alpha_max
        return [ContactPose(a + u * t, n, t, top * _tri(u * cycles / length), 0.0)
                for u in arange(length, self.o.step)]  # fmt: skip

    def _corner(self, a: NDArray, b: NDArray, c: NDArray, sense: int) -> list[ContactPose]:
        """Roll about corner ``b`` from face ``a``-``b`` onto face ``b``-``c``.

        The tip first slides past the corner along the first face.
        """
        t = _unit(b - a)
        n = _rot(t, -sense * np.pi / 2)
        o = self.o
        out = [ContactPose(b, n, t, 0.0, float(s)) for s in arange(o.corner_s, o.step)]
        t2 = _unit(c - b)
        turn = float(np.arccos(np.clip(t @ t2, -1.0, 1.0)))
        for phi in arange(turn, self.o.roll_step)[1:]:
            tr = _rot(t, sense * phi)
            out.append(ContactPose(b, _rot(tr, -sense * np.pi / 2), tr, 0.0, o.corner_s))
        return out

    def distal_pose(self, cp: ContactPose, roll: int, offset: float = 0.0) -> NDArray[np.float64]:
        """World pose (4x4) of the distal shape frame for ``cp``, ``offset`` [m] off the surface.

        ``roll`` picks one of the four turns of the square link about its axis.
        """
        half = self.spec.distal.local_bounds()[1]  # half width (x, y) and half length (z)
        d = np.cos(cp.alpha) * cp.t - np.sin(cp.alpha) * cp.n
        m = -(np.sin(cp.alpha) * cp.t + np.cos(cp.alpha) * cp.n)  # face normal, to the object
        centre = cp.c - (half[2] - cp.s) * d - half[1] * m + offset * cp.n
        return make_pose(self.frame(d, roll), [centre[0], centre[1], self.o.plane_z])

    @staticmethod
    def frame(d: NDArray[np.float64], roll: int) -> NDArray[np.float64]:
        """Distal frame with z along ``d``; ``roll`` 0/1/2/3: x up, y up, x down, y down."""
        z = np.array([d[0], d[1], 0.0])
        up = Z_AXIS if roll in (0, 1) else -Z_AXIS
        if roll in (0, 2):
            return np.column_stack([up, np.cross(z, up), z])
        return np.column_stack([np.cross(up, z), up, z])

    def finger_angles(self, cp: ContactPose, roll: int) -> NDArray[np.float64]:
        """Deflection (2,) [rad] of the contact pose (link turn ``roll``): the hand turned in."""
        d = np.cos(cp.alpha) * cp.t - np.sin(cp.alpha) * cp.n
        m = -(np.sin(cp.alpha) * cp.t + np.cos(cp.alpha) * cp.n)
        R = self.frame(d, roll)
        # the proximal axis must lean towards the object (m): about x it is
        # cos(a) d + sin(a) y_distal, about y it is cos(b) d - sin(b) x_distal
        if roll in (0, 2):
            return np.array([self.o.deflection * np.sign(m @ R[:2, 1]), 0.0])
        return np.array([0.0, -self.o.deflection * np.sign(m @ R[:2, 0])])

    def prism_distance(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance [m] of points (n, 3) to the guide's solid (a prism on the table)."""
        g = self.o.guide
        c = np.asarray(g["center"], dtype=np.float64)
        h = float(g.get("height", 0.16))
        if g["kind"] == "circle":
            rho = np.linalg.norm(p[:, :2] - c, axis=1)
            dxy = np.maximum(rho - float(g["radius"]), 0.0)
        else:
            half = 0.5 * np.asarray(g["size"], dtype=np.float64)
            dxy = np.linalg.norm(np.maximum(np.abs(p[:, :2] - c) - half, 0.0), axis=1)
        dz = np.maximum(p[:, 2] - h, 0.0)
        return np.hypot(dxy, dz)
