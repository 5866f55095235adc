"""``explorer reproduce jentoft2011``: setup, strategy geometry, and the experiment end to end."""

from __future__ import annotations

import json

import pytest

from explorer.evaluation.metrics import map_metrics
from explorer.evaluation.reproduce import (
    OBJECTS,
    PAPER,
    PLANE_Z,
    REPRODUCTION_PENETRATION,
    episode_config,
    reproduce_jentoft2011,
    target_volume,
    true_solid,
)
from explorer.io.map_io import load_map
from explorer.map.voxel_map import Grid


@pytest.mark.parametrize("name", sorted(OBJECTS))
def test_target_is_one_layer_of_1mm_voxels_in_the_plane(name):
    lo, hi = target_volume(name)
    g = Grid.from_bounds(lo, hi, 0.001)
    assert g.shape[2] == 1
    # the layer's slab holds the plane (its top face; origins snap to the resolution)
    assert g.origin[2] < PLANE_Z <= g.origin[2] + g.resolution + 1e-12
    assert g.origin[2] == pytest.approx(PLANE_Z - 0.001, abs=1e-12)
    cfg = episode_config(name)
    assert cfg.contact_threshold_deg == 15.0 and cfg.span_threshold == 0.040
    assert cfg.resolution == 0.001 and cfg.noise == "none"
    # without noise, the margin is the reproduction's penetration bound, 0.2 mm
    assert cfg.margin == pytest.approx(REPRODUCTION_PENETRATION) == 0.0002
    assert cfg.tip_margin == pytest.approx(0.0002)


@pytest.mark.slow
def test_reproduce_jentoft2011_end_to_end(tmp_path):
    table = reproduce_jentoft2011(tmp_path, extra_noise=())
    on_disk = json.loads((tmp_path / "table.json").read_text())
    assert on_disk == table
    assert (tmp_path / "fig5.png").stat().st_size > 10_000
    for name, row in table["objects"].items():
        ours, paper = row["ours"], row["paper"]
        assert paper == PAPER[name]
        episode = json.loads((tmp_path / name / "episode.json").read_text())
        assert episode["metrics"]["contact_error_max_mm"] == ours["contact_error_max_mm"]
        # the figures come from the exported map, checked against the true geometry
        vmap, _ = load_map(tmp_path / name / "map.npz")
        class _R:
            object_placement = episode["object"]

        m = map_metrics(vmap, true_solid(_R()))  # type: ignore[arg-type]
        assert m["contact_error_max_mm"] == pytest.approx(ours["contact_error_max_mm"])
        assert m["map_nodes"] == ours["map_nodes"]
        assert m["soundness_violations"] == 0
        assert ours["rigid_collisions"] == 0
        # the reproduction's margin covers the penetration its motions made
        assert (episode["metrics"]["finger_penetration_max_mm"]
                <= 1000.0 * REPRODUCTION_PENETRATION)
        assert ours["contact_error_max_mm"] <= paper["contact_error_max_mm"]
        assert row["intersection"]["estimates"] > 0
