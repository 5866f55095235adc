import dataclasses
import math

import numpy as np
import pybullet as pb
import pytest
import trimesh

from robots.finger import FingerSpec, deflection_angle
from robots.kinematics import READY_Q
from sim.control import JointPath
from sim.exceptions import CommandError, OptionsError
from sim.noise import NoiseModel, worst_case_link_error
from sim.sinking import measure_sinking
from sim.world import (
    CONTACT_PENETRATION_TOLERANCE,
    END_STOP_LINK,
    World,
    WorldOptions,
)
from sim.world_options import OBJECT_SKIN

THRESHOLD = math.radians(15.0)
Q0 = np.array(READY_Q)


def _move(world, kin, q_from, offset, **path_kw):
    """Arm angles that shift the (undeflected) distal link by ``offset`` [m]; run there."""
    target = kin.link_poses(q_from)[FingerSpec.DISTAL]
    target[:3, 3] += offset
    res = kin.ik(FingerSpec.DISTAL, target, q_from)
    assert res.success
    return res.q, JointPath(res.q, **path_kw)


def _side_box(kin):
    """Place a box 1 cm in front of the finger, its top edge 46 mm below the joint."""
    tip = kin.link_poses(Q0)[FingerSpec.DISTAL][:3, 3]  # distal centre: z spans +-0.03
    return {"kind": "box", "size": [0.06, 0.1, tip[2] - 0.01],
            "position": [tip[0] + 0.01 + 0.01 + 0.03, tip[1]]}


def _press(world, kin, depth):
    """Move into the box face by ``depth`` [m] beyond first contact, then hold; max deflection."""
    q1, path = _move(world, kin, Q0, [0.01 + depth, 0.0, 0.0], max_velocity=0.1)
    peak = 0.0
    world.step(path)
    while not world.path_done:
        obs = world.step()
        peak = max(peak, deflection_angle(obs.finger_angles))
    for _ in range(60):
        obs = world.step()
    return q1, deflection_angle(obs.finger_angles)


@pytest.mark.parametrize("form", ["box", "mesh"])
def test_depths_are_into_the_true_solid_not_pybullets_skin(kin, tmp_path, form):
    spec = _side_box(kin)
    if form == "mesh":  # the same box as a (convex) mesh file: the same hull
        path = tmp_path / "box.stl"
        trimesh.creation.box(extents=spec["size"]).export(path)
        spec = {"kind": "mesh", "path": str(path), "position": spec["position"]}
    with World([spec]) as world:
        _press(world, kin, 0.015)
        body = world.objects[0].body
        raw = [-p[8] for p in pb.getContactPoints(bodyA=world.robot, bodyB=body,
                                                  physicsClientId=world.client)
               if world.link_names.get(p[3]) == FingerSpec.DISTAL]
        ours = [d for _, _, d in world.sensing_contacts()]
        assert raw and len(raw) == len(ours)
        assert world.objects[0].margin == OBJECT_SKIN  # either is its hull grown by the skin
        np.testing.assert_allclose(np.array(raw) - OBJECT_SKIN, ours, atol=1e-12)
        assert world.max_sensing_penetration < 0.1e-3  # into the true box: 0.06 mm measured


def test_a_link_inside_an_object_without_a_contact_point_is_counted(kin):
    """The depth is read from overlaps too, not only from the contact manifold.

    A triangle shell once let the distal link 2.5 mm into a concave mesh with no contact
    point, and a depth read from contact points alone stayed 0. Here the object's
    contacts with the distal link are switched off and the object is moved onto it.
    """
    with World([_side_box(kin)]) as world:
        body, cid = world.objects[0].body, world.client
        distal = next(i for i, n in world.link_names.items() if n == FingerSpec.DISTAL)
        pb.setCollisionFilterPair(world.robot, body, distal, -1, 0, physicsClientId=cid)
        world.step()
        assert world.max_sensing_penetration == 0.0
        centre = kin.link_poses(Q0)[FingerSpec.DISTAL][:3, 3]
        pos, quat = pb.getBasePositionAndOrientation(body, physicsClientId=cid)
        # the box's -x face 2 mm past the link's centre plane, towards the joint's side
        half_x = 0.5 * world.objects[0].shape.half_extents[0] * 2
        pb.resetBasePositionAndOrientation(body, [centre[0] + half_x - 0.002, pos[1], pos[2]],
                                           quat, physicsClientId=cid)
        world.step()
        assert not [p for p in pb.getContactPoints(bodyA=world.robot, bodyB=body,
                                                   physicsClientId=cid) if p[3] == distal]
        assert world.max_sensing_penetration > 0.005  # the link is 7.5 mm wide each way


