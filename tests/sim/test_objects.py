import numpy as np
import pybullet as pb
import pytest

from robots.finger import FingerSpec
from robots.kinematics import READY_Q
from sim.exceptions import ObjectPlacementError, ObjectSpecError
from sim.world import World


def _specs(files):
    return [
        {"kind": "box", "size": [0.06, 0.04, 0.08], "position": [0.5, 0.0], "yaw": 0.3},
        {"kind": "cylinder", "radius": 0.025, "height": 0.08, "position": [0.5, 0.1]},
        {"kind": "sphere", "radius": 0.03, "position": [0.5, -0.1, 0.03]},
        {"kind": "l_block", "position": [0.6, 0.0], "yaw": 1.0},
        {"kind": "u_channel", "position": [0.6, 0.15], "scale": 1.5},
        {"kind": "mesh", "path": str(files["obj"]), "position": [0.6, -0.15], "scale": 0.5},
        {"kind": "mesh", "path": str(files["stl"]), "position": [0.7, 0.0]},
        {"kind": "urdf", "path": str(files["urdf"]), "position": [0.7, 0.15], "yaw": 0.2},
    ]


def test_every_object_kind_loads_and_rests_on_the_table(mesh_files):
    with World(_specs(mesh_files)) as world:
        assert len(world.objects) == 8
        for obj in world.objects:
            lo, _ = pb.getAABB(obj.body, -1, physicsClientId=world.client)
            # the AABB is padded by 1 mm (a concave mesh's compound twice) past the skin
            assert lo[2] > -0.002 - obj.margin - 1e-6, obj.name
            if obj.shape is not None:
                pts = obj.shape.to_trimesh().vertices @ obj.pose[:3, :3].T + obj.pose[:3, 3]
                assert pts[:, 2].min() == pytest.approx(0.0, abs=1e-9)
            assert len(obj.placement["position"]) == 3


def test_placement_records_what_was_used(mesh_files):
    with World([{"kind": "u_channel", "position": [0.6, 0.1], "yaw": 0.5, "scale": 2.0}]) as w:
        p = w.objects[0].placement
        assert p["kind"] == "u_channel" and p["scale"] == 2.0 and p["yaw"] == 0.5
        assert p["position"][2] == pytest.approx(0.06)  # half of the scaled 0.06 m height


def test_a_concave_mesh_collides_as_a_solid_not_its_hull_nor_a_shell():
    with World([{"kind": "u_channel", "position": [0.6, 0.0, 0.03]}]) as world:
        cid, body = world.client, world.objects[0].body
        skin = world.objects[0].margin
        probe = pb.createMultiBody(
            0.0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.001, physicsClientId=cid),
            basePosition=[0.6, 0.01, 0.03], physicsClientId=cid)
        # Inside the channel's slot: inside the convex hull, outside the solid.
        assert pb.getClosestPoints(probe, body, 0.0, physicsClientId=cid) == ()

        def depth(y: float) -> float:
            pb.resetBasePositionAndOrientation(probe, [0.6, y, 0.03], [0, 0, 0, 1],
                                               physicsClientId=cid)
            pts = pb.getClosestPoints(probe, body, 0.0, physicsClientId=cid)
            return -min(p[8] for p in pts) if pts else 0.0

        # The base spans y in [-25, -10] mm. A ball reaching 2 mm into it from the slot:
        assert depth(-0.011) == pytest.approx(0.002 + skin, abs=1e-6)
        # and one in its middle, 6.5 mm from either face, where a triangle shell has nothing.
        # A compound's depth is its deepest piece's: here 3.1 mm, the ball lies on the
        # diagonal between two of the prisms the section's triangles make.
        assert depth(-0.0175) > 0.003


def test_convexity_test_of_meshes():
    import trimesh

    from robots.shapes import Mesh, l_block
    from sim.objects import _is_convex

    def mesh(m):
        return Mesh(np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces))

    assert _is_convex(mesh(trimesh.creation.box(extents=(0.04, 0.05, 0.06))))
    assert _is_convex(mesh(trimesh.creation.capsule(height=0.05, radius=0.02)))
    assert _is_convex(mesh(trimesh.creation.icosphere(2, radius=0.03)))
    assert not _is_convex(mesh(trimesh.creation.torus(0.05, 0.02)))
    assert not _is_convex(l_block())
    a, b = trimesh.creation.box(extents=(0.02,) * 3), trimesh.creation.box(extents=(0.02,) * 3)
    b.apply_translation([0.05, 0.0, 0.0])
    assert not _is_convex(mesh(trimesh.util.concatenate([a, b])))  # two bodies, each convex
    dented = trimesh.creation.icosphere(2, radius=0.03)
    v = dented.vertices.copy()
    v[0] *= 0.8  # one vertex pushed in
    assert not _is_convex(Mesh(v, np.asarray(dented.faces)))


