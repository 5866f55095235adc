"""``planned``: motion choice as path planning (paper V-D) in the closed loop.

Each **query** freezes the map (:class:`explorer.planning_view.SweeperMapView`),
makes goal poses — pad and tip poses over the voxels of open contact sets when
there are any (narrowing, Algorithm 1 step 4), else probes past the frontier of
the unknown (:mod:`explorer.strategies.planned_goals`) — solves them by IK, keeps
the valid ones of lowest cost density and asks :class:`planners.JointSpacePlanner`
for a joint-space path under the map with the cost (``--cost``). Validity is the
planners' :class:`planners.ValidityChecker`: rigid links only in Empty voxels or
outside the target volume, the distal link never in a Contact voxel.

The path is cut into short straight pieces, each sent with its own speed: where
the distal link may overlap non-Empty voxels (the test of
:func:`planners.time_parametrize`) its points move at most ``probe_speed``, elsewhere
the arm moves at the context's joint speed limit. Closed loop:

- a **contact** (the detector's rising edge or a newly opened set) stops the arm,
  which backs off along the way it came until it is ``backoff`` [m] back and
  valid under the updated map; then a new query;
- a set **localized** while a path runs makes the rest of the path be checked
  against the new map; an invalid rest means a new query;
- an open set that ``max_attempts`` narrowing queries in a row have not made
  smaller (no goal, no path, or a path that emptied none of its voxels) is
  closed as a **bounding surface** (Algorithm 1, 7B).

``planning_times`` holds the wall-clock time [s] of every query (goals, IK and
OMPL together), which :func:`explorer.episode.run_episode` reports as
``planning_time_p50_s``. The strategy never reads ground truth.
"""

from __future__ import annotations

import itertools
import time
from collections import deque
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from explorer.contact_sets import SetStatus
from explorer.planning_view import SweeperMapView
from explorer.strategies.base import Strategy, StrategyContext, Tick
from explorer.strategies.planned_goals import probe_poses, rank_goals
from explorer.sweeper import Sweeper
from planners.costs import parse_cost
from planners.costs.base import CostContext
from planners.exceptions import PlannersError
from planners.goals import GoalOptions, candidate_poses, goal_configurations
from planners.map_view import MapSnapshot
from planners.planner import JointSpacePlanner, PlannerOptions
from planners.validity import ValidityChecker, ValidityOptions
from robots.shapes import Box
from sim.control import JointPath
from sim.world import Observation

#: The default objective: narrow open sets first, then explore, on short paths.
DEFAULT_COST = "narrowing=5,frontier=1,path_length=1"


