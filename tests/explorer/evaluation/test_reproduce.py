"""``explorer reproduce jentoft2011``: setup, strategy geometry, and the experiment end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from explorer.evaluation.metrics import map_metrics
from explorer.evaluation.reproduce import (
    OBJECTS,
    PAPER,
    PLANE_Z,
    episode_config,
    reproduce_jentoft2011,
    target_volume,
    true_solid,
)
from explorer.io.map_io import load_map
from explorer.map.voxel_map import Grid
from explorer.strategies.planar import ContactPose, PlanarStrokeStrategy
from robots.finger import FingerSpec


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
    assert cfg.resolution == 0.001 and cfg.noise == "none" and cfg.margin is None


def _strategy(roll: int) -> PlanarStrokeStrategy:
    s = PlanarStrokeStrategy()
    s._roll = roll
    s._ctx = type("Ctx", (), {"finger": FingerSpec()})()  # type: ignore[assignment]
    return s


@pytest.mark.parametrize("roll", range(4))
@pytest.mark.parametrize("alpha, s_face", [(0.0, 0.0), (0.3, 0.0), (0.0, 0.02)])
def test_contact_pose_puts_the_face_point_on_the_contact(roll, alpha, s_face):
    s = _strategy(roll)
    n = np.array([0.0, -1.0])
    cp = ContactPose(np.array([0.5, -0.02]), n, np.array([1.0, 0.0]), alpha, s_face)
    T = s.distal_pose(cp)
    R, p = T[:3, :3], T[:3, 3]
    assert p[2] == pytest.approx(PLANE_Z)
    assert abs(R[2, 2]) < 1e-12  # finger axis horizontal
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    # the point of the object-side face at s from the tip is the contact
    local = np.array([0.0, 0.0, 0.03 - s_face])
    d = R[:, 2]
    m = np.array([-(np.sin(alpha) * cp.t + np.cos(alpha) * n)[0],
                  -(np.sin(alpha) * cp.t + np.cos(alpha) * n)[1], 0.0])  # fmt: skip
    touching = p + R @ local + 0.01 * m
    np.testing.assert_allclose(touching[:2], cp.c, atol=1e-12)
    # the finger axis tilts into the surface by alpha
    assert float(-(d[:2] @ n)) == pytest.approx(np.sin(alpha), abs=1e-12)
    # the undeflected (proximal) axis leans further into the object
    a = s.finger_angles(cp)
    Rp = R @ (_rx(-a[0]) @ _ry(-a[1]))
    assert float(-(Rp[:2, 2] @ n)) > float(-(d[:2] @ n))


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(b: float) -> np.ndarray:
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_passes_cover_the_whole_outline():
    for guide in (OBJECTS["block"][1], OBJECTS["cylinder"][1]):
        s = PlanarStrokeStrategy(guide=guide)
        pts = np.concatenate([np.array([cp.c for cp in alts[0]]) for alts in s.passes()])
        centre = np.asarray(guide["center"])
        ang = np.sort(np.degrees(np.arctan2(*(pts - centre).T[::-1])))
        assert np.max(np.diff(ang)) < 10.0 and ang[0] < -170 and ang[-1] > 170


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
        assert ours["contact_error_max_mm"] <= paper["contact_error_max_mm"]
        assert row["intersection"]["estimates"] > 0
