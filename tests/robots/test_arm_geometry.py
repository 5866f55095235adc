"""The arm's collision primitives, as Pinocchio reads them, equal ``panda_collision.urdf``."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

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
