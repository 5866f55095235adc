"""The map's chunks and the contact sets in a recording (explorer.io.rerun_map)."""

from __future__ import annotations

import numpy as np
import pytest

from explorer.io.rerun_map import CHUNK, MapLogger
from explorer.map.voxel_map import Grid, State, VoxelMap

rr = pytest.importorskip("rerun")  # the viz extra; the README's test command installs it


def _final_contact_boxes(path) -> int:
    """Contact boxes in the latest row of every contact chunk (Rerun's dataframe API)."""
    from rerun.chunk import RrdReader

    tab = RrdReader(str(path)).stream().collect().reader(index="sim_time").to_arrow_table()
    total = 0
    for c in tab.column_names:
        if c.startswith("/world/map/contact/") and c.endswith(":centers"):
            rows = [v for v in tab.column(c).to_pylist() if v is not None]
            total += len(rows[-1]) if rows else 0
    return total


def test_the_map_logger_logs_only_the_chunks_that_changed_and_finds_what_was_not_marked(
        tmp_path):
    grid = Grid((0.0, 0.0, 0.0), 0.001, (3 * CHUNK, 3 * CHUNK, 2 * CHUNK))
    vmap = VoxelMap(grid)
    rec = rr.RecordingStream("test", recording_id="logger")
    rec.save(str(tmp_path / "m.rrd"))
    log = MapLogger(rec, grid)
    rng = np.random.default_rng(0)
    for step in range(6):
        rec.set_time("sim_time", duration=float(step))
        ijk = rng.integers(0, CHUNK, (20, 3)) + np.array([CHUNK, CHUNK, 0])  # chunk (1, 1, 0)
        vmap.set_states(ijk, rng.choice([State.EMPTY, State.POSSIBLE_CONTACT, State.CONTACT],
                                        len(ijk)).astype(np.uint8))
        log.mark(ijk.min(axis=0) - CHUNK, ijk.max(axis=0) + CHUNK)  # 27 chunks marked
        before = log.chunks_logged
        assert log.log_dirty(vmap) == 1 and log.chunks_logged == before + 1
        assert log.log_dirty(vmap) == 0  # nothing marked, nothing logged
    counts = vmap.counts()
    for state in (State.EMPTY, State.POSSIBLE_CONTACT, State.CONTACT):
        assert log.logged_counts[state] == counts[state]
    assert log.log_all(vmap) == 0  # the marks covered every change
    vmap.set_states(np.array([[2 * CHUNK + 1, 0, 0]]), np.array([State.CONTACT], np.uint8))
    assert log.log_all(vmap) == 1  # an unmarked change is found and logged
    rec.flush()
    rec.disconnect()
    assert _final_contact_boxes(tmp_path / "m.rrd") == vmap.counts()[State.CONTACT]
