"""Tests of the mesh generators (clrender.meshes) and of reading and cleaning (clrender.meshio).

The generators are checked against geometry computed here independently of
their parametrisations (a sphere's normal is its radius direction, a torus's
points away from the tube's centre line, a height field's normal comes from
finite differences), so a wrong parametrisation cannot agree with itself.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from clrender import meshes
from clrender.errors import MeshError, SceneError
from clrender.mesh import Mesh
from clrender.meshio import angle_weighted_normals, clean_mesh, load_mesh

CASES = {
    "uv_sphere": dict(radius=1.5, segments=12, rings=6, center=(0.5, -1.0, 2.0)),
    "icosphere": dict(radius=0.7, subdivisions=2),
    "torus": dict(major_radius=1.2, minor_radius=0.4, segments=16, rings=8),
    "cylinder": dict(radius=0.6, height=1.5, segments=10, caps=True),
    "cylinder_open": dict(radius=0.6, height=1.5, segments=10, caps=False),
    "wavy_plane": dict(size=4.0, resolution=8, amplitude=0.2, frequency=2.0),
    "plane": dict(size=3.0, resolution=3),
}
CLOSED = ["uv_sphere", "icosphere", "torus", "cylinder"]


def build(case: str) -> Mesh:
    return meshes.GENERATORS[case.replace("_open", "")](**CASES[case])


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


# --------------------------------------------------------------------------
# Independent geometry
# --------------------------------------------------------------------------

def unit(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def height(p, x, y):
    return p["amplitude"] * np.sin(p["frequency"] * x) * np.sin(p["frequency"] * y)


def true_normals(case: str, points: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """The exact unit normal at ``points`` on the surface, from geometry alone.

    ``corners`` (k, 3, 3) are the triangles the points were sampled in (tells a
    cylinder's cap from its side).
    """
    p = CASES[case]
    if case in ("uv_sphere", "icosphere"):
        return unit(points - np.asarray(p.get("center", (0, 0, 0))))
    if case == "torus":
        axis_dir = unit(points * [1, 1, 0])
        return unit(points - p["major_radius"] * axis_dir)
    if case.startswith("cylinder"):
        z = corners[:, :, 2]
        at_end = np.abs(np.abs(z) - p["height"] / 2) < 1e-12
        on_cap = at_end.all(axis=1) & (np.ptp(z, axis=1) == 0)
        normals = points * [1, 1, 0]
        normals[on_cap] = [0.0, 0.0, 1.0] * np.sign(z[on_cap, :1])
        return unit(normals)
    if case == "wavy_plane":
        x, y, e = points[:, 0], points[:, 1], 1e-6
        dhdx = (height(p, x + e, y) - height(p, x - e, y)) / (2 * e)
        dhdy = (height(p, x, y + e) - height(p, x, y - e)) / (2 * e)
        return unit(np.stack([-dhdx, -dhdy, np.ones_like(x)], axis=-1))
    return np.tile([0.0, 0.0, 1.0], (len(points), 1))


def random_barycentrics(k: int, rng) -> np.ndarray:
    b = rng.random((k, 3)) ** 2  # squared: many samples close to edges and corners
    return b / b.sum(axis=1, keepdims=True)


def face_normals(mesh: Mesh) -> np.ndarray:
    a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    return np.cross(b - a, c - a)


def merged_faces(mesh: Mesh) -> np.ndarray:
    """Faces re-indexed by position, merging seam and pole duplicates (bit-identical)."""
    _, group = np.unique(mesh.vertices, axis=0, return_inverse=True)
    return group.reshape(-1)[mesh.faces]


# --------------------------------------------------------------------------
# Generators
# --------------------------------------------------------------------------

@pytest.mark.parametrize("case", CASES)
def test_generator_arrays(case):
    mesh = build(case)
    assert mesh.vertices.dtype == np.float64 and mesh.vertices.shape[1] == 3
    assert mesh.normals.dtype == np.float64 and mesh.normals.shape == mesh.vertices.shape
    assert mesh.faces.dtype == np.int32 and mesh.faces.shape[1] == 3
    assert mesh.faces.min() >= 0 and mesh.faces.max() < mesh.n_vertices
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-15)
    assert mesh.uv.shape[0] == mesh.n_vertices
    assert np.all(np.bincount(mesh.faces.ravel(), minlength=mesh.n_vertices) > 0), "unused vertex"


@pytest.mark.parametrize("case", CASES)
def test_vertices_lie_on_surface_with_its_normals(case):
    mesh = build(case)
    assert np.allclose(mesh.surface.point(mesh.uv), mesh.vertices, rtol=0, atol=1e-12)
    assert np.allclose(mesh.surface.normal(mesh.uv), mesh.normals, rtol=0, atol=1e-12)
    corners = mesh.vertices[mesh.faces]
    truth = true_normals(case, corners.reshape(-1, 3), np.repeat(corners, 3, axis=0))
    assert np.allclose(mesh.normals[mesh.faces.ravel()], truth, rtol=0, atol=1e-9)


@pytest.mark.parametrize("case", CASES)
def test_interpolated_uv_gives_exact_normal(case, rng):
    """Barycentric uv inside any triangle maps to the surface point the triangle
    stands for (near the flat sample, no wrap-around at seams or poles) and its
    exact normal there."""
    mesh = build(case)
    per_face = 6
    bary = random_barycentrics(mesh.n_faces * per_face, rng)
    face = np.repeat(np.arange(mesh.n_faces), per_face)
    corners = mesh.vertices[mesh.faces[face]]
    uv = np.einsum("kc,kcd->kd", bary, mesh.uv[mesh.faces[face]])
    flat = np.einsum("kc,kcd->kd", bary, corners)

    points, normals = mesh.surface.point(uv), mesh.surface.normal(uv)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-14)
    assert np.allclose(normals, true_normals(case, points, corners), rtol=0, atol=1e-9)
    longest_edge = np.linalg.norm(corners - np.roll(corners, 1, axis=1), axis=2).max(axis=1)
    assert np.all(np.linalg.norm(points - flat, axis=1) <= longest_edge)
    if case in ("plane", "wavy_plane"):  # flat positions: the sample is the point
        assert np.allclose(points, flat, rtol=0, atol=1e-12)


def test_sphere_normal_at_interpolated_uv_is_radial(rng):
    mesh = meshes.uv_sphere(radius=2.0, segments=7, rings=3)
    bary = random_barycentrics(mesh.n_faces, rng)
    uv = np.einsum("kc,kcd->kd", bary, mesh.uv[mesh.faces])
    assert np.allclose(mesh.surface.normal(uv), unit(mesh.surface.point(uv)), atol=1e-14)
    assert np.allclose(np.linalg.norm(mesh.surface.point(uv), axis=1), 2.0)


@pytest.mark.parametrize("case", CASES)
def test_faces_are_counter_clockwise_seen_from_outside(case):
    mesh = build(case)
    fn = face_normals(mesh)
    for k in range(3):
        assert np.all(np.einsum("ij,ij->i", fn, mesh.normals[mesh.faces[:, k]]) > 0)


@pytest.mark.parametrize("case", CLOSED)
def test_closed_meshes_are_watertight(case):
    mesh = build(case)
    faces = merged_faces(mesh)
    assert np.all(faces != np.roll(faces, 1, axis=1)), "a face collapses when merged"
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, counts = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    assert np.all(counts == 2), "an undirected edge not shared by exactly two faces"
    _, counts = np.unique(directed, axis=0, return_counts=True)
    assert np.all(counts == 1), "neighbouring faces disagree on orientation"
    # outward orientation of the whole surface: positive enclosed volume
    a, b, c = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
    assert volume > 0


def test_sphere_and_torus_topology():
    for case, euler in (("uv_sphere", 2), ("icosphere", 2), ("torus", 0)):
        faces = merged_faces(build(case))
        edges = np.unique(np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1), axis=0)
        assert len(np.unique(faces)) - len(edges) + len(faces) == euler, case


def test_generator_sizes():
    assert meshes.uv_sphere(segments=8, rings=4).n_faces == 2 * 8 * 3
    assert meshes.icosphere(subdivisions=0).n_faces == 20
    assert meshes.icosphere(subdivisions=3).n_faces == 20 * 4**3
    assert meshes.torus(segments=5, rings=3).n_faces == 30
    assert meshes.cylinder(segments=5, caps=False).n_faces == 10
    assert meshes.cylinder(segments=5).n_faces == 20
    assert meshes.plane().n_vertices == 4 and meshes.plane().n_faces == 2
    assert np.array_equal(meshes.plane().normals, np.tile([0.0, 0.0, 1.0], (4, 1)))


def test_wavy_plane_is_flat_with_waving_normals():
    mesh = meshes.wavy_plane()
    assert np.all(mesh.vertices[:, 2] == 0.0)
    assert np.allclose(mesh.bounds()[0], (-5, -5, 0)) and np.allclose(mesh.bounds()[1], (5, 5, 0))
    assert mesh.normals[:, 2].min() < 1.0 - 1e-3  # the normals do tilt


def test_center_moves_the_mesh_not_the_normals():
    moved = meshes.torus(center=(1.0, 2.0, 3.0))
    base = meshes.torus()
    assert np.allclose(moved.vertices, base.vertices + (1, 2, 3))
    assert np.array_equal(moved.normals, base.normals)


@pytest.mark.parametrize("make, params, name", [
    (meshes.uv_sphere, dict(segments=2), "segments"),
    (meshes.uv_sphere, dict(rings=1), "rings"),
    (meshes.uv_sphere, dict(radius=0.0), "radius"),
    (meshes.uv_sphere, dict(radius="1"), "radius"),
    (meshes.uv_sphere, dict(segments=True), "segments"),
    (meshes.uv_sphere, dict(segments=16.0), "segments"),
    (meshes.uv_sphere, dict(center=(0, 0)), "center"),
    (meshes.icosphere, dict(subdivisions=-1), "subdivisions"),
    (meshes.icosphere, dict(subdivisions=9), "subdivisions"),
    (meshes.torus, dict(minor_radius=1.5), "minor_radius"),
    (meshes.torus, dict(rings=2), "rings"),
    (meshes.cylinder, dict(caps=1), "caps"),
    (meshes.cylinder, dict(height=-1.0), "height"),
    (meshes.wavy_plane, dict(resolution=0), "resolution"),
    (meshes.wavy_plane, dict(amplitude=math.nan), "amplitude"),
    (meshes.plane, dict(size=math.inf), "size"),
])
def test_bad_parameters_name_the_parameter(make, params, name):
    with pytest.raises(SceneError, match=f"'{name}'"):
        make(**params)


def test_generate_by_name():
    mesh = meshes.generate("torus", {"segments": 8, "rings": 4}, "scene.toml: object 1")
    assert mesh.n_faces == 64 and mesh.name == "torus"
    assert meshes.generate("plane", None, "s").n_faces == 2
    assert set(meshes.GENERATORS) == {"uv_sphere", "icosphere", "torus", "cylinder",
                                      "wavy_plane", "plane"}


@pytest.mark.parametrize("name, params, pattern", [
    ("teapot", {}, r"^scene.toml: unknown mesh generator 'teapot' \(known: uv_sphere, icosphere"),
    ("uv_sphere", {"radius": 1.0, "sides": 3},
     r"^scene.toml: uv_sphere: unknown parameter 'sides' \(known: radius"),
    ("uv_sphere", {"segments": 2},
     r"^scene.toml: uv_sphere: parameter 'segments' must be in 3\.\."),
    ("torus", {"rings": "many"}, r"^scene.toml: torus: parameter 'rings' must be an integer"),
    ("plane", [1, 2], r"^scene.toml: plane: 'params' must be a table"),
])
def test_generate_errors_are_one_line(name, params, pattern):
    with pytest.raises(SceneError, match=pattern) as err:
        meshes.generate(name, params, "scene.toml")
    assert "\n" not in str(err.value)


# --------------------------------------------------------------------------
# angle_weighted_normals
# --------------------------------------------------------------------------

def test_angle_weighted_normals_hand_example():
    # triangle A in the xy-plane (normal +z), B in the xz-plane (normal -y);
    # at the origin A's angle is 90 deg and B's 45 deg, at (1,0,0) the reverse
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, -1]]
    faces = [[0, 1, 2], [0, 3, 1]]
    normals = angle_weighted_normals(vertices, faces)
    s5 = math.sqrt(5.0)
    expected = [[0, -1 / s5, 2 / s5],   # (pi/2)(+z) + (pi/4)(-y)
                [0, -2 / s5, 1 / s5],   # (pi/4)(+z) + (pi/2)(-y)
                [0, 0, 1], [0, -1, 0]]
    assert np.allclose(normals, expected, atol=1e-15)


def test_angle_weighted_normals_ignore_degenerate_and_unused():
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0], [9, 9, 9]]
    faces = [[0, 1, 2], [0, 1, 3]]  # the second is collinear: zero area, no direction
    normals = angle_weighted_normals(vertices, faces)
    assert np.allclose(normals[:3], [0, 0, 1])
    assert np.array_equal(normals[3:], np.zeros((2, 3)))  # only degenerate faces / none


def test_weld_shares_normals_across_split_vertices():
    # two faces of a 90-degree fold with the shared edge's vertices duplicated
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0],     # face in z = 0, normal +z
                         [0, 0, 0], [0, 0, -1], [1, 0, 0]],   # face in y = 0, normal -y
                        dtype=float)
    faces = [[0, 1, 2], [3, 4, 5]]
    split = angle_weighted_normals(vertices, faces)
    assert np.allclose(split[0], [0, 0, 1]) and np.allclose(split[3], [0, -1, 0])
    welded = angle_weighted_normals(vertices, faces, weld=True)
    assert np.allclose(welded[0], unit(np.array([0.0, -1.0, 1.0])))  # equal 90-degree angles
    assert np.array_equal(welded[0], welded[3]) and np.array_equal(welded[1], welded[5])


# --------------------------------------------------------------------------
# load_mesh: round trips
# --------------------------------------------------------------------------

@pytest.fixture
def sample():
    """An icosphere with normals the file must keep: tilted away from any computed ones."""
    mesh = meshes.icosphere(subdivisions=1)
    tilted = unit(mesh.normals + 0.3 * np.roll(mesh.normals, 1, axis=1))
    return mesh.vertices, mesh.faces.astype(np.int64), tilted


def write_obj(path, vertices, faces, normals=None, normal_order=None):
    lines = [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in vertices]
    if normals is None:
        lines += ["f " + " ".join(str(i + 1) for i in face) for face in faces]
    else:
        order = np.arange(len(vertices)) if normal_order is None else normal_order
        lines += [f"vn {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in normals[order]]
        where = np.argsort(order)  # vertex i's normal is line where[i] of the vn block
        lines += ["f " + " ".join(f"{i + 1}//{where[i] + 1}" for i in face) for face in faces]
    path.write_text("\n".join(lines) + "\n")
    return path


def write_ply_ascii(path, vertices, faces, normals=None, face_count_prefix=True):
    props = ["property double x", "property double y", "property double z"]
    if normals is not None:
        props += ["property double nx", "property double ny", "property double nz"]
    header = ["ply", "format ascii 1.0", f"element vertex {len(vertices)}", *props,
              f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    rows = [" ".join(repr(float(x)) for x in (v if normals is None else (*v, *n)))
            for v, n in zip(vertices, vertices if normals is None else normals)]
    rows += ["3 " + " ".join(str(i) for i in face) for face in faces]
    path.write_text("\n".join(header + rows) + "\n")
    return path


def write_off(path, vertices, faces):
    rows = ["OFF", f"{len(vertices)} {len(faces)} 0"]
    rows += [" ".join(repr(float(x)) for x in v) for v in vertices]
    rows += ["3 " + " ".join(str(i) for i in face) for face in faces]
    path.write_text("\n".join(rows) + "\n")
    return path


def test_obj_round_trip_keeps_order_and_normals(tmp_path, sample):
    vertices, faces, normals = sample
    mesh = load_mesh(write_obj(tmp_path / "s.obj", vertices, faces, 3.0 * normals))
    assert np.array_equal(mesh.vertices, vertices) and np.array_equal(mesh.faces, faces)
    assert np.allclose(mesh.normals, normals, rtol=0, atol=1e-15)  # normalised, not recomputed
    assert mesh.info["normals_computed"] == 0 and mesh.faces.dtype == np.int32


def test_obj_with_separate_normal_indices(tmp_path, sample, rng):
    vertices, faces, normals = sample
    order = rng.permutation(len(vertices))
    mesh = load_mesh(write_obj(tmp_path / "s.obj", vertices, faces, normals, order))
    assert np.array_equal(mesh.vertices, vertices)
    assert np.allclose(mesh.normals, normals, rtol=0, atol=1e-15)


def test_ply_ascii_round_trip(tmp_path, sample):
    vertices, faces, normals = sample
    mesh = load_mesh(write_ply_ascii(tmp_path / "s.ply", vertices, faces, normals))
    assert np.array_equal(mesh.vertices, vertices) and np.array_equal(mesh.faces, faces)
    assert np.allclose(mesh.normals, normals, rtol=0, atol=1e-15)
    assert mesh.info == {"source": str(tmp_path / "s.ply"), "format": "ply", "normals_computed": 0}


def test_ply_binary_float32_via_trimesh(tmp_path, sample):
    vertices, faces, normals = sample
    tm = trimesh.Trimesh(vertices, faces, vertex_normals=normals, process=False)
    path = tmp_path / "s.ply"
    path.write_bytes(tm.export(file_type="ply", vertex_normal=True))
    mesh = load_mesh(path)
    assert np.allclose(mesh.vertices, vertices, atol=1e-7)
    assert np.allclose(mesh.normals, normals, atol=1e-7)
    assert mesh.info["normals_computed"] == 0


def test_ply_zero_and_nan_normals_are_recomputed(tmp_path, sample):
    vertices, faces, normals = sample
    normals = normals.copy()
    normals[5] = 0.0
    normals[7] = np.nan
    mesh = load_mesh(write_ply_ascii(tmp_path / "s.ply", vertices, faces, normals))
    assert mesh.info["normals_computed"] == 2
    computed = angle_weighted_normals(vertices, faces)
    assert np.allclose(mesh.normals[[5, 7]], computed[[5, 7]], atol=1e-15)
    keep = np.setdiff1d(np.arange(len(vertices)), [5, 7])
    assert np.allclose(mesh.normals[keep], normals[keep], atol=1e-15)


def test_off_without_normals_computes_them(tmp_path, sample):
    vertices, faces, _ = sample
    mesh = load_mesh(write_off(tmp_path / "s.off", vertices, faces))
    assert np.array_equal(mesh.vertices, vertices) and np.array_equal(mesh.faces, faces)
    assert mesh.info["normals_computed"] == len(vertices)
    assert np.allclose(mesh.normals, angle_weighted_normals(vertices, faces), atol=1e-15)
    # on a sphere the angle-weighted normal is close to the radius direction
    assert np.min(np.einsum("ij,ij->i", mesh.normals, unit(vertices))) > 0.99


def test_obj_without_normals(tmp_path, sample):
    vertices, faces, _ = sample
    mesh = load_mesh(write_obj(tmp_path / "s.obj", vertices, faces))
    assert np.array_equal(mesh.vertices, vertices)
    assert mesh.info["normals_computed"] == len(vertices)


def test_stl_corners_get_smooth_normals(tmp_path, sample):
    vertices, faces, _ = sample
    path = tmp_path / "s.stl"
    path.write_bytes(trimesh.Trimesh(vertices, faces, process=False).export(file_type="stl"))
    mesh = load_mesh(path)
    # STL stores one vertex per face corner; trimesh keeps them unmerged
    assert mesh.n_vertices == 3 * len(faces)
    assert np.allclose(mesh.vertices, vertices[faces.ravel()], atol=1e-7)
    assert mesh.info["normals_computed"] == 3 * len(faces)
    # welded by position, the corners share the indexed mesh's normals (float32 file)
    expected = angle_weighted_normals(vertices, faces)[faces.ravel()]
    assert np.allclose(mesh.normals, expected, atol=1e-6)


def test_glb_scene_with_node_transform(tmp_path, sample):
    vertices, faces, normals = sample
    matrix = np.diag([2.0, 1.0, 0.5, 1.0])
    matrix[:3, 3] = (1.0, -2.0, 3.0)
    scene = trimesh.Scene()
    scene.add_geometry(trimesh.Trimesh(vertices, faces, vertex_normals=normals, process=False),
                       node_name="a", transform=matrix)
    scene.add_geometry(trimesh.Trimesh(vertices, faces, process=False), node_name="b")
    path = tmp_path / "s.glb"
    path.write_bytes(scene.export(file_type="glb"))
    mesh = load_mesh(path)
    n = len(vertices)
    assert mesh.n_vertices == 2 * n and mesh.n_faces == 2 * len(faces)
    moved = vertices * [2.0, 1.0, 0.5] + [1.0, -2.0, 3.0]
    first_is_a = np.allclose(mesh.vertices[:n], moved, atol=1e-6)
    a, b = (slice(0, n), slice(n, 2 * n)) if first_is_a else (slice(n, 2 * n), slice(0, n))
    assert np.allclose(mesh.vertices[a], moved, atol=1e-6)
    assert np.allclose(mesh.vertices[b], vertices, atol=1e-6)
    # normals transform by the inverse transpose of the node's linear part
    assert np.allclose(mesh.normals[a], unit(normals / [2.0, 1.0, 0.5]), atol=1e-6)
    assert mesh.info["normals_computed"] == n  # the second geometry had none


# --------------------------------------------------------------------------
# load_mesh: invalid files
# --------------------------------------------------------------------------

TRIANGLE = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
TWO_FACES = np.array([[0, 1, 2], [1, 3, 2]])


def assert_mesh_error(path, *patterns):
    with pytest.raises(MeshError) as err:
        load_mesh(path, where="scene.toml: object 1")
    message = str(err.value)
    assert "\n" not in message and message.startswith("scene.toml: object 1: ")
    assert str(path) in message
    for pattern in patterns:
        assert pattern in message, message


def test_missing_and_unsupported_files(tmp_path):
    assert_mesh_error(tmp_path / "nope.obj", "not found")
    (tmp_path / "m.xyz").write_text("1 2 3\n")
    assert_mesh_error(tmp_path / "m.xyz", "unsupported mesh format '.xyz'")


@pytest.mark.parametrize("suffix, data, expected", [
    (".ply", b"\x00\x17garbage" * 20, "cannot read this PLY file"),
    (".glb", b"\x00\x17garbage" * 20, "cannot read this GLB file"),
    (".off", b"garbage\n1 2\n", "cannot read this OFF file"),
    (".obj", b"this is not\nan obj file\n", "no triangles"),
    (".stl", b"\x00\x17garbage" * 20, "no triangles"),
    (".obj", b"", "no triangles"),
])
def test_garbage_files(tmp_path, suffix, data, expected):
    path = tmp_path / f"bad{suffix}"
    path.write_bytes(data)
    assert_mesh_error(path, expected)


def test_truncated_ply(tmp_path, sample):
    vertices, faces, normals = sample
    data = trimesh.Trimesh(vertices, faces, process=False).export(file_type="ply")
    path = tmp_path / "cut.ply"
    path.write_bytes(data[: len(data) * 2 // 3])
    assert_mesh_error(path, "cannot read this PLY file", "truncated")


@pytest.mark.parametrize("fraction", [0.3, 0.5, 0.8, 0.95])
@pytest.mark.parametrize("writer", [write_ply_ascii, write_off])
def test_truncated_text_files(tmp_path, sample, writer, fraction):
    # trimesh returns the faces before the cut without complaint; the header tells
    vertices, faces, _ = sample
    name = "cut.ply" if writer is write_ply_ascii else "cut.off"
    path = writer(tmp_path / name, vertices, faces)
    text = path.read_text()
    path.write_text(text[: int(len(text) * fraction)])
    with pytest.raises(MeshError, match="truncated|cannot read") as err:
        load_mesh(path)
    assert str(path) in str(err.value)


def test_nan_vertex_is_named(tmp_path):
    vertices = TRIANGLE.copy()
    vertices[2, 1] = np.nan
    path = write_obj(tmp_path / "nan.obj", vertices, TWO_FACES)
    assert_mesh_error(path, "vertex 2", "non-finite")
    vertices[2, 1] = np.inf
    assert_mesh_error(write_ply_ascii(tmp_path / "inf.ply", vertices, TWO_FACES), "vertex 2")


@pytest.mark.parametrize("writer", [write_obj, write_ply_ascii, write_off])
def test_face_index_out_of_range_is_named(tmp_path, writer):
    faces = np.array([[0, 1, 2], [1, 7, 2]])
    suffix = {write_obj: ".obj", write_ply_ascii: ".ply", write_off: ".off"}[writer]
    path = writer(tmp_path / f"oob{suffix}", TRIANGLE, faces)
    assert_mesh_error(path, "face 1", "out of range", "4 vertices")


def test_vertices_without_faces(tmp_path):
    path = tmp_path / "points.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    assert_mesh_error(path, "no triangles")


# --------------------------------------------------------------------------
# clean_mesh
# --------------------------------------------------------------------------

def test_clean_keeps_a_good_mesh_as_it_is():
    mesh = meshes.uv_sphere()
    cleaned = clean_mesh(mesh, "s")
    assert np.array_equal(cleaned.vertices, mesh.vertices)
    assert np.array_equal(cleaned.faces, mesh.faces) and cleaned.faces.dtype == np.int32
    assert np.array_equal(cleaned.normals, mesh.normals)
    assert cleaned.info == {"dropped_faces": 0, "normals_computed": 0}
    assert cleaned.surface is mesh.surface and cleaned.uv is mesh.uv


def test_clean_drops_zero_area_faces():
    mesh = meshes.plane(size=2.0, resolution=2)
    n = mesh.n_vertices
    vertices = np.vstack([mesh.vertices, [[3.0, 0.0, 0.0], [4.0, 0.0, 0.0], [5.0, 0.0, 0.0],
                                          [3.0, 1e-8, 0.0]]])
    bad = [[0, 0, 1],              # repeated index
           [n, n + 1, n + 2],      # collinear
           [n, n + 1, n + 3]]      # sliver, area 5e-9 > 1e-14 * diagonal^2 = 4e-13: kept
    faces = np.vstack([mesh.faces, bad])
    normals = np.vstack([mesh.normals, np.tile([0.0, 0.0, 1.0], (4, 1))])
    uv = np.vstack([mesh.uv, np.zeros((4, 2))])
    dirty = Mesh(vertices, faces, normals, name="p", surface=mesh.surface, uv=uv)
    cleaned = clean_mesh(dirty)
    assert cleaned.info["dropped_faces"] == 2
    assert np.array_equal(cleaned.faces, np.vstack([mesh.faces, bad[2:]]))
    assert np.array_equal(cleaned.vertices, vertices) and cleaned.uv is uv

    # a sliver far below the tolerance (relative to the bounding box) is dropped too
    vertices[n + 3, 1] = 1e-16
    assert clean_mesh(Mesh(vertices, faces, normals, uv=uv)).info["dropped_faces"] == 3


def test_clean_counts_accumulate():
    mesh = meshes.plane()
    mesh.faces = np.vstack([mesh.faces, [[0, 1, 1]]])
    once = clean_mesh(mesh)
    mesh.info = {"dropped_faces": 4, "normals_computed": 1}
    twice = clean_mesh(clean_mesh(mesh))
    assert once.info["dropped_faces"] == 1 and twice.info["dropped_faces"] == 5
    assert twice.info["normals_computed"] == 1


def test_clean_repairs_normals():
    mesh = meshes.icosphere(subdivisions=1)
    normals = mesh.normals.copy()
    normals[3] = np.nan
    normals[4] = 0.0
    normals[5] *= 7.0
    cleaned = clean_mesh(Mesh(mesh.vertices, mesh.faces, normals))
    assert cleaned.info["normals_computed"] == 2
    computed = angle_weighted_normals(mesh.vertices, mesh.faces)
    assert np.allclose(cleaned.normals[[3, 4]], computed[[3, 4]], atol=1e-15)
    assert np.allclose(cleaned.normals[5], mesh.normals[5], atol=1e-15)
    assert np.allclose(np.linalg.norm(cleaned.normals, axis=1), 1.0, atol=1e-15)


def test_clean_gives_unused_vertices_a_unit_normal():
    vertices = np.vstack([TRIANGLE, [[5.0, 5.0, 5.0]]])
    cleaned = clean_mesh(Mesh(vertices, TWO_FACES, np.zeros((5, 3))))
    assert cleaned.info["normals_computed"] == 5
    assert np.allclose(cleaned.normals, [0.0, 0.0, 1.0])


@pytest.mark.parametrize("vertices, faces, expected", [
    (np.zeros((0, 3)), np.zeros((0, 3), dtype=int), "no vertices"),
    (TRIANGLE, np.zeros((0, 3), dtype=int), "no faces"),
    (np.where(np.arange(12).reshape(4, 3) == 4, np.inf, TRIANGLE), TWO_FACES, "vertex 1"),
    (TRIANGLE, np.array([[0, 1, 2], [1, 3, 2], [0, -1, 2]]), "face 2 uses vertex index -1"),
    (TRIANGLE, np.array([[0, 1, 2], [1, 4, 2]]), "face 1 uses vertex index 4"),
    (TRIANGLE, np.array([[0, 1, 1], [2, 2, 3]]), "all 2 faces have zero area"),
    (TRIANGLE, TWO_FACES.astype(float), "must be integers"),
])
def test_clean_rejects_unrenderable_meshes(vertices, faces, expected):
    normals = np.tile([0.0, 0.0, 1.0], (len(vertices), 1))
    with pytest.raises(MeshError, match="^obj 3: ") as err:
        clean_mesh(Mesh(vertices, faces, normals, name="m"), "obj 3")
    assert expected in str(err.value)
