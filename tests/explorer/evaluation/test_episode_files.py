"""``object.obj`` beside ``episode.json``: the true object as placed, for outside tools."""

import json

import numpy as np
import pytest
import trimesh

from explorer.evaluation.episodes import run_episode, write_episode
from explorer.evaluation.metrics import SOLID_METRICS
from explorer.evaluation.solids import Solid, placed_solid, world_mesh
from explorer.runtime.config import EpisodeConfig, parse_object
from explorer.runtime.strategy import Strategy
from explorer.strategies import make_strategy
from robots.kinematics import READY_Q
from robots.poses import make_pose, rotation_about
from robots.shapes import Cylinder, Sphere
from sim.control import JointPath
from sim.world import END_STOP_LINK
from tests.object_files import CUBE_URDF


@pytest.mark.parametrize("shape", [Cylinder(0.06, 0.1), Cylinder(0.012, 0.2), Sphere(0.06),
                                   Sphere(0.015)])
def test_exported_curves_lie_within_two_hundredths_of_a_mm_inside_the_surface(shape):
    pose = make_pose(rotation_about([0, 0, 1], 0.7), [0.5, -0.1, 0.05])
    solid = Solid(shape, pose)
    tm = world_mesh(solid)
    assert tm.is_watertight
    pts, _ = trimesh.sample.sample_surface(tm, 20000, seed=1)
    sd = solid.signed_distance(np.concatenate([pts, tm.vertices, tm.triangles_center]))
    assert sd.max() <= 1e-9  # inscribed: never outside the true solid
    assert sd.min() >= -2e-5  # and within 0.02 mm of its surface


def _episode(obj: str, tmp_path):
    cfg = EpisodeConfig(object=parse_object(obj), strategy="random", budget=0.5, seed=1)
    result = run_episode(cfg)
    return result, write_episode(result, tmp_path)


def test_a_mesh_object_is_written_in_the_world_frame(tmp_path):
    _, files = _episode("u_channel", tmp_path)
    doc = json.loads(files["episode"].read_text())
    assert doc["object_mesh"] == "object.obj" and files["object"] == tmp_path / "object.obj"
    written = trimesh.load(tmp_path / "object.obj", force="mesh")
    solid = placed_solid(doc["object"])
    assert solid is not None and written.is_watertight
    # every written vertex is on the placed solid's surface, and the volumes agree
    assert np.abs(solid.signed_distance(np.asarray(written.vertices))).max() < 1e-9
    truth = solid.shape.to_trimesh()
    np.testing.assert_allclose(written.volume, truth.volume, rtol=1e-9)


def test_the_physics_time_is_written_and_is_part_of_the_loop(tmp_path):
    result, files = _episode("box", tmp_path)
    m = json.loads(files["episode"].read_text())["metrics"]
    assert m["physics_wall_time_s"] == result.metrics["physics_wall_time_s"]
    assert 0.0 < m["physics_wall_time_s"] < m["loop_wall_time_s"]


def test_a_urdf_object_has_no_mesh_and_null_solid_metrics(tmp_path):
    urdf = tmp_path / "thing.urdf"
    urdf.write_text(CUBE_URDF)
    out = tmp_path / "out"
    _, files = _episode(str(urdf), out)
    doc = json.loads(files["episode"].read_text())
    assert doc["object_mesh"] is None and "object" not in files
    assert sorted(p.name for p in out.iterdir()) == ["episode.json"]
    for key in SOLID_METRICS:
        assert doc["metrics"][key] is None, key
    # what needs no ground truth is still counted
    assert doc["metrics"]["contact_voxels"] >= 0 and doc["metrics"]["map_nodes"] >= 1


class _TurnIntoTheBox(Strategy):
    """Turn joint 1 by 1 rad: the finger sweeps through a tall box there (rigid collisions)."""

    name = "turn_into_the_box"
    options_class = type(make_strategy("random").options)

    def reset(self, ctx, obs):
        self.sent = False

    def next_command(self, tick, sweeper):
        if self.sent:
            return None
        self.sent = True
        return JointPath(np.array(READY_Q) + np.array([1.0, 0, 0, 0, 0, 0, 0]), max_velocity=0.3)


def test_episode_json_names_each_rigid_collision(tmp_path):
    box = {"kind": "box", "size": [0.1, 0.1, 0.58],
           "position": [0.3 * np.cos(0.8), 0.3 * np.sin(0.8)]}
    result = run_episode(EpisodeConfig(object=box, budget=5.0), strategy=_TurnIntoTheBox())
    doc = json.loads(write_episode(result, tmp_path)["episode"].read_text())
    events = doc["metrics"]["rigid_collision_events"]
    assert doc["metrics"]["rigid_collisions"] == len(events) >= 1
    rigid = {"finger_proximal", END_STOP_LINK} | {f"panda_link{i}" for i in range(9)}
    assert all(e["other"] == "box" and e["link"] in rigid and e["depth_mm"] >= 0
               and 0.0 < e["t_s"] <= 5.0 for e in events)
    assert [e["t_s"] for e in events] == sorted(e["t_s"] for e in events)
