"""``explorer.evaluation.compare``: tasks, the summary table, and one tiny end-to-end comparison."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from explorer.evaluation.compare import compare, coverage_curve, markdown, summarize, tasks_of
from explorer.exceptions import InvalidInputError


def test_costs_only_for_planning_strategies() -> None:
    tasks = tasks_of(["box"], ["planned", "random"], [0, 1], 5.0, ["path_length", "narrowing"])
    assert len(tasks) == 2 * 2 + 2
    assert {t.cost for t in tasks if t.strategy == "random"} == {""}
    assert {t.cost for t in tasks if t.strategy == "planned"} == {"path_length", "narrowing"}
    assert len({t.id for t in tasks}) == len(tasks)


def _row(obj: str, label: str, seed: int, cov: float, **kw: object) -> dict[str, object]:
    return {"object": obj, "label": label, "strategy": label, "seed": seed, "status": "ok",
            "coverage": cov, "rigid_collisions": 0, "soundness_violations": 0,
            "planning_time_p50_s": None, "contact_sets_localized": 1, **kw}


def test_summary_medians_and_ratios() -> None:
    rows = [_row("box", "random_probes", s, c) for s, c in enumerate([0.01, 0.02, 0.03])]
    rows += [_row("box", "random", s, c) for s, c in enumerate([0.5, 0.5, 0.5])]
    rows += [_row("box", "scripted", s, c) for s, c in enumerate([0.04, 0.04, 0.05])]
    rows += [_row("box", "planned", s, c, planning_time_p50_s=0.2 + s, rigid_collisions=s)
             for s, c in enumerate([0.08, 0.06, 0.1])]
    by = {e["label"]: e for e in summarize(rows)}
    p = by["planned"]
    assert p["coverage_median"] == pytest.approx(0.08)
    assert p["coverage_min"] == pytest.approx(0.06)
    assert p["vs_random_probes"] == pytest.approx(4.0)
    assert "vs_random" not in p  # the unguarded crash reference is never a denominator
    assert p["vs_scripted"] == pytest.approx(2.0)
    assert p["rigid_collisions_max"] == 2
    assert p["planning_time_p50_s_max"] == pytest.approx(2.2)
    text = markdown(list(by.values()), 5.0, [0, 1, 2])
    assert "| box | planned | 3 | 0.0800 | 0.0600 | 4.00 | 2.00 |" in text


def test_totals_per_strategy_over_every_object_and_seed() -> None:
    from explorer.evaluation.tables import totals

    rows = [_row(o, "planned", s, 0.1, coverage_5mm=c5, soundness_violations=v,
                 soundness_violations_centre=v, finger_penetration_max_mm=pen,
                 contact_error_p95_mm=p95, coverage_5mm_bound=c5 + 0.1)
            for (o, s, c5, v, pen, p95) in [("box", 0, 0.2, 0, 0.01, 3.0),
                                            ("box", 1, 0.4, 2, 0.05, 9.0),
                                            ("sphere", 0, 0.3, 1, None, 6.0)]]
    rows.append({**_row("sphere", "planned", 1, 0.0), "status": "failed"})
    (t,) = totals(rows)
    assert t["episodes"] == 4 and t["failed"] == 1
    assert t["soundness_violations_sum"] == 3 and t["rigid_collisions_sum"] == 0
    assert t["finger_penetration_max_mm"] == pytest.approx(0.05)
    assert t["coverage_5mm_median"] == pytest.approx(0.3)
    assert t["coverage_5mm_min"] == pytest.approx(0.2)
    assert t["coverage_5mm_bound_median"] == pytest.approx(0.4)
    assert t["contact_error_p95_mm_median"] == pytest.approx(6.0)
    assert t["contact_error_p95_mm_max"] == pytest.approx(9.0)
    text = markdown(summarize(rows), 120.0, [0, 1], [t])
    assert "| planned | 4 (1 failed) | 3 | 3 | 0 | 0.050 | 0.3000 | 0.2000 |" in text


def test_bad_inputs(tmp_path: Path) -> None:
    with pytest.raises(InvalidInputError):
        compare([], ["random"], [0], 1.0, tmp_path)
    with pytest.raises(InvalidInputError):
        compare(["no_such_thing"], ["random"], [0], 1.0, tmp_path)
    with pytest.raises(InvalidInputError):
        compare(["box"], ["random"], [0], -1.0, tmp_path)


def test_coverage_curve_of_no_contact_is_zero() -> None:
    placement = {"kind": "sphere", "radius": 0.03, "position": [0.5, 0.0, 0.03], "yaw": 0.0}
    target = ([0.43, -0.07, 0.0], [0.57, 0.07, 0.1])
    curve = coverage_curve([(0.0, np.zeros((0, 3), np.int64))], placement, target, 0.002)
    assert curve == [(0.0, 0.0)]


def test_tiny_comparison_writes_table_and_plot(tmp_path: Path) -> None:
    out = compare(["sphere"], ["scripted", "random"], [0], 1.5, tmp_path / "cmp")
    files = out["files"]
    assert all(Path(f).is_file() for f in files.values())
    with open(files["csv"]) as f:
        rows = list(csv.DictReader(f))
    assert [r["strategy"] for r in rows] == ["scripted", "random"]
    assert all(r["status"] == "ok" for r in rows)
    for r in out["rows"]:
        t = [p[0] for p in r["curve"]]
        assert t == sorted(t) and t[-1] == pytest.approx(1.5, abs=0.01)
        assert (tmp_path / "cmp" / "episodes" / r["id"] / "curve.csv").is_file()
        assert (tmp_path / "cmp" / "episodes" / r["id"] / "episode.json").is_file()
    assert "| sphere | random |" in Path(files["markdown"]).read_text()

    # a rerun resumes: the finished episodes are read back, not run again (their files
    # keep their times), and the rows and curves are those of the first run
    lines: list[str] = []
    stamps = {r["id"]: (tmp_path / "cmp" / "episodes" / r["id"] / "episode.json").stat().st_mtime_ns
              for r in out["rows"]}
    again = compare(["sphere"], ["scripted", "random"], [0], 1.5, tmp_path / "cmp",
                    progress=lines.append)
    assert all("finished by an earlier run" in ln for ln in lines) and len(lines) == 2
    for r0, r1 in zip(out["rows"], again["rows"], strict=True):
        assert r1["id"] == r0["id"] and r1["coverage"] == r0["coverage"]
        assert np.allclose(r1["curve"], r0["curve"], atol=5e-4)  # curve.csv: t to 1 ms
        folder = tmp_path / "cmp" / "episodes" / r0["id"]
        assert (folder / "episode.json").stat().st_mtime_ns == stamps[r0["id"]]
    # an episode whose files are incomplete runs again
    (tmp_path / "cmp" / "episodes" / out["rows"][0]["id"] / "curve.csv").unlink()
    lines.clear()
    compare(["sphere"], ["scripted", "random"], [0], 1.5, tmp_path / "cmp", progress=lines.append)
    assert sum("finished by an earlier run" in ln for ln in lines) == 1

    # tables of parts of a grid join into the table of the whole: split the rows in two
    from explorer.evaluation.tables import tabulate

    text = Path(files["csv"]).read_text().splitlines(keepends=True)
    head, body = text[0], text[1:]
    parts = []
    for k, chunk in enumerate((body[:1], body[1:])):
        parts.append(tmp_path / f"part{k}.csv")
        parts[-1].write_text(head + "".join(chunk))
    joined = tabulate(parts, tmp_path / "joined")
    assert Path(joined["files"]["csv"]).read_text() == Path(files["csv"]).read_text()
    whole = Path(files["markdown"]).read_text()
    assert Path(joined["files"]["markdown"]).read_text() == whole
    assert "| scripted | 1 | 0 | 0 | 0 |" in whole  # the per-strategy totals
    with pytest.raises(InvalidInputError, match="does not exist"):
        tabulate([tmp_path / "nothing.csv"], tmp_path / "joined")
    (tmp_path / "bad.csv").write_text("a,b\n1,2\n")
    with pytest.raises(InvalidInputError, match="not a comparison table"):
        tabulate([tmp_path / "bad.csv"], tmp_path / "joined")


def test_noise_presets_are_rows_of_their_own_with_their_own_baseline() -> None:
    from explorer.evaluation.compare import tasks_of

    tasks = tasks_of(["box"], ["random_probes", "scripted"], [0], 5.0, noises=["none", "paper"])
    assert [t.label for t in tasks] == ["random_probes", "scripted", "random_probes @paper",
                                        "scripted @paper"]
    rows = [_row("box", "random_probes", 0, 0.02), _row("box", "scripted", 0, 0.04),
            _row("box", "random_probes @paper", 0, 0.01, noise="paper"),
            _row("box", "scripted @paper", 0, 0.04, noise="paper")]
    by = {e["label"]: e for e in summarize(rows)}
    assert by["scripted"]["vs_random_probes"] == pytest.approx(2.0)
    assert by["scripted @paper"]["vs_random_probes"] == pytest.approx(4.0)
    with pytest.raises(InvalidInputError, match="noise"):
        compare(["box"], ["scripted"], [0], 1.0, Path("/nonexistent/never"), noises=["loud"])
