"""The report: ``grasps.json`` holds the contract fields, best first; ``grasps.png`` is drawn."""

from __future__ import annotations

import json

import numpy as np

from explorer.grasping import plan_grasps, write_grasps
from tests.explorer.grasping.synthetic import saved_map


def test_candidates_are_ranked_and_json_has_the_contract_fields(box_map, tmp_path):
    vmap, sw = box_map
    path = saved_map(tmp_path, vmap, sw)
    cands = plan_grasps(path)
    scores = [c.score for c in cands]
    assert scores == sorted(scores, reverse=True)
    j, png = write_grasps(cands, tmp_path / "out", path)
    data = json.loads(j.read_text())
    assert isinstance(data, list) and len(data) == len(cands)
    for entry in data:
        assert {"position", "quaternion_xyzw", "width", "score", "reason"} <= set(entry)
    assert png.stat().st_size > 1000
    # hand convention: y of the quaternion's rotation is the closing direction
    c = cands[0]
    x, y, z, w = c.quaternion_xyzw
    Ry = np.array([2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)])
    np.testing.assert_allclose(Ry, c.closing, atol=1e-9)
