"""Grasp options: values out of range are refused with our own error."""

from __future__ import annotations

import pytest

from explorer.exceptions import InvalidInputError
from explorer.grasping import GraspOptions


def test_out_of_range_options_are_invalid_input():
    with pytest.raises(InvalidInputError):
        GraspOptions(friction_angle=2.0)
    with pytest.raises(InvalidInputError, match="jaw_clearance"):
        GraspOptions(jaw_clearance=-0.001)
    with pytest.raises(InvalidInputError, match="approach angle"):
        GraspOptions(approach_angles=())
