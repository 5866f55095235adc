"""How far can a contact set on a flat face narrow? The floor no motion can go under.

A set opened where the finger touches the plane z = 0 only loses a candidate voxel when the
voxel becomes Empty, and a voxel becomes Empty only when its whole cube lies inside the link
shrunk by the sweeper's margin. The finger rests on the simulated object's skin
(:data:`sim.world_options.OBJECT_SKIN`, 0.1 mm outside the true plane), so while it does, the
shrunk link stays above ``skin + margin`` and no cube reaching below that height can ever be
emptied; such a cube that touches the link when the set opens stays in the set whatever the
finger does next ("resting" below). Even if the finger sank by the whole penetration bound
(0.3 mm, the margin), the shrunk link would stay above the plane itself, so the cubes that
reach below the plane stay in any case ("favourable": the floor under every motion).

This script places the distal link (a 20 x 20 x 60 mm box) with a corner pointing straight
down, its three edges rising at 35 deg (the sharpest contact a box has, and a single point
on the plane), over many random alignments of the voxel grid, and prints the radius of that
group (the least, over its voxels, of the largest distance to another), both for the
sweeper's own candidate test (``LinkVoxelizer.touches``: the voxel's cube against the link
grown by the margin, along the link's axes) and for the exact distance between the cube and
the link (fcl). The radius rule (``EpisodeConfig.contact_radius``, 1.5 voxels) localizes a set
only when that radius is at most the rule's; any rule that guarantees the issue's 2 voxels of
contact error needs a radius of at most 2 - (sqrt(3) - 1) / 2 = 1.63 voxels. Pure geometry:
no simulator, no object truth.

Run: .venv/bin/python notebooks/results/issue15/contact-radius/floor.py [ALIGNMENTS]
"""

from __future__ import annotations

import sys

import fcl
import numpy as np

from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.voxel_map import Grid
from explorer.sweeping.contact_sets import eccentricities
from robots.poses import make_pose
from robots.shapes import Box
from sim.world_options import OBJECT_SKIN

HALF = np.array([0.01, 0.01, 0.03])  # the distal link's half sizes [m]
MARGIN = 0.0003  # the sweeper's margin without noise (explorer.runtime.episode)
#: the largest radius [voxels] of a rule whose Contact voxels are within 2 voxels of error
GUARANTEE_2 = 2.0 - (np.sqrt(3.0) - 1.0) / 2.0


def vertex_down() -> np.ndarray:
    """Rotation putting the link's (+x, +y, +z) corner straight down."""
    d = HALF / np.linalg.norm(HALF)
    down = np.array([0.0, 0.0, -1.0])
    v, c = np.cross(d, down), float(d @ down)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + K + K @ K * ((1 - c) / float(v @ v))


def placed(R: np.ndarray, rho: float) -> np.ndarray:
    """Pose of rotation ``R`` whose link, edges rounded by ``rho``, rests on the skin."""
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * (HALF - rho)
    low = corners @ R.T
    p = -low[np.argmin(low[:, 2])]
    p[2] += rho + OBJECT_SKIN
    return make_pose(R, p)


def radii(T: np.ndarray, rho: float, voxel: float, offset: np.ndarray, below: float
          ) -> tuple[float, float]:
    """(test, exact) radius [voxels] of the cubes reaching under ``below`` [m] that touch."""
    n = round(0.06 / voxel)
    grid = Grid(tuple((np.array([-0.03, -0.03, -0.01]) + offset).tolist()), voxel, (n, n, n))
    c = grid.centers(np.argwhere(np.ones(grid.shape, bool)))
    c = c[c[:, 2] - 0.5 * voxel < below]
    link = LinkVoxelizer(Box(tuple(2 * HALF)), voxel, MARGIN)
    test = link.touches(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]), c)
    core = fcl.CollisionObject(fcl.Box(*(2 * (HALF - rho))), fcl.Transform(T[:3, :3], T[:3, 3]))
    exact = np.zeros(len(c), bool)
    for i in np.flatnonzero(test):  # the test is a superset of the exact one
        cube = fcl.CollisionObject(fcl.Box(voxel, voxel, voxel), fcl.Transform(np.eye(3), c[i]))
        r = fcl.DistanceResult()
        fcl.distance(core, cube, fcl.DistanceRequest(), r)
        exact[i] = r.min_distance <= rho + MARGIN
    return tuple(float(eccentricities(c[s]).min()) / voxel for s in (test, exact))  # type: ignore[return-value]


def main(alignments: int = 60) -> None:
    """Print the table over ``alignments`` grid alignments per row."""
    R = vertex_down()
    print(f"corner straight down on a plane, {alignments} random grid alignments each, "
          f"margin {1000 * MARGIN:.1f} mm; radius in voxels (min / median / max), and the "
          f"share of alignments within 1.5 voxels (the default rule) and {GUARANTEE_2:.2f} "
          "(any rule guaranteeing 2 voxels of error)\n")
    print("| voxel [mm] | finger edges | cubes kept | test radius | exact radius "
          "| exact <= 1.5 | exact <= 1.63 |")
    print("|---|---|---|---|---|---|---|")
    for voxel in (0.001, 0.002):
        for rho, finger in ((0.001, "rounded 1 mm (shipped)"), (0.0, "sharp")):
            T = placed(R, rho)
            for below, kept in ((OBJECT_SKIN + MARGIN, "resting"), (0.0, "favourable")):
                rng = np.random.default_rng(1)
                r = np.array([radii(T, rho, voxel, rng.uniform(0.0, voxel, 3), below)
                              for _ in range(alignments)])
                t, e = r[:, 0], r[:, 1]
                print(f"| {1000 * voxel:.0f} | {finger} | {kept} "
                      f"| {t.min():.2f} / {np.median(t):.2f} / {t.max():.2f} "
                      f"| {e.min():.2f} / {np.median(e):.2f} / {e.max():.2f} "
                      f"| {np.mean(e <= 1.5 + 1e-9):.2f} | {np.mean(e <= GUARANTEE_2):.2f} |")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 60)