def test_pressing_into_a_box_deflects_past_the_threshold_and_the_box_stays(kin):
    with World([_side_box(kin)]) as world:
        pose0 = world.object_poses()[0]
        _, held = _press(world, kin, 0.015)
        assert held > THRESHOLD
        assert world.sensing_contacts()
        assert world.rigid_collision_count == 0
        assert world.max_sensing_penetration < CONTACT_PENETRATION_TOLERANCE
        assert world.max_sensing_penetration < 0.1e-3  # measured 0.06 mm
        np.testing.assert_array_equal(world.object_poses()[0], pose0)


def test_pressing_past_the_joint_limit_is_a_rigid_collision(kin):
    with World([_side_box(kin)]) as world:
        _press(world, kin, 0.05)
        assert world.rigid_collision_count >= 1
        assert {e.link for e in world.rigid_collisions} == {END_STOP_LINK}


def test_finger_springs_back_within_a_degree_in_half_a_second(kin):
    with World([_side_box(kin)]) as world:
        _press(world, kin, 0.015)
        world.step(JointPath(Q0, max_velocity=0.3))
        while world.sensing_contacts():
            world.step()
        released = world.time
        settled = None
        while world.time < released + 1.0:
            world.step()
            if deflection_angle(world.true_state()[1]) > math.radians(1.0):
                settled = None
            elif settled is None:
                settled = world.time
        assert settled is not None and settled - released < 0.5


@pytest.mark.parametrize("seed", range(3))
def test_free_space_motion_keeps_deflection_under_a_quarter_threshold(seed):
    rng = np.random.default_rng(seed)
    with World() as world:
        lo, hi = world.arm_lower, world.arm_upper
        waypoints = np.clip(Q0 + rng.uniform(-0.5, 0.5, size=(3, 7)), lo, hi)
        waypoints[:, 1] = np.minimum(waypoints[:, 1], 0.0)  # keep the finger above the table
        world.step(JointPath(waypoints))
        peak = 0.0
        while not world.path_done:
            world.step()
            peak = max(peak, deflection_angle(world.true_state()[1]))
        assert peak < THRESHOLD / 4
        assert world.rigid_collision_count == 0
        q, _ = world.true_state()
        for _ in range(120):
            world.step()
        np.testing.assert_allclose(world.true_state()[0], waypoints[-1], atol=2e-3)
        del q


def test_path_speed_respects_the_velocity_limit():
    with World() as world:
        target = Q0 + 0.3
        world.step(JointPath(target, max_velocity=0.2))
        prev = world.true_state()[0]
        fastest = 0.0
        while not world.path_done:
            world.step()
            q = world.true_state()[0]
            fastest = max(fastest, float(np.max(np.abs(q - prev))) / world.options.time_step)
            prev = q
        assert fastest < 0.2 * 1.1


def test_driving_a_rigid_link_into_an_object_is_recorded():
    # A tall box where the wrist passes when joint 1 turns.
    box = {"kind": "box", "size": [0.1, 0.1, 0.58], "position": [0.3 * math.cos(0.8),
                                                                 0.3 * math.sin(0.8)]}
    with World([box]) as world:
        world.run(JointPath(Q0 + np.array([1.0, 0, 0, 0, 0, 0, 0]), max_velocity=0.3),
                  max_time=5.0)
        assert world.rigid_collision_count >= 1
        links = {e.link for e in world.rigid_collisions}
        assert FingerSpec.DISTAL not in links
        assert all(e.other == "box" and e.depth >= 0.0 for e in world.rigid_collisions)
        world.reset()
        assert world.rigid_collision_count == 0


def _rollout(world, seed, n=300):
    obs0 = world.reset(seed)
    out = [np.concatenate([[obs0.t], obs0.q_arm, obs0.finger_angles])]
    world.step(JointPath(Q0 + 0.2))
    for _ in range(n):
        obs = world.step()
        out.append(np.concatenate([[obs.t], obs.q_arm, obs.finger_angles]))
    return np.array(out)


def test_same_seed_same_observations_bit_for_bit(kin):
    opts = WorldOptions(noise=dataclasses.replace(NoiseModel.paper(), dropout_probability=0.1))
    with World([_side_box(kin)], opts) as a, World([_side_box(kin)], opts) as b:
        ra = _rollout(a, 7)
        np.testing.assert_array_equal(ra, _rollout(b, 7))
        np.testing.assert_array_equal(ra, _rollout(a, 7))  # after reset in the same world
        assert not np.array_equal(ra, _rollout(a, 8))


