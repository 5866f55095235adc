"""Parallel-jaw (Panda hand) grasps planned on a map, their report, and trials in simulation.

Modules by step: surface, candidates, regions, planning, report, trial (options beside
them). May import robots, sim (trials only), explorer.io and below; not evaluation or cli.
"""

from typing import TYPE_CHECKING

from planners.plugins import lazy_exports

if TYPE_CHECKING:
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

__getattr__, __dir__ = lazy_exports(__name__, {
    "GraspCandidate": "explorer.grasping.candidates:GraspCandidate",
    "GraspOptions": "explorer.grasping.options:GraspOptions",
    "GraspPlan": "explorer.grasping.planning:GraspPlan",
    "HandPose": "explorer.grasping.candidates:HandPose",
    "RegionChecker": "explorer.grasping.regions:RegionChecker",
    "SurfacePoint": "explorer.grasping.surface:SurfacePoint",
    "TrialOptions": "explorer.grasping.trial:TrialOptions",
    "TrialResult": "explorer.grasping.trial:TrialResult",
    "approach_frames": "explorer.grasping.candidates:approach_frames",
    "dedupe": "explorer.grasping.planning:dedupe",
    "episode_object": "explorer.grasping.trial:episode_object",
    "hand_poses": "explorer.grasping.candidates:hand_poses",
    "hand_regions": "explorer.grasping.regions:hand_regions",
    "localized_surface": "explorer.grasping.surface:localized_surface",
    "plan": "explorer.grasping.planning:plan",
    "plan_grasps": "explorer.grasping.planning:plan_grasps",
    "quaternion_xyzw": "explorer.grasping.candidates:quaternion_xyzw",
    "read_map": "explorer.grasping.surface:read_map",
    "run_trial": "explorer.grasping.trial:run_trial",
    "try_grasps": "explorer.grasping.trial:try_grasps",
    "write_grasps": "explorer.grasping.report:write_grasps",
})
