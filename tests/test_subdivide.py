"""The 90-degree rule's conforming edge subdivision (clrender/subdivide.py).

Checked against independent facts: edge counts on closed meshes (every edge
shared by exactly two faces, once in each direction: no T-junction), the
surface's area and signed volume (midpoint splits of flat triangles change
neither; a flipped child would change the volume), each child lying inside
its parent with the parent's material, the rule itself recomputed with
reference.extrapolate_normals, and data per face corner (the colour attributes) carried as the
original face's linear interpolation (tests/test_subdivide_colors.py renders it).
"""
from __future__ import annotations

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.errors import OptionError
from clrender.mesh import Mesh
from clrender.subdivide import enlarged_spread, position_ids, subdivide_for_enlarged, subdivide_with_corners


def bipyramid(n: int = 4, drop_deg: float = 10.0) -> Mesh:
    """A closed convex bipyramid on the unit sphere with radial normals: n equator vertices
    dropped ``drop_deg`` below the equator, so the north pole's normal is 90 + drop_deg
    degrees from its neighbours' (100 by default)."""
    lat = -np.radians(drop_deg)
    phi = 2 * np.pi * np.arange(n) / n
    ring = np.stack([np.cos(lat) * np.cos(phi), np.cos(lat) * np.sin(phi), np.full(n, np.sin(lat))], axis=1)
    v = np.concatenate([[[0.0, 0.0, 1.0]], ring, [[0.0, 0.0, -1.0]]])
    j = np.arange(n)
    faces = np.concatenate([np.stack([np.zeros(n, int), 1 + j, 1 + (j + 1) % n], 1),
                            np.stack([np.full(n, n + 1), 1 + (j + 1) % n, 1 + j], 1)])
    return Mesh(v, faces.astype(np.int32), v.copy(), name="bipyramid")


def closed_meshes():
    return {
        "icosphere0": meshes.icosphere(subdivisions=0),
        "icosphere1": meshes.icosphere(subdivisions=1),
        "uv_sphere_12x6": meshes.uv_sphere(segments=12, rings=6),
        "uv_sphere_6x3": meshes.uv_sphere(segments=6, rings=3),
        "torus_8x6": meshes.torus(segments=8, rings=6),
        "cylinder_6": meshes.cylinder(segments=6),
        "bipyramid_100deg": bipyramid(),
    }


def run(mesh, angle=90.0, depth=4, tri_mat=None):
    mat = np.zeros(mesh.n_faces, np.int32) if tri_mat is None else tri_mat
    return subdivide_for_enlarged(mesh.vertices, mesh.faces, mesh.normals, mat, angle, depth)


def directed_edge_counts(vertices, faces):
    """{(pa, pb): count} over the faces' directed edges, vertices merged by position."""
    pid = position_ids(vertices)
    e = pid[np.stack([faces, np.roll(faces, -1, axis=1)], axis=-1).reshape(-1, 2)]
    keys, counts = np.unique(e, axis=0, return_counts=True)
    return {tuple(k): c for k, c in zip(keys.tolist(), counts.tolist())}


def area_and_volume(vertices, faces):
    A, B, C = (vertices[faces[:, k]] for k in range(3))
    cross = np.cross(B - A, C - A)
    return 0.5 * np.linalg.norm(cross, axis=1).sum(), np.einsum("ij,ij->", A, cross) / 6.0


def max_enlarged_angle(faces, normals):
    """The rule's quantity recomputed with the reference's eq. (5)."""
    E = ref.extrapolate_normals(*(normals[faces[:, k]] for k in range(3)))
    cos = [np.sum(E[i] * E[j], axis=1) for i, j in ((0, 1), (1, 2), (2, 0))]
    return np.degrees(np.arccos(np.clip(np.min(cos, axis=0), -1, 1)))