class PlannedStrategy(Strategy):
    """Plan, execute in closed loop, replan on contact or invalidation (see the module doc).

    Args:
        cost: ``--cost`` spec, a weighted sum of registered or ``module:Class`` cost
            functions (default :data:`DEFAULT_COST`).
        planner: OMPL planner name (BIT* found goals most reliably within budget).
        plan_time: OMPL wall-clock budget [s] per query.
        goal_time: IK wall-clock budget [s] per query.
        goals: goals (lowest cost density first) given to the planner.
        probe_speed: speed cap [m/s] of every point while the distal link may
            overlap non-Empty voxels.
        depth: how far [m] probes reach past the frontier.
        backoff: distance [m] the arm retreats along its way after a contact.
        max_attempts: narrowing queries without progress before a set is closed
            as a bounding surface.
        max_acceleration: joint acceleration limit [rad/s^2] of every command.
        piece: longest joint step [rad] of the sub-segments a path is cut into
            (each gets its own speed).
    """

    name: ClassVar[str] = "planned"

    def __init__(
        self,
        cost: str | None = None,
        planner: str = "bitstar",
        plan_time: float = 0.25,
        goal_time: float = 0.2,
        goals: int = 4,
        probe_speed: float = 0.05,
        depth: float = 0.025,
        backoff: float = 0.01,
        max_attempts: int = 3,
        max_acceleration: float = 2.0,
        piece: float = 0.05,
    ) -> None:
        self.cost_spec = cost or DEFAULT_COST
        self.cost = parse_cost(self.cost_spec)
        self.planner_name = planner
        self.plan_time = float(plan_time)
        self.goal_time = float(goal_time)
        self.n_goals = int(goals)
        self.probe_speed = float(probe_speed)
        self.depth = float(depth)
        self.backoff = float(backoff)
        self.max_attempts = int(max_attempts)
        self.max_acceleration = float(max_acceleration)
        self.piece = float(piece)
        self.cooldown_ticks = 12
        self.validity = ValidityOptions()
        PlannerOptions(planner=planner, time_budget=self.plan_time)  # fail early on bad names
        self.planning_times: list[float] = []
        self._planner: JointSpacePlanner | None = None
        self._ctx: StrategyContext | None = None

    # ------------------------------------------------------------------ set-up
    def reset(self, ctx: StrategyContext, obs: Observation) -> None:  # noqa: D102
        self._ctx = ctx
        if self._planner is None or self._planner.kinematics is not ctx.kinematics:
            self._planner = JointSpacePlanner(ctx.kinematics)
        self._seed = int(ctx.rng.integers(1, 2**31 - 1))
        self._rng = np.random.default_rng(self._seed)
        self._centre = 0.5 * (np.asarray(ctx.target_lo) + np.asarray(ctx.target_hi))
        self._queue: deque[tuple[NDArray[np.float64], float]] = deque()
        self._history: deque[NDArray[np.float64]] = deque(maxlen=6000)
        self._mode = "idle"  # idle | moving | backoff | settle
        self._was_contact = False
        self._view: SweeperMapView | None = None
        self._attempts: dict[int, int] = {}
        self._sizes: dict[int, int] = {}
        self._narrowing = False
        self._settle = 0
        self._cooldown = 0
        self._retreats = 0
        self.planning_times = []
        self.stats = {"queries": 0, "paths": 0, "no_goal": 0, "no_path": 0,
                      "contacts": 0, "replans": 0, "bounding": 0, "invalid_start": 0}

    # ------------------------------------------------------------------ queries
    def _snapshot(self) -> tuple[MapSnapshot, ValidityChecker]:
        assert self._planner is not None and self._view is not None
        snap = MapSnapshot.of(self._view)
        return snap, self._planner.checker(snap, self.validity)

    def _query(self, q0: NDArray[np.float64], sweeper: Sweeper) -> NDArray[np.float64] | None:
        """One planning query from ``q0``: a path (n, 7) [rad], or None."""
        ctx, planner = self._ctx, self._planner
        assert ctx is not None and planner is not None
        t0 = time.perf_counter()
        self.stats["queries"] += 1
        snap, check = self._snapshot()
        seed = int(self._rng.integers(1, 2**31 - 1))
        distal = ctx.finger.distal
        assert isinstance(distal, Box)
        open_sets = sweeper.sets_with(SetStatus.OPEN)
        self._narrowing = bool(open_sets)
        if open_sets:
            opts = GoalOptions(targets=4, orientations=3, time_budget=self.goal_time,
                               max_goals=3 * self.n_goals, seed=seed)
            poses = [p for p in candidate_poses(snap, distal, opts) if p.kind != "frontier"]
        else:
            opts = GoalOptions(time_budget=self.goal_time, max_goals=3 * self.n_goals, seed=seed)
            poses = probe_poses(snap, distal, self._rng, self._centre, depth=self.depth)
        goals = goal_configurations(ctx.kinematics, check, q0, opts, poses=poses)
        path = None
        if len(goals.q) == 0:
            self.stats["no_goal"] += 1
        else:
            best = rank_goals(self.cost, CostContext.of(check), goals.q, self.n_goals)
            try:
                result = planner.plan(
                    snap, q0, goals.q[best], self.cost,
                    PlannerOptions(planner=self.planner_name, time_budget=self.plan_time,
                                   seed=self._seed, validity=self.validity))
            except PlannersError:
                result = None
            if result is not None and result.found:
                path = result.path
                self.stats["paths"] += 1
            else:
                self.stats["no_path"] += 1
        self.planning_times.append(time.perf_counter() - t0)
        if path is not None:
            self._load(check, path)
        return path

    def _load(self, check: ValidityChecker, path: NDArray[np.float64]) -> None:
        """Cut ``path`` into sub-segments, each with its own speed, and queue them."""
        ctx = self._ctx
        assert ctx is not None
        dense = [path[0]]
        for a, b in itertools.pairwise(path):
            n = max(1, int(np.ceil(float(np.max(np.abs(b - a))) / self.piece)))
            dense += [a + (b - a) * (i / n) for i in range(1, n + 1)]
        p = np.asarray(dense)
        slow = [bool(check.distal_in_unknown(check.motion_states(a, b)).any())
                for a, b in itertools.pairwise(p)]
        corners = self._distal_corners(p)
        self._queue.clear()
        last_v = None
        for i in range(1, len(p)):
            step = float(np.max(np.abs(p[i] - p[i - 1])))
            v = ctx.max_joint_velocity
            if slow[i - 1]:
                # the distal link's points move at most probe_speed (pieces are short:
                # the displacement of its corners stands for the motion's)
                moved = float(np.max(np.linalg.norm(corners[i] - corners[i - 1], axis=1)))
                v = min(v, step * self.probe_speed / max(moved, 1e-6))
            v = max(v, 1e-3)
            if self._queue and last_v is not None and abs(v - last_v) < 1e-9 and not slow[i - 1]:
                self._queue[-1] = (p[i], v)  # same straight line, same speed: merge
            else:
                self._queue.append((p[i], v))
            last_v = v
        self._path = p

    # ------------------------------------------------------------------ helpers
    def _distal_corners(self, qs: NDArray[np.float64]) -> NDArray[np.float64]:
        """World corners (n, 8, 3) [m] of the (undeflected) distal link at each of ``qs``."""
        ctx = self._ctx
        assert ctx is not None
        lo, hi = ctx.finger.distal.local_bounds()
        c = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                      for z in (lo[2], hi[2])])  # fmt: skip
        out = []
        for q in qs:
            T = ctx.kinematics.link_poses(q)[ctx.finger.DISTAL]
            out.append(c @ T[:3, :3].T + T[:3, 3])
        return np.asarray(out)

    def _send(self) -> JointPath:
        q, v = self._queue.popleft()
        return JointPath(q[None, :], max_velocity=v, max_acceleration=self.max_acceleration)

    def _backoff_path(self, q_now: NDArray[np.float64], distance: float
                      ) -> NDArray[np.float64] | None:
        """Waypoints back along the way the arm came, to a state valid under the map now."""
        ctx = self._ctx
        assert ctx is not None
        _, check = self._snapshot()
        kin = ctx.kinematics
        tip0 = kin.link_poses(q_now)[ctx.finger.DISTAL][:3, 3]
        out: list[NDArray[np.float64]] = []
        last = q_now
        for q in reversed(self._history):
            if float(np.max(np.abs(q - last))) < 0.03:
                continue
            out.append(q)
            last = q
            far = np.linalg.norm(kin.link_poses(q)[ctx.finger.DISTAL][:3, 3] - tip0)
            if far >= distance and check.is_valid(q):
                return np.asarray(out)
        return np.asarray(out) if out else None

    def _close_stuck_sets(self, sweeper: Sweeper, t: float) -> None:
        """Count narrowing attempts without progress; close sets that ran out of them."""
        for s in sweeper.sets_with(SetStatus.OPEN):
            before = self._sizes.get(s.id)
            if before is not None:
                self._attempts[s.id] = 0 if s.size < before else self._attempts.get(s.id, 0) + 1
            self._sizes[s.id] = s.size
            if self._attempts.get(s.id, 0) >= self.max_attempts:
                sweeper.close_bounding(s.id, t)
                self.stats["bounding"] += 1

    # ------------------------------------------------------------------ the loop
    def next_command(self, tick: Tick, sweeper: Sweeper) -> JointPath | None:  # noqa: D102
        if self._view is None:
            self._view = SweeperMapView(sweeper)
        q = np.asarray(tick.obs.q_arm, dtype=np.float64).copy()
        self._history.append(q)
        rising = tick.in_contact and not self._was_contact
        self._was_contact = tick.in_contact
        new_contact = rising or tick.update.opened is not None

        if self._mode == "moving":
            if new_contact:
                self.stats["contacts"] += 1
                self._queue.clear()
                self._retreats = 0
                if self._start_backoff(q, self.backoff):
                    return self._send_backoff()
                self._mode = "idle"
            elif tick.update.localized and not self._rest_valid(q):
                self.stats["replans"] += 1
                self._queue.clear()
                self._mode = "idle"
            elif not tick.path_done:
                return None
            elif self._queue:
                return self._send()
            else:
                self._mode = "idle"
        if self._mode == "backoff":
            if not tick.path_done:
                return None
            if self._queue:
                return self._send()
            self._mode, self._settle = "settle", 0
        if self._mode == "settle":
            # let the finger spring back and the detector release before planning;
            # while it holds on, retreat farther along the way the arm came
            self._settle += 1
            if tick.in_contact and self._settle > 24 and self._retreats < 4:
                self._retreats += 1
                if self._start_backoff(q, self.backoff * (1 + self._retreats)):
                    return self._send_backoff()
            if tick.in_contact and self._settle < 120:
                return None
            self._mode = "idle"
        # idle: a new query
        if self._cooldown > 0:
            self._cooldown -= 1
            return None
        if self._narrowing:
            self._close_stuck_sets(sweeper, tick.obs.t)
        for s in sweeper.sets_with(SetStatus.OPEN):
            self._sizes.setdefault(s.id, s.size)
        _, check = self._snapshot()
        if not check.is_valid(q):
            self.stats["invalid_start"] += 1
            if self._start_backoff(q, 2 * self.backoff):
                return self._send_backoff()
            return None
        path = self._query(q, sweeper)
        if path is None or not self._queue:
            self._cooldown = self.cooldown_ticks
            return None
        self._mode = "moving"
        return self._send()

    def _start_backoff(self, q: NDArray[np.float64], distance: float) -> bool:
        """Queue a retreat of ``distance`` [m] along the way the arm came; False if none."""
        back = self._backoff_path(q, distance)
        self._queue.clear()
        if back is None or not len(back):
            return False
        self._mode = "backoff"
        self._backoff_waypoints = back
        return True

    def _send_backoff(self) -> JointPath:
        """The retreat as one command (it retraces states the arm has just been in)."""
        ctx = self._ctx
        assert ctx is not None
        return JointPath(self._backoff_waypoints, max_velocity=0.5 * ctx.max_joint_velocity,
                         max_acceleration=self.max_acceleration)

    def _rest_valid(self, q: NDArray[np.float64]) -> bool:
        """Whether the rest of the queued path is valid under the map now."""
        _, check = self._snapshot()
        rest = np.asarray([q, *(w for w, _ in self._queue)])
        return check.check_path(rest)

    def describe(self) -> dict[str, object]:  # noqa: D102
        return {
            "name": self.name, "cost": self.cost.describe(), "planner": self.planner_name,
            "plan_time": self.plan_time, "goal_time": self.goal_time, "goals": self.n_goals,
            "probe_speed": self.probe_speed,
            "depth": self.depth, "backoff": self.backoff, "max_attempts": self.max_attempts,
            "stats": dict(getattr(self, "stats", {})),
        }  # fmt: skip
