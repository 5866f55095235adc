"""The numba sweep kernels against the numpy reference: identical voxel sets."""

import zlib

import numpy as np
import pytest

from explorer.map.kernels_ref import DenseReferenceMap, inside_voxels
from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.voxel_map import State, VoxelMap
from robots.poses import make_pose
from tests.explorer.helpers import LINK_SHAPES, random_pose


@pytest.mark.parametrize("name", sorted(LINK_SHAPES))
@pytest.mark.parametrize("margin", [0.0, 0.0007])
def test_kernel_matches_reference_on_random_poses(name, margin):
    # crc32, not hash(): str hashes change with PYTHONHASHSEED, and a failure must reproduce
    rng = np.random.default_rng(zlib.crc32(f"{name} {margin!r}".encode()))
    link = LinkVoxelizer(LINK_SHAPES[name], 0.001, margin)
    vmap = VoxelMap.from_bounds([0, 0, 0], [0.08, 0.07, 0.09], 0.001)
    ref = DenseReferenceMap(vmap.grid)
    for _ in range(25):
        T = random_pose(rng, -0.01, 0.09)  # some poses stick out of the grid
        assert vmap.sweep(link, T).emptied == ref.sweep(link, T)
    np.testing.assert_array_equal(vmap.dense(), ref.states)
    assert vmap.counts()[State.EMPTY] == int(np.count_nonzero(ref.states == State.EMPTY))


def _axis_rotations():
    """All 24 proper rotations that map axes onto axes."""
    out = []
    for perm in ([0, 1, 2], [1, 2, 0], [2, 0, 1], [1, 0, 2], [0, 2, 1], [2, 1, 0]):
        for signs in np.ndindex(2, 2, 2):
            R = np.eye(3)[:, perm] * (np.array(signs) * 2 - 1)
            if np.linalg.det(R) > 0:
                out.append(R)
    return out


def test_box_kernel_matches_reference_on_voxel_aligned_poses():
    """Axis-aligned boxes whose faces fall on voxel centres: the exact-boundary path."""
    rng = np.random.default_rng(3)
    link = LinkVoxelizer(LINK_SHAPES["box"], 0.001, 0.0)
    vmap = VoxelMap.from_bounds([0, 0, 0], [0.1, 0.1, 0.1], 0.001)
    ref = DenseReferenceMap(vmap.grid)
    for R in _axis_rotations():
        p = np.round(rng.uniform(0.02, 0.08, 3), 3) + 0.0005 * rng.integers(0, 2, 3)
        T = make_pose(R, p)
        assert vmap.sweep(link, T).emptied == ref.sweep(link, T)
    np.testing.assert_array_equal(vmap.dense(), ref.states)


def test_sweep_reports_emptied_contact_voxels():
    link = LinkVoxelizer(LINK_SHAPES["box"], 0.001, 0.0)
    vmap = VoxelMap.from_bounds([0, 0, 0], [0.1, 0.1, 0.1], 0.001)
    T = make_pose(np.eye(3), [0.05, 0.05, 0.05])
    ijk = inside_voxels(vmap.grid, link, T)
    vmap.set_states(ijk[:10], State.POSSIBLE_CONTACT)
    vmap.set_states(ijk[10:15], State.CONTACT)
    r = vmap.sweep(link, T)
    assert r.emptied == len(ijk)
    assert r.contact_emptied == 15
    assert vmap.sweep(link, T).emptied == 0  # idempotent


def test_sweep_grows_pools_and_stays_identical():
    """Many scattered updates overflow the initial pools; retries must not change results."""
    rng = np.random.default_rng(11)
    link = LinkVoxelizer(LINK_SHAPES["thin_box"], 0.002, 0.0)
    vmap = VoxelMap.from_bounds([0, 0, 0], [0.6, 0.6, 0.6], 0.002)
    ref = DenseReferenceMap(vmap.grid)
    for _ in range(60):
        T = random_pose(rng, 0.0, 0.6)
        assert vmap.sweep(link, T).emptied == ref.sweep(link, T)
    np.testing.assert_array_equal(vmap.dense(), ref.states)
    assert vmap.leaf_blocks > 64  # the initial leaf pool was outgrown


def test_box_kernel_matches_reference_with_nearly_level_axes():
    """Axes tilted 1e-6..1e-2 rad off level: the slab maths meets huge slopes there."""
    from robots.poses import rotation_about

    rng = np.random.default_rng(8)
    for margin in (0.0, 0.0005):
        link = LinkVoxelizer(LINK_SHAPES["box"], 0.001, margin)
        vmap = VoxelMap.from_bounds([0, 0, 0], [0.1, 0.1, 0.1], 0.001)
        ref = DenseReferenceMap(vmap.grid)
        rots = _axis_rotations()
        for _ in range(40):
            base = rots[rng.integers(len(rots))]
            tilt = 10.0 ** rng.uniform(-6, -2) * rng.choice([-1, 1])
            axis = rng.normal(size=3)
            R = rotation_about(axis / np.linalg.norm(axis), tilt) @ base
            p = np.round(rng.uniform(0.02, 0.08, 3), 3) + 0.0005 * rng.integers(0, 2, 3)
            T = make_pose(R, p)
            assert vmap.sweep(link, T).emptied == ref.sweep(link, T)
        np.testing.assert_array_equal(vmap.dense(), ref.states)


def test_block_cull_holds_every_voxel_its_block_column_empties():
    """sweep_box skips a block column when its widened slab reach misses it: never wrongly."""
    from explorer.map import kernels as K
    from explorer.map.kernels_ref import inside_voxels as ref_inside

    rng = np.random.default_rng(21)
    res = 0.001
    vmap = VoxelMap.from_bounds([0, 0, 0], [0.08, 0.08, 0.08], res)
    nz = vmap.grid.shape[2]
    origin = np.asarray(vmap.grid.origin, dtype=np.float64)
    checked = 0
    for name in ("box", "thin_box"):
        for margin in (0.0, 0.0007):
            link = LinkVoxelizer(LINK_SHAPES[name], res, margin)
            for _ in range(30):
                T = random_pose(rng, 0.0, 0.08)
                R, p = T[:3, :3], T[:3, 3]
                hs = K.box_shrunk_half_extents(R, link.params, link.inside_margin, res)
                if min(hs) < 0.0 or min(abs(R[2])) < 1e-3:
                    continue
                w = np.array([1.0 / (R[2, a] * res) for a in range(3)] + [1.0 / res])
                ext = np.abs(R) @ hs
                c0 = (p[2] - origin[2]) / res - 0.5
                ijk = ref_inside(vmap.grid, link, T)
                for bi, bj in {(int(i) >> 3, int(j) >> 3) for i, j, _ in ijk}:
                    k0, k1 = K._block_column_reach(
                        bi, bj, R, p, hs, w, origin, res, nz, c0, ext[2] + res, True
                    )
                    mine = ijk[((ijk[:, 0] >> 3) == bi) & ((ijk[:, 1] >> 3) == bj), 2]
                    assert k0 <= mine.min() and mine.max() <= k1
                    checked += 1
    assert checked > 100
