"""The compiled mesh signed distance against its numpy twin, and its sign on a known solid."""

import numpy as np
import pytest
import trimesh

from robots.mesh_distance import mesh_signed_distance, mesh_signed_distance_reference
from robots.shapes import Mesh, l_block, u_channel

#: Largest difference [m] allowed between the kernel and its twin: both compute the exact
#: distance to the nearest triangle in float64, so they differ by rounding only (seen:
#: 1e-17 m on these meshes; 1e-15 m is some 500 ulp of a centimetre).
TWIN_TOLERANCE = 1e-15
RADIUS = 0.03  # [m]


def _icosphere() -> Mesh:
    return Mesh.from_trimesh(trimesh.creation.icosphere(subdivisions=2, radius=RADIUS), "sphere")


MESHES = {"l_block": l_block, "u_channel": u_channel, "icosphere": _icosphere}


def _points_around(mesh: Mesh, rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniform points in the mesh's bounds grown by 1 cm, and points 0.1-2 mm off its surface."""
    lo, hi = mesh.vertices.min(axis=0) - 0.01, mesh.vertices.max(axis=0) + 0.01
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    on, face = trimesh.sample.sample_surface(tm, n // 2, seed=int(rng.integers(2**31)))
    offset = rng.choice([-1.0, 1.0], n // 2) * rng.uniform(1e-4, 2e-3, n // 2)
    near = on + offset[:, None] * tm.face_normals[face]
    return np.concatenate([rng.uniform(lo, hi, (n - n // 2, 3)), near])


@pytest.mark.parametrize("name", sorted(MESHES))
def test_kernel_equals_its_numpy_twin_inside_and_outside(name):
    mesh = MESHES[name]()
    rng = np.random.default_rng(sorted(MESHES).index(name))
    p = _points_around(mesh, rng, 1000)
    fast = mesh_signed_distance(p, mesh.vertices, mesh.faces)
    ref = mesh_signed_distance_reference(p, mesh.vertices, mesh.faces)
    assert np.count_nonzero(ref < 0) > 100 and np.count_nonzero(ref > 0) > 100  # both sides
    np.testing.assert_array_equal(np.sign(fast), np.sign(ref))
    np.testing.assert_allclose(fast, ref, rtol=0.0, atol=TWIN_TOLERANCE)
    np.testing.assert_array_equal(mesh.signed_distance(p), fast)  # the shape uses the kernel


def test_sphere_mesh_is_the_sphere_within_its_facet_error():
    mesh = _icosphere()
    tri = mesh.vertices[mesh.faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    # the mesh lies between the ball of its nearest face plane and the sphere through its
    # vertices, so its signed distance lies between theirs (inclusion makes sd smaller)
    inner = np.abs(np.einsum("fi,fi->f", normal, tri[:, 0])).min()
    assert np.allclose(np.linalg.norm(mesh.vertices, axis=1), RADIUS)
    assert 0.0 < RADIUS - inner < 0.001  # the facet error [m] (0.53 mm here)
    rng = np.random.default_rng(5)
    direction = rng.normal(size=(2000, 3))
    rho = rng.uniform(0.0, 2.0 * RADIUS, 2000)
    p = direction / np.linalg.norm(direction, axis=1, keepdims=True) * rho[:, None]
    sd = mesh.signed_distance(p)
    assert np.all(sd >= rho - RADIUS - TWIN_TOLERANCE)
    assert np.all(sd <= rho - inner + TWIN_TOLERANCE)
    inside, outside = rho < inner, rho > RADIUS
    assert inside.sum() > 500 and outside.sum() > 500
    assert np.all(sd[inside] < 0.0) and np.all(sd[outside] > 0.0)


@pytest.mark.parametrize("family", ["superquadric", "union", "overhang"])
def test_the_binned_kernel_equals_brute_force_on_generated_meshes(family):
    from robots.mesh_distance import GRID_CELLS, mesh_signed_distance_grid, mesh_signed_distance_nb
    from sim.generated import generate

    mesh = generate(family, 100).mesh
    rng = np.random.default_rng(7)
    p = _points_around(mesh, rng, 3000)
    tri = np.ascontiguousarray(mesh.vertices[mesh.faces])
    brute = mesh_signed_distance_nb(p, tri)
    lo, hi = tri.reshape(-1, 3).min(axis=0), tri.reshape(-1, 3).max(axis=0)
    cell = float(np.max(hi - lo)) / GRID_CELLS
    n = np.maximum(np.ceil((hi - lo + 1e-9) / cell).astype(np.int64), 1)
    binned = mesh_signed_distance_grid(p, tri, lo - 1e-9, cell, n)
    assert np.count_nonzero(brute < 0) > 300 and np.count_nonzero(brute > 0) > 300
    np.testing.assert_array_equal(np.sign(binned), np.sign(brute))
    np.testing.assert_allclose(binned, brute, rtol=0.0, atol=TWIN_TOLERANCE)
    np.testing.assert_array_equal(mesh.signed_distance(p), binned)  # the shape takes it


def test_a_capped_distance_keeps_its_sign_and_everything_under_the_cap() -> None:
    from sim.generated import generate

    mesh = generate("union", 101).mesh
    p = _points_around(mesh, np.random.default_rng(3), 4000)
    full = mesh.signed_distance(p)
    cap = 0.002
    capped = mesh.signed_distance(p, cap)
    np.testing.assert_array_equal(np.sign(capped), np.sign(full))
    np.testing.assert_array_equal(capped, np.clip(full, -cap, cap))
