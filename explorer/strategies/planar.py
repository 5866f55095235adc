"""``planar``: stroke and roll a horizontal finger around an outline (paper section IV).

The paper's planar experiment moved the finger by hand: "approach the object to
contact, roll the finger against surface to generate rotation around the axis
perpendicular to finger axis and normal surface", stroking it across the
surface. This strategy plays that experimenter's hand. Like the experimenter,
it is told roughly where the object is (``guide``: a rectangle or a circle in
the plane); it uses that only to plan where to move the hand. The map is built
from the measured finger poses and contact flag alone, as in every episode.

Both finger links lie in the horizontal plane ``z = plane_z``; the compliant
joint bends about the vertical axis. Each *contact pose* puts the distal link
against the outline at contact point ``c`` (outward normal ``n``, stroke
direction ``t``) so that the point of the distal link's object-side face at
``s`` [m] from its tip touches ``c``, with the finger axis tilted ``alpha``
[rad] into the surface (``s = 0``: the tip corner touches; ``alpha = 0``: the
face lies along the tangent). The arm is placed so that the distal link holds
that pose when deflected by ``deflection`` and pressed ``press`` [m] further
in, i.e. the spring holds it against the object.

A *pass* walks along part of the outline: first out of contact (every pose
``standoff`` [m] off the surface, finger straight) and back, which empties the
space the finger will occupy, so that contact sets only hold voxels near the
surface; then in contact, rolling: on flat faces the tip corner touches and
``alpha`` swings between 0 and ``alpha_max``; at a convex corner the face
rolls about the corner through the corner's angle; on a circle the face rolls
tangentially with ``s`` swinging between ``s_min`` and ``s_max``. Passes are
short (a face, a corner, a sixth of a circle) and run in the sense that keeps
the hand on the robot's side of the object.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from explorer.runtime.options import Options
from explorer.runtime.strategy import DONE, Done, Strategy, StrategyContext, Tick
from explorer.sweeping.sweeper import Sweeper
from robots.finger import FingerSpec
from robots.poses import make_pose
from sim.control import JointPath
from sim.world import Observation

_Z = np.array([0.0, 0.0, 1.0])
#: An IK target: a distal pose (4x4) and the finger angles (2,) it is held at (None: 0).
_Target = tuple[NDArray[np.float64], NDArray[np.float64] | None]
#: The guide when none is given: the default box's outline.
_DEFAULT_GUIDE = {"kind": "rectangle", "center": [0.5, 0.0], "size": [0.06, 0.04]}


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


def _arange(length: float, step: float) -> NDArray[np.float64]:
    n = max(1, int(np.ceil(length / step)))
    return np.linspace(0.0, length, n + 1)


@dataclass(frozen=True)
class PlanarOptions(Options):
    """Options of the planar stroking strategy.

    Attributes:
        guide: the experimenter's view of the object: ``{"kind": "rectangle",
            "center": [x, y], "size": [sx, sy]}`` or ``{"kind": "circle",
            "center": [x, y], "radius": r}`` [m] (axis-aligned rectangle), with
            ``"height"`` [m] of the solid (default 0.16), to keep the arm clear.
        plane_z: height [m] of the plane of the finger.
        deflection: deflection [rad] the contact poses are planned for
            (between the detector's threshold and the joint limit). 0.30 rad
            (17 deg): at 20 deg the spring pressed the block's face hard enough
            near the joint that pybullet let the link sink 0.7 mm into it, past
            the sweeper's 0.2 mm margin (7 soundness violations); at 0.30 rad
            there were none.
        press: how much further [m] the hand presses in than that (small: the
            spring's preload, not the hand, should hold the finger on the object;
            near the joint 1 mm would add about 10 deg).
        standoff: distance [m] of the out-of-contact pass from the surface.
        alpha_max: largest tilt [rad] of the finger into a flat face.
        wave: stroke length [m] of one rolling cycle.
        step: spacing [m] of contact poses along the outline.
        roll_step: angle step [rad] of rolls about corners.
        corner_s: where [m] from the tip the face touches a corner it rolls about.
        s_min, s_max: range [m] of the touching point on a circle.
        arc_alpha: range [rad] of the tilt where the tip corner strokes a circle
            (used where the arm cannot roll the face along it).
        lift: height [m] above ``plane_z`` for moves over the object.
        max_velocity: joint speed limit [rad/s] near and in contact (default: the
            context's); moves out of contact go twice as fast.
        max_acceleration: joint acceleration limit [rad/s^2] (doubled likewise).
        seeds: random arm configurations tried per pass and roll (after the
            starts of the passes planned before).
        max_joint_step: largest joint change [rad] between consecutive poses.
        centring: gain [-] of the IK's null-space pull to mid-range joints.
        good_clearance: a pass plan whose arm keeps this far [m] from the table
            and the guide's solid is taken without trying further seeds.
        min_clearance: plans whose arm comes closer than this [m] are refused.
    """

    guide: Mapping[str, Any] = field(default_factory=lambda: dict(_DEFAULT_GUIDE))
    plane_z: float = 0.12
    deflection: float = 0.30
    press: float = 0.0002
    standoff: float = 0.002
    alpha_max: float = float(np.deg2rad(20.0))
    wave: float = 0.012
    step: float = 0.0015
    roll_step: float = float(np.deg2rad(3.0))
    corner_s: float = 0.008
    s_min: float = 0.004
    arc_alpha: tuple[float, float] = (float(np.deg2rad(15.0)), float(np.deg2rad(45.0)))
    s_max: float = 0.045
    lift: float = 0.07
    max_velocity: float | None = None
    max_acceleration: float = 3.0
    seeds: int = 16
    max_joint_step: float = 0.15
    centring: float = 0.1
    good_clearance: float = 0.02
    min_clearance: float = 0.0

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


class PlanarStrokeStrategy(Strategy):
    """Stroke and roll the finger around ``guide`` in the plane ``z = plane_z``.

    Options: :class:`PlanarOptions` (keywords or an instance).
    """

    name: ClassVar[str] = "planar"
    options_class: ClassVar[type[PlanarOptions]] = PlanarOptions
    options: PlanarOptions

    def __init__(self, options: PlanarOptions | None = None, /, **values: Any) -> None:
        super().__init__(options, **values)
        self._roll = 0
        self._seeds = self.options.seeds
        self._ctx: StrategyContext | None = None
        self.unplanned_passes: list[int] = []

    # ------------------------------------------------------------------ geometry
    def passes(self) -> list[list[list[ContactPose]]]:
        """The passes in order, each as alternatives (contact poses) in preferred order.

        Every pass is short enough that the arm can follow it without running
        into a joint limit. The first alternative runs in the sense that keeps
        the hand on the robot's side of the object (stroke direction with x >= 0
        where it can); the second runs the other way round.
        """
        g = self.options.guide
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
        lo, hi = self.options.arc_alpha
        for u in _arange(abs(a1 - a0) * r, self.options.step):
            a = a0 + sense * u / r
            n = np.array([np.cos(a), np.sin(a)])
            t = _rot(n, sense * np.pi / 2)
            w = _tri(u / self.options.wave)
            if tip:
                out.append(ContactPose(center + r * n, n, t, lo + (hi - lo) * w, 0.0))
            else:
                s = self.options.s_min + (self.options.s_max - self.options.s_min) * w
                out.append(ContactPose(center + r * n, n, t, 0.0, s))
        return out

    def _face(self, a: NDArray, b: NDArray, sense: int) -> list[ContactPose]:
        """Stroke the tip corner from ``a`` to ``b``, rocking it (0 to ``alpha_max``).

        The object is on the left for sense +1.
        """
        t = _unit(b - a)
        n = _rot(t, -sense * np.pi / 2)
        length = float(np.linalg.norm(b - a))
        cycles = max(1, round(length / self.options.wave))
        top = self.options.alpha_max
        return [ContactPose(a + u * t, n, t, top * _tri(u * cycles / length), 0.0)
                for u in _arange(length, self.options.step)]  # fmt: skip

    def _corner(self, a: NDArray, b: NDArray, c: NDArray, sense: int) -> list[ContactPose]:
        """Roll about corner ``b`` from face ``a``-``b`` onto face ``b``-``c``.

        The tip first slides past the corner along the first face.
        """
        t = _unit(b - a)
        n = _rot(t, -sense * np.pi / 2)
        o = self.options
        out = [ContactPose(b, n, t, 0.0, float(s)) for s in _arange(o.corner_s, o.step)]
        t2 = _unit(c - b)
        turn = float(np.arccos(np.clip(t @ t2, -1.0, 1.0)))
        for phi in _arange(turn, self.options.roll_step)[1:]:
            tr = _rot(t, sense * phi)
            out.append(ContactPose(b, _rot(tr, -sense * np.pi / 2), tr, 0.0, self.options.corner_s))
        return out

    def distal_pose(self, cp: ContactPose, offset: float = 0.0) -> NDArray[np.float64]:
        """World pose (4x4) of the distal shape frame for ``cp``, ``offset`` [m] off the surface."""
        spec = self._spec
        half = spec.distal.local_bounds()[1]  # half width (x, y) and half length (z)
        d = np.cos(cp.alpha) * cp.t - np.sin(cp.alpha) * cp.n
        m = -(np.sin(cp.alpha) * cp.t + np.cos(cp.alpha) * cp.n)  # face normal, to the object
        centre = cp.c - (half[2] - cp.s) * d - half[1] * m + offset * cp.n
        return make_pose(self._frame(d, self._roll), [centre[0], centre[1], self.options.plane_z])

    @staticmethod
    def _frame(d: NDArray[np.float64], roll: int) -> NDArray[np.float64]:
        """Distal frame with z along ``d``; ``roll`` 0/1/2/3: x up, y up, x down, y down."""
        z = np.array([d[0], d[1], 0.0])
        up = _Z if roll in (0, 1) else -_Z
        if roll in (0, 2):
            return np.column_stack([up, np.cross(z, up), z])
        return np.column_stack([np.cross(up, z), up, z])

    def finger_angles(self, cp: ContactPose) -> NDArray[np.float64]:
        """Deflection (2,) [rad] of the contact pose: the hand turned into the object."""
        d = np.cos(cp.alpha) * cp.t - np.sin(cp.alpha) * cp.n
        m = -(np.sin(cp.alpha) * cp.t + np.cos(cp.alpha) * cp.n)
        R = self._frame(d, self._roll)
        # the proximal axis must lean towards the object (m): about x it is
        # cos(a) d + sin(a) y_distal, about y it is cos(b) d - sin(b) x_distal
        if self._roll in (0, 2):
            return np.array([self.options.deflection * np.sign(m @ R[:2, 1]), 0.0])
        return np.array([0.0, -self.options.deflection * np.sign(m @ R[:2, 0])])

    # ------------------------------------------------------------------ clearance
    def _prism_distance(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance [m] of points (n, 3) to the guide's solid (a prism on the table)."""
        g = self.options.guide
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

    def clearance(self, q: NDArray[np.float64]) -> float:
        """Smallest gap [m] between the arm's collision spheres and the table or the guide."""
        ctx = self._ctx
        assert ctx is not None
        poses = ctx.kinematics.rigid_body_poses(q, self._bodies)
        c = np.array([T[:3, 3] for T in poses])[self._spheres]
        gap_table = c[:, 2] - ctx.table_z - self._radii
        gap_obj = self._prism_distance(c) - self._radii
        return float(min(gap_table.min(), gap_obj.min()))

    def finger_clearance(self, q: NDArray[np.float64]) -> float:
        """Smallest distance [m] of the straight finger's box points to the guide's solid.

        The points are corners and edge midpoints (a rough check off the plane).
        """
        ctx = self._ctx
        assert ctx is not None
        pts = []
        for name, T in ctx.kinematics.link_poses(q).items():
            half = ctx.finger.shapes[name].local_bounds()[1]
            pts.append(self._box_points * half @ T[:3, :3].T + T[:3, 3])
        return float(self._prism_distance(np.concatenate(pts)).min())

    def _jump(self, qa: NDArray, qb: NDArray, samples: int = 24
              ) -> tuple[list[NDArray], bool]:  # fmt: skip
        """Waypoints for a joint-space move from ``qa`` to ``qb`` clear of the object.

        Straight if that is clear, else over via points raised above both ends;
        the flag tells whether the move is clear.
        """

        def clear(a: NDArray, b: NDArray) -> bool:
            for u in np.linspace(0.0, 1.0, samples):
                q = (1 - u) * a + u * b
                if self.finger_clearance(q) < 0.01 or self.clearance(q) < 0.0:
                    return False
            return True

        if clear(qa, qb):
            return [qb], True
        ctx = self._ctx
        assert ctx is not None
        raised = []
        for q in (qa, qb):
            T = ctx.kinematics.link_poses(q)[FingerSpec.DISTAL]
            up = self._chain([(self._lifted(T, h), None) for h in _arange(0.25, 0.01)[1:]], q)
            raised.append(up)
        if raised[0] is not None and raised[1] is not None:
            via = [*raised[0], *raised[1][::-1]]
            if clear(raised[0][-1], raised[1][-1]):
                return [*via, qb], True
        return [qb], False

    # ------------------------------------------------------------------ inverse kinematics
    def _ik(self, T: NDArray, angles: NDArray | None, q0: NDArray, iterations: int = 60
            ) -> NDArray | None:  # fmt: skip
        """Arm angles that put the distal shape frame at ``T``, near ``q0``.

        Damped least squares on the world-frame pose error, with a null-space
        pull towards the middle of the joint ranges: along a long chain of
        poses the redundant joint drifts away from its limits rather than into
        them (the plain solver of :mod:`robots.kinematics` does not).
        """
        ctx = self._ctx
        assert ctx is not None
        model, data, fid = self._pin
        fa = np.zeros(2) if angles is None else angles
        lo, hi = ctx.q_lower, ctx.q_upper
        mid, span = 0.5 * (lo + hi), hi - lo
        q = np.concatenate([np.clip(q0, lo, hi), fa])
        R_t, p_t = T[:3, :3], T[:3, 3]
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        eye6, eye7 = 1e-6 * np.eye(6), np.eye(7)
        for it in range(iterations):
            pin.computeJointJacobians(model, data, q)
            P = pin.updateFramePlacement(model, data, fid)
            e = np.concatenate([p_t - P.translation, pin.log3(R_t @ P.rotation.T)])
            if it >= 1 and e[:3] @ e[:3] < 1e-12 and e[3:] @ e[3:] < 1e-10:
                return q[:7].copy()
            J = pin.getFrameJacobian(model, data, fid, world)[:, :7]
            Jp = J.T @ np.linalg.solve(J @ J.T + eye6, eye7[:6, :6])
            dq = Jp @ e
            if it == 0:  # one null-space step per call; then converge on the pose alone
                dq += (eye7 - Jp @ J) @ ((mid - q[:7]) * (self.options.centring / span))
            step = np.abs(dq).max()
            if step > 0.2:
                dq *= 0.2 / step
            q[:7] = np.clip(q[:7] + dq, lo, hi)
        return None

    def _chain(self, targets: Sequence[tuple[NDArray, NDArray | None]], q0: NDArray,
               jump: bool = False) -> NDArray | None:  # fmt: skip
        """Arm configurations (n, 7) along ``targets`` (pose, finger angles), or None.

        Each is seeded from the one before so that the arm moves continuously
        (``jump``: the first may be far from ``q0``).
        """
        q = q0
        out = []
        for k, (T, angles) in enumerate(targets):
            r = self._ik(T, angles, q, 100 if jump and k == 0 else 40)
            if r is None:
                return None
            if np.max(np.abs(r - q)) > self.options.max_joint_step and not (jump and k == 0):
                return None
            q = r
            out.append(q)
        return np.asarray(out)

    def _lap(self, free: Sequence[tuple[NDArray, NDArray | None]], q_seed: NDArray
             ) -> NDArray | None:  # fmt: skip
        """Configurations along ``free``, solved from its middle outwards.

        A joint limit is then half as far away as from one end.
        """
        from robots.kinematics import IkOptions

        ctx = self._ctx
        assert ctx is not None
        m = len(free) // 2
        seed = int(ctx.rng.integers(1 << 31))
        r = ctx.kinematics.ik(FingerSpec.DISTAL, free[m][0], q_seed,
                              options=IkOptions(restarts=4, seed=seed))  # fmt: skip
        if not r.success:
            return None
        left = self._chain(free[:m + 1][::-1], r.q)
        right = self._chain(free[m:], r.q)
        if left is None or right is None:
            return None
        return np.concatenate([left[::-1], right[1:]])

    def _pass_plan(self, poses: list[ContactPose], rng: np.random.Generator
                   ) -> tuple[float, list[tuple[NDArray, bool]]] | None:  # fmt: skip
        """Clearance [m] and waypoint blocks of one pass, or None.

        The first arm configuration with good clearance, else the best, is used.
        """
        ctx = self._ctx
        assert ctx is not None
        # zig-zag out of contact: the band beyond the finger's far side is swept too
        free: list[_Target] = [(self.distal_pose(cp, self.options.standoff + 0.004 * (i % 2)), None)
                               for i, cp in enumerate(poses)]  # fmt: skip
        angles = [self.finger_angles(cp) for cp in poses]
        contact: list[_Target] = [(self.distal_pose(cp, -self.options.press), a)
                                  for cp, a in zip(poses, angles, strict=True)]  # fmt: skip
        offsets = np.linspace(self.options.standoff, 0.0, 4)[1:]
        approach: list[_Target] = [(self.distal_pose(poses[0], off), None) for off in offsets]
        approach += [(contact[0][0], f * angles[0]) for f in (0.25, 0.5, 0.75)]
        # out of the plane straight up: the solid is a prism, and the finger is outside it
        # release the spring where the finger is, so that contact ends before it moves
        out_end: list[_Target] = [
            (self.distal_pose(poses[-1], -self.options.press * f), f * angles[-1])
            for f in np.linspace(1.0, 0.0, 5)
        ]  # fmt: skip
        out_end += [(self.distal_pose(poses[-1], off), None)
                    for off in np.linspace(0.0, self.options.standoff, 3)[1:]]  # fmt: skip
        up_end: list[_Target] = [(self._lifted(free[-1][0], h), None)
                                 for h in _arange(self.options.lift, 0.005)[1:]]  # fmt: skip

        def complete(lap: NDArray) -> list[tuple[NDArray, bool]] | None:
            # down at the pass's end, sweep back to its start out of contact, then stroke
            down = self._chain(up_end, lap[-1])
            if down is None:
                self.failures["descend"] += 1
                return None
            touch = self._chain(approach + contact, lap[0])
            if touch is None:
                self.failures["contact"] += 1
                return None
            leave = self._chain(out_end + up_end, touch[-1])
            if leave is None:
                self.failures["leave"] += 1
                return None
            k = len(approach)
            return [(down[::-1], True), (lap[::-1], True), (touch[:k], False),
                    (touch[k:], False), (leave, False)]  # fmt: skip

        ranked: list[tuple[float, NDArray]] = []
        seeds = [*self._pool[::-1], *(rng.uniform(ctx.q_lower, ctx.q_upper)
                                       for _ in range(self._seeds))]  # fmt: skip
        for q_seed in seeds:
            lap = self._lap(free, q_seed)
            if lap is None:
                self.failures["lap"] += 1
                continue
            score = min(self.clearance(q) for q in lap[:: max(1, len(lap) // 20)])
            if score >= self.options.good_clearance:
                plan = complete(lap)
                if plan is not None:
                    self._pool.append(lap[0])
                    return score, plan
            else:
                ranked.append((score, lap))
        ranked.sort(key=lambda item: -item[0])
        for score, lap in ranked:
            plan = complete(lap)
            if plan is not None:
                self._pool.append(lap[0])
                return score, plan
        return None

    # ------------------------------------------------------------------ strategy
    @property
    def _spec(self) -> FingerSpec:
        assert self._ctx is not None
        return self._ctx.finger

    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        from robots.shapes import Sphere

        self._ctx = ctx
        kin = ctx.kinematics
        self._pin = (kin.model, kin.model.createData(),
                     kin.model.getFrameId(f"{FingerSpec.DISTAL}_shape"))  # fmt: skip
        bodies = kin.rigid_bodies()
        self._bodies = bodies
        # the base (links 0 and 1) stands on the table and never moves near the object
        keep = [isinstance(b.shape, Sphere) and b.link not in ("panda_link0", "panda_link1")
                for b in bodies]  # fmt: skip
        self._spheres = np.array(keep)
        self._radii = np.array([getattr(b.shape, "radius", 0.0)
                                for b, k in zip(bodies, keep, strict=True) if k])  # fmt: skip
        self._blocks: list[tuple[NDArray, bool]] = []
        self._pool: list[NDArray] = []
        self.failures = {"lap": 0, "descend": 0, "contact": 0, "leave": 0, "jump": 0}
        self.unplanned_passes = []
        corners = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * 3)).reshape(3, -1).T
        self._box_points = corners[np.abs(corners).sum(axis=1) >= 2]
        self.rolls: list[int] = []
        for index, alternatives in enumerate(self.passes()):
            start = self._blocks[-1][0][-1] if self._blocks else np.asarray(obs.q_arm, float)
            best: tuple[float, int, list[tuple[NDArray, bool]], list[NDArray]] | None = None
            order = sorted(range(4), key=lambda r: r not in self.rolls[-1:])
            tries = [(poses, roll) for poses in alternatives for roll in order]
            seeds = self.options.seeds
            for k, (poses, roll) in enumerate(tries * 2):  # a second round with more seeds
                if k == len(tries):
                    if best is not None:
                        break
                    self._seeds = 3 * seeds
                if best is not None and best[0] >= self.options.good_clearance:
                    break
                self._roll = roll
                plan = self._pass_plan(poses, ctx.rng)
                if plan is None or plan[0] < self.options.min_clearance:
                    continue
                jump, safe = self._jump(start, plan[1][0][0][0])
                if not safe:
                    self.failures["jump"] += 1
                    continue
                if best is None or plan[0] > best[0]:
                    best = (plan[0], roll, plan[1], jump)
            self._seeds = seeds
            if best is None:
                self.unplanned_passes.append(index)
                continue
            self.rolls.append(best[1])
            self._blocks.append((np.asarray(best[3]), True))
            self._blocks.extend(best[2])
        self._next = 0

    def _lifted(self, T: NDArray, h: float) -> NDArray:
        out = T.copy()
        out[2, 3] += h
        return out

    def _line(self, a: NDArray, b: NDArray, step: float = 0.002) -> list[NDArray]:
        out = []
        for u in np.linspace(0.0, 1.0, max(2, int(np.linalg.norm(b[:3, 3] - a[:3, 3]) / step))):
            T = a.copy()
            T[:3, 3] = (1 - u) * a[:3, 3] + u * b[:3, 3]
            out.append(T)
        return out

    def next_command(self, tick: Tick, sweeper: Sweeper) -> JointPath | Done | None:  # noqa: D102
        if self._next > 0 and not tick.path_done:
            return None
        ctx = self._ctx
        assert ctx is not None
        if self._next >= len(self._blocks):
            return DONE
        w, free = self._blocks[self._next]
        self._next += 1
        v = self.options.max_velocity or ctx.max_joint_velocity
        a = self.options.max_acceleration
        if free:
            return JointPath(w, max_velocity=2 * v, max_acceleration=2 * a)
        return JointPath(w, max_velocity=v, max_acceleration=a)

    def describe(self) -> dict[str, object]:
        """Options, and how the passes were planned (rolls, unplanned passes, failures)."""
        return {**super().describe(), "rolls": getattr(self, "rolls", []),
                "unplanned_passes": self.unplanned_passes,
                "failures": dict(getattr(self, "failures", {}))}
