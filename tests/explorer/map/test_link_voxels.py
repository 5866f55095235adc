"""Link voxel predicates are conservative in the right direction."""

import numpy as np
import pytest

from explorer.exceptions import InvalidInputError
from explorer.map.link_voxels import LinkVoxelizer
from robots.poses import random_rotation
from tests.explorer.helpers import LINK_SHAPES

RES = 0.001
# offsets of 27 probe points (centre, faces, edges, corners) and a denser 5^3 lattice
PROBES = np.array(np.meshgrid(*[np.linspace(-0.5, 0.5, 5)] * 3)).reshape(3, -1).T


@pytest.mark.parametrize("name", sorted(LINK_SHAPES))
def test_inside_voxels_lie_wholly_in_the_shrunk_link(name):
    rng = np.random.default_rng(5)
    shape = LINK_SHAPES[name]
    margin = 0.0004
    link = LinkVoxelizer(shape, RES, margin)
    R = random_rotation(rng)
    p = np.array([0.0003, -0.0002, 0.0001])
    r = shape.bounding_radius + 0.002
    centers = rng.uniform(-r, r, (6000, 3))
    inside = link.inside(R, p, centers)
    assert inside.sum() > 100
    probes = (centers[inside][:, None, :] + PROBES[None] * RES).reshape(-1, 3)
    local = (probes - p) @ R
    assert np.all(shape.signed_distance(local) <= -margin + 1e-12)


@pytest.mark.parametrize("name", sorted(LINK_SHAPES))
def test_touches_covers_every_voxel_meeting_the_margin_shell(name):
    rng = np.random.default_rng(6)
    shape = LINK_SHAPES[name]
    margin = 0.0004
    link = LinkVoxelizer(shape, RES, margin)
    R = random_rotation(rng)
    p = np.zeros(3)
    r = shape.bounding_radius + 0.002
    centers = rng.uniform(-r, r, (6000, 3))
    probes = (centers[:, None, :] + PROBES[None] * RES).reshape(-1, 3)
    sd = shape.signed_distance((probes - p) @ R).reshape(len(centers), -1)
    meets_shell = np.any(np.abs(sd) <= margin, axis=1)
    assert meets_shell.sum() > 50
    touches = link.touches(R, p, centers)
    assert np.all(touches[meets_shell])
    assert not np.any(touches & link.inside(R, p, centers))


def test_bad_resolution_and_margin_are_refused():
    for res in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(InvalidInputError, match="resolution"):
            LinkVoxelizer(LINK_SHAPES["box"], res, 0.0)
    for m in (-0.001, float("nan")):
        with pytest.raises(InvalidInputError, match="margin"):
            LinkVoxelizer(LINK_SHAPES["box"], RES, m)
