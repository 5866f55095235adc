"""A link whose edges are rounded (the simulated finger is) empties only voxels inside it."""

from __future__ import annotations

import numpy as np
import pytest

from explorer.map.voxel_map import State, VoxelMap
from explorer.sweeping.sweeper import Sweeper, SweeperOptions
from robots.poses import make_pose, rotation_about
from robots.shapes import Box

SIZE = (0.02, 0.02, 0.06)
MARGIN, RHO, RES = 0.0002, 0.001, 0.001


def _worst_excess(edge_radius: float, seed: int) -> float:
    """How far [m] the emptied cubes reach out of the rounded box shrunk by the margin."""
    rng = np.random.default_rng(seed)
    vmap = VoxelMap.from_bounds(np.full(3, -0.05), np.full(3, 0.05), RES)
    sw = Sweeper(vmap, {"l": Box(SIZE)}, ["l"],
                 SweeperOptions(margin=MARGIN, edge_radius=edge_radius))
    axis = rng.normal(size=3)
    T = make_pose(rotation_about(axis / np.linalg.norm(axis), rng.uniform(0, np.pi)),
                  rng.uniform(-0.003, 0.003, 3))
    sw.update({"l": T}, False)
    ijk = vmap.voxels_in_state(State.EMPTY)
    assert len(ijk) > 1000
    c = vmap.grid.centers(ijk)
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * RES / 2
    pts = (c[:, None, :] + corners[None]).reshape(-1, 3)
    local = (pts - T[:3, 3]) @ T[:3, :3]
    inner = 0.5 * np.asarray(SIZE) - RHO
    out = np.linalg.norm(np.maximum(np.abs(local) - inner, 0.0), axis=1) - (RHO - MARGIN)
    return float(out.max())


@pytest.mark.parametrize("seed", range(5))
def test_every_emptied_cube_lies_inside_the_rounded_link(seed: int) -> None:
    assert _worst_excess(RHO, seed) <= 1e-12


def test_a_sharp_model_of_the_rounded_link_would_empty_outside_it() -> None:
    # the check above can fail: the sharp box reaches out of the rounded one at its edges
    assert max(_worst_excess(0.0, seed) for seed in range(5)) > 1e-4
