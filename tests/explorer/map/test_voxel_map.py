"""The sparse voxel map: construction, queries, memory, node counts."""

import numpy as np
import pytest

from explorer.exceptions import InvalidInputError, TargetVolumeError
from explorer.map.kernels_ref import inside_voxels
from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.octree import count_region_leaves_dense
from explorer.map.voxel_map import Grid, State, VoxelMap
from robots.poses import make_pose
from robots.shapes import Box
from tests.explorer.helpers import random_pose


def test_a_cubic_metre_at_one_millimetre_is_constructible_and_usable():
    vmap = VoxelMap.from_bounds([0, 0, 0], [1, 1, 1], 0.001)
    assert vmap.grid.shape == (1000, 1000, 1000)
    assert vmap.nbytes < 1 << 20  # nothing explored yet: well under a megabyte
    link = LinkVoxelizer(Box((0.02, 0.02, 0.06)), 0.001, 0.0)
    T = make_pose(None, [0.5, 0.5, 0.5])
    r = vmap.sweep(link, T)
    # faces on voxel boundaries: ties may round either way, never outwards
    assert 18 * 18 * 60 <= r.emptied <= 20 * 20 * 60
    assert r.emptied == len(inside_voxels(vmap.grid, link, T))
    assert vmap.counts()[State.EMPTY] == r.emptied
    assert vmap.counts()[State.UNEXPLORED] == 10**9 - r.emptied
    assert vmap.states_at_points([[0.5, 0.5, 0.5], [0.9, 0.9, 0.9], [5, 5, 5]]).tolist() == [
        State.EMPTY, State.UNEXPLORED, State.UNEXPLORED]  # fmt: skip
    assert vmap.nbytes < 2 << 20


@pytest.mark.parametrize(
    "lo, hi, res, error",
    [
        ([0, 0, 0], [1, 1, 1], 0.0, InvalidInputError),
        ([0, 0, 0], [1, 1, 1], -0.001, InvalidInputError),
        ([0, 0, 0], [1, 1, 1], float("nan"), InvalidInputError),
        ([0, 0, 0], [1, 1, 1], "fine", InvalidInputError),
        ([0, 0, float("nan")], [1, 1, 1], 0.001, InvalidInputError),
        ([0, 0, 0], [1, 0, 1], 0.001, InvalidInputError),
        ([0, 0], [1, 1], 0.001, InvalidInputError),
        ([0, 0, 0], [100, 100, 100], 1e-5, TargetVolumeError),
        ([0, 0, 0], [1e9, 1, 1], 1e-6, TargetVolumeError),
    ],
)
def test_bad_targets_are_refused_with_a_clear_error(lo, hi, res, error):
    with pytest.raises(error):
        VoxelMap.from_bounds(lo, hi, res)


def test_set_and_get_states_and_out_of_grid_indices():
    vmap = VoxelMap.from_bounds([0, 0, 0], [0.05, 0.05, 0.05], 0.001)
    ijk = np.array([[0, 0, 0], [49, 49, 49], [10, 20, 30]])
    vmap.set_states(ijk, [State.EMPTY, State.CONTACT, State.POSSIBLE_CONTACT])
    assert vmap.states_at(ijk).tolist() == [1, 3, 2]
    before = vmap.dense().copy()
    with pytest.raises(InvalidInputError, match="outside the grid"):
        vmap.set_states([[50, 0, 0]], State.EMPTY)
    with pytest.raises(InvalidInputError, match=r"0\.\.3"):
        vmap.set_states([[1, 1, 1]], 7)
    np.testing.assert_array_equal(vmap.dense(), before)
    lo, hi = vmap.explored_bounds()
    assert lo.tolist() == [0, 0, 0] and hi.tolist() == [50, 50, 50]


def test_node_count_matches_the_dense_reference():
    rng = np.random.default_rng(2)
    link = LinkVoxelizer(Box((0.012, 0.02, 0.03)), 0.001, 0.0)
    vmap = VoxelMap.from_bounds([0, 0, 0], [0.07, 0.05, 0.09], 0.001)
    for _ in range(15):
        vmap.sweep(link, random_pose(rng, 0.0, 0.08))
    ijk = rng.integers(0, [70, 50, 90], (300, 3))
    vmap.set_states(ijk, rng.integers(2, 4, 300))
    assert vmap.node_count() == count_region_leaves_dense(vmap.dense())
    # an empty map is one leaf; a planar map is counted as a quadtree
    assert VoxelMap.from_bounds([0, 0, 0], [0.3, 0.3, 0.3], 0.001).node_count() == 1
    planar = VoxelMap(Grid((0.0, 0.0, 0.0), 0.001, (40, 40, 1)))
    planar.set_states([[0, 0, 0]], State.CONTACT)
    # the 64 x 64 root splits down to the single voxel: 3 siblings on each of 6 levels + 1
    assert planar.node_count() == 3 * 6 + 1


def test_dense_reference_counts_by_hand():
    a = np.zeros((2, 2), np.uint8)
    assert count_region_leaves_dense(a) == 1
    a[0, 0] = 1
    assert count_region_leaves_dense(a) == 4
    b = np.zeros((4, 4, 4), np.uint8)
    b[:2, :2, :2] = 1
    assert count_region_leaves_dense(b) == 8


def test_memory_follows_the_explored_region_not_the_target():
    link = LinkVoxelizer(Box((0.02, 0.02, 0.06)), 0.001, 0.0)
    small = VoxelMap.from_bounds([0, 0, 0], [0.2, 0.2, 0.2], 0.001)
    large = VoxelMap.from_bounds([0, 0, 0], [1.0, 1.0, 1.0], 0.001)
    for x in np.arange(0.05, 0.15, 0.002):
        T = make_pose(None, [x, 0.1, 0.1])
        small.sweep(link, T)
        large.sweep(link, T)
    # the same sweep costs the same leaves; only the top table differs (16 KiB at most)
    assert small.leaf_blocks == large.leaf_blocks
    assert large.nbytes - small.nbytes <= 4 * 16**3


def test_copy_is_independent():
    vmap = VoxelMap.from_bounds([0, 0, 0], [0.02, 0.02, 0.02], 0.001)
    other = vmap.copy()
    other.set_states([[1, 1, 1]], State.EMPTY)
    assert vmap.states_at([[1, 1, 1]]).tolist() == [0]
