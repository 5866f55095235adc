"""The benchmark history: snapshots, their comparison, the CLI, and CI's report.

``test_quick_snapshot_reports_against_the_committed_baseline`` is the report CI prints
(``tests/conftest.py`` shows its table at the end of the session): it checks that the
quick suite runs and that every figure the baseline has is compared, never how fast
anything was.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from explorer.evaluation import history
from explorer.exceptions import InvalidInputError

ROOT = Path(__file__).resolve().parents[3]


def _snap(**benches):
    return history.snapshot(benches, quick=False, commit=("abc", False))


def test_compare_gives_ratios_and_says_which_side_is_better():
    base = _snap(sweep={"us_per_link_update": 40.0, "speedup_vs_octomap": 400.0},
                 sim={"real_time_factor": 16.0}, other={"x": 1})
    new = _snap(sweep={"us_per_link_update": 20.0, "speedup_vs_octomap": 300.0},
                sim={"real_time_factor": 16.0})
    rows = {(r["benchmark"], r["figure"]): r for r in history.compare(new, base)}
    assert set(rows) == {("sweep", "us_per_link_update"), ("sweep", "speedup_vs_octomap"),
                         ("sim", "real_time_factor")}
    faster = rows["sweep", "us_per_link_update"]
    assert faster["ratio"] == 0.5 and faster["better"] is True
    assert rows["sweep", "speedup_vs_octomap"]["better"] is False  # 0.75 of a "higher"
    assert rows["sim", "real_time_factor"]["better"] is None
    text = history.format_rows(list(rows.values()), new, base)
    assert "0.500" in text and "better" in text and "worse" in text


def test_compare_skips_figures_missing_or_not_numbers():
    base = _snap(sweep={"us_per_link_update": None}, episode={"real_time_factor": 0})
    new = _snap(sweep={"us_per_link_update": 3.0}, episode={"real_time_factor": 2.0})
    rows = history.compare(new, base)
    assert [(r["figure"], r["ratio"]) for r in rows] == [("real_time_factor", None)]


def test_load_refuses_what_is_not_a_snapshot(tmp_path):
    bad = tmp_path / "x.json"
    bad.write_text('{"benchmark": "sweep"}')
    with pytest.raises(InvalidInputError, match="not a bench-history/1 snapshot"):
        history.load(bad)
    bad.write_text("{")
    with pytest.raises(InvalidInputError, match="not a benchmark snapshot"):
        history.load(bad)
    with pytest.raises(InvalidInputError, match="no benchmark snapshot"):
        history.load(tmp_path / "missing.json")


def test_run_all_refuses_an_unknown_benchmark():
    with pytest.raises(InvalidInputError, match="unknown benchmarks"):
        history.run_all(only=("sweep", "nope"))


def test_the_committed_history_files_are_snapshots_that_compare():
    base = history.load(history.BASELINE)
    assert set(base["benchmarks"]) == set(history.SUITE)
    for path in sorted(history.BASELINE.parent.glob("*.json")):
        snap = history.load(path)
        assert history.compare(snap, base), path.name


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "explorer.cli", "bench", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_bench_compare_cli_prints_the_table_and_bad_input_exits_2(tmp_path):
    path = tmp_path / "new.json"
    path.write_text(json.dumps(_snap(sim={"real_time_factor": 32.0})))
    r = _cli("compare", str(path))
    assert r.returncode == 0, r.stderr
    assert "sim" in r.stdout and "real_time_factor" in r.stdout
    for argv, msg in ((["compare"], "needs the snapshot"),
                      (["compare", str(tmp_path / "none.json")], "no benchmark snapshot"),
                      (["all", str(path)], "takes no file"),
                      (["sweep", str(path)], "takes no file"),
                      (["all", "--out", str(tmp_path)], "refusing to replace")):
        r = _cli(*argv)
        assert r.returncode == 2 and msg in r.stderr, (argv, r.stderr)
        assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_quick_snapshot_reports_against_the_committed_baseline(tmp_path, record_property):
    out = tmp_path / "quick.json"
    r = _cli("all", "--quick", "--out", str(out))
    assert r.returncode == 0, r.stderr
    snap = history.load(out)
    assert snap == json.loads(r.stdout)
    assert snap["quick"] and set(snap["benchmarks"]) == set(history.QUICK)
    assert snap["benchmarks"]["sweep"]["agrees_with_numpy_reference"] is True
    base_path = history.BASELINE.with_name("baseline-quick.json")
    base = history.load(base_path)
    rows = history.compare(snap, base)
    expected = {(b, f) for b in history.QUICK for f in history.FIGURES.get(b, {})
                if isinstance(base["benchmarks"].get(b, {}).get(f), int | float)}
    assert {(r["benchmark"], r["figure"]) for r in rows} == expected
    assert all(r["ratio"] is not None and math.isfinite(r["ratio"]) and r["ratio"] > 0
               for r in rows)
    record_property("bench_report", history.format_rows(rows, snap, base))
