"""The synthetic maps of the box and the cylinder as fixtures (built once per session)."""

from __future__ import annotations

import pytest

from explorer.map.voxel_map import VoxelMap
from explorer.sweeping.sweeper import Sweeper
from tests.explorer.grasping.synthetic import cached_map


@pytest.fixture
def box_map() -> tuple[VoxelMap, Sweeper]:
    return cached_map("box")


@pytest.fixture
def cylinder_map() -> tuple[VoxelMap, Sweeper]:
    return cached_map("cylinder")
