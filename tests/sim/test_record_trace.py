import math
from pathlib import Path

import numpy as np
import pytest

from robots.finger import FingerSpec, deflection_angle
from sim.noise import NoiseModel
from sim.record_trace import COLUMNS, load_trace, record_snapback_trace, summarize, write_trace

TRACE = Path(__file__).parents[1] / "data" / "snapback_trace.csv"
THRESHOLD = math.radians(15.0)


@pytest.fixture(scope="module")
def fresh():
    return record_snapback_trace(seed=0)  # raises on any rigid collision


def test_fresh_recording_snaps_back_through_free_space_after_a_long_deflection(fresh):
    stats = summarize(fresh)
    limit = min(hi for _, hi in FingerSpec().joint_limits)
    assert math.radians(25.0) < math.radians(stats["max_true_deflection_deg"]) < limit
    assert stats["snapback_samples"] >= 2
    # Past the snap-back, contact is regained (the side face), above the threshold again.
    contact = fresh[:, 5] > 0.5
    starts = np.flatnonzero(np.diff(contact.astype(int)) == 1)
    assert len(starts) == 2
    second = contact & (fresh[:, 0] > fresh[starts[1], 0])
    assert max(deflection_angle(a) for a in fresh[second, 1:3]) > THRESHOLD


def test_observations_differ_from_truth_by_at_most_the_paper_noise(fresh):
    bound = NoiseModel.paper().finger_angle_bound
    assert np.all(np.abs(fresh[:, 1:3] - fresh[:, 3:5]) <= bound)
    assert np.all(np.diff(fresh[:, 0]) > 0)


def test_committed_trace_is_the_documented_contract(tmp_path, fresh):
    head = TRACE.read_text().splitlines()[0]
    assert head == "# produced by: python -m sim.record_trace tests/data/snapback_trace.csv"
    assert TRACE.stat().st_size < 300_000
    data = load_trace(TRACE)
    assert tuple(data) == COLUMNS
    rows = np.column_stack([data[c] for c in COLUMNS])
    assert summarize(rows)["snapback_samples"] >= 2
    assert np.all(np.diff(data["t"]) > 0)
    # write/load round trip
    write_trace(fresh, tmp_path / "t.csv")
    back = load_trace(tmp_path / "t.csv")
    np.testing.assert_allclose(back["finger_angle_x"], fresh[:, 1], rtol=1e-8, atol=1e-12)
