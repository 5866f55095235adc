"""``explorer reproduce jentoft2011``: the paper's planar experiment (section IV, Fig. 5).

A block of 60 x 40 mm cross-section and a cylinder of 50 mm diameter, both
160 mm tall, stand on the table in front of the robot. The map is one layer of
1 mm voxels in the horizontal plane 120 mm above the table (a quadtree: its
leaves are the paper's "nodes"); the finger is held horizontal in that plane
and stroked and rolled across the surfaces by
:class:`explorer.strategies.planar.PlanarStrokeStrategy`; contact is a 15 deg
deflection; contact sets of at most 40 mm extent are localized.

For each object the run writes ``DIR/<object>/episode.json`` and
``DIR/<object>/map.npz``, and beside them ``DIR/table.json`` (the paper's
figures and ours side by side, with the line-intersection baseline of section
V-B on the same recorded finger data) and ``DIR/fig5.png``. Every figure of
ours is computed from the exported map with :func:`explorer.evaluation.metrics.map_metrics`
against the true geometry; nothing is taken from a formula.
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explorer.evaluation.episodes import EpisodeResult, run_episode, write_episode
from explorer.evaluation.intersection import (
    baseline_figures,
    estimate_errors,
    face_lines,
    intersection_estimates,
)
from explorer.evaluation.solids import Solid, placed_solid
from explorer.exceptions import InvalidInputError
from explorer.io.map_io import atomic_write, save_map
from explorer.map.voxel_map import State
from explorer.runtime.config import EpisodeConfig
from explorer.sweeping.contact_sets import SetStatus

#: Height [m] of the map's plane above the table.
PLANE_Z = 0.12
#: Where the objects stand [m] (the DESIGN.md default placement).
POSITION = (0.5, 0.0)
#: Margin [m] of the target volume around the object's cross-section.
TARGET_MARGIN = 0.04
STRATEGY = "explorer.strategies.planar:PlanarStrokeStrategy"

#: The objects of the experiment: name -> (object spec, guide for the strategy).
OBJECTS: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "block": (
        {"kind": "box", "size": [0.06, 0.04, 0.16], "position": list(POSITION)},
        {"kind": "rectangle", "center": list(POSITION), "size": [0.06, 0.04], "height": 0.16},
    ),
    "cylinder": (
        {"kind": "cylinder", "radius": 0.025, "height": 0.16, "position": list(POSITION)},
        {"kind": "circle", "center": list(POSITION), "radius": 0.025, "height": 0.16},
    ),
}

#: The paper's figures (section IV); what it does not report is None.
PAPER: dict[str, dict[str, Any]] = {
    "block": {"contact_error_max_mm": 0.9, "contact_error_mean_mm": None,
              "map_nodes": "~3000", "contacts": None, "coverage": None},
    "cylinder": {"contact_error_max_mm": 0.5, "contact_error_mean_mm": None,
                 "map_nodes": "~3000", "contacts": None, "coverage": None},
}  # fmt: skip

Progress = Callable[[str], None]


def target_volume(name: str, resolution: float = 0.001
                  ) -> tuple[tuple[float, ...], tuple[float, ...]]:  # fmt: skip
    """One voxel layer around the object's cross-section, at the plane [m]."""
    guide = OBJECTS[name][1]
    cx, cy = guide["center"]
    if guide["kind"] == "circle":
        hx = hy = float(guide["radius"])
    else:
        hx, hy = (0.5 * v for v in guide["size"])
    # Grid origins snap to multiples of the resolution, so a layer cannot be centred on
    # the plane: it is the voxel slab just below it (119-120 mm at 1 mm), whose top face
    # is the plane; the 20 mm thick finger, centred on the plane, covers it entirely.
    lo = (cx - hx - TARGET_MARGIN, cy - hy - TARGET_MARGIN, PLANE_Z - resolution)
    hi = (cx + hx + TARGET_MARGIN, cy + hy + TARGET_MARGIN, PLANE_Z)
    return lo, hi


#: The penetration [m] the reproduction's margins cover (the runtime's
#: :data:`~explorer.runtime.episode.PENETRATION_BOUND` covers loaded sliding on curved
#: hulls, which the guided planar rolling does not do).
REPRODUCTION_PENETRATION = 0.0002


def reproduction_margin(noise: str) -> float:
    """The sweeper margin [m] of the reproduction: the noise bound plus its penetration."""
    from explorer.runtime.episode import sweeper_margin
    from robots.finger import FingerSpec
    from robots.kinematics import FingerArmKinematics
    from sim.noise import NoiseModel

    spec = FingerSpec()
    return sweeper_margin(NoiseModel.from_name(noise), FingerArmKinematics(spec),
                          list(spec.shapes), REPRODUCTION_PENETRATION)