@pytest.mark.parametrize("name", list(closed_meshes()))
def test_conforming_on_closed_meshes(name):
    """No T-junction: every directed edge appears once and its reverse once."""
    mesh = closed_meshes()[name]
    v, f, n, t, info = run(mesh)
    assert info["triangles_added"] > 0, "every test mesh breaks the rule"
    for verts, faces in ((mesh.vertices, mesh.faces), (v, f)):
        counts = directed_edge_counts(verts, faces)
        assert set(counts.values()) == {1}, "an edge used twice in one direction"
        assert all((b, a) in counts for a, b in counts), "an edge without its twin: T-junction or hole"
    print(f"{name}: {mesh.n_faces} -> {f.shape[0]} faces, {info}")


@pytest.mark.parametrize("name", list(closed_meshes()))
def test_orientation_area_and_volume_preserved(name):
    mesh = closed_meshes()[name]
    v, f, n, t, _ = run(mesh)
    a0, vol0 = area_and_volume(mesh.vertices, mesh.faces)
    a1, vol1 = area_and_volume(v, f)
    assert a1 == pytest.approx(a0, rel=1e-12)
    assert vol1 == pytest.approx(vol0, rel=1e-12) and vol0 > 0
    assert np.array_equal(v[: mesh.n_vertices], mesh.vertices), "old vertices move"
    assert np.array_equal(n[: mesh.n_vertices], mesh.normals), "old normals change"
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("name", list(closed_meshes()))
def test_children_inside_parents_with_their_material(name):
    """tri_mat = parent index: each child lies in its parent (barycentrics >= 0), same facing,
    and a face touching no split edge is kept verbatim."""
    mesh = closed_meshes()[name]
    parent_ids = np.arange(mesh.n_faces, dtype=np.int32)
    v, f, n, t, _ = run(mesh, depth=1, tri_mat=parent_ids)
    assert np.all(np.diff(t) >= 0), "children replace their parent in place"
    P = mesh.vertices[mesh.faces[t]]                       # (m', 3, 3) parent corners
    for k in range(3):
        c = ref.signed_barycentrics(v[f[:, k]], P[:, 0], P[:, 1], P[:, 2])
        assert np.all(c >= -1e-12)
    ng_parent = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    ng_child = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert np.all(np.einsum("ij,ij->i", ng_parent, ng_child) > 0)
    kids = np.bincount(t, minlength=mesh.n_faces)
    assert set(kids.tolist()) <= {1, 2, 3, 4}
    single = np.flatnonzero(kids == 1)
    assert np.array_equal(f[np.searchsorted(t, single)], mesh.faces[single])


def test_every_split_pattern_occurs():
    """icosphere(1)'s first round keeps some faces and splits others along 1, 2 and 3 edges."""
    mesh = meshes.icosphere(subdivisions=1)
    *_, t, _ = run(mesh, depth=1, tri_mat=np.arange(mesh.n_faces, dtype=np.int32))
    assert set(np.bincount(t).tolist()) == {1, 2, 3, 4}


@pytest.mark.parametrize("name", ["uv_sphere_12x6", "uv_sphere_6x3", "icosphere0", "torus_8x6",
                                  "bipyramid_100deg"])
def test_rule_holds_after_subdivision(name):
    mesh = closed_meshes()[name]
    before = max_enlarged_angle(mesh.faces, mesh.normals)
    v, f, n, t, info = run(mesh)
    after = max_enlarged_angle(f, n)
    assert before.max() > 90 and after.max() <= 90 + 1e-9
    assert info["rule_breakers_left"] == 0
    np.testing.assert_allclose(enlarged_spread(f, n), after, atol=1e-6)
    print(f"{name}: enlarged spread {before.max():.1f} -> {after.max():.1f} deg, {info}")


