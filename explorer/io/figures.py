"""Pictures of a map (``map.png``), in the manner of the paper's Fig. 5.

Voxels are drawn by state — Unexplored light grey, Empty white, PossibleContact
orange — and Contact voxels by the extent of their contact set (a colour bar in
[mm]); a 3-D map is shown as projections from above and from the side: a
column shows Contact if it holds any, else PossibleContact, else a grey that
lightens with the fraction of it that is Empty (white: all Empty). A one-layer
map is shown as it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from explorer.io.map_io import atomic_write
from explorer.map.voxel_map import State, VoxelMap
from explorer.sweeping.contact_sets import ContactSet, SetStatus

_STATE_RGB = {
    State.UNEXPLORED: (0.62, 0.62, 0.62),
    State.EMPTY: (1.0, 1.0, 1.0),
    State.POSSIBLE_CONTACT: (0.98, 0.6, 0.2),
}


def contact_extent_mm(vmap: VoxelMap, sets: Sequence[ContactSet]) -> dict[int, float]:
    """Linear key -> extent [mm] of the smallest localized set holding that voxel."""
    out: dict[int, float] = {}
    for s in sets:
        if s.status is not SetStatus.LOCALIZED or s.span is None:
            continue
        span = 1000.0 * s.span
        for key in s.voxels.tolist():
            if span < out.get(key, np.inf):
                out[key] = span
    return out


def _project(
    states: NDArray[np.uint8], extent: NDArray[np.float64], axis: int
) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """Per column: Empty fraction, any PossibleContact, any Contact, least Contact extent."""
    empty = (states == State.EMPTY).mean(axis=axis)
    possible = (states == State.POSSIBLE_CONTACT).any(axis=axis)
    contact = (states == State.CONTACT).any(axis=axis)
    ext = np.where(states == State.CONTACT, extent, np.inf).min(axis=axis)
    return empty, possible, contact, ext


def _rgba(
    empty: NDArray, possible: NDArray, contact: NDArray, ext: NDArray, vmax: float
) -> NDArray:
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    grey = _STATE_RGB[State.UNEXPLORED][0]
    level = grey + (1.0 - grey) * empty  # light grey (unexplored) to white (all Empty)
    img = np.stack([level, level, level, np.ones_like(level)], axis=-1)
    img[possible] = (*_STATE_RGB[State.POSSIBLE_CONTACT], 1.0)
    img[contact] = cmap(np.clip(np.nan_to_num(ext[contact], posinf=vmax) / vmax, 0.0, 1.0))
    return img


def plot_map(vmap: VoxelMap, sets: Sequence[ContactSet], path: str | Path, title: str = "") -> Path:
    """Draw ``vmap`` to a PNG at ``path`` (written atomically)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    g = vmap.grid
    lo, hi = np.zeros(3, np.int64), np.asarray(g.shape, dtype=np.int64)
    bounds = vmap.explored_bounds()
    if np.prod(hi) > 64_000_000 and bounds is not None:  # too large to draw whole
        lo, hi = bounds
    states = vmap.dense(lo, hi)
    extent = np.full(states.shape, np.inf)
    for key, mm in contact_extent_mm(vmap, sets).items():
        ijk = g.unlinear(np.array([key]))[0] - lo
        extent[tuple(ijk)] = mm
    finite = extent[np.isfinite(extent)]
    vmax = max(float(finite.max()) if finite.size else 1.0, 1.0)
    o = g.origin_array * 1000.0 + lo * g.resolution * 1000.0
    size = np.asarray(states.shape) * g.resolution * 1000.0
    views = (
        [("from above (x-y)", 2, (0, 1))]
        if g.shape[2] == 1
        else [("from above (x-y)", 2, (0, 1)), ("from the side (x-z)", 1, (0, 2))]
    )
    fig, axes = plt.subplots(
        1, len(views), figsize=(5.5 * len(views) + 1.5, 5.5), squeeze=False, layout="constrained"
    )
    for ax, (name, axis, (a, b)) in zip(axes[0], views, strict=True):
        ax.imshow(
            np.transpose(_rgba(*_project(states, extent, axis), vmax=vmax), (1, 0, 2)),
            origin="lower",
            extent=(o[a], o[a] + size[a], o[b], o[b] + size[b]),
            interpolation="nearest",
        )
        ax.set_xlabel(f"{'xyz'[a]} [mm]")
        ax.set_ylabel(f"{'xyz'[b]} [mm]")
        ax.set_title(name)
    sm = plt.cm.ScalarMappable(cmap="viridis", norm=plt.Normalize(0.0, vmax))
    fig.colorbar(sm, ax=axes[0].tolist(), label="Contact: extent of its contact set [mm]")
    handles = [
        Patch(facecolor=rgb, edgecolor="k", label=st.name.replace("_", " ").title())
        for st, rgb in _STATE_RGB.items()
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=3, frameon=False)
    fig.suptitle(title)
    p = Path(path)
    atomic_write(p, lambda f: fig.savefig(f, format="png", dpi=110))
    plt.close(fig)
    return p