def episode_config(name: str, budget: float = 600.0, noise: str = "none", seed: int = 0
                   ) -> EpisodeConfig:  # fmt: skip
    """The episode of one object of the experiment."""
    spec, guide = OBJECTS[name]
    margin = reproduction_margin(noise)
    return EpisodeConfig(
        object=spec, strategy=STRATEGY,
        strategy_options={"guide": guide, "plane_z": PLANE_Z},
        budget=budget, resolution=0.001, seed=seed, noise=noise,
        target=target_volume(name), target_slice=True,
        # the noise bound plus 0.2 mm, not the runtime's 0.3 mm (which covers a finger
        # sliding under load on a curved hull, 0.243 mm): the guided planar rolling sinks
        # 0.02 mm into the skin and not into the true solid (measured; the test asserts
        # the penetration stays within this margin)
        margin=margin, tip_margin=max(0.0, 2.0 * REPRODUCTION_PENETRATION - margin),
        span_threshold=0.040, contact_thickness=None, contact_radius=None,  # the paper's span
        contact_threshold_deg=15.0,
        friction_cone=None,  # the paper's Algorithm 1, every candidate in each set
    )  # fmt: skip


def true_solid(result: EpisodeResult) -> Solid:
    """The object as placed (ground truth, for the metrics only)."""
    solid = placed_solid(result.object_placement)
    if solid is None:
        raise InvalidInputError("the reproduction needs a primitive object, not a URDF")
    return solid


def baseline(result: EpisodeResult, min_angle_deg: float = 2.0) -> dict[str, Any]:
    """Line-intersection baseline on the episode's recorded finger data."""
    if result.trace is None:
        return {"contact_error_max_mm": None, "contact_error_mean_mm": None, "estimates": 0}
    lines = face_lines(result.trace)
    est = intersection_estimates(lines, min_angle=np.deg2rad(min_angle_deg))
    err = estimate_errors(est.points, true_solid(result).signed_distance, PLANE_Z)
    row = baseline_figures(err, est)
    row["min_angle_deg"] = min_angle_deg
    row["contact_samples"] = len(lines)
    return row


def _ours(result: EpisodeResult) -> dict[str, Any]:
    m = result.metrics
    keys = ("contact_error_max_mm", "contact_error_mean_mm", "map_nodes", "coverage",
            "soundness_violations", "rigid_collisions", "contact_voxels",
            "contact_sets_localized", "contact_sets_bounding", "contact_sets_open",
            "false_contacts", "sim_time_s", "wall_time_s")  # fmt: skip
    row = {k: m.get(k) for k in keys}
    row["contacts"] = m.get("contacts_detected")
    row["sweeper_margin_m"] = result.margin
    row["strategy"] = {k: result.strategy.get(k) for k in ("rolls", "unplanned_passes",
                                                          "failures")}  # fmt: skip
    return row


def _write_json(path: Path, data: Any) -> None:
    text = json.dumps(data, indent=2, allow_nan=False).encode()
    atomic_write(path, lambda f: f.write(text))


