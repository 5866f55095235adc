"""What the agent reads from the robot: sensor readings only, with their noise.

Numpy only (no pybullet), so that strategies and planners can take it without the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, slots=True)
class Observation:
    """Sensor readings only (noise applied).

    Attributes:
        t: time stamp [s] of the reading (held readings keep their old stamp).
        q_arm: arm encoder readings (7,) [rad].
        finger_angles: compliant-joint deflection readings (2,) [rad], about
            the proximal x axis, then the rotated y axis.

    """

    t: float
    q_arm: NDArray[np.float64] = field(repr=False)
    finger_angles: NDArray[np.float64] = field(repr=False)
