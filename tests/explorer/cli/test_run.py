"""`explorer run`: files, determinism, bad flags, interruption."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import trimesh

from explorer import cli
from explorer.exceptions import InvalidInputError
from explorer.io.map_io import read_map_arrays
from explorer.runtime.config import parse_object

FAST = ["--strategy", "random", "--budget", "2", "--quiet"]


def test_run_writes_its_five_files_and_same_seed_gives_same_bytes(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert cli.main(["run", *FAST, "--seed", "3", "--noise", "paper", "--out", str(a)]) == 0
    out = capsys.readouterr().out
    assert "soundness_violations" in out and str(a) in out
    assert cli.main(["run", *FAST, "--seed", "3", "--noise", "paper", "--out", str(b)]) == 0
    assert sorted(p.name for p in a.iterdir()) == [
        "episode.json", "map.npz", "map.png", "object.obj", "trajectory.npz"]
    assert (a / "map.npz").read_bytes() == (b / "map.npz").read_bytes()
    assert (a / "trajectory.npz").read_bytes() == (b / "trajectory.npz").read_bytes()
    ep = json.loads((a / "episode.json").read_text())
    m = ep["metrics"]
    for key in (
        "soundness_violations",
        "soundness_violations_centre",
        "contact_error_max_mm",
        "contact_error_mean_mm",
        "contact_error_p95_mm",
        "coverage",
        "coverage_5mm",
        "coverage_5mm_bound",
        "contacts_detected",
        "false_contacts",
        "contact_sets_localized",
        "contact_sets_bounding",
        "rigid_collisions",
        "finger_penetration_max_mm",
        "map_nodes",
        "map_bytes",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "planning_time_p50_s",
    ):
        assert key in m
    assert m["soundness_violations"] == 0
    assert m["finger_penetration_max_mm"] >= 0.0
    assert m["planning_time_p50_s"] is None  # no planner in this strategy: null, not invented
    assert ep["config"]["seed"] == 3 and ep["config"]["noise"] == "paper"
    assert ep["object"]["kind"] == "box" and len(ep["object"]["position"]) == 3
    arrays = read_map_arrays(a / "map.npz")
    assert arrays["states"].dtype == np.uint8
    # the true object as placed, world frame, named in episode.json, for outside tools
    assert ep["object_mesh"] == "object.obj"
    mesh = trimesh.load(a / "object.obj", force="mesh")
    assert mesh.is_watertight
    half = 0.5 * np.asarray(ep["object"]["size"])
    centre = np.asarray(ep["object"]["position"])
    if abs(ep["object"].get("yaw", 0.0)) < 1e-12:
        np.testing.assert_allclose(mesh.bounds, [centre - half, centre + half], atol=1e-9)
    np.testing.assert_allclose(mesh.volume, np.prod(2 * half), rtol=1e-9)
    np.testing.assert_allclose(mesh.centroid, centre, atol=1e-9)


@pytest.mark.parametrize(
    "argv",
    [
        ["--object", "teapot"],
        ["--object", "box:0.1,0.2"],
        ["--object", "sphere:-1"],
        ["--object", "missing.obj"],
        ["--budget", "-1"],
        ["--resolution", "0"],
        ["--resolution", "nan"],
        ["--noise", "loud"],
        ["--strategy", "nonsense"],
        ["--strategy", "random", "--cost", "narrowing=1"],
        ["--position", "0.5"],
        ["--scale", "0"],
        ["--seed", "x"],
        ["--position", "0.0", "0.0"],  # inside the arm's base
        ["--object-skin", "-0.001"],
        ["--object-skin", "nan"],
        ["--contact-radius", "-1"],
        ["--contact-radius", "span"],
        ["--option", "stroke"],  # no value
        ["--option", "=1"],  # no key
        ["--option", "no_such_option=1"],
        ["--option", "stroke=-1"],
        ["--option", "stroke=0.1", "--option", "stroke=0.2"],
    ],
)
def test_bad_flags_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, argv):
    out = tmp_path / "out"
    code = cli.main(["run", "--budget", "1", "--quiet", "--out", str(out), *argv])
    assert code == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("explorer: error:"), err
    assert not out.exists()


def test_contact_radius_flag_reaches_the_config():
    from explorer.cli.commands import episode_config_of
    from explorer.cli.parser import build_parser

    parser = build_parser()
    base = ["run", "--budget", "1"]
    assert episode_config_of(parser.parse_args(base)).contact_radius == 1.5
    assert episode_config_of(parser.parse_args([*base, "--contact-radius", "2"])).contact_radius \
        == 2.0
    assert episode_config_of(parser.parse_args([*base, "--contact-radius", "None"])
                             ).contact_radius is None


def test_parse_object_forms(tmp_path):
    assert parse_object("box:0.1,0.2,0.3")["size"] == [0.1, 0.2, 0.3]
    c = parse_object("cylinder:0.02,0.1", [0.4, 0.1], yaw=0.3, scale=2.0)
    assert (c["radius"], c["height"], c["position"], c["yaw"], c["scale"]) == (
        0.02,
        0.1,
        [0.4, 0.1],
        0.3,
        2.0,
    )
    assert parse_object("l_block")["kind"] == "l_block"
    mesh = tmp_path / "thing.STL"
    mesh.write_text("solid x\nendsolid x\n")
    assert parse_object(str(mesh))["kind"] == "mesh"
    with pytest.raises(InvalidInputError, match="unknown object"):
        parse_object("l_block:1,2")


def test_an_interrupted_run_leaves_no_file(tmp_path):
    import threading

    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "explorer.cli",
            "run",
            "--strategy",
            "random",
            "--budget",
            "600",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    seen: list[str] = []
    started = threading.Event()

    def watch() -> None:  # the progress bar shows once the episode is under way
        assert proc.stderr is not None
        while chunk := proc.stderr.read(64):
            seen.append(chunk)
            if "sim s" in "".join(seen):
                started.set()

    reader = threading.Thread(target=watch, daemon=True)
    reader.start()
    assert started.wait(timeout=240), "".join(seen)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=120)
    except subprocess.TimeoutExpired:  # say where it hangs before failing
        proc.send_signal(signal.SIGUSR1)
        time.sleep(3.0)
        proc.kill()
        reader.join(timeout=10)
        pytest.fail("no exit 120 s after SIGINT; stacks:\n" + "".join(seen)[-6000:])
    reader.join(timeout=10)
    err = "".join(seen)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert not out.exists() or not any(out.iterdir())
    leftovers = [p for p in tmp_path.rglob("*") if p.is_file()]
    assert leftovers == []
    # nothing half-made either: at most the empty --out folder, no temporary file or folder
    left = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    assert left in ([], ["out"]), left


def test_the_summary_says_when_the_finger_sank_deeper_than_the_margin() -> None:
    from types import SimpleNamespace

    from explorer.cli.run import summary

    def notes(pen_mm: float) -> list[str]:
        result = SimpleNamespace(margin=0.0002, tip_margin=0.0012, strategy={"name": "planned"},
                                 metrics={"finger_penetration_max_mm": pen_mm})
        return [x for x in summary(result, {}).splitlines() if x.startswith("note:")]

    assert notes(1.14) == []
    (note,) = notes(1.84)
    assert "1.84 mm" in note and "1.40 mm margin" in note and "unsound" in note


def test_the_summary_says_when_the_strategy_stood_idle_and_touched_nothing() -> None:
    """A strategy that never started a probe says so.

    Measured: ``--option psi=0.785`` on the default box, 60 s: 0 contacts, idle 60 s, 63 of
    63 decisions without a candidate (every probe's start out of the arm's space).
    """
    from types import SimpleNamespace

    from explorer.cli.run import summary

    def notes(idle: float, contacts: int) -> list[str]:
        strategy = {"name": "planned", "time_by_motion": {"idle": idle, "approach": 60 - idle},
                    "stats": {"no_candidate": 63}}
        result = SimpleNamespace(margin=0.0003, tip_margin=0.0, strategy=strategy,
                                 metrics={"sim_time_s": 60.0, "contacts_detected": contacts,
                                          "finger_penetration_max_mm": 0.0})
        return [x for x in summary(result, {}).splitlines() if x.startswith("note:")]

    (note,) = notes(60.0, 0)
    assert "idle 60 of 60 s" in note and "63 decisions" in note and "standoff" in note
    assert notes(60.0, 3) == []  # it touched something: not idle for want of a start
    assert notes(20.0, 0) == []  # it moved


def test_options_reach_the_strategy_as_json_values():
    from explorer.runtime.config import parse_options

    assert parse_options(["stroke=0.12", "blend=true", "side_levels=[0.25]", "planner=bitstar"]
                         ) == {"stroke": 0.12, "blend": True, "side_levels": [0.25],
                               "planner": "bitstar"}
