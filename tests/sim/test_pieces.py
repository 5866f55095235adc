"""Concave meshes collide as convex pieces whose union holds the true solid."""

from __future__ import annotations

import manifold3d as mf
import numpy as np
import pytest

from robots.exceptions import InvalidShapeError
from robots.shapes import Mesh, l_block, u_channel
from sim.generated import FAMILIES, TEST_SEEDS, TUNING_SEEDS, generate
from sim.pieces import CACHE_ENV, coacd_pieces, convex_pieces, hull_file


def _solid(mesh: Mesh) -> mf.Manifold:
    return mf.Manifold(mf.Mesh64(np.asarray(mesh.vertices), np.asarray(mesh.faces, np.uint64)))


def _union(pieces) -> mf.Manifold:
    return mf.Manifold.batch_boolean([mf.Manifold.hull_points(p) for p in pieces],
                                     mf.OpType.Add)


def _missing_and_extra(mesh: Mesh, pieces) -> tuple[float, float]:
    """Volumes of the solid outside the pieces and of the pieces outside it, over its own."""
    solid, union = _solid(mesh), _union(pieces)
    return ((solid - union).volume() / solid.volume(),
            (union - solid).volume() / solid.volume())


CONCAVE = [(f, s) for f in ("extrusion", "union", "overhang")
           for s in (*TUNING_SEEDS[:3], *TEST_SEEDS)]


@pytest.mark.parametrize(("family", "seed"), CONCAVE)
def test_a_generated_concave_object_knows_pieces_that_are_exactly_its_solid(family, seed):
    mesh = generate(family, seed).mesh
    assert mesh.pieces is not None
    missing, extra = _missing_and_extra(mesh, mesh.pieces)
    assert missing < 1e-9 and extra < 1e-9, (missing, extra)


@pytest.mark.parametrize("family", ["superquadric", "polyhedron"])
def test_convex_families_have_no_pieces(family):
    assert family in FAMILIES and generate(family, 0).mesh.pieces is None


@pytest.mark.parametrize(("make", "triangles"), [(l_block, 4), (u_channel, 6)])
def test_the_shipped_prisms_are_their_triangles_prisms(make, triangles):
    mesh = make()
    assert mesh.pieces is not None and len(mesh.pieces) == triangles  # of the section
    missing, extra = _missing_and_extra(mesh, mesh.pieces)
    assert missing < 1e-9 and extra < 1e-9
    big = mesh.scaled(2.0)
    np.testing.assert_allclose(big.vertices, 2.0 * mesh.vertices)
    for a, b in zip(big.pieces, mesh.pieces, strict=True):
        np.testing.assert_allclose(a, 2.0 * b)


def test_pieces_are_checked():
    m = l_block()
    with pytest.raises(InvalidShapeError, match="convex piece"):
        Mesh(m.vertices, m.faces, pieces=(np.zeros((3, 3)),))
    with pytest.raises(InvalidShapeError, match="convex piece"):
        Mesh(m.vertices, m.faces, pieces=(np.full((4, 3), np.nan),))
    with pytest.raises(InvalidShapeError, match="at least one"):
        Mesh(m.vertices, m.faces, pieces=())


def test_a_mesh_without_pieces_is_decomposed_by_coacd_and_cached(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    known = u_channel()
    mesh = Mesh(known.vertices, known.faces, source="a file")  # as read from a file
    pieces = convex_pieces(mesh)
    assert len(pieces) >= 2  # concave: more than its hull
    missing, extra = _missing_and_extra(mesh, pieces)
    # each piece is the hull of a part of the solid: all of the solid is inside them, to
    # rounding (slivers at the cuts: 1e-4 of the volume, microns thick, within the skin)
    assert missing < 1e-3 and extra < 1e-2, (missing, extra)
    assert len(list(tmp_path.glob("pieces-*.npz"))) == 1
    again = coacd_pieces(mesh)  # from the cache
    assert len(again) == len(pieces)
    for a, b in zip(again, pieces, strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_hull_file_has_one_object_per_piece(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    pieces = l_block().pieces
    path = hull_file(pieces)
    text = path.read_text()
    assert path.parent == tmp_path and text.count("\no ") + text.startswith("o ") == len(pieces)
    assert hull_file(pieces) == path  # named by its content