def test_noise_is_bounded_and_observations_are_read_only():
    noise = NoiseModel.paper()
    with World(options=WorldOptions(noise=noise), seed=3) as world:
        for _ in range(200):
            obs = world.step()
            q, f = world.true_state()
            assert np.all(np.abs(obs.q_arm - q) <= noise.arm_joint_bound)
            assert np.all(np.abs(obs.finger_angles - f) <= noise.finger_angle_bound)
        with pytest.raises(ValueError):
            obs.q_arm[0] = 1.0


def test_sample_rate_holds_readings_and_dropouts_keep_old_stamps():
    noise = NoiseModel(sample_rate=30.0, dropout_probability=0.3)
    with World(options=WorldOptions(noise=noise), seed=1) as world:
        stamps = {world.step().t for _ in range(480)}  # 2 s
        assert len(stamps) < 0.8 * 60
        gaps = np.diff(sorted(stamps))
        assert np.all(gaps >= 1.0 / 30.0 - world.options.time_step)


def test_worst_case_link_error_covers_paper_noise(kin):
    bound = worst_case_link_error(NoiseModel.paper(), kin)
    # Arm encoders: under the paper's 0.5 mm; deflection 0.5 deg per axis at 67 mm.
    arm_only = worst_case_link_error(dataclasses.replace(NoiseModel.paper(),
                                                         finger_angle_bound=0.0), kin)
    assert arm_only[FingerSpec.DISTAL] <= 0.5e-3
    assert bound[FingerSpec.DISTAL] > bound[FingerSpec.PROXIMAL]
    slow = worst_case_link_error(dataclasses.replace(NoiseModel.paper(), sample_rate=15.0),
                                 kin, max_link_speed=0.03)
    assert slow[FingerSpec.DISTAL] == pytest.approx(bound[FingerSpec.DISTAL] + 0.002)


@pytest.mark.parametrize(
    ("waypoints", "kw", "match"),
    [
        (np.zeros(6), {}, "waypoints must be"),
        (Q0 + np.array([0, 0, 0, 5.0, 0, 0, 0]), {}, "joint 4"),
        (Q0, {"max_velocity": 0.0}, "max_velocity"),
    ],
)
def test_bad_commands_are_rejected(waypoints, kw, match):
    with World() as world, pytest.raises(CommandError, match=match):
        world.step(JointPath(waypoints, **kw))


def test_noise_presets_by_name():
    assert NoiseModel.from_name("paper") == NoiseModel.paper()
    assert NoiseModel.from_name("none") == NoiseModel()
    with pytest.raises(ValueError, match="known: none, paper"):
        NoiseModel.from_name("loud")


def test_an_axial_push_is_not_sensed_and_the_rigid_box_keeps_the_link_out(kin):
    """The sensing blind spot: a force along the finger passes through the compliant joint.

    The finger points straight down onto a box top 5 mm below its tip; pushing on
    1 mm past the touch does not bend the joint (measured 0.26 deg), and the box,
    rigid as the paper assumes, stalls the arm rather than let the link in (measured
    0.08 mm; 0.86 mm with pybullet's 50 solver iterations; ``max_sensing_penetration``,
    reported by episodes as ``finger_penetration_max_mm``).
    """
    centre = kin.link_poses(Q0)[FingerSpec.DISTAL][:3, 3]  # distal centre: z spans +-0.03
    top = centre[2] - 0.03 - 0.005  # 5 mm below the tip
    box = {"kind": "box", "size": [0.1, 0.1, top], "position": [centre[0], centre[1]]}
    with World([box]) as world:
        _, path = _move(world, kin, Q0, [0.0, 0.0, -0.006], max_velocity=0.1)
        world.step(path)
        peak = 0.0
        while not world.path_done:
            peak = max(peak, deflection_angle(world.step().finger_angles))
        assert world.sensing_contacts()
        assert peak < math.radians(1.0)  # far under the 15 deg detector threshold
        assert world.max_sensing_penetration < 0.15e-3


