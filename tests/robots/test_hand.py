"""The Panda hand's boxes, as Pinocchio reads them, equal ``panda.urdf`` and its hand mesh.

The expected boxes are computed from the URDF's text (:mod:`tests.robots.urdf_text`) and the
palm's collision mesh (trimesh), the way the hand was described before Pinocchio read it; they
are held to 1e-9 m.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh

from robots.hand import MAX_OPENING, HandBox, panda_hand_geometry
from tests.robots.urdf_text import floats, origin, package_file, panda_urdf

TOL = 1e-9  # [m]


def _expected() -> tuple[list[HandBox], float]:
    root = ET.parse(panda_urdf()).getroot()
    links = {ln.get("name"): ln for ln in root.findall("link")}
    joints = {j.get("name"): j for j in root.findall("joint")}
    mesh = links["panda_hand"].find("collision/geometry/mesh")
    assert mesh is not None
    lo, hi = trimesh.load(package_file(str(mesh.get("filename"))), force="mesh").bounds
    boxes = [HandBox("palm", tuple((lo + hi) / 2), tuple((hi - lo) / 2), 0)]
    for joint, link, name in (("panda_finger_joint1", "panda_leftfinger", "left"),
                              ("panda_finger_joint2", "panda_rightfinger", "right")):
        j = joints[joint]
        axis = j.find("axis")
        side = int(floats(axis.get("xyz") if axis is not None else None)[1])
        cols = links[link].findall("collision")
        for i, col in enumerate(cols):
            T = origin(j) @ origin(col)
            box = col.find("geometry/box")
            assert box is not None
            half = np.abs(T[:3, :3]) @ (floats(box.get("size")) / 2)
            boxes.append(HandBox(f"{name}:{i}", tuple(T[:3, 3]), tuple(half), side,
                                 i == len(cols) - 1))
    return boxes, float(origin(joints["panda_hand_tcp_joint"])[2, 3])


def test_boxes_and_tcp_equal_the_urdf():
    geo = panda_hand_geometry()
    boxes, tcp = _expected()
    assert [(b.name, b.side, b.pad) for b in geo.boxes] == [(b.name, b.side, b.pad) for b in boxes]
    for got, want in zip(geo.boxes, boxes, strict=True):
        np.testing.assert_allclose(got.center, want.center, rtol=0, atol=TOL, err_msg=got.name)
        np.testing.assert_allclose(got.half, want.half, rtol=0, atol=TOL, err_msg=got.name)
    assert geo.tcp == pytest.approx(tcp, abs=TOL)


def test_documented_values():
    geo = panda_hand_geometry()
    assert geo.tcp == pytest.approx(0.1034, abs=TOL)  # TCP 103.4 mm along z
    assert geo.max_opening == pytest.approx(0.08, abs=TOL) and MAX_OPENING == 0.08
    # the finger joints sit at z = 58.4 mm: the pads' centre is 45.25 mm above them
    assert geo.pad_center_z == pytest.approx(0.0584 + 0.04525, abs=TOL)
    np.testing.assert_allclose(geo.pad_half, [0.00875, 0.0076, 0.00925], rtol=0, atol=TOL)
    assert sum(b.pad for b in geo.boxes) == 2


def test_fingers_open_symmetrically_along_y():
    geo = panda_hand_geometry()
    for box in geo.boxes:
        c0, h0 = box.at(0.0)
        c1, h1 = box.at(0.03)
        np.testing.assert_array_equal(h0, h1)
        np.testing.assert_allclose(c1 - c0, [0.0, box.side * 0.015, 0.0], rtol=0, atol=1e-15)
    parts = geo.parts(0.02)
    assert [b for b, _, _ in parts] == list(geo.boxes)
