"""Goal generation: finger poses that narrow contact sets or push the frontier, then IK.

Three kinds of candidate poses of the distal link's shape frame (z = finger axis,
pointing from the compliant joint to the tip), all from orientations drawn around
"finger pointing down" (tilts and azimuths from a seeded generator):

- ``"pad"``: a voxel of an open contact set lies just inside the distal link's pad
  (a side face), the link tilted and turned so the pad rolls or slides over the set
  from a new orientation (Algorithm 1, step 4);
- ``"tip"``: the voxel lies just inside the fingertip: fingertip tracing, which can
  narrow flat and concave regions that the pad can only bound (Fig. 3 c, d);
- ``"frontier"``: the distal link's lower half covers a frontier voxel (Unexplored
  next to Empty), to explore further.

Each pose goes through Pinocchio IK (:meth:`robots.kinematics.FingerArmKinematics.ik`);
reachable configurations that are valid under the map become goal states for
:meth:`planners.planner.JointSpacePlanner.plan`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.exceptions import OptionsError
from planners.map_view import MapSnapshot
from planners.validity import ValidityChecker
from robots.kinematics import FingerArmKinematics, IkOptions
from robots.shapes import Box

KINDS = ("pad", "tip", "frontier")


@dataclass(frozen=True)
class GoalOptions:
    """Options of :func:`goal_configurations`.

    Attributes:
        targets: voxels drawn per kind (open-set voxels for pad and tip, frontier voxels).
        orientations: finger orientations tried per target voxel.
        max_tilt: largest tilt [rad] of the finger axis from straight down.
        time_budget: wall-clock budget [s] of IK over all candidates.
        max_goals: stop once this many valid goals are found.
        ik_iterations: damped least-squares iterations per IK attempt.
        ik_restarts: random IK restarts after the attempt from the seed configuration.
        position_tolerance: IK success bound [m].
        rotation_tolerance: IK success bound [rad].
        seed: seed of the target and orientation draws (and of IK restarts).
    """

    targets: int = 4
    orientations: int = 3
    max_tilt: float = 0.6
    time_budget: float = 0.3
    max_goals: int = 8
    ik_iterations: int = 60
    ik_restarts: int = 1
    position_tolerance: float = 5e-4
    rotation_tolerance: float = 5e-3
    seed: int = 1

    def __post_init__(self) -> None:
        for name in ("targets", "orientations", "max_goals", "ik_iterations"):
            if int(getattr(self, name)) < 1:
                raise OptionsError(name, getattr(self, name), "an integer >= 1")
        if not (0.0 <= self.max_tilt < math.pi / 2):
            raise OptionsError("max_tilt", self.max_tilt, "in [0, pi/2) [rad]")
        if not self.time_budget > 0.0:
            raise OptionsError("time_budget", self.time_budget, "> 0 [s]")


@dataclass(frozen=True, eq=False)
class FingerPose:
    """A candidate pose of the distal link's shape frame.

    Attributes:
        kind: ``"pad"``, ``"tip"`` or ``"frontier"``.
        target: the voxel centre [m] the pose is built around.
        pose: world pose (4x4) of the distal shape frame.
    """

    kind: str
    target: NDArray[np.float64]
    pose: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class GoalSet:
    """Valid joint goals and the finger poses they reach.

    Attributes:
        q: goal configurations (k, 7) [rad].
        poses: the candidate pose each goal reaches (same order).
        tried: how many candidate poses were tried.
        ik_time: wall-clock time [s] spent in IK and checks.
    """

    q: NDArray[np.float64]
    poses: tuple[FingerPose, ...]
    tried: int
    ik_time: float


def _frame(axis: NDArray[np.float64], toward: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation with z = ``axis`` and x as close as possible to ``toward``."""
    z = axis / np.linalg.norm(axis)
    x = toward - (toward @ z) * z
    if np.linalg.norm(x) < 1e-9:
        x = np.cross(z, [0.0, 1.0, 0.0]) if abs(z[1]) < 0.9 else np.cross(z, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _axes(rng: np.random.Generator, n: int, max_tilt: float) -> NDArray[np.float64]:
    """``n`` finger axes around straight down (tilt <= max_tilt, spread azimuths)."""
    tilt = rng.uniform(0.3 * max_tilt, max_tilt, n) if max_tilt > 0 else np.zeros(n)
    az = rng.uniform(0.0, 2 * math.pi) + 2 * math.pi * np.arange(n) / n
    return np.column_stack([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)])