def test_a_tilted_push_is_sensed_before_the_link_sinks_into_the_box():
    """A finger tilted 0.35 rad, pushed straight down at 10 mm/s (``explorer bench sinking``).

    The distal link is not in the box when the deflection reaches 8 or 15 deg (measured
    0 mm; with pybullet's 50 solver iterations it sank 7.7 mm and never bent to 8 deg).
    """
    result = measure_sinking(tilt=0.35)
    assert result["rigid_collisions"] == 0
    assert result["sinking_mm"]["8deg"] is not None and result["sinking_mm"]["8deg"] <= 0.2
    assert result["sinking_mm"]["15deg"] is not None and result["sinking_mm"]["15deg"] <= 0.2
    assert result["max_sinking_mm"] < 0.6  # measured 0.52 mm, when the jammed tip slips


@pytest.mark.parametrize(
    ("fields", "match"),
    [
        ({"solver_iterations": 0}, "solver_iterations"),
        ({"solver_iterations": 50.0}, "solver_iterations"),
        ({"sub_steps": -1}, "sub_steps"),
        ({"contact_erp": 1.5}, "contact_erp"),
        ({"contact_stiffness": 1e6}, "go together"),
        ({"contact_stiffness": -1.0, "contact_damping": 1.0}, "contact_stiffness"),
        ({"arm_effort_scale": 0.0}, "arm_effort_scale"),
        ({"engine": (("numSolverIterations", 10),)}, "unknown engine parameters"),
    ],
)
def test_bad_solver_options_are_rejected(fields, match):
    with pytest.raises(OptionsError, match=match):
        WorldOptions(**fields)


def test_the_simulated_finger_is_its_box_with_edges_rounded_by_the_spec_edge_radius() -> None:
    """Bullet rounds a URDF box by its collision margin; the model says by how much."""
    import pybullet as pb

    w = World([{"kind": "sphere", "radius": 0.025, "position": [0.8, 0.5]}])
    try:
        cid, rho = w.client, w.spec.edge_radius
        link = next(k for k, v in w.link_names.items() if v == w.spec.DISTAL)
        state = pb.getLinkState(w.robot, link, computeForwardKinematics=True, physicsClientId=cid)
        p = np.asarray(state[0])
        R = np.asarray(pb.getMatrixFromQuaternion(state[1])).reshape(3, 3)
        half = 0.5 * np.asarray(w.spec.distal.size)
        ball = pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.005, physicsClientId=cid)
        # a ball touching the sharp box at a face, an edge and a corner
        for corner in ([1, 0, 0], [1, 1, 0], [1, 1, 1]):
            c = np.asarray(corner, dtype=float)
            u = c / np.linalg.norm(c)
            on_box = c * half + (1 - c) * 0.0
            body = pb.createMultiBody(0, ball, basePosition=(R @ (on_box + 0.005 * u) + p).tolist(),
                                      physicsClientId=cid)
            pb.performCollisionDetection(physicsClientId=cid)
            gap = min(q[8] for q in pb.getClosestPoints(w.robot, body, 0.01, linkIndexA=link,
                                                         physicsClientId=cid))
            k = int(c.sum())  # the rounded solid is rho (sqrt k - 1) short of the sharp box
            assert gap == pytest.approx(rho * (np.sqrt(k) - 1.0), abs=2e-5)
            pb.removeBody(body, physicsClientId=cid)
    finally:
        w.close()


def test_a_streamed_reference_is_tracked_without_stopping():
    """One setpoint per tick along a joint ramp: the arm moves at the streamed speed.

    The whole way, that is: a JointPath re-sent each tick would start every segment from rest.
    """
    from sim.control import JointSetpoint

    with World() as world:
        dt, qd = world.options.time_step, np.array([0.0, 0.1, 0.0, -0.1, 0.0, 0.1, 0.0])
        q = np.array(Q0)
        lags, speeds = [], []
        prev = world.true_state()[0]
        for k in range(240):
            q = q + qd * dt
            world.step(JointSetpoint(q, qd))
            now = world.true_state()[0]
            if k >= 60:  # after the first quarter second
                lags.append(float(np.max(np.abs(now - q))))
                speeds.append(float(np.max(np.abs(now - prev))) / dt)
            prev = now
        assert max(lags) < 0.002  # rad
        assert min(speeds) > 0.09 and max(speeds) < 0.11
        assert np.allclose(world.commanded(), q)


def test_physics_wall_time_is_the_stepping_part_of_the_wall_time_and_resets(kin):
    import time

    with World([_side_box(kin)]) as w:
        assert w.physics_wall_time == 0.0
        t0 = time.perf_counter()
        for _ in range(50):
            w.step()
        wall = time.perf_counter() - t0
        spent = w.physics_wall_time
        assert 0.0 < spent <= wall
        w.step()
        assert w.physics_wall_time > spent  # it accumulates
        w.reset()
        assert w.physics_wall_time == 0.0
