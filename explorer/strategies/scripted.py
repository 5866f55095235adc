"""``scripted``: the paper's hand-driven protocol (section IV) as a fixed script, in 3D.

The object is known only through the target volume (its bounding box grown by
``target_margin``, cut at the table top): the strategy shrinks it back to a box
that holds the object and lays out **sites** on that box, points on its top face
and on its four sides, each with an approach direction along the face's inward
normal. At each site it runs a few **probes**, guarded straight-line approaches
of the fingertip, each in a slightly different finger pose:

- the first with the finger tilted by ``tilt`` so that the distal link's tip
  leads (fingertip tracing, Fig. 3d: an edge of the tip touches first);
- then rolled by ``+-roll`` about the axis perpendicular to the finger and the
  face normal (the paper's rolling), and shifted by ``+-side`` [m] along that
  axis (the paper's side-to-side sweep, which empties the voxels beside the
  finger's side faces).

A probe stops on the detector's contact flag and retreats along the path it
came (always safe), back to its start outside the object's box. A site where
the first probe touches nothing is left at once. Between sites the finger is
lifted above the box, carried across and lowered, all on straight Cartesian
lines solved by IK on closely spaced waypoints.

Safety by construction: every commanded configuration keeps the rigid bodies
(arm and proximal link) ``clearance`` outside the object's box and above the
table; only the compliant distal link ever enters the box, and it is tilted so
that its far part touches first, with a long lever for the deflection.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from explorer.exceptions import InvalidInputError
from explorer.runtime.strategy import Done, Strategy, StrategyContext, Tick
from explorer.strategies.motions import Clearance, distal_pose, line_waypoints
from explorer.sweeping.sweeper import Sweeper
from robots.finger import FingerSpec, deflection_angle
from sim.control import JointPath
from sim.world import Observation

_Z = np.array([0.0, 0.0, 1.0])
#: Side faces of the object's box: name -> (world axis, sign of the outward normal).
_FACES: dict[str, tuple[int, float]] = {
    "top": (2, 1.0), "-x": (0, -1.0), "+x": (0, 1.0), "-y": (1, -1.0), "+y": (1, 1.0),
}


@dataclass(frozen=True)
class _Site:
    """A point ``p`` [m] on the object's box and the unit approach direction ``d``.

    With ``end`` set, the site is a **clearing line** instead: the finger held
    straight down, its tip run (guarded) from ``p`` to ``end`` [m] to sweep free
    space; ``d`` is then the line's direction.
    """

    p: NDArray[np.float64]
    d: NDArray[np.float64]
    top: bool
    end: NDArray[np.float64] | None = None


@dataclass(frozen=True)
class _Variant:
    """A probe at a site: extra tilt [rad], offset [m] along the roll axis.

    With ``clear`` set, a clearing line in front of a side site instead: the
    finger straight down, run from above the target volume down the face,
    ``clear`` [m] along it from the site.
    """

    roll: float
    side: float
    clear: float | None = None


@dataclass
class _Segment:
    """A commanded motion: waypoints (n, 7) [rad], speed [rad/s], stop on contact."""

    waypoints: NDArray[np.float64]
    velocity: float
    guarded: bool
    kind: str = ""


def e_axis(T: NDArray[np.float64], site: _Site) -> NDArray[np.float64]:
    """Unit axis [-] perpendicular to the finger axis of pose ``T`` and the approach direction."""
    e = np.cross(T[:3, 2], site.d)
    n = float(np.linalg.norm(e))
    if n > 1e-9:
        return e / n
    f = np.cross(site.d, _Z)
    return f / max(float(np.linalg.norm(f)), 1e-9)


def finger_rotation(a: NDArray[np.float64], e: NDArray[np.float64], psi: float) -> NDArray:
    """Rotation of the distal link: z along the finger axis ``a``, x from ``e`` turned by ``psi``.

    ``e`` is projected onto the plane normal to ``a``; ``psi`` [rad] turns the
    link about its own axis.
    """
    z = a / np.linalg.norm(a)
    x = e - (e @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = np.cos(psi), np.sin(psi)
    x, y = c * x + s * y, -s * x + c * y
    return np.column_stack([x, y, z])


class ScriptedStrategy(Strategy):
    """Approach, roll and sweep at sites laid out on the object's box (paper section IV).

    Args:
        tilt: angle [rad] of the finger axis from straight down at side sites
            (tip towards the object).
        top_tilt: angle [rad] of the finger axis from straight down at top
            sites; above ``atan(friction)`` (0.46 rad for 0.5) the tip slides
            on the face instead of jamming, and the normal force has a long
            lever about the compliant joint.
        roll: extra tilt [rad] of the rolled probes, both ways.
        side: offset [m] of the side-sweep probes along the roll axis, both ways.
        psi: turn [rad] of the distal link about its own axis.
        standoff: distance [m] outside the object's box where approaches start.
        depth: how far [m] into the box an approach may run (less where the
            rigid bodies would come within ``clearance``).
        clearance: distance [m] the arm and proximal link keep from the
            object's box and from the table.
        tip_height: lowest height [m] of the distal link's corners above the table.
        target_margin: how much [m] the target volume was grown around the object.
        top_grid: number of top sites along x and y.
        side_columns: number of side sites across each side face.
        side_levels: heights of side sites, as fractions [-] of the box height
            from the top (clipped to what the clearance allows).
        faces: the box's faces to visit, in order: ``top``, ``-x``, ``+x``,
            ``-y``, ``+y`` (world axes). For a map meant for a parallel-jaw
            grasp, opposite sides first (``("-y", "+y", "top")``).
        face_lines: after a side site's probes (if its first touched), clearing
            lines with the finger straight down, ``face_gap`` [m] off the face,
            from above the target volume to ``face_below`` [m] under the site's
            height (as the table and the rigid bodies allow), at these offsets
            [m] along the face: they sweep the wedge between the face and the
            tilted finger's leading face, where a side contact's far candidates
            lie. Outside the object's box, so safe by construction. ``()``
            disables them.
        face_gap, face_below: see ``face_lines`` [m].
        clear_step: waypoint spacing [m] of clearing lines (they run in free
            space, mostly: the arm stops at each waypoint).
        approach_step: waypoint spacing [m] of guarded approaches.
        transfer_step: waypoint spacing [m] of transfers.
        approach_velocity: joint speed limit [rad/s] of approaches (default:
            half the context's limit).
        max_velocity: joint speed limit [rad/s] of transfers (default: the context's).
        max_acceleration: joint acceleration limit [rad/s^2] of every path.
        sweep: after a contact the deflected link is backed off ``backoff`` [m]
            along the approach and each face of it (with ``trailing``, the faces
            that trailed too) is swept by a short guarded move tangential to the
            surface, so that the face sinks this far [m] into where its shell was
            (the contact set's free voxels); 0 disables the sweeps.
        backoff: see ``sweep`` [m].
        touch: deflection [rad] read as the first touch (well under the
            detector's threshold, above the sensor noise).
    """

    name: ClassVar[str] = "scripted"

    def __init__(
        self,
        tilt: float = 0.5,
        top_tilt: float = 0.9,
        roll: float = 0.25,
        side: float = 0.004,
        psi: float = 0.0,
        standoff: float = 0.012,
        depth: float = 0.03,
        clearance: float = 0.01,
        tip_height: float = 0.004,
        target_margin: float = 0.04,
        top_grid: tuple[int, int] = (3, 2),
        side_columns: int = 3,
        side_levels: tuple[float, ...] = (0.25, 0.6),
        approach_step: float = 0.004,
        transfer_step: float = 0.03,
        approach_velocity: float | None = None,
        max_velocity: float | None = None,
        max_acceleration: float = 2.0,
        sweep: float = 0.004,
        backoff: float = 0.001,
        touch: float = 0.06,
        trailing: bool = True,
        faces: tuple[str, ...] = ("top", "-x", "+y", "+x", "-y"),
        face_lines: tuple[float, ...] = (-0.005, 0.005),
        face_gap: float = 0.001,
        clear_step: float = 0.012,
        face_below: float = 0.02,
    ) -> None:
        self.tilt = float(tilt)
        self.top_tilt = float(top_tilt)
        self.roll = float(roll)
        self.side = float(side)
        self.psi = float(psi)
        self.standoff = float(standoff)
        self.depth = float(depth)
        self.clearance = float(clearance)
        self.tip_height = float(tip_height)
        self.target_margin = float(target_margin)
        self.top_grid = (int(top_grid[0]), int(top_grid[1]))
        self.side_columns = int(side_columns)
        self.side_levels = tuple(float(v) for v in side_levels)
        self.approach_step = float(approach_step)
        self.transfer_step = float(transfer_step)
        self.approach_velocity = approach_velocity
        self.max_velocity = max_velocity
        self.max_acceleration = float(max_acceleration)
        self.sweep = float(sweep)
        self.backoff = float(backoff)
        self.touch = float(touch)
        self.trailing = bool(trailing)
        faces = tuple(str(f) for f in faces)
        unknown = sorted(set(faces) - set(_FACES))
        if unknown or not faces or len(set(faces)) != len(faces):
            raise InvalidInputError(
                f"faces must be distinct names among {', '.join(_FACES)}, got {list(faces)}"
            )
        self.faces = faces
        self.face_lines = tuple(float(v) for v in face_lines)
        self.face_gap = float(face_gap)
        self.clear_step = float(clear_step)
        self.face_below = float(face_below)
        self._touch_q: NDArray | None = None
        self._defl_now = self._defl0 = 0.0
        self._ctx: StrategyContext | None = None

    # ------------------------------------------------------------------ set-up
    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        self._ctx = ctx
        lo = np.asarray(ctx.target_lo, dtype=np.float64) + self.target_margin
        hi = np.asarray(ctx.target_hi, dtype=np.float64) - self.target_margin
        lo[2] = max(float(ctx.target_lo[2]), ctx.table_z)
        self._lo, self._hi = lo, hi
        self._clear = Clearance(ctx.kinematics, lo, hi, self.clearance, ctx.table_z)
        spec = ctx.finger
        self._tip_offset = spec.tip_distance - float(spec.distal_pose[2, 3])
        self._v_fast = self.max_velocity or ctx.max_joint_velocity
        self._v_slow = self.approach_velocity or 0.5 * ctx.max_joint_velocity
        self._q_ref = np.asarray(obs.q_arm, dtype=np.float64).copy()
        self._sites_list = self._sites()
        self._probes = [(i, v) for i, site in enumerate(self._sites_list)
                        for v in self._site_variants(site)]
        self._next = 0
        self._site_ran = False
        self._plan: list[_Segment] = []
        self._current: _Segment | None = None
        self._site_now = -1
        self._touched = False
        self._probes_run = 0
        self._contacts = 0

    def _sites(self) -> list[_Site]:
        lo, hi = self._lo, self._hi
        c = 0.5 * (lo + hi)
        sites: list[_Site] = []
        nx, ny = self.top_grid
        height = hi[2] - lo[2]
        for face in self.faces:
            if face == "top":
                for fx in _fractions(nx):
                    for fy in _fractions(ny):
                        p = np.array(
                            [lo[0] + fx * (hi[0] - lo[0]), lo[1] + fy * (hi[1] - lo[1]), hi[2]]
                        )
                        sites.append(_Site(p, -_Z, True))
                continue
            axis, sign = _FACES[face]
            n = np.zeros(3)
            n[axis] = sign
            other = 1 - axis
            for level in self.side_levels:
                for f in _fractions(self.side_columns):
                    p = c.copy()
                    p[axis] = hi[axis] if sign > 0 else lo[axis]
                    p[other] = lo[other] + f * (hi[other] - lo[other])
                    p[2] = hi[2] - level * height
                    sites.append(_Site(p, -n, False))
        return sites

    def _variants(self) -> list[_Variant]:
        return [_Variant(0.0, 0.0), _Variant(self.roll, 0.0), _Variant(-self.roll, 0.0),
                _Variant(0.0, self.side), _Variant(0.0, -self.side)]  # fmt: skip

    def _site_variants(self, site: _Site) -> list[_Variant]:
        """The probes of a site: its variants, then (side sites) the clearing lines."""
        if site.end is not None:
            return [_Variant(0.0, 0.0)]
        if site.top:
            return self._variants()
        return [*self._variants(), *(_Variant(0.0, 0.0, o) for o in self.face_lines)]

    def _finger_section(self) -> float:
        """Width [m] of the distal link's (square) section, the width a clearing line sweeps."""
        assert self._ctx is not None
        lo, hi = self._ctx.finger.distal.local_bounds()
        return float(min(hi[0] - lo[0], hi[1] - lo[1]))

    def _plan_done(self) -> bool:
        """Whether every probe and line has been started and the last motion has ended."""
        return self._next >= len(self._probes) and self._current is None

    def _face_line(self, site: _Site, offset: float) -> _Site:
        """The clearing line ``offset`` [m] along a side site's face, just off the face."""
        ctx = self._ctx
        assert ctx is not None
        half = 0.5 * self._finger_section()
        e = np.cross(site.d, _Z)
        e /= np.linalg.norm(e)
        base = site.p - (self.face_gap + half) * site.d + offset * e
        p0, p1 = base.copy(), base.copy()
        p0[2] = float(ctx.target_hi[2]) + 0.005
        # down past the site: a tilted tip face reaches ~15 mm below its leading edge
        p1[2] = float(site.p[2]) - self.face_below
        return _Site(p0, -_Z, False, p1)

    # ------------------------------------------------------------------ geometry
    def _probe_line(self, site: _Site, var: _Variant) -> tuple[NDArray, NDArray] | None:
        """Start and end poses (distal shape frame) of a probe's approach."""
        d = site.d
        if site.end is not None:
            a = -_Z
            e = np.cross(d, _Z) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
        elif site.top:
            h = site.p - 0.5 * (self._lo + self._hi)
            h[2] = 0.0
            h = h / np.linalg.norm(h) if np.linalg.norm(h) > 1e-6 else np.array([-1.0, 0.0, 0.0])
            beta = self.top_tilt + var.roll
            a = np.cos(beta) * d + np.sin(beta) * h  # tip leans outwards, arm over the object
            e = np.cross(h, _Z)
        else:
            beta = self.tilt + var.roll
            a = np.cos(beta) * (-_Z) + np.sin(beta) * d  # tip leads towards the object
            e = np.cross(d, _Z)
        e = e / np.linalg.norm(e)
        # The distal link is square in section: of the four equivalent turns about its
        # axis, take the one nearest the present orientation (least wrist motion).
        R_now = distal_pose(self._ctx.kinematics, self._q_ref)[:3, :3]  # type: ignore[union-attr]
        R = min((finger_rotation(a, e, self.psi + k * np.pi / 2) for k in range(4)),
                key=lambda Rk: float(np.trace(Rk.T @ R_now)) * -1.0)
        p = site.p + var.side * e
        t0 = p - self.standoff * d if site.end is None else site.p
        t1 = p + self.depth * d if site.end is None else site.end
        T0, T1 = np.eye(4), np.eye(4)
        T0[:3, :3] = T1[:3, :3] = R
        T0[:3, 3] = t0 - self._tip_offset * a
        T1[:3, 3] = t1 - self._tip_offset * a
        return T0, T1

    def _safe_height(self) -> float:
        """Height [m] of the distal frame above which it clears the box in any orientation."""
        ctx = self._ctx
        assert ctx is not None
        lo, hi = ctx.finger.distal.local_bounds()
        return float(self._hi[2] + 0.01 + np.linalg.norm(hi - lo) / 2)

    # ------------------------------------------------------------------ planning
    def _plan_probe(self, site: _Site, var: _Variant, q_start: NDArray | None = None
                    ) -> list[_Segment] | None:
        """Transfer and guarded approach of a probe; ``q_start``: its start's IK, if known."""
        ctx = self._ctx
        assert ctx is not None
        kin = ctx.kinematics
        if var.clear is not None:
            return self._plan_probe(self._face_line(site, var.clear), _Variant(0.0, 0.0))
        line = self._probe_line(site, var)
        if line is None:
            return None
        T0, T1 = line
        if q_start is None:
            start_ik = kin.ik(FingerSpec.DISTAL, T0, self._q_ref)
            if not start_ik.success:
                return None
            q_start = start_ik.q
        step = self.approach_step if site.end is None else self.clear_step
        approach = line_waypoints(kin, T0, T1, q_start, step)
        if approach is None or not self._clear.rigid_ok(approach[0]):
            return None
        n_ok = 1
        for q in approach[1:]:
            T = distal_pose(kin, q)
            if not (self._clear.rigid_ok(q)
                    and self._clear.distal_above_table(T, self.tip_height)):
                break
            n_ok += 1
        approach = approach[:n_ok]
        if n_ok < 3:
            return None
        transfer = self._plan_transfer(distal_pose(kin, self._q_ref), T0, approach[0])
        if transfer is None:
            return None
        self._probe_frame = (T0, site.d, e_axis(T0, site))
        kind = "approach" if site.end is None else "clear"
        return [*transfer, _Segment(approach, self._v_slow, True, kind)]

    def _plan_transfer(self, Tc: NDArray, Ts: NDArray, q_goal: NDArray) -> list[_Segment] | None:
        ctx = self._ctx
        assert ctx is not None
        kin = ctx.kinematics
        if self._joint_line_ok(self._q_ref, q_goal):
            return [_Segment(q_goal[None, :], self._v_fast, False)]
        direct = line_waypoints(kin, Tc, Ts, self._q_ref, self.transfer_step / 3)
        if direct is not None and self._transfer_ok(direct):
            return [_Segment(direct, self._v_fast, False)]
        z_safe = max(self._safe_height(), Tc[2, 3], Ts[2, 3])
        Tu, Ta = Tc.copy(), Ts.copy()
        Tu[2, 3] = z_safe
        Ta[2, 3] = z_safe
        segs: list[_Segment] = []
        q = self._q_ref
        for A, B in ((Tc, Tu), (Tu, Ta), (Ta, Ts)):
            w = line_waypoints(kin, A, B, q, self.transfer_step)
            if w is None or not self._transfer_ok(w):
                if len(segs) == 1 and self._joint_line_ok(q, q_goal, step=0.005):
                    # lifted clear of the box, the arm can turn straight to the goal
                    # (the Cartesian leg can fail on a branch of the IK)
                    return [segs[0], _Segment(q_goal[None, :], self._v_fast, False)]
                return None
            w = self._decimate(q, w)
            segs.append(_Segment(w, self._v_fast, False))
            q = w[-1]
        return segs

    def _decimate(self, q0: NDArray, w: NDArray) -> NDArray:
        """Fewer waypoints: skip those whose joint-space chord stays safe.

        The arm stops at every waypoint, so fewer of them is a much quicker transfer.
        """
        out, last, i = [], q0, 0
        while i < len(w):
            j = len(w) - 1
            while j > i and not self._joint_line_ok(last, w[j]):
                j = (i + j) // 2
            out.append(w[j])
            last, i = w[j], j + 1
        return np.asarray(out)

    def _joint_line_ok(self, q0: NDArray, q1: NDArray, step: float = 0.02) -> bool:
        """Whether the straight joint-space line is a safe transfer (checked every ``step``)."""
        n = max(1, int(np.ceil(float(np.max(np.abs(q1 - q0))) / step)))
        return self._transfer_ok(q0 + np.linspace(0.0, 1.0, n + 1)[:, None] * (q1 - q0))

    def _transfer_ok(self, w: NDArray) -> bool:
        ctx = self._ctx
        assert ctx is not None
        for q in w:
            T = distal_pose(ctx.kinematics, q)
            if not (self._clear.rigid_ok(q) and self._clear.distal_clear(T, 0.002)
                    and self._clear.distal_above_table(T, self.tip_height)):
                return False
        return True

    def _next_probe(self) -> list[_Segment] | None:
        while self._next < len(self._probes):
            i, var = self._probes[self._next]
            self._next += 1
            if i != self._site_now:
                self._site_now, self._site_ran, self._touched = i, False, False
            elif self._site_ran and not self._touched:
                continue  # the site's first probe touched nothing: nothing to roll on
            plan = self._plan_probe(self._sites_list[i], var)
            if plan is not None:
                self._site_ran = True
                self._probes_run += 1
                return plan
        return None

    # ------------------------------------------------------------------ the loop
    def _on_contact(self, seg: _Segment, q: NDArray, obs: Observation) -> JointPath:
        """Back off to just short of the contact, then sweep the faces that led into it.

        The contact's depth along the approach direction ``d`` is read from the
        deflected distal link (whose surface touches the object); the undeflected
        finger is backed off to ``backoff`` [m] short of it. From there each face of
        the distal link that led into the contact (or ran parallel to the motion)
        is swept by a short guarded move tangential to the face met: the voxels
        in front of that face (the contact set's free part) come inside the finger.
        """
        w = seg.waypoints
        k = int(np.argmin(np.max(np.abs(w - q), axis=1)))
        self._touched = True
        self._contacts += 1
        rest, self._plan = self._plan, []
        T0, d, _ = self._probe_frame
        kin = self._ctx.kinematics  # type: ignore[union-attr]
        if seg.kind == "approach" and self.sweep > 0:
            # the deflected link as it touches, backed off along d: its shells hold the set
            T_now = distal_pose(kin, q)
            T_def = kin.link_poses(q, obs.finger_angles)[FingerSpec.DISTAL]
            over = float(np.max(self._clear.distal_corners(T_now) @ d)
                         - np.max(self._clear.distal_corners(T_def) @ d))
            # first straight back along d (the finger relaxes in free space), then turn
            Tr = _shift(T_now, -(max(over, 0.0) + 2.0 * self.backoff) * d)
            Tb = _shift(T_def, -self.backoff * d)
            poses, guarded = [Tr, Tb], [False, True]
            for t in self._sweep_moves(Tb, d):
                poses += [_shift(Tb, t), Tb]
                guarded += [True, False]
            poses.append(T0)
            guarded.append(False)
            plan = self._plan_lines(q, poses, guarded)
            if plan is not None:
                plan[1].kind = "sweep"
                self._plan = plan[1:]
                return self._send(plan[0])
        if seg.kind == "sweep":
            # back to where the sweep started and carry on with the rest of the plan
            self._plan = rest[1:] if rest and not rest[0].guarded else rest
            return self._send(_Segment(w[: k + 1][::-1], self._v_slow, False))
        self._plan = []
        return self._send(_Segment(w[: k + 1][::-1], self._v_slow, False))

    def _sweep_moves(self, T: NDArray, d: NDArray) -> list[NDArray]:
        """Tangential moves [m] that sweep the shells of the distal link's leading faces."""
        moves = []
        R = T[:3, :3]
        for axis in range(3):
            for sign in (1.0, -1.0):
                n = sign * R[:, axis]
                if n @ d < -0.05 and not self.trailing:
                    continue
                t = n - (n @ d) * d
                nt = float(np.linalg.norm(t))
                if nt < 0.25:
                    continue  # the face meets the surface nearly flat
                moves.append(min(self.sweep / nt, 3.0 * self.sweep) * t / nt)
        return moves

    def _plan_lines(self, q0: NDArray, poses: list[NDArray], guarded: list[bool]
                    ) -> list[_Segment] | None:
        """Straight lines from ``q0`` through ``poses`` (rigid bodies kept clear)."""
        kin = self._ctx.kinematics  # type: ignore[union-attr]
        segs, q = [], q0
        for T, g in zip(poses, guarded, strict=True):
            w = line_waypoints(kin, distal_pose(kin, q), T, q, self.approach_step)
            if w is None or not all(self._clear.rigid_ok(x) and self._clear.distal_above_table(
                    distal_pose(kin, x), self.tip_height) for x in w):
                return None
            segs.append(_Segment(w, self._v_slow, g, "sweep" if g else ""))
            q = w[-1]
        return segs

    def _send(self, seg: _Segment) -> JointPath:
        if seg.guarded:
            self._touch_q = None
            self._defl0 = self._defl_now
        self._current = seg
        self._q_ref = seg.waypoints[-1].copy()
        return JointPath(seg.waypoints, max_velocity=seg.velocity,
                         max_acceleration=self.max_acceleration)

    def next_command(self, tick: Tick, sweeper: Sweeper) -> JointPath | Done | None:  # noqa: D102
        self._defl_now = deflection_angle(tick.obs.finger_angles)
        seg = self._current
        if seg is not None and seg.kind == "sweep" and not tick.in_contact and (
                deflection_angle(tick.obs.finger_angles) > self._defl0 + self.touch):
            # a sweep stops at the first touch: pressing on would only risk the finger
            return self._on_contact(seg, np.asarray(tick.obs.q_arm, dtype=np.float64), tick.obs)
        if seg is not None and seg.guarded:
            if self._touch_q is None and deflection_angle(tick.obs.finger_angles) > self.touch:
                self._touch_q = np.asarray(tick.obs.q_arm, dtype=np.float64).copy()
            if tick.in_contact:
                return self._on_contact(seg, np.asarray(tick.obs.q_arm, dtype=np.float64), tick.obs)
        if seg is not None and not tick.path_done:
            return None
        if self._plan:
            nxt = self._plan.pop(0)
            if nxt.guarded and tick.in_contact:
                self._plan.insert(0, nxt)
                return None
            return self._send(nxt)
        if seg is not None and seg.guarded and (
                seg.kind != "clear" or not self._transfer_ok(seg.waypoints[-1:])):
            # no contact on the whole approach: go back the way it came (a clearing
            # line too, where it ends too close beside the box for a transfer)
            return self._send(_Segment(seg.waypoints[::-1], self._v_fast, False))
        plan = self._next_probe()
        if plan is None:
            self._current = None
            return None
        self._plan = plan
        return self._send(self._plan.pop(0))

    def describe(self) -> dict[str, object]:  # noqa: D102
        return {
            "name": self.name, "tilt": self.tilt, "top_tilt": self.top_tilt, "roll": self.roll,
            "side": self.side, "sweep": self.sweep, "backoff": self.backoff,
            "trailing": self.trailing,
            "psi": self.psi, "standoff": self.standoff, "depth": self.depth,
            "clearance": self.clearance, "top_grid": list(self.top_grid),
            "side_columns": self.side_columns, "side_levels": list(self.side_levels),
            "faces": list(self.faces), "face_lines": list(self.face_lines),
            "face_gap": self.face_gap, "face_below": self.face_below,
            "clear_step": self.clear_step,
        }  # fmt: skip


def _shift(T: NDArray[np.float64], v: NDArray[np.float64]) -> NDArray[np.float64]:
    """``T`` translated by ``v`` [m]."""
    out = T.copy()
    out[:3, 3] += v
    return out


def _fractions(n: int) -> list[float]:
    """``n`` evenly spread fractions of a face, inset from its edges."""
    if n <= 1:
        return [0.5]
    return list(np.linspace(0.15, 0.85, n))
