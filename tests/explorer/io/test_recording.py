"""Rerun recordings of episodes (explorer.io.recording), read back with Rerun's own API."""

from __future__ import annotations

import numpy as np
import pyarrow as pa
import pytest

from explorer import cli
from explorer.evaluation.episodes import run_episode, write_outputs
from explorer.io.map_io import load_map
from explorer.io.trajectory import load_trajectory
from explorer.map.voxel_map import State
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
    assert not list(d.glob(".*.tmp"))  # no temporary left beside the recording


@pytest.mark.slow
def test_replay_writes_the_recording_from_the_episode_files(recorded):
    d, result = recorded
    folder = d / "episode"
    trace = load_trajectory(folder / "trajectory.npz")
    assert len(trace["t"]) == round(BUDGET * 240)
    assert cli.main(["replay", str(folder)]) == 0
    tab = _table(folder / "replay.rrd")
    vmap, _ = load_map(folder / "map.npz")
    counts = vmap.counts()
    assert _final_sizes(tab, "/world/map/contact/", ":centers") == counts[State.CONTACT]
    assert (_final_sizes(tab, "/world/map/possible_contact/", ":centers")
            == counts[State.POSSIBLE_CONTACT])
    assert _sim_times(tab).max() == pytest.approx(BUDGET)
    ents = _entities(tab)
    assert "/ground_truth/object" in ents
    assert len([e for e in ents if e.startswith("/world/sets/")]) == len(result.sweeper.sets)


def test_record_needs_rerun_and_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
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


def test_an_aborted_recording_leaves_nothing(tmp_path):
    from explorer.io.recording import EpisodeRecorder
    from explorer.runtime.episode import EpisodeRuntime

    path = tmp_path / "x.rrd"
    with EpisodeRuntime(EpisodeConfig(budget=1.0)) as rt:
        rec = EpisodeRecorder(path, rt)
        rec.abort()
    assert not list(tmp_path.iterdir())


def test_record_without_a_path_writes_episode_rrd_into_the_out_folder(tmp_path, capsys):
    out = tmp_path / "o"
    assert cli.main(["run", "--strategy", "random", "--budget", "1", "--quiet", "--record",
                     "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "episode.json", "episode.rrd", "map.npz", "map.png", "object.obj", "trajectory.npz"]
    assert str(out / "episode.rrd") in capsys.readouterr().out
    t = _sim_times(_table(out / "episode.rrd"))
    assert t.max() == pytest.approx(1.0)
