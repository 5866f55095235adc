"""The grasp report: ``grasps.json`` (candidates, best first) and ``grasps.png`` (two views)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from explorer.grasping.candidates import GraspCandidate
from explorer.grasping.surface import read_map
from explorer.io.map_io import atomic_write
from explorer.map.voxel_map import VoxelMap


def write_grasps(
    cands: Sequence[GraspCandidate],
    out_dir: str | Path,
    source: str | Path | VoxelMap | None = None,
) -> tuple[Path, Path]:
    """Write ``grasps.json`` (list, best first) and ``grasps.png`` into ``out_dir``.

    ``source`` (the map) draws the contact voxels behind the grasps.
    Returns the two paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jpath = out / "grasps.json"
    text = json.dumps([c.to_json() for c in cands], indent=1).encode()
    atomic_write(jpath, lambda f: f.write(text))
    ppath = out / "grasps.png"
    vmap = None
    if isinstance(source, VoxelMap):
        vmap = source
    elif source is not None:
        vmap = read_map(source)[0]
    _draw(cands, ppath, vmap)
    return jpath, ppath


def _draw(cands: Sequence[GraspCandidate], path: Path, vmap: VoxelMap | None) -> None:
    """Top (x-y) and side (x-z) views: contact voxels, and each grasp's jaws and approach."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 5))
    views = ((0, 1, "top view", "y [m]"), (0, 2, "side view", "z [m]"))
    contact = np.empty((0, 3))
    if vmap is not None:
        from explorer.map.voxel_map import State

        ijk = vmap.voxels_in_state(State.CONTACT)
        contact = vmap.grid.centers(ijk) if len(ijk) else contact
    for ax, (a, b, title, ylabel) in zip(axes, views, strict=True):
        if len(contact):
            ax.scatter(contact[:, a], contact[:, b], s=1, c="0.6", label="Contact voxels")
        for rank, c in reversed(list(enumerate(cands[:10]))):
            p = np.asarray(c.position)
            y = np.asarray(c.closing) * c.width / 2
            z = np.asarray(c.approach) * 0.04
            color = plt.cm.viridis(rank / 10)
            ax.plot([p[a] - y[a], p[a] + y[a]], [p[b] - y[b], p[b] + y[b]], "-o", c=color,
                    ms=3, lw=2 if rank == 0 else 1)
            ax.annotate("", (p[a], p[b]), (p[a] - z[a], p[b] - z[b]),
                        arrowprops={"arrowstyle": "->", "color": color})
            ax.update_datalim([(p[a] - z[a], p[b] - z[b])])  # keep the arrow's tail in view
            ax.text(p[a], p[b], str(rank + 1), fontsize=7)
        ax.autoscale_view()
        ax.set_title(title)
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylabel)
        ax.set_aspect("equal", adjustable="datalim")
    fig.suptitle(f"{len(cands)} grasp candidates (jaws at open width; arrows: approach)"
                 if cands else "no grasp candidates")
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
