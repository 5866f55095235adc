"""Where a map's Contact voxels lie off the true surface (analysis; reads ground truth).

For each Contact voxel of an episode's ``map.npz``, the paper's error (distance from its
centre to the nearest true surface, minus half a voxel) and the nearest surface point
(the nearest of 50 000 area-uniform samples of the true mesh). A voxel over the
error bound whose nearest surface point has, within 2 mm, a sample whose normal turns
more than 30 deg from its own lies beside an edge or a corner (a face's plane carried
past the face's end: an "overhang"); any other lies off a face (a tilted or lifted
sheet on a smooth or gently curved part).

    python offsurface.py EPISODE_DIR [EPISODE_DIR ...] [--plot OUT.png]

Prints one JSON line per episode. Metrics only: nothing here is what the agent knows.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import trimesh

from explorer.evaluation.solids import placed_solid, surface_distance, table_solid, world_mesh
from explorer.io.map_io import load_map
from explorer.map.voxel_map import State

BOUND_MM = 2.0  # the max contact error, 2 voxels of 1 mm
EDGE_MM = 2.0  # radius about a nearest surface point searched for a turn of the surface
EDGE_DEG = 30.0  # a turn of the normal by more than this is an edge or a corner


def analyse(episode: Path) -> tuple[dict[str, object], np.ndarray, np.ndarray]:
    """The episode's row, its Contact voxels' centres [m] and their errors [mm]."""
    ep = json.loads((episode / "episode.json").read_text())
    vmap, _ = load_map(episode / "map.npz")
    solid = placed_solid(ep["object"])
    table = table_solid()
    res = vmap.resolution
    c = vmap.grid.centers(vmap.voxels_in_state(State.CONTACT))
    err = 1000.0 * np.maximum(surface_distance([solid, table], c) - 0.5 * res, 0.0)
    bad = err > BOUND_MM
    mesh = world_mesh(solid)
    pts, tri = trimesh.sample.sample_surface(mesh, 50_000, seed=0)
    k = np.concatenate([np.argmin(((q[:, None, :] - pts[None]) ** 2).sum(axis=2), axis=1)
                        for q in np.array_split(c[bad], max(1, int(bad.sum()) // 64))])
    # beside an edge: within EDGE_MM of the nearest surface point, the surface turns
    # (some sample's normal is more than EDGE_DEG off that point's)
    n = mesh.face_normals[tri]
    beside = np.zeros(len(k), dtype=bool)
    for i, j in enumerate(k):
        near = np.sum((pts - pts[j]) ** 2, axis=1) <= (EDGE_MM / 1000.0) ** 2
        beside[i] = bool(np.min(n[near] @ n[j]) < np.cos(np.radians(EDGE_DEG)))
    row = {
        "episode": episode.name, "object": ep["config"]["object"].get("kind"),
        "contact_voxels": int(len(c)), "over_bound": int(bad.sum()),
        "over_bound_fraction": round(float(bad.mean()), 4) if len(c) else None,
        "beside_edge": int(beside.sum()), "off_face": int((~beside).sum()),
        "error_max_mm": round(float(err.max()), 2) if len(c) else None,
        "error_p95_mm": round(float(np.percentile(err, 95)), 2) if len(c) else None,
    }
    return row, c, err


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("episodes", nargs="+", type=Path)
    ap.add_argument("--plot", type=Path, default=None)
    a = ap.parse_args()
    figs = []
    for e in a.episodes:
        row, c, err = analyse(e)
        print(json.dumps(row))
        figs.append((e.name, c, err))
    if a.plot is not None:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(len(figs), 3, figsize=(15, 5 * len(figs)), squeeze=False)
        for row_axes, (name, c, err) in zip(axes, figs):
            mm = 1000.0 * c
            ok = err <= BOUND_MM
            for ax, (i, j) in zip(row_axes, ((0, 1), (0, 2), (1, 2))):
                ax.scatter(mm[ok, i], mm[ok, j], s=1, c="tab:green", alpha=0.15)
                sc = ax.scatter(mm[~ok, i], mm[~ok, j], s=2, c=err[~ok], cmap="autumn_r",
                                vmin=BOUND_MM, vmax=15.0)
                ax.set_aspect("equal")
                ax.set_xlabel("xyz"[i] + " [mm]")
                ax.set_ylabel("xyz"[j] + " [mm]")
                ax.set_title(f"{name}: Contact voxels, error > {BOUND_MM:g} mm coloured")
            fig.colorbar(sc, ax=row_axes[-1], label="error [mm]")
        fig.savefig(a.plot, dpi=60, bbox_inches="tight")


if __name__ == "__main__":
    main()