def reproduce_jentoft2011(
    out_dir: Path,
    progress: Progress | None = None,
    budget: float = 600.0,
    extra_noise: Sequence[str] = ("paper",),
) -> dict[str, Any]:
    """Run the planar experiment; write its files under ``out_dir``; return the table.

    Args:
        out_dir: output directory (created).
        progress: gets a short line of text now and then.
        budget: largest simulated time [s] of each episode (the strategy ends
            earlier when it has stroked the whole outline).
        extra_noise: noise presets for additional rows (the paper's tracker
            noise by default); ``()`` runs only the noise-free episodes.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table: dict[str, Any] = {
        "schema": "jentoft2011/1",
        "setup": {
            "plane_z_m": PLANE_Z, "layer_z_m": [PLANE_Z - 0.001, PLANE_Z],
            "resolution_m": 0.001, "span_threshold_m": 0.040,
            "contact_threshold_deg": 15.0, "strategy": STRATEGY,
            # the planar strategy is given the outline: the paper's finger was moved by
            # hand, by someone who saw the object; the experiment measures localization
            "motion": "along the known outline, as the paper's experimenter",
            "objects": {k: v[0] for k, v in OBJECTS.items()},
            "metric": "contact error = distance from each Contact voxel centre to the true "
                      "surface minus half a voxel (explorer.evaluation.metrics.map_metrics), "
                      "from map.npz",
            "baseline": "intersection of the distal link's contacting face lines of consecutive "
                        "contact samples turned >= min_angle_deg apart (section V-B)",
        },
        "objects": {},
        "extra_rows": [],
    }  # fmt: skip
    results: dict[str, EpisodeResult] = {}
    for noise in ("none", *extra_noise):
        for name in OBJECTS:
            label = name if noise == "none" else f"{name} (noise {noise})"

            def tick(t: float, label: str = label) -> None:
                if progress is not None:
                    progress(f"{label}: {t:.0f} s simulated")

            result = run_episode(episode_config(name, budget, noise), tick, record=True)
            row = {"ours": _ours(result), "intersection": baseline(result)}
            if noise == "none":
                results[name] = result
                sub = out / name
                save_map(sub / "map.npz", result.map, result.sweeper.sets)
                write_episode(result, sub)
                table["objects"][name] = {"paper": PAPER[name], **row}
            else:
                table["extra_rows"].append({"object": name, "noise": noise, **row})
            if progress is not None:
                o = row["ours"]
                progress(f"{label}: max error {o['contact_error_max_mm']} mm, "
                         f"{o['map_nodes']} nodes")  # fmt: skip
    _write_json(out / "table.json", table)
    write_figure(out / "fig5.png", results, table)
    return table


def contact_extent_image(result: EpisodeResult) -> NDArray[np.float64]:
    """Per voxel of the layer: extent [mm] of the localized set holding it, else NaN."""
    g = result.map.grid
    img = np.full(g.shape[:2], np.nan)
    for s in result.sweeper.sets:
        if s.status is not SetStatus.LOCALIZED or not s.size:
            continue
        ijk = g.unlinear(s.voxels)
        span = 1000.0 * (s.span or 0.0)
        cur = img[ijk[:, 0], ijk[:, 1]]
        img[ijk[:, 0], ijk[:, 1]] = np.where(np.isnan(cur), span, np.minimum(cur, span))
    states = result.map.dense()[:, :, 0]
    img[states != State.CONTACT] = np.nan
    return img


def write_figure(path: Path, results: dict[str, EpisodeResult], table: dict[str, Any]) -> None:
    """Fig. 5 of the paper from our maps: states in grey, Contact by set extent."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Circle, Rectangle

    fig, axes = plt.subplots(1, len(results), figsize=(6.0 * len(results), 5.6))
    axes = np.atleast_1d(axes)
    grey = ListedColormap(["white", "#d9d9d9", "#f4a582", "#d9d9d9"])
    im = None
    for ax, (name, result) in zip(axes, results.items(), strict=True):
        g = result.map.grid
        lo = g.origin_array * 1000.0
        hi = g.upper * 1000.0
        ext = (lo[0], hi[0], lo[1], hi[1])
        states = result.map.dense()[:, :, 0].astype(float)
        ax.imshow(states.T, origin="lower", extent=ext, cmap=grey, vmin=-0.5, vmax=3.5,
                  interpolation="nearest")  # fmt: skip
        im = ax.imshow(contact_extent_image(result).T, origin="lower", extent=ext,
                       cmap="viridis", vmin=0.0, vmax=40.0, interpolation="nearest")  # fmt: skip
        p = result.object_placement
        x, y = 1000.0 * p["position"][0], 1000.0 * p["position"][1]
        outline: Rectangle | Circle
        if p["kind"] == "box":
            sx, sy = 1000.0 * p["size"][0], 1000.0 * p["size"][1]
            outline = Rectangle((x - sx / 2, y - sy / 2), sx, sy, fill=False)
        else:
            outline = Circle((x, y), 1000.0 * p["radius"], fill=False)
        outline.set(edgecolor="red", linestyle="--", linewidth=0.8)
        ax.add_patch(outline)
        row = table["objects"][name]
        o, b = row["ours"], row["intersection"]
        ax.set_title(
            f"{name}: max error {o['contact_error_max_mm']:.2f} mm (paper "
            f"{row['paper']['contact_error_max_mm']} mm), {o['map_nodes']} nodes\n"
            f"line intersection: max {_fmt(b['contact_error_max_mm'])} mm, "
            f"mean {_fmt(b['contact_error_mean_mm'])} mm",
            fontsize=9,
        )
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.text(0.01, 0.01, "white: unexplored   light grey: empty   orange: possible contact\n"
                "coloured: contact (colour = extent of its contact set)   red dashes: true outline",
                transform=ax.transAxes, fontsize=7, va="bottom")  # fmt: skip
    if im is not None:
        fig.colorbar(im, ax=list(axes), label="extent of the contact set [mm]", shrink=0.8)
    fig.suptitle("Space-Sweeping in the plane z = 120 mm (cf. Jentoft & Howe, Fig. 5)")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130)
    plt.close(fig)
    data = buf.getvalue()
    atomic_write(Path(path), lambda f: f.write(data))


def _fmt(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.2f}"
