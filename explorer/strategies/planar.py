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

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from explorer.runtime.strategy import DONE, Done, Strategy, StrategyContext, Tick
from explorer.strategies.outline import ContactPose, PlanarOptions, PlanarOutline, arange
from explorer.sweeping.sweeper import Sweeper
from planners.clearance import rigid_gap
from planners.geometry import ArmGeometry
from robots.finger import FingerSpec
from robots.kinematics import IkOptions
from sim.control import JointPath
from sim.observation import Observation

#: An IK target: a distal pose (4x4) and the finger angles (2,) it is held at (None: 0).
_Target = tuple[NDArray[np.float64], NDArray[np.float64] | None]


class PlanarStrokeStrategy(Strategy[PlanarOptions]):
    """Stroke and roll the finger around ``guide`` in the plane ``z = plane_z``.

    Options: :class:`PlanarOptions` (keywords or an instance).
    """

    name: ClassVar[str] = "planar"
    options_class = PlanarOptions

    def __init__(self, options: PlanarOptions | None = None, /, **values: Any) -> None:
        super().__init__(options, **values)
        self._roll = 0
        self._seeds = self.options.seeds
        self._ctx: StrategyContext | None = None
        self.unplanned_passes: list[int] = []

    # ------------------------------------------------------------------ clearance
    def clearance(self, q: NDArray[np.float64]) -> float:
        """Smallest gap [m] between the arm's rigid bodies and the table or the guide.

        The bodies are the arm model every clearance test shares (the planners'
        sphere covers, :func:`planners.clearance.rigid_gap`).
        """
        ctx = self._ctx
        assert ctx is not None
        return rigid_gap(self._geometry, q, self.outline.prism_distance, ctx.table_z)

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
        return float(self.outline.prism_distance(np.concatenate(pts)).min())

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
            up = self._chain([(self._lifted(T, h), None) for h in arange(0.25, 0.01)[1:]], q)
            raised.append(up)
        if raised[0] is not None and raised[1] is not None:
            via = [*raised[0], *raised[1][::-1]]
            if clear(raised[0][-1], raised[1][-1]):
                return [*via, qb], True
        return [qb], False

    # ------------------------------------------------------------------ inverse kinematics
    def _ik(self, T: NDArray, angles: NDArray | None, q0: NDArray, iterations: int = 60
            ) -> NDArray | None:  # fmt: skip
        """Arm angles that put the distal shape frame at ``T``, near ``q0`` (None: no solution).

        One attempt of :meth:`robots.kinematics.FingerArmKinematics.ik` from ``q0``,
        with the pose error in world axes and a null-space pull to mid-range joints
        (``centring``): along a long chain of poses the redundant joint drifts away
        from its limits rather than into them.
        """
        ctx = self._ctx
        assert ctx is not None
        opts = IkOptions(max_iterations=iterations, restarts=0, centring=self.options.centring,
                         world_error=True)
        r = ctx.kinematics.ik(FingerSpec.DISTAL, T, q0, finger_angles=angles, options=opts)
        return r.q if r.success else None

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
        o, roll = self.options, self._roll

        def pose(cp: ContactPose, offset: float) -> NDArray[np.float64]:
            return self.outline.distal_pose(cp, roll, offset)

        # zig-zag out of contact: the band beyond the finger's far side is swept too
        free: list[_Target] = [(pose(cp, o.standoff + 0.004 * (i % 2)), None)
                               for i, cp in enumerate(poses)]  # fmt: skip
        angles = [self.outline.finger_angles(cp, roll) for cp in poses]
        contact: list[_Target] = [(pose(cp, -o.press), a)
                                  for cp, a in zip(poses, angles, strict=True)]  # fmt: skip
        offsets = np.linspace(o.standoff, 0.0, 4)[1:]
        approach: list[_Target] = [(pose(poses[0], off), None) for off in offsets]
        approach += [(contact[0][0], f * angles[0]) for f in (0.25, 0.5, 0.75)]
        # out of the plane straight up: the solid is a prism, and the finger is outside it
        # release the spring where the finger is, so that contact ends before it moves
        out_end: list[_Target] = [(pose(poses[-1], -o.press * f), f * angles[-1])
                                  for f in np.linspace(1.0, 0.0, 5)]  # fmt: skip
        out_end += [(pose(poses[-1], off), None)
                    for off in np.linspace(0.0, o.standoff, 3)[1:]]  # fmt: skip
        up_end: list[_Target] = [(self._lifted(free[-1][0], h), None)
                                 for h in arange(self.options.lift, 0.005)[1:]]  # fmt: skip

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
    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        self._ctx = ctx
        self._geometry = ArmGeometry(ctx.kinematics)
        self.outline = PlanarOutline(self.options, ctx.finger)
        self._blocks: list[tuple[NDArray, bool]] = []
        self._pool: list[NDArray] = []
        self.failures = {"lap": 0, "descend": 0, "contact": 0, "leave": 0, "jump": 0}
        self.unplanned_passes = []
        corners = np.array(np.meshgrid(*[[-1.0, 0.0, 1.0]] * 3)).reshape(3, -1).T
        self._box_points = corners[np.abs(corners).sum(axis=1) >= 2]
        self.rolls: list[int] = []
        for index, alternatives in enumerate(self.outline.passes()):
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
