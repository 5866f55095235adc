"""`explorer run` on generated objects and on repaired mesh files (the must-show of issue 14)."""

import json

import pytest

from explorer import cli
from explorer.evaluation.compare import tasks_of
from explorer.exceptions import InvalidInputError
from explorer.runtime.config import expand_objects, parse_object
from sim.generated import TEST_SET, generate
from tests.robots.test_mesh_repair import edge_sharing_boxes, holed_box


def test_gen_forms_take_the_generators_placement_unless_given():
    g = generate("superquadric", 100)
    spec = parse_object("gen:superquadric:100")
    assert spec == {
        "kind": "generated",
        "family": "superquadric",
        "seed": 100,
        "position": list(g.position[:2]),
        "yaw": g.yaw,
        "scale": 1.0,
    }
    moved = parse_object("gen:superquadric:100", [0.55, 0.02], yaw=0.5)
    assert moved["position"] == [0.55, 0.02] and moved["yaw"] == 0.5
    assert parse_object("box")["yaw"] == 0.0 and parse_object("box")["position"] == [0.5, 0.0]


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("gen:teapot:1", "families: superquadric"),
        ("gen:union:-1", "integer >= 0"),
        ("gen:union:1.5", "integer >= 0"),
        ("gen:union", "gen:FAMILY:SEED"),
    ],
)
def test_bad_gen_forms_are_refused(text, match):
    with pytest.raises(InvalidInputError, match=match):
        parse_object(text)


def test_compare_expands_gen_test_to_the_20_test_objects():
    objects = expand_objects(["box", "gen:test", "gen:union:7"])
    assert objects == ["box", *(f"gen:{f}:{s}" for f, s in TEST_SET), "gen:union:7"]
    assert len(tasks_of(objects, ["random"], [0], 1.0)) == 22


def test_run_on_a_generated_object_records_its_placement(tmp_path):
    out = tmp_path / "g"
    argv = [
        "run",
        "--object",
        "gen:superquadric:100",
        "--strategy",
        "random",
        "--budget",
        "2",
        "--quiet",
        "--out",
        str(out),
    ]
    assert cli.main(argv) == 0
    ep = json.loads((out / "episode.json").read_text())
    g = generate("superquadric", 100)
    obj = ep["object"]
    assert (obj["kind"], obj["family"], obj["seed"]) == ("generated", "superquadric", 100)
    assert obj["position"] == pytest.approx(list(g.position), abs=1e-12)
    assert obj["yaw"] == g.yaw
    assert ep["metrics"]["soundness_violations"] == 0


@pytest.mark.slow
# 40 s: the probes start from the target volume, 10-40 mm out, and both objects are touched
@pytest.mark.parametrize("make", [holed_box, edge_sharing_boxes])
def test_a_repaired_mesh_gives_a_sound_map(tmp_path, capsys, make):
    path = tmp_path / "broken.obj"
    make(path)
    out = tmp_path / "run"
    argv = [
        "run",
        "--object",
        str(path),
        "--strategy",
        "scripted",
        "--budget",
        "40",
        "--quiet",
        "--out",
        str(out),
    ]
    assert cli.main(argv) == 0
    assert f"object file {path}: repaired (" in capsys.readouterr().err
    m = json.loads((out / "episode.json").read_text())["metrics"]
    assert m["contacts_detected"] > 0  # the finger touched the repaired solid
    assert m["soundness_violations"] == 0
