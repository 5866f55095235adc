"""`explorer batch`: grids, resume, recorded failures, local pool and Ray alike."""

import csv
import json

import pytest

import explorer.evaluation.batch as batch
from explorer import cli
from explorer.evaluation.batch import Task, load_grid, run_batch
from explorer.exceptions import InvalidInputError


def _grid(tmp_path, text):
    p = tmp_path / "grid.toml"
    p.write_text(text)
    return p


def test_grid_is_the_product_of_its_lists(tmp_path):
    tasks = load_grid(
        _grid(
            tmp_path,
            'budget = 2.0\nobjects = ["box", "sphere"]\n'
            'strategies = ["random"]\nseeds = [0, 1, 2]\n',
        )
    )
    assert len(tasks) == 6
    assert len({t.id for t in tasks}) == 6
    assert tasks[0] == Task("box", "random", "", 0, "none", 2.0, 0.001)


def test_gen_test_in_a_grid_is_the_fixed_test_set(tmp_path):
    from sim.generated import TEST_SET

    tasks = load_grid(_grid(tmp_path, 'objects = ["box", "gen:test"]\nstrategies = ["random"]\n'))
    assert [t.object for t in tasks] == ["box", *(f"gen:{f}:{s}" for f, s in TEST_SET)]
    assert len(TEST_SET) == 20


@pytest.mark.parametrize(
    "text, match",
    [
        ("objects = [", "not valid TOML"),
        ('colour = "red"', "unknown keys"),
        ('objects = ["teapot"]', "unknown object"),
        ("seeds = [0.5]", "seeds"),
        ('noise = ["loud"]', "noise"),
        ("budget = -1", "positive"),
    ],
)
def test_bad_grids_are_refused_before_anything_runs(tmp_path, text, match):
    with pytest.raises(InvalidInputError, match=match):
        load_grid(_grid(tmp_path, text))


def test_interrupted_batch_reruns_only_the_missing_episodes(tmp_path, monkeypatch):
    broken = tmp_path / "broken.obj"
    broken.write_text("not a mesh\n")
    tasks = load_grid(
        _grid(
            tmp_path,
            f'budget = 1.0\nobjects = ["box", "{broken}"]\n'
            'strategies = ["random"]\nseeds = [0, 1]\n',
        )
    )
    ran = []
    real = batch.run_task

    def counting(task, out):
        ran.append(Task(**task).id)
        return real(task, out)

    monkeypatch.setattr(batch, "run_task", counting)
    out = tmp_path / "out"
    half = [t for t in tasks if t.object == "box"][:1]  # as if interrupted after one episode
    run_batch(half, out)
    assert ran == [half[0].id]
    ran.clear()
    rows = run_batch(tasks, out)
    assert sorted(ran) == sorted(t.id for t in tasks if t.id != half[0].id)
    status = {r["id"]: r["status"] for r in rows}
    assert [status[t.id] for t in tasks] == ["ok", "ok", "failed", "failed"]
    failed = [r for r in rows if r["status"] == "failed"]
    assert all("broken.obj" in r["error"] for r in failed)
    err = json.loads((out / "episodes" / failed[0]["id"] / "error.json").read_text())
    assert "Traceback" in err["traceback"]
    with open(out / "results.csv") as f:
        table = list(csv.DictReader(f))
    assert [r["id"] for r in table] == [t.id for t in tasks]
    ran.clear()
    run_batch(tasks, out)  # finished episodes are skipped; failed ones are retried
    assert sorted(ran) == sorted(r["id"] for r in failed)


def test_local_pool_gives_the_same_table_as_in_process(tmp_path):
    tasks = load_grid(
        _grid(
            tmp_path,
            'budget = 1.0\nobjects = ["box", "sphere"]\nstrategies = ["random"]\nseeds = [3]\n',
        )
    )
    a = run_batch(tasks, tmp_path / "a")
    b = run_batch(tasks, tmp_path / "b", workers=2)
    keys = ("id", "status", "contacts_detected", "map_nodes", "free_coverage")
    assert [{k: r[k] for k in keys} for r in a] == [{k: r[k] for k in keys} for r in b]
    for t in tasks:
        pa = tmp_path / "a" / "episodes" / t.id / "map.npz"
        pb = tmp_path / "b" / "episodes" / t.id / "map.npz"
        assert pa.read_bytes() == pb.read_bytes()


@pytest.mark.slow
def test_ray_run_matches_the_local_pool(tmp_path):
    import ray  # in the dev extra, so that this runs in CI: never skipped

    tasks = load_grid(
        _grid(
            tmp_path, 'budget = 1.0\nobjects = ["box"]\nstrategies = ["random"]\nseeds = [0, 1]\n'
        )
    )
    ray.init(num_cpus=2, include_dashboard=False)
    try:
        address = ray.get_runtime_context().gcs_address
        r = run_batch(tasks, tmp_path / "ray", ray_address=address)
    finally:
        ray.shutdown()
    local = run_batch(tasks, tmp_path / "local", workers=2)  # the local process pool
    assert [x["status"] for x in r] == ["ok", "ok"]
    keys = ("id", "status", "contacts_detected", "map_nodes", "free_coverage")
    assert [{k: x[k] for k in keys} for x in r] == [{k: x[k] for k in keys} for x in local]
    for t in tasks:  # the same maps, byte for byte
        pr = tmp_path / "ray" / "episodes" / t.id / "map.npz"
        pl = tmp_path / "local" / "episodes" / t.id / "map.npz"
        assert pr.read_bytes() == pl.read_bytes()


def test_cli_batch_exit_codes(tmp_path, capsys):
    assert cli.main(["batch", str(tmp_path / "missing.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
    g = _grid(tmp_path, 'budget = 1.0\nobjects = ["box"]\nstrategies = ["random"]\n')
    assert cli.main(["batch", str(g), "--workers", "0"]) == 2
    assert cli.main(["batch", str(g), "--out", str(tmp_path / "o")]) == 0
    assert "1 episodes ok, 0 failed" in capsys.readouterr().out
