"""Rerun recordings of episodes (explorer.io.recording), read back with Rerun's own API."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pytest

from explorer import cli
from explorer.evaluation.episodes import run_episode, write_outputs
from explorer.exceptions import InvalidInputError
from explorer.io import recording
from explorer.io.map_io import load_map
from explorer.io.recording import load_trajectory, replay, save_trajectory
from explorer.io.rerun_map import CHUNK, MapLogger
from explorer.map.voxel_map import Grid, State, VoxelMap
from explorer.runtime.config import EpisodeConfig
from robots.kinematics import FingerArmKinematics

rr = pytest.importorskip("rerun")  # the viz extra; the README's test command installs it
BUDGET = 12.0


def _table(path) -> pa.Table:
    """The whole recording as one table on the sim_time timeline (Rerun's dataframe API)."""
    from rerun.chunk import RrdReader

    return RrdReader(str(path)).stream().collect().reader(index="sim_time").to_arrow_table()


def _entities(tab: pa.Table) -> set[str]:
    return {c.split(":")[0] for c in tab.column_names if c.startswith("/")}


def _final_sizes(tab: pa.Table, prefix: str, component: str) -> int:
    """Sum over the entities under ``prefix`` of the instances in their latest row."""
    total = 0
    for c in tab.column_names:
        if c.startswith(prefix) and c.endswith(component):
            rows = [v for v in tab.column(c).to_pylist() if v is not None]
            total += len(rows[-1]) if rows else 0
    return total


def _sim_times(tab: pa.Table) -> np.ndarray:
    return tab.column("sim_time").cast(pa.int64()).to_numpy() / 1e9


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A 12 s default episode recorded live, with its files written.

    Under the span rule, so that it localizes contacts in that time.
    """
    d = tmp_path_factory.mktemp("recorded")
    cfg = EpisodeConfig(strategy="planned", budget=BUDGET, contact_radius=None,
                        record=str(d / "live.rrd"))
    result = run_episode(cfg, record=True)  # the trace, for trajectory.npz
    write_outputs(result, d / "episode", figure=False)
    return d, result


@pytest.mark.slow
def test_a_recorded_episode_reads_back_with_its_entities_timeline_and_final_map(recorded):
    d, result = recorded
    tab = _table(d / "live.rrd")
    ents = _entities(tab)
    bodies = FingerArmKinematics().rigid_bodies()
    links = {b.link for b in bodies}
    robot = {e for e in ents if e.startswith("/world/robot/")}
    assert robot == ({f"/world/robot/{k}" for k in links} | {"/world/robot/finger_distal"}
                     | {f"/world/robot/{b.link}/{i:02d}" for i, b in enumerate(bodies)})
    posed = [c for c in tab.column_names if c.endswith("Transform3D:quaternion")]
    assert len(posed) == len(links) + 1  # every link posed over time, the distal one too
    for e in ("/world/target_volume", "/world/table", "/plots/deflection_deg", "/plots/in_contact",
              "/ground_truth", "/ground_truth/object"):
        assert e in ents, e
    t = _sim_times(tab)
    assert t.min() == pytest.approx(1.0 / 240.0) and t.max() == pytest.approx(BUDGET)
    counts = result.map.counts()
    assert counts[State.CONTACT] > 0  # the check below compares something
    assert _final_sizes(tab, "/world/map/contact/", ":centers") == counts[State.CONTACT]
    assert (_final_sizes(tab, "/world/map/possible_contact/", ":centers")
            == counts[State.POSSIBLE_CONTACT])
    sets = sorted(e for e in ents if e.startswith("/world/sets/"))
    assert len(sets) == len(result.sweeper.sets)
    # the map was logged as it grew (at many times, not once at the end), and the
    # dirty boxes missed nothing the last frame's full comparison found
    assert result.metrics["record_final_fixes"] == 0
    map_cols = [c for c in tab.column_names if c.startswith("/world/map/")]
    logged = np.zeros(tab.num_rows, bool)
    for c in map_cols:
        logged |= tab.column(c).is_valid().to_numpy(zero_copy_only=False)
    assert len(np.unique(t[logged])) > 10
    assert not list(d.glob(".*.partial"))


@pytest.mark.slow
def test_replay_writes_the_recording_from_the_episode_files(recorded):
    d, result = recorded
    folder = d / "episode"
    trace = load_trajectory(folder / "trajectory.npz")
    assert len(trace["t"]) == round(BUDGET * 240)
    assert cli.main(["replay", str(folder)]) == 0
    tab = _table(folder / "episode.rrd")
    vmap, _ = load_map(folder / "map.npz")
    counts = vmap.counts()
    assert _final_sizes(tab, "/world/map/contact/", ":centers") == counts[State.CONTACT]
    assert (_final_sizes(tab, "/world/map/possible_contact/", ":centers")
            == counts[State.POSSIBLE_CONTACT])
    assert _sim_times(tab).max() == pytest.approx(BUDGET)
    ents = _entities(tab)
    assert "/ground_truth/object" in ents
    assert len([e for e in ents if e.startswith("/world/sets/")]) == len(result.sweeper.sets)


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
    tab = _table(tmp_path / "m.rrd")
    assert _final_sizes(tab, "/world/map/contact/", ":centers") == vmap.counts()[State.CONTACT]


def test_record_needs_rerun_and_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    real = recording.importlib.util.find_spec
    monkeypatch.setattr(recording.importlib.util, "find_spec",
                        lambda name, *a: None if name == "rerun" else real(name, *a))
    code = cli.main(["run", "--budget", "1", "--quiet", "--out", str(tmp_path / "o"),
                     "--record", str(tmp_path / "e.rrd")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "[viz]" in err
    assert not (tmp_path / "o").exists() and not (tmp_path / "e.rrd").exists()


@pytest.mark.parametrize("argv, words", [
    (["run", "--budget", "1", "--record", "x.txt"], "a recording is a .rrd file"),
    (["run", "--budget", "1", "--record", "/no/such/folder/x.rrd"], "does not exist"),
    (["run", "--budget", "1", "--record", "--record-rate", "0"], "record_rate must be in"),
])
def test_a_bad_record_path_exits_2_in_one_line(argv, words, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err


def test_replay_of_a_folder_without_a_trajectory_exits_2_in_one_line(tmp_path, capsys):
    (tmp_path / "episode.json").write_text(json.dumps({"target_volume": {}}))
    (tmp_path / "map.npz").write_bytes(b"")
    assert cli.main(["replay", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "trajectory.npz" in err
    assert not (tmp_path / "episode.rrd").exists()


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


def test_an_aborted_recording_leaves_nothing(tmp_path):
    from explorer.io.recording import EpisodeRecorder
    from explorer.runtime.episode import EpisodeRuntime

    path = tmp_path / "x.rrd"
    with EpisodeRuntime(EpisodeConfig(budget=1.0)) as rt:
        rec = EpisodeRecorder(path, rt)
        rec.abort()
    assert not list(tmp_path.iterdir())


def test_replay_refuses_a_folder_that_is_not_an_episode(tmp_path):
    with pytest.raises(InvalidInputError, match=r"episode\.json"):
        replay(tmp_path)


def test_quaternions_match_pinocchio_near_every_branch():
    import pinocchio as pin

    from explorer.io.recording import quaternions_xyzw

    rng = np.random.default_rng(1)
    # small, large and near-pi rotations: each branch of Shepperd's method
    Rs = np.array([pin.exp3(rng.normal(size=3) * s) for s in (1e-4, 1.0, 3.1, 3.14159) * 25])
    q = quaternions_xyzw(Rs)
    ref = np.array([pin.Quaternion(R).coeffs() for R in Rs])  # x y z w
    err = np.minimum(np.abs(q - ref).max(axis=1), np.abs(q + ref).max(axis=1))  # q ~ -q
    assert err.max() < 1e-12


def test_record_without_a_path_writes_episode_rrd_into_the_out_folder(tmp_path, capsys):
    out = tmp_path / "o"
    assert cli.main(["run", "--strategy", "random", "--budget", "1", "--quiet", "--record",
                     "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "episode.json", "episode.rrd", "map.npz", "map.png", "object.obj", "trajectory.npz"]
    assert str(out / "episode.rrd") in capsys.readouterr().out
    t = _sim_times(_table(out / "episode.rrd"))
    assert t.max() == pytest.approx(1.0)
