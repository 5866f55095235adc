"""Parallel-jaw (Panda hand) grasps planned on a map, their report, and trials in simulation.

Modules by step: surface, candidates, regions, planning, report, trial (options beside them).
They import robots, sim (trials only), explorer.map and explorer.io; never explorer.cli.
"""

from explorer.grasping.candidates import (
    GraspCandidate,
    HandPose,
    approach_frames,
    hand_poses,
    quaternion_xyzw,
)
from explorer.grasping.options import GraspOptions
from explorer.grasping.planning import GraspPlan, dedupe, plan, plan_grasps
from explorer.grasping.regions import RegionChecker, hand_regions
from explorer.grasping.report import write_grasps
from explorer.grasping.surface import SurfacePoint, localized_surface, read_map
from explorer.grasping.trial import (
    TrialOptions,
    TrialResult,
    episode_object,
    run_trial,
    try_grasps,
)

__all__ = [
    "GraspCandidate",
    "GraspOptions",
    "GraspPlan",
    "HandPose",
    "RegionChecker",
    "SurfacePoint",
    "TrialOptions",
    "TrialResult",
    "approach_frames",
    "dedupe",
    "episode_object",
    "hand_poses",
    "hand_regions",
    "localized_surface",
    "plan",
    "plan_grasps",
    "quaternion_xyzw",
    "read_map",
    "run_trial",
    "try_grasps",
    "write_grasps",
]
