"""map.npz: the DESIGN.md contract, atomic writes, validating loads."""

import pickle

import numpy as np
import pytest

from explorer.exceptions import MapFormatError
from explorer.io.map_io import SCHEMA, load_map, read_map_arrays, save_map
from explorer.map.voxel_map import State, VoxelMap
from explorer.sweeping.sweeper import Sweeper
from robots.poses import make_pose
from robots.shapes import Box


def _explored_map():
    vmap = VoxelMap.from_bounds([-0.05, -0.04, 0.0], [0.05, 0.04, 0.1], 0.001)
    sw = Sweeper(vmap, {"d": Box((0.02, 0.02, 0.06))}, ["d"])
    for x in np.arange(-0.02, 0.02, 0.002):
        sw.update({"d": make_pose(None, [x, 0.0, 0.05])}, False, 0.0)
    sw.update({"d": make_pose(None, [0.021, 0.0, 0.05])}, True, 1.0)
    return vmap, sw


def test_roundtrip_follows_the_contract(tmp_path):
    vmap, sw = _explored_map()
    path = save_map(tmp_path / "map.npz", vmap, sw.sets)
    with np.load(path, allow_pickle=False) as z:
        assert str(z["schema"]) == SCHEMA
        assert z["resolution"].dtype == np.float64 and z["resolution"].shape == ()
        assert z["origin"].dtype == np.float64 and z["origin"].shape == (3,)
        states = z["states"]
        assert states.dtype == np.uint8 and states.ndim == 3
        # voxel (i, j, k) of the file has its centre at origin + (ijk + 0.5) * resolution
        ijk = np.argwhere(states == State.POSSIBLE_CONTACT)[0]
        centre = z["origin"] + (ijk + 0.5) * z["resolution"]
        assert vmap.states_at_points([centre])[0] == State.POSSIBLE_CONTACT
        # the file holds the explored sub-box, not the whole target
        assert states.size < np.prod(vmap.grid.shape)
    loaded, arrays = load_map(path)
    assert loaded.grid == vmap.grid
    np.testing.assert_array_equal(loaded.dense(), vmap.dense())
    assert arrays["set_offsets"][-1] == sum(s.size for s in sw.sets)
    assert not list(tmp_path.glob(".*tmp"))


def test_saving_twice_gives_identical_bytes(tmp_path, monkeypatch):
    vmap, sw = _explored_map()
    a = save_map(tmp_path / "a.npz", vmap, sw.sets).read_bytes()
    import time

    later = time.time() + 3600.0  # an hour later: zip time stamps must not leak in
    monkeypatch.setattr(time, "time", lambda: later)
    monkeypatch.setattr(time, "localtime", lambda *_: time.gmtime(later))
    b = save_map(tmp_path / "b.npz", vmap, sw.sets).read_bytes()
    assert a == b


def _write(path, **arrays):
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    return path


def _good():
    return {
        "schema": np.array(SCHEMA),
        "resolution": np.array(0.001),
        "origin": np.zeros(3),
        "states": np.zeros((2, 2, 2), np.uint8),
    }


@pytest.mark.parametrize(
    "change, message",
    [
        ({"schema": np.array("voxel-map/2")}, "schema"),
        ({"resolution": np.array(-1.0)}, "resolution"),
        ({"resolution": np.array(np.nan)}, "resolution"),
        ({"resolution": np.array(1, np.int64)}, "resolution"),
        ({"origin": np.zeros(2)}, "origin"),
        ({"origin": np.array([0.0, np.inf, 0.0])}, "origin"),
        ({"states": np.zeros((2, 2), np.uint8)}, "states"),
        ({"states": np.zeros((2, 2, 2), np.int32)}, "states"),
        ({"states": np.full((2, 2, 2), 9, np.uint8)}, "0..3"),
    ],
)
def test_malformed_maps_are_refused(tmp_path, change, message):
    arrays = _good() | change
    path = _write(tmp_path / "bad.npz", **arrays)
    with pytest.raises(MapFormatError, match=message):
        read_map_arrays(path)


def test_missing_key_corrupt_file_and_pickles_are_refused(tmp_path):
    arrays = _good()
    del arrays["states"]
    with pytest.raises(MapFormatError, match="missing key"):
        read_map_arrays(_write(tmp_path / "a.npz", **arrays))
    (tmp_path / "b.npz").write_bytes(b"not a zip file at all")
    with pytest.raises(MapFormatError, match="not a readable npz"):
        read_map_arrays(tmp_path / "b.npz")
    good = _write(tmp_path / "c.npz", **_good())
    (tmp_path / "d.npz").write_bytes(good.read_bytes()[:100])
    with pytest.raises(MapFormatError):
        read_map_arrays(tmp_path / "d.npz")
    obj = np.array([{"evil": 1}], dtype=object)
    with open(tmp_path / "e.npz", "wb") as f:
        np.savez(f, **_good(), extra=obj)
    with pytest.raises(MapFormatError, match="pickled"):
        load_map(tmp_path / "e.npz")
    (tmp_path / "f.npz").write_bytes(pickle.dumps(_good()))
    with pytest.raises(MapFormatError):
        read_map_arrays(tmp_path / "f.npz")
    with pytest.raises(MapFormatError, match="no such file"):
        read_map_arrays(tmp_path / "missing.npz")


def test_a_failed_write_leaves_nothing_behind(tmp_path, monkeypatch):
    vmap, sw = _explored_map()
    target = tmp_path / "map.npz"
    save_map(target, vmap, sw.sets)
    before = target.read_bytes()

    def boom(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(np, "savez_compressed", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        save_map(target, vmap, sw.sets)
    assert target.read_bytes() == before  # the old file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.npz"]
