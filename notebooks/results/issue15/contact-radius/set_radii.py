"""How far an episode's contact sets narrowed: each set's radius, in voxels.

The radius of a set is the least, over its voxels, of the largest distance to another (the
radius rule localizes a set once it is at most ``EpisodeConfig.contact_radius``). Reads only
``map.npz`` (no ground truth).

Run: .venv/bin/python notebooks/results/issue15/contact-radius/set_radii.py EPISODE_DIR [...]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from explorer.io.map_io import load_map, sets_from_arrays
from explorer.sweeping.contact_sets import eccentricities


def main(folders: list[str]) -> None:
    """Print one line per episode: the sets' radii and how many are within 2, 3 and 4 voxels."""
    print("| episode | sets | radius min / p10 / median [voxels] | voxels per set (median) "
          "| <= 2 | <= 3 | <= 4 |")
    print("|---|---|---|---|---|---|---|")
    for folder in folders:
        vmap, a = load_map(Path(folder) / "map.npz")
        g = vmap.grid
        r, n = [], []
        for s in sets_from_arrays(a):
            r.append(float(eccentricities(g.centers(g.unlinear(np.asarray(s.voxels)))).min())
                     / g.resolution)
            n.append(s.size)
        ra = np.array(r)
        print(f"| {Path(folder).name} | {len(ra)} | {ra.min():.2f} / {np.percentile(ra, 10):.2f} / "
              f"{np.median(ra):.2f} | {int(np.median(n))} | {(ra <= 2).sum()} | {(ra <= 3).sum()} "
              f"| {(ra <= 4).sum()} |")


if __name__ == "__main__":
    main(sys.argv[1:])
