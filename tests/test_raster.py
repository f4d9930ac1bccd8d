"""The visibility pass (clrender/raster.py, kernels/raster.cl) on every device.

Watertightness is checked with the rasterizer's coverage counter (how many
triangles cover each sample, front and back faces alike): on a closed convex
mesh every sample is covered 0 or 2 times, on an open sheet 0 or 1 times, never
a crack (an odd count inside) nor a double hit.  Which triangle is visible is
checked against an independent float64 numpy ray cast (Möller-Trumbore in
clrender/oracle/, with its own camera), so the camera transform, the
near plane and the depth test are checked too.
"""
from __future__ import annotations

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.camera import ray_camera
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions

CENTRE = np.array([[0.5, 0.5]], np.float32)


def make_scene(mesh_list, camera, W, H):
    objs = [SceneObject(m, Material()) for m in mesh_list]
    return Scene(objects=objs, lights=[Light()], camera=camera, render=RenderSettings(W, H))


def visibility(renderer, scene, offsets=CENTRE):
    """(ids (H, W, S) int32, coverage (H, W, S) int32) from the device."""
    import pyopencl as cl

    W, H = scene.render.width, scene.render.height
    prepared = renderer.prepare(scene, ShadingOptions(mode="phong"))
    raycam = ray_camera(scene, W, H)
    vis_buf, coverage, _ = renderer.rasterizer.visibility(prepared, raycam, W, H, offsets, count_coverage=True)
    S = offsets.shape[0]
    ids = np.empty(W * H * S, np.int32)
    cl.enqueue_copy(renderer.queue, ids, vis_buf)
    return ids.reshape(H, W, S), coverage


def reference_ids(scene):
    """Face id (-1: none) of each pixel centre by the numpy ray cast, and an interior mask:
    pixels whose 3x3 neighbourhood sees the same face (not touching an edge)."""
    o, d = ref.sample_rays(scene, [[0.5, 0.5]])
    face, _, _ = ref.nearest_hits(scene, o[:, :, 0], d[:, :, 0])
    return face, interior_mask(face)


