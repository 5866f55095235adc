"""Options of grasp planning (:func:`explorer.grasping.planning.plan`), with their units."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from explorer.exceptions import InvalidInputError


@dataclass(frozen=True)
class GraspOptions:
    """Options of :func:`~explorer.grasping.planning.plan_grasps`.

    Attributes:
        friction_angle: largest angle [rad] between a normal and the grasp line.
        jaw_clearance: least gap [m] between each open pad and its contact.
        stop_margin: the closing sweep is checked up to this far [m] short of each
            contact (the contact voxels themselves are not free).
        approach_distance: length [m] of the straight approach along hand z.
        approach_angles: tilts [rad] of the approach from straight down towards
            horizontal, about the closing axis (0 top-down, +-pi/2 from the side).
        depth_offsets: shifts [m] of the TCP along the approach from the pair's
            midpoint (positive: deeper).
        table_height: z [m] of the table top.
        table_clearance: surface points this close [m] to the table are the
            table; hand parts outside the target volume must clear it by this [m].
        free_outside_target: treat space outside the target volume (above the
            table) as free: the target volume holds the object by construction.
        max_candidates: keep at most this many, best first.
        dedupe_distance: a candidate this close [m] to a better one ...
        dedupe_angle: ... with approach and closing axes within this [rad] is dropped.
    """

    friction_angle: float = np.deg2rad(25.0)
    jaw_clearance: float = 0.008
    stop_margin: float = 0.003
    approach_distance: float = 0.05
    approach_angles: tuple[float, ...] = tuple(np.deg2rad([0.0, 45.0, -45.0, 90.0, -90.0]))
    depth_offsets: tuple[float, ...] = (0.0, 0.006, -0.006)
    table_height: float = 0.0
    table_clearance: float = 0.004
    free_outside_target: bool = True
    max_candidates: int = 50
    dedupe_distance: float = 0.008
    dedupe_angle: float = np.deg2rad(15.0)

    def __post_init__(self) -> None:
        for name in ("jaw_clearance", "stop_margin", "approach_distance", "table_clearance",
                     "dedupe_distance", "dedupe_angle"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InvalidInputError(f"GraspOptions.{name} must be finite and >= 0, got {v!r}")
        if not 0 < self.friction_angle < np.pi / 2:
            raise InvalidInputError(
                "GraspOptions.friction_angle must lie in (0, pi/2) [rad], "
                f"got {self.friction_angle}"
            )
        if self.max_candidates < 0 or not self.approach_angles:
            raise InvalidInputError("GraspOptions needs max_candidates >= 0 and an approach angle")
