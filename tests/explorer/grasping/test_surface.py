"""Surface points of a map: table contacts are skipped; other schemas and formats are refused."""

from __future__ import annotations

import numpy as np
import pytest

from explorer.exceptions import MapFormatError
from explorer.grasping import plan, plan_grasps
from explorer.io.map_io import map_arrays


def test_table_contacts_are_not_the_object(box_map):
    vmap, sw = box_map
    arrays = dict(map_arrays(vmap, sw.sets))
    # move every set to the table top: nothing is left to grasp
    g = vmap.grid
    status = arrays["set_status"]
    keys = []
    offsets = [0]
    for i in range(len(status)):
        ijk = np.array([[10 + i, 10, 0]])
        keys.append(g.linear(ijk))
        offsets.append(offsets[-1] + 1)
    arrays["set_voxels"] = np.concatenate(keys)
    arrays["set_offsets"] = np.asarray(offsets)
    arrays["set_normals"] = np.tile([0.0, 0.0, 1.0], (len(status), 1))
    result = plan(vmap, arrays=arrays)
    assert result.candidates == ()
    assert result.skipped_table == int(np.sum(status == 1))
    assert "on the table" in result.message


def test_errors_for_other_schemas_and_formats(tmp_path):
    bad = tmp_path / "map.npz"
    np.savez(bad, schema=np.array("voxel-map/0"), resolution=np.array(0.001),
             origin=np.zeros(3), states=np.zeros((1, 1, 1), np.uint8))
    with pytest.raises(MapFormatError, match="voxel-map/1"):
        plan_grasps(bad)
    other = tmp_path / "map.bt"
    other.write_bytes(b"# Octomap OcTree binary file\n")
    with pytest.raises(MapFormatError, match="unknown map format"):
        plan_grasps(other)
    text = tmp_path / "notzip.npz"
    text.write_text("hello")
    with pytest.raises(MapFormatError, match="not a readable npz"):
        plan_grasps(text)