def test_convex_mesh_collides_as_a_solid_hull(mesh_files):
    """A convex mesh is a solid to pybullet: a ball inside it is in contact, not in a hollow."""
    with World([{"kind": "mesh", "path": str(mesh_files["stl"]), "position": [0.6, 0.0]}]) as world:
        cid = world.client
        probe = pb.createMultiBody(
            0.0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=0.003, physicsClientId=cid),
            basePosition=[0.6, 0.0, 0.02], physicsClientId=cid)  # the 40 mm cube's centre
        pts = pb.getClosestPoints(probe, world.objects[0].body, 0.0, physicsClientId=cid)
        assert pts and min(p[8] for p in pts) < -0.015


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ({"kind": "mesh", "path": "/nonexistent/thing.obj"}, "thing.obj does not exist"),
        ({"kind": "urdf", "path": "/nonexistent/thing.urdf"}, "thing.urdf does not exist"),
        ({"kind": "mesh", "path": "GARBAGE"}, "garbage.obj"),
        ({"kind": "urdf", "path": "BAD_URDF"}, "bad.urdf could not be loaded"),
        ({"kind": "mesh", "path": "OBJ", "scale": 0.0}, "scale must be positive, got 0.0"),
        ({"kind": "mesh", "path": "STL", "scale": -2}, "scale must be positive, got -2"),
        ({"kind": "urdf", "path": "URDF", "scale": 0}, "scale must be positive"),
        ({"kind": "l_block", "scale": -1}, "scale must be positive"),
        ({"kind": "mesh", "path": "URDF"}, "expected one of"),
        ({"kind": "teapot"}, "unknown object kind 'teapot'"),
        ({"kind": "box", "size": [0.1, 0.1]}, "box needs 'size'"),
        ({"kind": "box", "size": [0.1, -0.1, 0.1]}, "box size"),
        ({"kind": "cylinder", "radius": 0.02}, "needs 'height'"),
        ({"kind": "sphere", "radius": 0.02, "position": [0.5]}, "position must be"),
    ],
)
def test_bad_object_specs_raise_clear_errors(mesh_files, spec, match):
    keys = {"GARBAGE": "garbage", "BAD_URDF": "bad_urdf", "OBJ": "obj", "STL": "stl",
            "URDF": "urdf"}
    spec = dict(spec)
    if spec.get("path") in keys:
        spec["path"] = str(mesh_files[keys[spec["path"]]])
    with pytest.raises(ObjectSpecError, match=match):
        World([spec])


@pytest.mark.parametrize(
    "spec",
    [
        {"kind": "box", "size": [0.1, 0.1, 0.1], "position": [0.5, 0.0, 0.02]},
        {"kind": "sphere", "radius": 0.05, "position": [0.5, 0.0, 0.0]},
        {"kind": "l_block", "position": [0.5, 0.0, 0.0]},
        {"kind": "urdf", "path": "URDF", "position": [0.5, 0.0, 0.0]},
    ],
)
def test_objects_through_the_table_are_rejected(mesh_files, spec):
    spec = dict(spec)
    if spec.get("path") == "URDF":
        spec["path"] = str(mesh_files["urdf"])
    with pytest.raises(ObjectPlacementError, match="below the table"):
        World([spec])


def test_objects_in_the_arms_start_pose_are_rejected(kin):
    tip = kin.link_poses(np.array(READY_Q))[FingerSpec.DISTAL][:3, 3]
    spec = {"kind": "box", "size": [0.05, 0.05, 1.0], "position": [tip[0], tip[1]]}
    with pytest.raises(ObjectPlacementError, match="intersects the arm's start pose"):
        World([spec])


@pytest.mark.parametrize("form", ["hull", "pieces"])
def test_bullets_hulls_carry_a_1mm_margin_that_the_objects_replace(form):
    """A small box rests 1 mm higher on a bare meshed cube than on a primitive box.

    A hull, alone or as pieces of a compound, is grown by Bullet's default 1 mm margin;
    :func:`~sim.objects.create_object` sets it to the skin (the next test).
    """
    import trimesh

    from sim.pieces import hull_file

    cid = pb.connect(pb.DIRECT)
    try:
        rest = {}
        for kind in ("primitive", form):
            pb.resetSimulation(physicsClientId=cid)
            if kind == "primitive":
                col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.05] * 3,
                                              physicsClientId=cid)
            elif kind == "hull":
                tm = trimesh.creation.box([0.1, 0.1, 0.1])
                col = pb.createCollisionShape(pb.GEOM_MESH, vertices=tm.vertices.tolist(),
                                              physicsClientId=cid)
            else:  # two halves
                half = np.asarray(trimesh.creation.box([0.05, 0.1, 0.1]).vertices)
                shift = np.array([0.025, 0.0, 0.0])
                path = hull_file((half - shift, half + shift))
                col = pb.createCollisionShape(pb.GEOM_MESH, fileName=str(path),
                                              physicsClientId=cid)
            pb.createMultiBody(0, col, basePosition=[0, 0, 0.05], physicsClientId=cid)
            small = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[0.01] * 3,
                                            physicsClientId=cid)
            body = pb.createMultiBody(0.1, small, basePosition=[0, 0, 0.13], physicsClientId=cid)
            pb.setGravity(0, 0, -9.81, physicsClientId=cid)
            for _ in range(480):
                pb.stepSimulation(physicsClientId=cid)
            rest[kind] = pb.getBasePositionAndOrientation(body, physicsClientId=cid)[0][2]
        assert abs(rest["primitive"] - 0.11) < 5e-5  # the primitive's margin is inside it
        assert abs(rest[form] - rest["primitive"] - 0.001) < 5e-5
    finally:
        pb.disconnect(cid)


