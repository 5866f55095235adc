"""Free-space regions: every hand box is checked on its approach, each finger on closing."""

from __future__ import annotations

from explorer.grasping import GraspOptions, hand_regions
from robots.hand import panda_hand_geometry


def test_regions_cover_the_whole_hand():
    geo = panda_hand_geometry()
    regions = hand_regions(0.06, 0.046, GraspOptions(), geo)
    names = {n for n, _, _ in regions}
    assert {f"approach:{b.name}" for b in geo.boxes} <= names
    assert {f"closing:{b.name}" for b in geo.boxes if b.side} <= names
