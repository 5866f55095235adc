"""The arm's collision primitives, as Pinocchio reads them, equal ``panda_collision.urdf``."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from robots.arm_geometry import panda_collision_bodies
from robots.shapes import Box, Cylinder, Sphere
from robots.urdf import ARM_LINKS
from tests.robots.urdf_text import floats, origin, panda_urdf


def _expected() -> list[tuple[str, object, np.ndarray]]:
    out = []
    for link in ET.parse(panda_urdf("panda_collision.urdf")).getroot().iter("link"):
        if link.get("name") not in ARM_LINKS:
            continue
        for col in link.iter("collision"):
            geom = col.find("geometry")
            assert geom is not None
            if (el := geom.find("sphere")) is not None:
                shape: object = Sphere(float(el.get("radius", "")))
            elif (el := geom.find("cylinder")) is not None:
                shape = Cylinder(float(el.get("radius", "")), float(el.get("length", "")))
            else:
                el = geom.find("box")
                assert el is not None
                shape = Box(tuple(floats(el.get("size"))))
            out.append((str(link.get("name")), shape, origin(col)))
    return out


def test_bodies_are_the_urdf_primitives_in_file_order():
    bodies = panda_collision_bodies()
    expected = _expected()
    assert [(link, shape) for link, shape, _ in bodies] == [(k, s) for k, s, _ in expected]
    for (link, _, pose), (_, _, want) in zip(bodies, expected, strict=True):
        np.testing.assert_allclose(pose, want, rtol=0, atol=1e-12, err_msg=link)


def test_bodies_cover_every_arm_link_but_the_flange_and_are_read_only():
    bodies = panda_collision_bodies()
    assert {link for link, _, _ in bodies} == set(ARM_LINKS) - {"panda_link8"}
    assert len(bodies) == 30
    for _, _, pose in bodies:
        assert pose.shape == (4, 4) and not pose.flags.writeable


def test_a_ball_cover_holds_the_hull_of_its_points():
    import manifold3d as mf

    from robots.arm_geometry import ball_cover

    rng = np.random.default_rng(4)
    pts = rng.normal(size=(40, 3)) * [0.05, 0.03, 0.02]
    balls = ball_cover(pts, 0.02)
    c = np.array([b[0] for b in balls])
    r = np.array([b[1] for b in balls])
    hull = mf.Manifold.hull_points(pts).to_mesh64()
    hv = np.asarray(hull.vert_properties)[:, :3]
    tri = hv[np.asarray(hull.tri_verts)]
    # the hull's vertices, points on its faces, and points inside it
    w = rng.dirichlet(np.ones(3), size=(len(tri), 20))
    face_pts = np.einsum("tkj,tjd->tkd", w, tri).reshape(-1, 3)
    inner = pts.mean(axis=0) + 0.9 * (face_pts - pts.mean(axis=0))
    for p in (hv, face_pts, inner):
        d = np.linalg.norm(p[:, None] - c[None], axis=2) - r
        assert np.all(d.min(axis=1) <= 1e-9)
    assert r.max() <= 0.5 * np.sqrt(3) * 0.02 + 2e-6  # no wider than its block (+ 1 um)


def test_link7_is_covered_by_balls_around_its_mesh_not_past_the_flange():
    """Balls around link7's mesh reach 12 mm past the flange; its capsule reached 43 mm.

    The simulator's link7 mesh ends at the flange (z = 107 mm in the link's frame).
    """
    import trimesh

    from robots.arm_geometry import mesh_cover_bodies
    from robots.finger import FingerSpec
    from robots.kinematics import FingerArmKinematics
    from robots.urdf import panda_source_urdf, resolve_uri

    balls = mesh_cover_bodies("panda_link7")
    assert balls and all(isinstance(s, Sphere) for _, s, _ in balls)
    c = np.array([p[:3, 3] for _, _, p in balls])
    r = np.array([s.radius for _, s, _ in balls])
    uri = "package://example-robot-data/robots/panda_description/meshes/collision/link7.stl"
    mesh = trimesh.load(resolve_uri(uri, panda_source_urdf()), force="mesh")
    v = np.asarray(mesh.vertices)
    assert np.all((np.linalg.norm(v[:, None] - c[None], axis=2) - r).min(axis=1) <= 1e-9)
    assert v[:, 2].max() == pytest.approx(0.107, abs=1e-3)
    assert (c[:, 2] + r).max() < 0.107 + 0.015
    capsule = [(s, p) for link, s, p in panda_collision_bodies()
               if link == "panda_link7" and isinstance(s, Sphere)]
    assert max(p[2, 3] + s.radius for s, p in capsule) > 0.107 + 0.04
    # and these are what the planners check for link7
    rigid = FingerArmKinematics(FingerSpec()).rigid_bodies()
    assert [b.shape for b in rigid if b.link == "panda_link7"] == [s for _, s, _ in balls]