@pytest.mark.parametrize("kind", ["box", "cylinder", "sphere", "hull"])
def test_an_object_collides_as_its_true_solid_grown_by_the_skin(kind, tmp_path):
    """An object's distance in pybullet plus its margin is the true one, at corners too.

    Probed at a face, an edge and a corner, just outside the true solid: the collision
    surface is the true solid grown by :data:`sim.world_options.OBJECT_SKIN` (Bullet's default
    margin rounds a primitive box or cylinder inside itself, a corner 0.73 mm short, an
    edge 0.41 mm; and a hull's depths were once corrected for a margin it had not).
    """
    import trimesh

    from sim.objects import collision_margin, create_object
    from sim.world_options import OBJECT_SKIN

    h = np.array([0.03, 0.02, 0.025])  # half extents of the box (and of the hull)
    margin = OBJECT_SKIN
    if kind == "cylinder":
        spec = {"kind": "cylinder", "radius": 0.03, "height": 0.05, "position": [0.5, 0.0]}
        # (outward direction, the true point it leaves from) about the centre
        probes = [([0, 0, 1], [0, 0, 0.025]), ([1, 0, 0], [0.03, 0, 0]),
                  ([1, 0, 1], [0.03, 0.0, 0.025]), ([0, 1, 1], [0, 0.03, 0.025]),
                  ([1, 1, 0], [0.03 / 2**0.5, 0.03 / 2**0.5, 0.0])]
    elif kind == "sphere":
        spec = {"kind": "sphere", "radius": 0.03, "position": [0.5, 0.0]}
        probes = [(u, 0.03 * np.asarray(u) / np.linalg.norm(u))
                  for u in ([0, 0, 1], [1, 0, 0], [1, 1, 1])]
    else:
        if kind == "box":
            spec = {"kind": "box", "size": (2 * h).tolist(), "position": [0.5, 0.0]}
        else:
            # (a concave mesh keeps its 1 mm margin for contacts, which a closest-point
            # query of a ball ignores: test_a_mesh_collides_a_margin_outside_itself...)
            path = tmp_path / "solid.stl"
            trimesh.creation.box(extents=2 * h).export(path)
            spec = {"kind": "mesh", "path": str(path), "position": [0.5, 0.0]}
        probes = [([0, 0, 1], [0, 0, h[2]]), ([1, 0, 0], [h[0], 0, 0]),
                  ([1, 0, 1], [h[0], 0, h[2]]), ([1, 1, 1], h)]
    cid = pb.connect(pb.DIRECT)
    try:
        obj = create_object(spec, cid)
        if kind == "cylinder":  # less the 128-gon's shortfall, 9 um at 30 mm
            assert OBJECT_SKIN - 1e-5 < collision_margin(obj) < OBJECT_SKIN
        else:
            assert collision_margin(obj) == margin
        margin = collision_margin(obj)
        centre = obj.pose[:3, 3]
        ball = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_SPHERE, radius=1e-4,
                                                             physicsClientId=cid),
                                  basePosition=[2.0, 2.0, 2.0], physicsClientId=cid)
        for gap in (0.0005, 0.0001):  # outside the skin, and inside it
            for direction, point in probes:
                u = np.asarray(direction, float) / np.linalg.norm(direction)
                p = centre + np.asarray(point, float) + gap * u
                pb.resetBasePositionAndOrientation(ball, p.tolist(), [0, 0, 0, 1],
                                                   physicsClientId=cid)
                d = min(c[8] for c in pb.getClosestPoints(ball, obj.body, 0.01,
                                                          physicsClientId=cid)) + 1e-4
                # GJK on a curve: 12 um
                assert abs(d + margin - gap) < 2e-5, (kind, direction, gap, d)
    finally:
        pb.disconnect(cid)


def test_the_skin_is_an_option_and_a_bad_one_is_refused():
    from sim.exceptions import OptionsError
    from sim.world import WorldOptions

    box = {"kind": "box", "size": [0.04, 0.04, 0.04], "position": [0.5, 0.0]}
    with World([box], WorldOptions(object_skin=0.0)) as world:
        assert world.objects[0].margin == 0.0
        assert pb.getDynamicsInfo(world.objects[0].body, -1,
                                  physicsClientId=world.client)[-1] == 0.0
    for bad in (-1e-4, float("nan"), 0.01):
        with pytest.raises(OptionsError, match="object_skin"):
            WorldOptions(object_skin=bad)