def candidate_poses(snapshot: MapSnapshot, distal: Box, options: GoalOptions | None = None
                    ) -> list[FingerPose]:
    """Candidate distal-link poses for the three kinds (see the module doc), seeded."""
    o = GoalOptions() if options is None else options
    rng = np.random.default_rng(o.seed)
    hx, _, hz = (0.5 * s for s in distal.size)
    inset = 0.5 * snapshot.resolution
    open_pts = snapshot.open_points()
    centre = open_pts.mean(axis=0) if len(open_pts) else None
    out: list[FingerPose] = []

    def draw(points: NDArray) -> NDArray:
        k = min(o.targets, len(points))
        return points[rng.choice(len(points), size=k, replace=False)] if k else points[:0]

    def add(kind: str, p: NDArray, local: NDArray, R: NDArray) -> None:
        T = np.eye(4)
        T[:3, :3] = R
        T[:3, 3] = p - R @ local
        out.append(FingerPose(kind, p.copy(), T))

    for p in draw(open_pts):
        assert centre is not None
        away = p - centre
        away[2] = 0.0
        for a in _axes(rng, o.orientations, o.max_tilt):
            # pad facing the set: x (pad normal) points from the voxel towards the set centre
            R = _frame(a, -away if np.linalg.norm(away) > 1e-9 else rng.normal(size=3))
            add("pad", p, np.array([hx - inset, 0.0, rng.uniform(0.0, 0.6) * hz]), R)
    for p in draw(open_pts):
        for a in _axes(rng, o.orientations, o.max_tilt):
            add("tip", p, np.array([0.0, 0.0, hz - inset]), _frame(a, rng.normal(size=3)))
    for p in draw(snapshot.frontier_points()):
        for a in _axes(rng, o.orientations, o.max_tilt):
            add("frontier", p, np.array([0.0, 0.0, 0.5 * hz]), _frame(a, rng.normal(size=3)))
    return out


def goal_configurations(kinematics: FingerArmKinematics, checker: ValidityChecker,
                        q_seed: ArrayLike, options: GoalOptions | None = None,
                        poses: list[FingerPose] | None = None) -> GoalSet:
    """IK for candidate poses (default: :func:`candidate_poses`), kept when valid.

    Args:
        kinematics: the robot.
        checker: the query's validity checker (its map gives the candidates).
        q_seed: configuration (7,) [rad] IK starts from (usually the current one).
        options: counts, budget, tolerances, seed.
        poses: candidate poses to use instead of the generated ones.
    """
    o = GoalOptions() if options is None else options
    spec = kinematics.spec
    if not isinstance(spec.distal, Box):
        raise OptionsError("distal shape", spec.distal.kind, "a box for goal generation")
    cands = candidate_poses(checker.snapshot, spec.distal, o) if poses is None else poses
    ik = IkOptions(position_tolerance=o.position_tolerance,
                   rotation_tolerance=o.rotation_tolerance, max_iterations=o.ik_iterations,
                   restarts=o.ik_restarts, seed=o.seed)
    t0 = time.perf_counter()
    qs: list[NDArray[np.float64]] = []
    kept: list[FingerPose] = []
    tried = 0
    for c in cands:
        if time.perf_counter() - t0 > o.time_budget or len(qs) >= o.max_goals:
            break
        tried += 1
        r = kinematics.ik(spec.DISTAL, c.pose, q_seed, options=ik)
        if r.success and checker.is_valid(r.q):
            qs.append(r.q)
            kept.append(c)
    q = np.array(qs).reshape(-1, 7)
    return GoalSet(q, tuple(kept), tried, time.perf_counter() - t0)
