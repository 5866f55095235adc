"""Time stamps for a planned path: slow where the distal link may touch the unknown.

The compliant link may enter Unexplored and PossibleContact voxels only at a capped
speed (fast motion into an object would deflect the finger past its limits before
the detector reacts). Speeds bound how fast any checked point of any link moves,
using the configuration-independent joint reach of :class:`planners.geometry.ArmGeometry`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planners.validity import ValidityChecker


def time_parametrize(checker: ValidityChecker, path: ArrayLike, probe_speed: float = 0.02,
                     free_speed: float = 0.15) -> NDArray[np.float64]:
    """Times [s] (n,) for the waypoints of ``path`` (n, 7), starting at 0.

    Args:
        checker: the query's validity checker (knows where the unknown is).
        path: joint-space waypoints [rad].
        probe_speed: speed cap [m/s] of every point while the distal link may overlap
            non-Empty voxels anywhere on a segment.
        free_speed: speed cap [m/s] elsewhere.
    """
    p = np.asarray(path, dtype=np.float64).reshape(-1, 7)
    times = np.zeros(len(p))
    for i in range(len(p) - 1):
        states = checker.motion_states(p[i], p[i + 1])
        slow = bool(checker.distal_in_unknown(states).any())
        bound = float(checker.geometry.motion_bound(p[i + 1] - p[i])[0])
        times[i + 1] = times[i] + bound / (probe_speed if slow else free_speed)
    return times