def interior_mask(face):
    H, W = face.shape
    pad = np.pad(face, 1, mode="edge")
    same = np.ones((H, W), bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            same &= pad[1 + dy:1 + dy + H, 1 + dx:1 + dx + W] == face
    return same


def orbit_camera(azimuth, elevation, distance=4.0, projection="perspective", scale=1.3):
    a, e = np.radians(azimuth), np.radians(elevation)
    pos = distance * np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    up = (0.0, 0.0, 1.0) if abs(elevation) < 80 else (0.0, 1.0, 0.0)
    return Camera(position=tuple(pos), focal_point=(0.0, 0.0, 0.0), view_up=up, view_angle=40.0,
                  projection=projection, parallel_scale=scale)


CLOSED_MESHES = {
    "uv_sphere": lambda: meshes.uv_sphere(radius=1.0, segments=12, rings=7),
    "icosphere": lambda: meshes.icosphere(radius=1.0, subdivisions=2),
}
POSES = [(20.0, 15.0, "perspective"), (-70.0, 85.0, "perspective"), (135.0, -40.0, "parallel"),
         (0.0, 0.0, "parallel")]


def assert_closed_coverage(cov, what):
    odd = cov % 2 == 1
    assert not odd.any(), f"{what}: {int(odd.sum())} samples hit an odd number of times (crack)"
    assert cov.max() <= 2, f"{what}: a sample covered {cov.max()} times (double hit on a shared edge)"


@pytest.mark.parametrize("mesh_name", sorted(CLOSED_MESHES))
def test_closed_convex_mesh_is_watertight(renderer, mesh_name):
    mesh = CLOSED_MESHES[mesh_name]()
    offsets = np.array([[0.5, 0.5], [0.125, 0.375], [0.875, 0.625], [0.0, 0.0]], np.float32)
    for az, el, proj in POSES:
        scene = make_scene([mesh], orbit_camera(az, el, projection=proj), 45, 38)
        ids, cov = visibility(renderer, scene, offsets)
        what = f"{mesh_name} az={az} el={el} {proj}"
        assert_closed_coverage(cov, what)
        assert ((cov == 2) == (ids >= 0)).all(), f"{what}: covered samples and visible ids disagree"
        assert (cov == 2).mean() > 0.15, f"{what}: the sphere hardly covers the image"
        assert (cov == 0).any()


def pixel_aligned_camera():
    """Parallel camera for a 32x32 image: window x = 16 X + 16, y = 16 Y + 16."""
    return Camera(position=(0.0, 0.0, 4.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 1.0, 0.0),
                  projection="parallel", parallel_scale=1.0, clipping_range=(1.0, 10.0))


def aligned_plane(z=0.0, flip=False):
    """A 6x6-cell sheet whose vertices land exactly on pixel centres (window 4.5, 8.5, ... 28.5):
    every vertex, every horizontal/vertical edge and every diagonal passes through sample points."""
    m = meshes.plane(size=1.5, resolution=6, center=(1.0 / 32.0, 1.0 / 32.0, z))
    if flip:
        m.faces = np.ascontiguousarray(m.faces[:, ::-1])
        m.normals = -m.normals
    return m


def test_aligned_camera_maps_vertices_to_pixel_centres():
    """The premise of the two tests below, checked in float64 with the host camera."""
    scene = make_scene([aligned_plane()], pixel_aligned_camera(), 32, 32)
    rc = ray_camera(scene, 32, 32)
    h = np.c_[aligned_plane().vertices, np.ones(49)] @ rc.homogeneous_matrix().T
    xy = h[:, :2] / h[:, 2:3]
    assert np.allclose(xy - 0.5, np.round(xy - 0.5), atol=0, rtol=0)
    assert xy.min() == 4.5 and xy.max() == 28.5


def test_open_sheet_on_pixel_centres_covered_exactly_once(renderer):
    scene = make_scene([aligned_plane()], pixel_aligned_camera(), 32, 32)
    offsets = np.array([[0.5, 0.5], [0.0, 0.0], [0.5, 0.0], [0.0, 0.5], [0.25, 0.75]], np.float32)
    ids, cov = visibility(renderer, scene, offsets)
    assert cov.max() <= 1, "a sample on a shared edge or vertex was hit twice"
    # window coordinates of every sample; image row r is window y = 31 - r
    x = np.arange(32)[None, :, None] + offsets[None, None, :, 0]
    y = (31 - np.arange(32))[:, None, None] + offsets[None, None, :, 1]
    inside = (x > 4.5) & (x < 28.5) & (y > 4.5) & (y < 28.5)
    outside = (x < 4.5) | (x > 28.5) | (y < 4.5) | (y > 28.5)
    assert (cov[inside] == 1).all(), f"{int((cov[inside] != 1).sum())} cracks inside the sheet"
    assert (cov[outside] == 0).all()
    assert ((cov == 1) == (ids >= 0)).all()


def test_closed_box_on_pixel_centres_covered_twice(renderer):
    """Two sheets facing away from each other (front and back of a flat closed box): the
    boundary's samples, on the tie rule's knife edge, count 0 or 2, never 1."""
    scene = make_scene([aligned_plane(0.25), aligned_plane(-0.25, flip=True)], pixel_aligned_camera(), 32, 32)
    offsets = np.array([[0.5, 0.5], [0.0, 0.0], [0.5, 0.25]], np.float32)
    ids, cov = visibility(renderer, scene, offsets)
    assert_closed_coverage(cov, "aligned box")
    assert (cov == 2).sum() >= 24 * 24
    # the front sheet (object 0: face ids < 72) is nearer everywhere
    assert ((ids >= 0) & (ids < 72)).sum() == (ids >= 0).sum()


def test_visible_ids_match_numpy_ray_cast(renderer):
    """Perspective and parallel silhouettes and visible triangles vs Möller-Trumbore (float64)."""
    mesh = meshes.icosphere(radius=1.0, subdivisions=2)
    for proj in ("perspective", "parallel"):
        scene = make_scene([mesh, meshes.uv_sphere(0.6, 10, 6, center=(0.9, 0.6, 0.8))],
                           orbit_camera(30.0, 20.0, projection=proj, scale=1.6), 61, 47)
        ids, _ = visibility(renderer, scene)
        face, interior = reference_ids(scene)
        assert interior.mean() > 0.5
        agree = (ids[:, :, 0] == face)[interior].mean()
        assert agree >= 0.999, f"{proj}: only {agree:.4%} of interior pixels see the reference's triangle"
        # silhouettes: covered vs not, everywhere except pixels next to a silhouette
        sil = interior_mask(face >= 0)
        assert ((ids[:, :, 0] >= 0) == (face >= 0))[sil].all()
        # edges included, float32 against float64 may differ only on a rare knife-edge pixel
        assert (ids[:, :, 0] != face).mean() <= 0.005


def ground_scene(W=48, H=40):
    """A large ground plane that passes under and behind the eye (near plane crossing)."""
    ground = meshes.plane(size=40.0, resolution=8, center=(0.0, 0.0, 0.0))
    cam = Camera(position=(0.3, 0.0, 1.0), focal_point=(0.3, 5.0, 0.2), view_up=(0.0, 0.0, 1.0),
                 view_angle=70.0, clipping_range=(0.05, 100.0))
    return make_scene([ground], cam, W, H)


def test_near_plane_crossing_ground(renderer):
    scene = ground_scene()
    ids, _ = visibility(renderer, scene)
    ids = ids[:, :, 0]
    face, interior = reference_ids(scene)
    # no holes near the bottom: the lowest rows look down at the ground near the camera's feet
    assert (ids[-6:] >= 0).all(), "holes in the ground just in front of the eye"
    assert (face[-6:] >= 0).all()
    # nothing from behind the eye: the sky stays empty where the ray cast sees nothing
    sky = interior & (face < 0)
    assert sky.sum() > 100
    assert (ids[sky] == -1).all(), "a triangle behind the eye was drawn into the sky"
    agree = (ids == face)[interior].mean()
    assert agree >= 0.999, f"ground: {agree:.4%} agreement with the ray cast"
    assert (ids != face).mean() <= 0.005


def test_near_plane_is_a_depth_test(renderer):
    """The near plane cuts the sphere's front cap off: through the hole the inside of the back
    half shows (two-sided), exactly where the ray cast's depth > near test says."""
    cam = Camera(position=(0.0, 0.0, 3.0), focal_point=(0.0, 0.0, 0.0), view_angle=45.0,
                 clipping_range=(2.5, 10.0))
    mesh = meshes.icosphere(1.0, 2)
    scene = make_scene([mesh], cam, 48, 40)
    ids, cov = visibility(renderer, scene)
    ids = ids[:, :, 0]
    face, interior = reference_ids(scene)
    assert (ids == face)[interior].mean() >= 0.999
    # the straddling triangles' rims too: drawing their parts nearer than the near plane
    # (no per-sample depth test) changes about 70 pixels here
    assert (ids != face).sum() <= 8, f"{int((ids != face).sum())} pixels differ from the ray cast"
    # the hole: pixels that see a triangle facing away from the eye, covered once (the cap is gone)
    A, B, C = (mesh.vertices[mesh.faces[:, k]] for k in range(3))
    away = np.einsum("ij,ij->i", np.cross(B - A, C - A), A) > 0  # outward normal . (A - 0): all outward
    centre = (A + B + C) / 3.0
    back = (ids >= 0) & (centre[np.maximum(ids, 0), 2] < 0.0)
    assert away.all() and back.sum() > 100, "the near plane did not cut the front cap"
    assert (cov[:, :, 0][back & interior] == 1).all()


def test_triangles_behind_the_eye_produce_nothing(renderer):
    cam = Camera(position=(0.0, 0.0, 4.0), focal_point=(0.0, 0.0, 0.0), view_angle=50.0,
                 clipping_range=(0.1, 20.0))
    behind = [meshes.plane(size=8.0, resolution=2, center=(0.0, 0.0, 5.0)),   # faces the eye from behind
              meshes.icosphere(0.5, 1, center=(0.3, -0.2, 6.0))]
    ids, cov = visibility(renderer, make_scene(behind, cam, 40, 32))
    assert (ids == -1).all() and (cov == 0).all()
    # beside a visible object, they change nothing
    sphere = meshes.icosphere(1.0, 2)
    alone, _ = visibility(renderer, make_scene([sphere], cam, 40, 32))
    both, _ = visibility(renderer, make_scene([sphere] + behind, cam, 40, 32))
    assert (alone >= 0).sum() > 100
    assert np.array_equal(alone, both)


def test_visibility_and_render_are_deterministic(renderer):
    scene = make_scene([meshes.icosphere(1.0, 2), meshes.torus(0.8, 0.3, 16, 8)],
                       orbit_camera(40.0, 30.0), 40, 36)
    offsets = np.array([[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]], np.float32)
    a, ca = visibility(renderer, scene, offsets)
    b, cb = visibility(renderer, scene, offsets)
    assert np.array_equal(a, b) and np.array_equal(ca, cb)
    r1 = renderer.render(scene, mode="phong").rgb
    r2 = renderer.render(scene, mode="phong").rgb
    assert r1.tobytes() == r2.tobytes()


def _setup_buffers(renderer, scene, region=None):
    """edges, aux, rect (as int32 bits) and the ids of one visibility pass."""
    import pyopencl as cl

    W, H = scene.render.width, scene.render.height
    ras = renderer.rasterizer
    prepared = renderer.prepare(scene, ShadingOptions(mode="phong"))
    vis, _, _ = ras.visibility(prepared, ray_camera(scene, W, H), W, H, CENTRE, region=region)
    out = {}
    for name, per in (("edges", 12), ("aux", 8), ("rect", 4)):
        a = np.empty(ras.buffers()[name].size // 4, np.int32)
        cl.enqueue_copy(renderer.queue, a, ras.buffers()[name])
        out[name] = a[:per * ras.n_tri]
    n = (W if region is None else region[2]) * (H if region is None else region[3])
    out["ids"] = np.empty(n, np.int32)
    cl.enqueue_copy(renderer.queue, out["ids"], vis)
    return out


@pytest.mark.parametrize("case", ["sphere", "ground", "behind", "region"])
def test_setup_in_lanes_matches_the_one_triangle_kernel(renderer, case):
    """setup_triangles_lanes (CPUs: RVW triangles per work-item) writes the very bits of
    setup_triangles: edge functions, origins, orientation, depth bound and pixel box, on a
    sphere (a triangle count that leaves a partial lane group), a ground plane crossing the
    eye plane, triangles behind the eye, and a region of the image."""
    if renderer.rasterizer.per_pixel:
        pytest.skip("GPUs run setup_triangles only")
    region = None
    if case == "ground":
        scene = ground_scene()
    elif case == "behind":
        cam = Camera(position=(0.0, 0.0, 0.0), focal_point=(0.0, 0.0, 1.0), view_up=(0.0, 1.0, 0.0))
        scene = make_scene([meshes.uv_sphere(1.0, 13, 7, center=(0.0, 0.0, -3.0)),
                            meshes.uv_sphere(0.5, 9, 5, center=(0.2, 0.1, 0.8))], cam, 41, 37)
    else:
        scene = make_scene([meshes.uv_sphere(1.0, 37, 19)], orbit_camera(30.0, 20.0), 83, 61)
        region = (13, 7, 40, 33) if case == "region" else None
    ras = renderer.rasterizer
    try:
        got = {}
        for lanes in (False, True):
            ras.lanes_setup = lanes
            got[lanes] = _setup_buffers(renderer, scene, region)
    finally:
        ras.lanes_setup = True
    assert ras.n_tri % ras.lanes != 0 or case != "sphere"
    for k in got[False]:
        np.testing.assert_array_equal(got[True][k], got[False][k], err_msg=k)
    assert (got[True]["ids"] >= 0).any()
