"""trajectory.npz and recordings made from episode folders (explorer.io.trajectory)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from explorer import cli
from explorer.exceptions import InvalidInputError
from explorer.io.trajectory import load_trajectory, replay, save_trajectory


def test_replay_of_a_folder_without_a_trajectory_exits_2_in_one_line(tmp_path, capsys):
    (tmp_path / "episode.json").write_text(json.dumps({"target_volume": {}}))
    (tmp_path / "map.npz").write_bytes(b"")
    assert cli.main(["replay", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "trajectory.npz" in err
    assert not (tmp_path / "replay.rrd").exists()


def test_a_trajectory_round_trips_and_a_bad_one_is_refused(tmp_path):
    n = 5
    trace = {"t": np.arange(n) / 240.0, "q_arm": np.ones((n, 7)),
             "finger_angles": np.zeros((n, 2)), "in_contact": np.array([0, 1, 1, 0, 0.0])}
    p = save_trajectory(tmp_path / "trajectory.npz", trace)
    back = load_trajectory(p)
    for k, v in trace.items():
        np.testing.assert_array_equal(back[k], v)
    np.savez(tmp_path / "bad.npz", t=np.zeros(3))
    with pytest.raises(InvalidInputError, match="trajectory"):
        load_trajectory(tmp_path / "bad.npz")


def test_replay_refuses_a_folder_that_is_not_an_episode(tmp_path):
    with pytest.raises(InvalidInputError, match=r"episode\.json"):
        replay(tmp_path)
