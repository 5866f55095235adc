"""Every notebook runs top to bottom (with small budgets) and writes what it says."""

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))

#: Files each notebook's code writes in its working folder (paths relative to it).
# (explorer.evaluation.episodes.write_outputs)
_EPISODE = ("episode.json", "map.npz", "map.png", "object.obj")
WRITES = {
    "01_quickstart": [f"runs/quickstart/{f}"
                      for f in (*_EPISODE, "trajectory.npz", "replay.rrd")],
    "02_custom_cost": [],
    "03_free_space_and_grasps": [
        f"runs/grasping/{f}"
        for f in (*_EPISODE, "map.bt", "map.ot", "map.bound.ply", "map.surface.obj",
                  "map.points.ply", "grasps.json", "grasps.png")
    ],
}


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 1
    assert {p.stem for p in NOTEBOOKS} == set(WRITES)  # a new notebook says what it writes


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    monkeypatch.setenv("EXPLORER_NOTEBOOK_BUDGET", "8")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    errors = [
        o
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
        if o.get("output_type") == "error"
    ]
    assert not errors
    # the notebook wrote what it says, in its working folder, and left nothing half-written
    written = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file()}
    assert set(WRITES[path.stem]) <= written, sorted(written)
    assert not [f for f in written if ".tmp" in Path(f).name], sorted(written)
