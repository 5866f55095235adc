"""Soundness cube by cube: the exact primitive tests agree with the solid's distance function."""

import numpy as np
import pytest

from explorer.evaluation.solids import Solid
from explorer.evaluation.soundness import (
    CUBE_TOLERANCE,
    cube_soundness_violations,
    cubes_meet_exactly,
    soundness_violations,
)
from explorer.map.voxel_map import State, VoxelMap
from robots.poses import make_pose, rotation_about
from robots.shapes import Box, Cylinder, Sphere, l_block

RES = 0.001
SOLIDS = {
    "box": Box((0.03, 0.02, 0.04)),
    "sphere": Sphere(0.015),
    "cylinder": Cylinder(0.012, 0.03),
}


def _placed(shape, yaw=0.4):
    return Solid(shape, make_pose(rotation_about([0, 0, 1.0], yaw), [0.01, -0.005, 0.02]))


@pytest.mark.parametrize("name", sorted(SOLIDS))
def test_the_exact_test_agrees_with_the_distance_function_on_random_cubes(name):
    """Min of the signed distance over a dense grid in each cube brackets the true minimum.

    The signed distance is 1-Lipschitz, so the minimum over the whole cube lies within the
    grid's half diagonal below the grid's minimum: where that settles the question, the
    exact test must answer the same.
    """
    solid = _placed(SOLIDS[name])
    rng = np.random.default_rng(11)
    centres = solid.pose[:3, 3] + rng.uniform(-0.03, 0.03, (3000, 3))
    h = 0.5 * RES
    meet = cubes_meet_exactly(centres, h, solid, CUBE_TOLERANCE)
    assert meet is not None
    g = np.linspace(-h, h, 11)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    slack = np.sqrt(3) * (g[1] - g[0]) / 2
    lowest = solid.signed_distance((centres[:, None] + grid[None]).reshape(-1, 3)).reshape(
        len(centres), -1).min(axis=1)
    surely_in = lowest < -CUBE_TOLERANCE
    surely_out = lowest - slack > -CUBE_TOLERANCE
    assert np.all(meet[surely_in]) and not np.any(meet[surely_out])
    assert surely_in.sum() > 50 and surely_out.sum() > 50  # both outcomes are exercised
    near_surface = (np.abs(lowest) < RES) & (surely_in | surely_out)
    assert near_surface.sum() > 20  # and cubes near the surface, where it matters


def _one_voxel(overlap):
    """A map whose one Empty voxel's cube reaches ``overlap`` [m] into the +x face of a box."""
    vmap = VoxelMap.from_bounds([-0.03, -0.03, 0.0], [0.03, 0.03, 0.05], RES)
    box = Solid(Box((0.04, 0.04, 0.04)), make_pose(None, [0.0, 0.0, 0.02]))
    g = vmap.grid
    # the voxel whose lower x face is at x = 0.021: move the box so its face is `overlap` past
    ijk = g.index_of([[0.0215, 0.0, 0.02]])
    face = g.centers(ijk)[0, 0] - 0.5 * RES
    shifted = Solid(box.shape, make_pose(None, [face + overlap - 0.02, 0.0, 0.02]))
    vmap.set_states(ijk, State.EMPTY)
    return vmap, shifted


@pytest.mark.parametrize(("overlap", "violations"), [(0.0001, 1), (0.00004, 0), (-0.0001, 0)])
def test_an_empty_cube_the_object_reaches_into_is_a_violation_its_centre_is_not(overlap,
                                                                                violations):
    vmap, box = _one_voxel(overlap)
    assert cube_soundness_violations(vmap, [box]) == violations
    assert soundness_violations(vmap, [box]) == 0  # the centre stays outside


def test_meshes_are_checked_by_sampling_and_agree_with_the_exact_box():
    """An L-block mesh is sampled; on its flat +x face it finds what the box test finds."""
    mesh = l_block()  # the +x face: x = 0.03, y in [-0.03, -0.005], the whole height
    lo, hi = mesh.local_bounds()
    vmap = VoxelMap.from_bounds([-0.06, -0.06, 0.0], [0.08, 0.08, 0.1], RES)
    g = vmap.grid
    zs = np.arange(0.03, 0.05, RES)
    for reach, expected in ((0.0002, len(zs)), (0.00002, 0)):
        ijk = g.index_of([[0.0405, -0.02, z] for z in zs])  # a column of voxels
        face = g.centers(ijk)[0, 0] - 0.5 * RES + reach  # the face `reach` into their cubes
        solid = Solid(mesh, make_pose(None, [face - hi[0], 0.0, -lo[2]]))
        box = Solid(Box((0.001, 0.02, 0.06)), make_pose(None, [face - 0.0005, -0.02, 0.04]))
        empty = VoxelMap(g)
        empty.set_states(ijk, State.EMPTY)
        assert cube_soundness_violations(empty, [solid]) == expected
        assert cube_soundness_violations(empty, [box]) == expected  # the exact test agrees
        assert soundness_violations(empty, [solid]) == 0  # no centre is inside
