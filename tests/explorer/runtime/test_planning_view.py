"""The planners' protocol is satisfied by the sweeper's map."""

import numpy as np

from explorer.map.voxel_map import VoxelMap
from explorer.runtime.planning_view import SweeperMapView
from explorer.sweeping.sweeper import Sweeper
from planners.map_view import MapSnapshot, MapView
from robots.poses import make_pose
from robots.shapes import Box


def test_adapter_satisfies_the_protocol_and_reads_live_state():
    vmap = VoxelMap.from_bounds([0.4, -0.05, 0.0], [0.6, 0.05, 0.1], 0.002)
    sw = Sweeper(vmap, {"d": Box((0.02, 0.02, 0.06))}, ["d"])
    view = SweeperMapView(sw)
    assert isinstance(view, MapView)
    assert view.open_set_points().shape == (0, 3)
    sw.update({"d": make_pose(None, [0.5, 0.0, 0.05])}, True, 0.0)
    pts = view.open_set_points()
    assert len(pts) == sw.sets[0].size
    np.testing.assert_array_equal(view.dense_states(), vmap.dense())
    snap = MapSnapshot.of(view)
    assert snap.states.shape == vmap.grid.shape and snap.open_mask.sum() == len(pts)