def test_counts_reported():
    mesh = meshes.uv_sphere(segments=6, rings=3)
    for depth in range(4):
        v, f, n, t, info = run(mesh, depth=depth)
        assert info["triangles_added"] == f.shape[0] - mesh.n_faces
        assert info["rule_breakers_left"] == int(np.count_nonzero(max_enlarged_angle(f, n) > 90.0))
        assert info["rounds"] == min(depth, 3)
        assert v.shape[0] == n.shape[0] and f.max() < v.shape[0] and t.shape[0] == f.shape[0]
    assert run(mesh, depth=1)[4]["rule_breakers_left"] > 0   # the depth limit leaves breakers, counted
    assert run(mesh, depth=0)[4] == {"triangles_added": 0,
                                     "rule_breakers_left": int((max_enlarged_angle(mesh.faces, mesh.normals)
                                                                > 90).sum()), "rounds": 0}


def test_deterministic():
    mesh = meshes.torus(segments=8, rings=6)
    a, b = run(mesh), run(mesh)
    for x, y in zip(a[:4], b[:4]):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    assert a[4] == b[4]
    assert a[1].dtype == np.int32 and a[3].dtype == np.int32 and a[0].dtype == np.float64


def test_mesh_that_obeys_is_unchanged():
    mesh = meshes.icosphere(subdivisions=3)
    v, f, n, t, info = run(mesh)
    assert info == {"triangles_added": 0, "rule_breakers_left": 0, "rounds": 0}
    assert np.array_equal(f, mesh.faces) and np.array_equal(v, mesh.vertices)


def test_seams_split_on_both_sides_keep_each_sides_normals():
    """A hard edge (cylinder cap rim): position-identical copies are split together, each side's
    midpoint gets its own side's normal, and the two midpoints are bit-identical in position."""
    mesh = meshes.cylinder(segments=6)
    v, f, n, t, info = run(mesh)
    new = np.arange(mesh.n_vertices, v.shape[0])
    pid = position_ids(v)
    shared = [k for k in new if np.count_nonzero(pid[new] == pid[k]) > 1]
    assert shared, "the rim must be split on both sides"
    normals_at = {}
    for k in shared:
        normals_at.setdefault(pid[k], set()).add(tuple(np.round(n[k], 12)))
    assert any(len(s) > 1 for s in normals_at.values()), "a hard edge keeps distinct normals per side"


def test_antipodal_edge_normals_finite():
    """Two triangles sharing an edge whose end normals are opposite: the midpoint normal is
    finite, unit, perpendicular to both (the great circle's midpoints) and near the faces' normal."""
    v = np.array([[0.0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, 0]])
    f = np.array([[0, 1, 2], [1, 0, 3]], np.int32)
    nrm = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 0, 1.0], [0, 0, 1.0]])
    v2, f2, n2, t2, info = subdivide_for_enlarged(v, f, nrm, np.zeros(2, np.int32), 45.0, 1)
    assert info["rounds"] == 1
    mid = n2[4:]
    assert np.all(np.isfinite(mid))
    np.testing.assert_allclose(np.linalg.norm(mid, axis=1), 1.0)
    edge_mid = np.flatnonzero(np.all(v2 == [0.5, 0, 0], axis=1))
    assert edge_mid.size == 1
    np.testing.assert_allclose(n2[edge_mid[0]], [0, 0, 1.0], atol=1e-12)


@pytest.mark.parametrize("angle, depth", [(0.0, 4), (181.0, 4), (float("nan"), 4), (90.0, -1), (90.0, 2.5),
                                          (90.0, 99)])
def test_bad_options(angle, depth):
    mesh = meshes.icosphere(subdivisions=0)
    with pytest.raises(OptionError, match="subdivide"):
        run(mesh, angle=angle, depth=depth)


# --------------------------------------------------------------------------
# data per face corner (colour attributes, any kind) carried through the subdivision
# --------------------------------------------------------------------------
def per_face_corner_data(mesh, seed=3, d=3):
    """Data per face corner that jumps between faces (each face's own values, as cell data and
    per-face texture coordinates have), with large and small magnitudes."""
    rng = np.random.default_rng(seed)
    return rng.normal(size=(mesh.n_faces, 3, d)) * np.array([1.0, 1e3, 1e-3])[:d]


