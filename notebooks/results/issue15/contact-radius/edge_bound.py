"""The most ``coverage_5mm`` the default box allows when its faces cannot be localized.

``floor.py`` shows that at 1 mm voxels no contact on a flat face narrows to a group the
radius rule (or any rule that guarantees 2 voxels of contact error) localizes. Contacts at
or near the box's edges still can. This script paints Contact every voxel that holds one of
the box's edges above the table (its four top edges and four vertical ones), and then also
every voxel within 1.5, 3 and 4.5 mm of those (contacts localized up to 3 mm from an edge,
and the 1.5-voxel rule's spread around them), and prints the checker's ``coverage_5mm`` of
each such map against the true box (:func:`explorer.evaluation.metrics.coverage_within`).
It is an upper bound on what any motion can reach with such a rule: every point of a face
farther than that from the edges has no Contact voxel within 5 mm.

Ground truth by design (it is a bound, not an agent). The default object is
``explorer run``'s (``parse_object("box")``, its standing pose).

Run: .venv/bin/python notebooks/results/issue15/contact-radius/edge_bound.py
"""

from __future__ import annotations

import numpy as np

from explorer.evaluation.metrics import coverage_within
from explorer.evaluation.solids import Solid
from explorer.map.voxel_map import Grid, State, VoxelMap
from planners.edt import distance_to_mask
from robots.poses import make_pose
from robots.shapes import Box

SIZE = np.array([0.06, 0.04, 0.08])  # explorer run's default box [m] (episode.json's object)
CENTRE = np.array([0.5, 0.0, 0.04])  # standing on the table at x = 0.5 m
VOXEL = 0.001


def main() -> None:
    """Print coverage_5mm of the edge-only maps."""
    obj = Solid(Box(tuple(SIZE.tolist())), make_pose(np.eye(3), CENTRE), "box")
    lo, hi = CENTRE - SIZE / 2, CENTRE + SIZE / 2
    grid = Grid.from_bounds(lo - 0.02, hi + 0.02, VOXEL)
    t = np.linspace(0.0, 1.0, 4000)
    edges = []
    for y in (lo[1], hi[1]):  # top edges along x
        edges.append(np.c_[lo[0] + t * (hi[0] - lo[0]), np.full_like(t, y), np.full_like(t, hi[2])])
    for x in (lo[0], hi[0]):  # top edges along y
        edges.append(np.c_[np.full_like(t, x), lo[1] + t * (hi[1] - lo[1]), np.full_like(t, hi[2])])
    for x in (lo[0], hi[0]):  # vertical edges
        for y in (lo[1], hi[1]):
            edges.append(np.c_[np.full_like(t, x), np.full_like(t, y), lo[2] + t * (hi[2] - lo[2])])
    ijk = np.unique(grid.index_of(np.vstack(edges)), axis=0)
    mask = np.zeros(grid.shape, bool)
    mask[tuple(ijk.T)] = True
    D = distance_to_mask(mask, VOXEL)
    print(f"default box {SIZE * 1000} mm, {VOXEL * 1000:.0f} mm voxels, "
          f"{len(ijk)} voxels on its edges above the table\n")
    print("| Contact voxels | count | coverage_5mm |")
    print("|---|---|---|")
    for grow in (0.0, 0.0015, 0.003, 0.0045):
        sel = np.argwhere(D <= grow + 1e-9)
        vmap = VoxelMap(grid)
        vmap.set_states(sel, np.full(len(sel), State.CONTACT, np.uint8))
        cov = coverage_within(vmap, obj, (State.CONTACT,))
        what = "the edges' voxels" if grow == 0 else f"within {1000 * grow:.1f} mm of them"
        print(f"| {what} | {len(sel)} | {cov:.3f} |")


if __name__ == "__main__":
    main()
