"""How far can a contact set on a flat face narrow? The floor no motion can go under.

A set opened where the finger touches the plane z = 0 keeps, whatever the finger does
next, every voxel whose cube straddles the plane and comes within the sweeper's margin of
the link: the finger never enters the object, so no such voxel can become Empty. This
script places the distal link (a 20 x 20 x 60 mm box with rounded edges) on the plane in
the poses that touch it at the smallest patch, and prints how many straddling voxels
touch it and the radius of that group (the least, over its voxels, of the largest
distance to another), both for the sweeper's own candidate test
(``LinkVoxelizer.touches``: the voxel's cube against the link grown by the margin, along
the link's axes) and for the exact distance between the cube and the rounded link (fcl).
The radius rule (``EpisodeConfig.contact_radius``) localizes a set only when that radius
is at most the rule's. Pure geometry: no simulator, no object truth.

Run: .venv/bin/python notebooks/results/issue15/contact-radius/floor.py
"""

from __future__ import annotations

import fcl
import numpy as np

from explorer.map.link_voxels import LinkVoxelizer
from explorer.map.voxel_map import Grid
from explorer.sweeping.contact_sets import eccentricities
from robots.poses import make_pose, rotation_about
from robots.shapes import Box
from sim.world_options import OBJECT_SKIN

HALF = np.array([0.01, 0.01, 0.03])  # the distal link's half sizes [m]
VOXEL = 0.001
#: the grid's z origin is not a whole number of voxels from the plane (no lucky alignment)
GRID = Grid((-0.04, -0.04, -0.00537), VOXEL, (80, 80, 60))


def vertex_down(yaw: float = 0.0) -> np.ndarray:
    """The link's (+x, +y, +z) corner straight down: its three edges 35 deg over the plane."""
    d = HALF / np.linalg.norm(HALF)
    down = np.array([0.0, 0.0, -1.0])
    v, c = np.cross(d, down), float(d @ down)
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    R = np.eye(3) + K + K @ K * ((1 - c) / float(v @ v))
    return rotation_about([0, 0, 1], yaw) @ R


def tip_edge_down(tilt: float) -> np.ndarray:
    """Finger pointing down, tilted by ``tilt`` [rad] about y: a tip edge lowest."""
    return rotation_about([0, 1, 0], tilt) @ rotation_about([1, 0, 0], np.pi)


def placed(R: np.ndarray, rho: float) -> np.ndarray:
    """Pose of rotation ``R`` whose rounded link rests on the simulated object's skin.

    The skin (:data:`sim.world_options.OBJECT_SKIN`, 0.1 mm) is where the simulator's
    collision surface lies, outside the true plane z = 0.
    """
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T * (HALF - rho)
    low = corners @ R.T
    p = np.array([0.0003, -0.0004, 0.0]) - low[np.argmin(low[:, 2])]
    p[2] += rho + OBJECT_SKIN
    return make_pose(R, p)


def floor(R: np.ndarray, rho: float, margin: float) -> tuple[int, float, int, float]:
    """(count, radius [mm]) of the straddling voxels touching the link: test, then exact."""
    T = placed(R, rho)
    ijk = np.argwhere(np.ones(GRID.shape, bool))
    c = GRID.centers(ijk)
    c = c[(np.abs(c[:, 2]) < 0.5 * VOXEL) & (np.linalg.norm(c[:, :2] - T[:2, 3], axis=1) < 0.06)]
    link = LinkVoxelizer(Box(tuple(2 * HALF)), VOXEL, margin)
    test = link.touches(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]), c)
    core = fcl.CollisionObject(fcl.Box(*(2 * (HALF - rho))), fcl.Transform(T[:3, :3], T[:3, 3]))
    exact = np.zeros(len(c), bool)
    for i in np.flatnonzero(test):  # the test is a superset of the exact one
        cube = fcl.CollisionObject(fcl.Box(VOXEL, VOXEL, VOXEL), fcl.Transform(np.eye(3), c[i]))
        r = fcl.DistanceResult()
        fcl.distance(core, cube, fcl.DistanceRequest(), r)
        exact[i] = r.min_distance <= rho + margin
    out = []
    for sel in (test, exact):
        out += [int(sel.sum()), 1000 * float(eccentricities(c[sel]).min()) if sel.any() else 0.0]
    return out[0], out[1], out[2], out[3]


def main() -> None:
    rows = [
        ("vertex down", vertex_down(), 0.001, 0.0003),
        ("vertex down, yawed 0.4 rad", vertex_down(0.4), 0.001, 0.0003),
        ("tip edge down, 0.9 rad (planned's top strokes)", tip_edge_down(0.9), 0.001, 0.0003),
        ("vertex down, edges rounded 0.2 mm", vertex_down(), 0.0002, 0.0003),
        ("vertex down, sharp edges", vertex_down(), 0.0, 0.0003),
        ("vertex down, sharp edges, margin 0.1 mm", vertex_down(), 0.0, 0.0001),
    ]
    print("| pose | edge radius [mm] | margin [mm] | voxels (test) | radius [mm] (test) "
          "| voxels (exact) | radius [mm] (exact) |")
    print("|---|---|---|---|---|---|---|")
    for name, R, rho, m in rows:
        n0, r0, n1, r1 = floor(R, rho, m)
        print(f"| {name} | {1000 * rho:.1f} | {1000 * m:.1f} | {n0} | {r0:.2f} | {n1} | {r1:.2f} |")


if __name__ == "__main__":
    main()