@pytest.mark.parametrize("name", list(closed_meshes()))
def test_corner_data_is_the_parents_linear_interpolation(name):
    """Each child's corner data is the original face's data interpolated (float64 signed
    barycentrics from the reference) at that corner, over every round (the original face known
    through tri_mat = its index, which children inherit); the unsplit faces keep theirs verbatim."""
    mesh = closed_meshes()[name]
    X = per_face_corner_data(mesh)
    origin = np.arange(mesh.n_faces, dtype=np.int32)
    v, f, n, t, Y, info = subdivide_with_corners(mesh.vertices, mesh.faces, mesh.normals, origin, X)
    assert info["triangles_added"] > 0 and Y.shape == (f.shape[0], 3, 3)
    P = mesh.vertices[mesh.faces[t]]
    for k in range(3):
        c = ref.signed_barycentrics(v[f[:, k]], P[:, 0], P[:, 1], P[:, 2])
        want = np.einsum("ij,ijd->id", c, X[t])
        np.testing.assert_allclose(Y[:, k], want, rtol=1e-12, atol=1e-12 * np.abs(X).max())
    kids = np.bincount(t, minlength=mesh.n_faces)
    single = np.flatnonzero(kids == 1)
    assert np.array_equal(Y[np.searchsorted(t, single)], X[single])
    # the same geometry as without data: the carry changes nothing else
    plain = subdivide_for_enlarged(mesh.vertices, mesh.faces, mesh.normals, origin)
    for a, b in zip(plain[:4], (v, f, n, t)):
        assert np.array_equal(a, b)


@pytest.mark.parametrize("name", ["uv_sphere_12x6", "bipyramid_100deg", "cylinder_6"])
def test_data_at_points_unchanged_by_subdivision(name):
    """Random points of every child: the data interpolated in the child equals the data
    interpolated in its original face at the same point (the surface's colour is unchanged)."""
    mesh = closed_meshes()[name]
    X = per_face_corner_data(mesh, seed=5)
    origin = np.arange(mesh.n_faces, dtype=np.int32)
    v, f, n, t, Y, _ = subdivide_with_corners(mesh.vertices, mesh.faces, mesh.normals, origin, X, 90.0, 4)
    rng = np.random.default_rng(7)
    w = rng.dirichlet(np.ones(3), size=(f.shape[0], 5))                   # (m', 5, 3) inside each child
    Q = np.einsum("isk,ikc->isc", w, v[f])                                 # the points
    in_child = np.einsum("isk,ikd->isd", w, Y)
    P = mesh.vertices[mesh.faces[t]][:, None]
    c = ref.signed_barycentrics(Q, P[:, :, 0], P[:, :, 1], P[:, :, 2])
    in_parent = np.einsum("isk,ikd->isd", c, X[t])
    np.testing.assert_allclose(in_child, in_parent, rtol=1e-11, atol=1e-11 * np.abs(X).max())


def test_infinite_corner_stays_in_the_children_that_touch_it():
    """The carry averages and selects (no zero-weight products): an infinite corner value reaches
    exactly the child corners where that corner's barycentric weight is positive, never a NaN."""
    mesh = bipyramid()
    X = np.ones((mesh.n_faces, 3, 1))
    X[0, 0, 0] = np.inf
    v, f, n, t, Y, _ = subdivide_with_corners(mesh.vertices, mesh.faces, mesh.normals,
                                              np.arange(mesh.n_faces), X, 90.0, 1)
    assert not np.isnan(Y).any()
    assert np.isinf(Y[t != 0]).sum() == 0
    P = mesh.vertices[mesh.faces[0]]
    for j in np.flatnonzero(t == 0):
        c = ref.signed_barycentrics(v[f[j]], P[0], P[1], P[2])
        assert np.array_equal(np.isinf(Y[j, :, 0]), c[:, 0] > 1e-12)
