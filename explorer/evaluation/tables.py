"""The comparison's tables: per object and strategy, per strategy, and joined from parts.

:func:`summarize` (medians over seeds, ratios to the baselines) and :func:`totals` (per
strategy over everything) of the rows :mod:`explorer.evaluation.compare` produces,
:func:`markdown` of both, and :func:`tabulate`, which joins the ``compare.csv`` of
comparisons run in parts (:func:`read_rows`) into one table without running anything.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from explorer.evaluation.batch import COLUMNS
from explorer.exceptions import InvalidInputError
from explorer.io.safe_write import atomic_write

#: The strategies whose coverage the others are divided by, in the table's order.
BASELINES = ("random_probes", "scripted")


def noise_suffix(noise: str) -> str:
    """What a label says of its noise preset (nothing for ``none``)."""
    return "" if noise == "none" else f" @{noise}"


#: compare.csv's text columns; every other column is a number (empty: None).
_TEXT_COLUMNS = frozenset({"label", "id", "object", "strategy", "cost", "noise", "status",
                           "error"})
#: Its columns of counts.
_INT_COLUMNS = frozenset({"seed", "soundness_violations", "soundness_violations_centre",
                          "rigid_collisions", "contacts_detected", "contact_sets_localized",
                          "contact_sets_bounding",
                          "false_contacts", "map_nodes", "map_bytes"})


def read_rows(paths: Sequence[str | Path]) -> list[dict[str, Any]]:
    """The rows earlier comparisons wrote to their ``compare.csv``, typed again.

    An episode (its ``id``) in several files is taken from the last one. Raises
    :class:`~explorer.exceptions.InvalidInputError` for a file that is missing or is not
    a comparison table.
    """
    by_id: dict[str, dict[str, Any]] = {}
    for path in paths:
        p = Path(path)
        if not p.is_file():
            raise InvalidInputError(f"comparison table {p} does not exist")
        with open(p, newline="") as f:
            reader = csv.DictReader(f)
            need = {"label", "id", "object", "status"}
            if not need <= set(reader.fieldnames or ()):
                raise InvalidInputError(
                    f"{p} is not a comparison table (compare.csv): no {sorted(need)} columns")
            for k, raw in enumerate(reader, start=2):
                row: dict[str, Any] = {}
                for key, text in raw.items():
                    if key in _TEXT_COLUMNS:
                        row[key] = text or ""
                    elif text in ("", None):
                        row[key] = None
                    else:
                        try:
                            num = float(text)
                        except ValueError:
                            raise InvalidInputError(
                                f"{p} line {k}: column {key!r} is not a number: {text!r}"
                            ) from None
                        row[key] = int(num) if key in _INT_COLUMNS else num
                by_id[row["id"]] = row
    return list(by_id.values())


def tabulate(paths: Sequence[str | Path], out_dir: Path) -> dict[str, Any]:
    """``compare.csv`` and ``compare.md`` of the rows of earlier comparisons; nothing is run.

    For a comparison split over machines or sessions: each ran part of the grid, and their
    tables are joined here (no coverage plot: the curves stay in the parts' folders).
    """
    rows = read_rows(paths)
    if not rows:
        raise InvalidInputError("the comparison tables hold no rows")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    budget = max(float(r.get("sim_time_s") or 0.0) for r in rows)
    seeds = sorted({int(r["seed"]) for r in rows if r.get("seed") is not None})
    summary, overall = summarize(rows), totals(rows)
    files = {"csv": out / "compare.csv", "markdown": out / "compare.md"}
    write_csv(rows, files["csv"])
    text = markdown(summary, budget, seeds, overall)
    atomic_write(files["markdown"], lambda f: f.write(text.encode()))
    return {"rows": rows, "summary": summary, "totals": overall, "files": files}


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """``compare.csv``: one row per episode, the label and the batch table's columns."""
    cols = ["label", *COLUMNS]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in cols})
    data = buf.getvalue().encode()
    atomic_write(path, lambda f: f.write(data))


def _median(values: Sequence[float | None]) -> float | None:
    v = [float(x) for x in values if x is not None]
    return float(np.median(v)) if v else None


def summarize(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per object and strategy label: medians over seeds, baselines' ratios, worst safety."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["object"], r["label"]), []).append(r)
    base = {(o, lab): _median([r.get("coverage") for r in rs if r["status"] == "ok"])
            for (o, lab), rs in groups.items()}
    out = []
    for (o, lab), rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        cov = _median([r.get("coverage") for r in ok])
        entry: dict[str, Any] = {
            "object": o, "label": lab, "episodes": len(rs), "failed": len(rs) - len(ok),
            "coverage_median": cov,
            "coverage_min": min((r["coverage"] for r in ok if r.get("coverage") is not None),
                                default=None),
            "rigid_collisions_max": max((r.get("rigid_collisions") or 0 for r in ok), default=None),
            "soundness_violations_max": max(
                (r.get("soundness_violations") or 0 for r in ok), default=None),
            "finger_penetration_max_mm": max(
                (r["finger_penetration_max_mm"] for r in ok
                 if r.get("finger_penetration_max_mm") is not None), default=None),
            "planning_time_p50_s_max": max(
                (r["planning_time_p50_s"] for r in ok if r.get("planning_time_p50_s") is not None),
                default=None),
            "localized_median": _median([r.get("contact_sets_localized") for r in ok]),
            "coverage_5mm_median": _median([r.get("coverage_5mm") for r in ok]),
            "coverage_5mm_bound_median": _median([r.get("coverage_5mm_bound") for r in ok]),
            "contact_error_p95_mm_median": _median([r.get("contact_error_p95_mm") for r in ok]),
        }
        # ``random`` (unguarded) is a crash reference, never a denominator
        suffix = noise_suffix(str(rs[0].get("noise", "none")))
        for b in BASELINES:
            ref = base.get((o, b + suffix))
            entry[f"vs_{b}"] = (cov / ref if cov is not None and ref else None)
        out.append(entry)
    return out


def totals(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per strategy label over every object and seed: the worst safety and the spread.

    Sums of cube-soundness violations (and centre ones) and rigid collisions (None where
    no row has the column: a table from before it was written), the deepest finger
    penetration, and the median and least ``coverage_5mm``, the median ``coverage`` and
    ``coverage_5mm_bound``, and the median and largest ``contact_error_p95_mm``.
    """
    def vals(rs: list[dict[str, Any]], key: str) -> list[float]:
        return [float(r[key]) for r in rs if r.get(key) is not None]

    groups: dict[str, list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault(r["label"], []).append(r)
    out = []
    for lab, rs in groups.items():
        ok = [r for r in rs if r["status"] == "ok"]
        pen, p95, cov5 = (vals(ok, k) for k in (
            "finger_penetration_max_mm", "contact_error_p95_mm", "coverage_5mm"))
        out.append({
            "label": lab, "episodes": len(rs), "failed": len(rs) - len(ok),
            **{f"{k}_sum": (int(sum(v)) if (v := vals(ok, k)) else None) for k in (
                "soundness_violations", "soundness_violations_centre", "rigid_collisions")},
            "finger_penetration_max_mm": max(pen, default=None),
            "coverage_5mm_median": _median(cov5),
            "coverage_5mm_min": min(cov5, default=None),
            "coverage_5mm_bound_median": _median(vals(ok, "coverage_5mm_bound")),
            "coverage_median": _median(vals(ok, "coverage")),
            "contact_error_p95_mm_median": _median(p95),
            "contact_error_p95_mm_max": max(p95, default=None),
        })
    return out


def _fmt(v: Any, spec: str = ".4f") -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return format(v, spec)
    return str(v)


def markdown(summary: Sequence[dict[str, Any]], budget: float, seeds: Sequence[int],
             overall: Sequence[dict[str, Any]] | None = None) -> str:
    """The comparison table in Markdown; with ``overall`` (:func:`totals`), that table first."""
    head = ("| object | strategy | episodes | coverage (median) | coverage (min) "
            "| x random_probes "
            "| x scripted | localized (median) | rigid collisions (max) "
            "| soundness violations (max) | finger penetration [mm] (max) "
            "| planning p50 [s] (max) | coverage_5mm (median) | coverage_5mm_bound (median) "
            "| contact error p95 [mm] (median) |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    lines = [f"Budget {budget:g} s simulated, seeds {list(seeds)}.\n\n"]
    if overall:
        lines.append(
            "Every object and seed, per strategy:\n\n"
            "| strategy | episodes | cube-soundness violations (sum) | centre violations (sum) "
            "| rigid collisions (sum) | finger penetration [mm] (max) "
            "| coverage_5mm (median) | coverage_5mm (min) | coverage_5mm_bound (median) "
            "| coverage (median) | contact error p95 [mm] (median) "
            "| contact error p95 [mm] (max) |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for e in overall:
            lines.append(
                f"| {e['label']} | {e['episodes']}"
                f"{' (' + str(e['failed']) + ' failed)' if e['failed'] else ''} "
                f"| {_fmt(e['soundness_violations_sum'])} "
                f"| {_fmt(e['soundness_violations_centre_sum'])} "
                f"| {_fmt(e['rigid_collisions_sum'])} "
                f"| {_fmt(e['finger_penetration_max_mm'], '.3f')} "
                f"| {_fmt(e['coverage_5mm_median'])} | {_fmt(e['coverage_5mm_min'])} "
                f"| {_fmt(e['coverage_5mm_bound_median'])} | {_fmt(e['coverage_median'])} "
                f"| {_fmt(e['contact_error_p95_mm_median'], '.1f')} "
                f"| {_fmt(e['contact_error_p95_mm_max'], '.1f')} |\n")
        lines.append("\nPer object and strategy, medians over seeds:\n\n")
    lines.append(head)
    for e in summary:
        lines.append(
            f"| {e['object']} | {e['label']} | {e['episodes']}"
            f"{' (' + str(e['failed']) + ' failed)' if e['failed'] else ''} "
            f"| {_fmt(e['coverage_median'])} | {_fmt(e['coverage_min'])} "
            f"| {_fmt(e['vs_random_probes'], '.2f')} | {_fmt(e['vs_scripted'], '.2f')} "
            f"| {_fmt(e['localized_median'], '.1f')} | {_fmt(e['rigid_collisions_max'])} "
            f"| {_fmt(e['soundness_violations_max'])} "
            f"| {_fmt(e['finger_penetration_max_mm'], '.2f')} "
            f"| {_fmt(e['planning_time_p50_s_max'], '.3f')} "
            f"| {_fmt(e['coverage_5mm_median'])} | {_fmt(e['coverage_5mm_bound_median'])} "
            f"| {_fmt(e['contact_error_p95_mm_median'], '.1f')} |\n")
    return "".join(lines)


__all__ = ["BASELINES", "markdown", "noise_suffix", "read_rows", "summarize", "tabulate",
           "totals", "write_csv"]
