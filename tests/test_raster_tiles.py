"""The tiled visibility pass (clrender/raster.py, kernels/raster.cl) beyond tests/test_raster.py:
its two kernels (one work-item per tile with SIMD rows and hidden-face skipping, for CPUs;
one work-item per pixel, for GPUs) give the same ids bit for bit; a region is bit-identical
to the same pixels of the whole image at any offset; edge functions relative to a pixel next
to the edge stay watertight far from the window origin, where the window-corner form
cracked; a degenerate sliver stays in its neighbourhood."""
from __future__ import annotations

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.camera import ray_camera
from clrender.mesh import Mesh
from clrender.raster import Rasterizer
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions

OFFSETS4 = np.array([[0.5, 0.5], [0.125, 0.375], [0.875, 0.625], [0.0, 0.0]], np.float32)


def make_scene(mesh_list, camera, W, H):
    return Scene(objects=[SceneObject(m, Material()) for m in mesh_list], lights=[Light()], camera=camera,
                 render=RenderSettings(W, H))


def ids_of(renderer, rasterizer, scene, offsets, region=None, coverage=False):
    """(ids (h, w, S), coverage or None) of ``rasterizer`` on the renderer's queue."""
    import pyopencl as cl

    W, H = scene.render.width, scene.render.height
    prepared = renderer.prepare(scene, ShadingOptions(mode="phong"))
    vis, cov, _ = rasterizer.visibility(prepared, ray_camera(scene, W, H), W, H, offsets,
                                        count_coverage=coverage, region=region)
    w, h = (W, H) if region is None else region[2:]
    out = np.empty(w * h * offsets.shape[0], np.int32)
    cl.enqueue_copy(renderer.queue, out, vis)
    return out.reshape(h, w, -1), cov


def orbit(az, el, distance=4.0, projection="perspective"):
    a, e = np.radians(az), np.radians(el)
    pos = distance * np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
    return Camera(position=tuple(pos), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=40.0,
                  projection=projection, parallel_scale=1.4)


def scenes():
    sphere, torus = meshes.uv_sphere(1.0, 24, 12), meshes.torus(0.8, 0.3, 24, 12)
    ground = meshes.plane(size=40.0, resolution=8)
    eye_level = Camera(position=(0.3, 0.0, 1.0), focal_point=(0.3, 5.0, 0.2), view_up=(0.0, 0.0, 1.0),
                       view_angle=70.0, clipping_range=(0.05, 100.0))
    return [make_scene([sphere, torus], orbit(30.0, 20.0), 61, 47),
            make_scene([torus], orbit(-110.0, 60.0, projection="parallel"), 50, 37),
            make_scene([ground, sphere], eye_level, 48, 40)]  # crosses the eye plane


@pytest.mark.parametrize("S", [1, 5])
def test_tile_and_pixel_kernels_agree(renderer, S):
    offsets = np.vstack([[[0.5, 0.5]], OFFSETS4])[:S].astype(np.float32)
    tiles = Rasterizer(renderer.ctx, renderer.queue, renderer.device, per_pixel=False)
    pixels = Rasterizer(renderer.ctx, renderer.queue, renderer.device, per_pixel=True)
    for k, scene in enumerate(scenes()):
        a, _ = ids_of(renderer, tiles, scene, offsets)  # hidden faces skipped
        b, cov_b = ids_of(renderer, pixels, scene, offsets, coverage=True)
        c, cov_c = ids_of(renderer, tiles, scene, offsets, coverage=True)  # every face visited
        assert (a >= 0).mean() > 0.2, f"scene {k}: too little covered to compare"
        assert np.array_equal(a, b), f"scene {k}: {int((a != b).sum())} samples differ between the kernels"
        assert np.array_equal(b, c) and np.array_equal(cov_b, cov_c)


def test_regions_are_the_whole_image_at_any_offset(renderer, rng):
    for scene in scenes():
        W, H = scene.render.width, scene.render.height
        whole, _ = ids_of(renderer, renderer.rasterizer, scene, OFFSETS4)
        for _ in range(4):
            c0, r0 = int(rng.integers(0, W - 1)), int(rng.integers(0, H - 1))
            w, h = int(rng.integers(1, W - c0 + 1)), int(rng.integers(1, H - r0 + 1))
            part, _ = ids_of(renderer, renderer.rasterizer, scene, OFFSETS4, region=(c0, r0, w, h))
            assert np.array_equal(part, whole[r0:r0 + h, c0:c0 + w]), f"region {(c0, r0, w, h)} differs"


def far_scene(N=6000):
    """A closed sphere of 5 px triangles in the middle of a 6000 x 6000 image, seen from 216 units:
    window coordinates ~3000 times depths ~216.  Edge functions taken relative to the window
    corner cancel there to about a pixel (the old form: 1 to 17 hits on one sample)."""
    cam = Camera(position=(0.0, -212.0, 40.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0),
                 view_angle=40.0)
    return make_scene([meshes.uv_sphere(1.0, 48, 24)], cam, N, N), (N // 2 - 48, N // 2 - 48, 96, 96)


def test_watertight_far_from_the_window_origin(renderer):
    scene, region = far_scene()
    ids, cov = ids_of(renderer, renderer.rasterizer, scene, OFFSETS4, region=region, coverage=True)
    values = set(np.unique(cov).tolist())
    assert values == {0, 2}, f"a closed sphere is covered 0 or 2 times per sample, got {values}"
    assert 0.3 < (cov == 2).mean() < 0.7
    assert ((cov == 2) == (ids >= 0)).all()
    # and the visible triangle is the float64 ray cast's at the pixel centres
    c0, r0, w, h = region
    N = scene.render.height
    x = (c0 + np.arange(w))[None, :] + 0.5
    y = (N - 1 - (r0 + np.arange(h)))[:, None] + 0.5
    o, d = ref.window_rays(scene, *np.broadcast_arrays(x, y))
    face, _, _ = ref.nearest_hits(scene, o, d)
    assert (ids[:, :, 0] != face).mean() <= 0.01, f"{int((ids[:, :, 0] != face).sum())} pixels differ"


def test_a_degenerate_sliver_stays_in_its_neighbourhood(renderer):
    """Three nearly collinear vertices (a sliver whose float edges may cross far away) draw
    nothing beyond their own box widened by its size and a pixel."""
    cam = Camera(position=(0.0, 0.0, 10.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 1.0, 0.0),
                 view_angle=40.0)
    W = H = 64
    scene = make_scene([meshes.plane(size=1.0, resolution=1)], cam, W, H)
    rc = ray_camera(scene, W, H)
    M = rc.homogeneous_matrix()
    rng = np.random.default_rng(7)
    verts, faces = [], []
    for k in range(200):  # slivers along random directions, 1e-7 .. 1e-3 off the line
        p, q = rng.uniform(-3.0, 3.0, (2, 2))
        t = rng.uniform(0.2, 0.8)
        off = 10.0 ** rng.uniform(-7, -3) * np.array([-(q - p)[1], (q - p)[0]])
        verts += [[*p, 0.0], [*q, 0.0], [*(p + t * (q - p) + off), 0.0]]
        faces.append([3 * k, 3 * k + 1, 3 * k + 2])
    v = np.array(verts)
    sliver = Mesh(v, np.array(faces, np.int32), np.tile([0.0, 0.0, 1.0], (len(v), 1)))
    scene = make_scene([sliver], cam, W, H)
    ids, _ = ids_of(renderer, renderer.rasterizer, scene, OFFSETS4)
    assert len(np.unique(ids[ids >= 0])) >= 5, "too few slivers hit a sample to check anything"
    h = np.c_[v, np.ones(len(v))] @ M.T
    xy = (h[:, :2] / h[:, 2:3]).reshape(-1, 3, 2)
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    grow = (hi - lo).max(axis=1) + 1.0
    x = np.arange(W)[None, :] + 0.5
    y = (H - 1 - np.arange(H))[:, None] + 0.5
    for t in np.unique(ids[ids >= 0]):
        rows, cols = np.nonzero((ids == t).any(axis=2))
        px, py = x[0, cols], y[rows, 0]
        assert (px >= lo[t, 0] - grow[t] - 1).all() and (px <= hi[t, 0] + grow[t] + 1).all()
        assert (py >= lo[t, 1] - grow[t] - 1).all() and (py <= hi[t, 1] + grow[t] + 1).all()


def doubled_sheet(second) -> Mesh:
    """A plane whose every triangle is there twice: the copy ``second(faces)`` follows the originals."""
    base = meshes.plane(size=2.0, resolution=5)
    f = base.faces
    return Mesh(base.vertices, np.ascontiguousarray(np.vstack([f, second(f)]).astype(np.int32)), base.normals)


@pytest.mark.parametrize("copy", ["same", "reversed"])
@pytest.mark.parametrize("S", [1, 5])
def test_depth_ties_go_to_the_lowest_id_in_both_kernels(renderer, copy, S):
    """The hand-derived truth of the tie rule: a triangle given twice in the same vertex order has
    bit-equal depths, so every covered sample shows the first copy (id < m), in the tile kernel (with
    hidden-face skipping) and the per-pixel kernel alike.  Reversed copies (a two-sided sheet) sum
    the depth in another order, so their ties are not exact: there the kernels must still agree."""
    offsets = np.vstack([[[0.5, 0.5]], OFFSETS4])[:S].astype(np.float32)
    sheet = doubled_sheet((lambda f: f) if copy == "same" else (lambda f: f[:, ::-1]))
    m = sheet.faces.shape[0] // 2
    for camera in (orbit(20.0, 35.0), orbit(200.0, -40.0), orbit(75.0, 60.0, projection="parallel")):
        scene = make_scene([sheet], camera, 41, 33)
        tiles = Rasterizer(renderer.ctx, renderer.queue, renderer.device, per_pixel=False)
        pixels = Rasterizer(renderer.ctx, renderer.queue, renderer.device, per_pixel=True)
        a, _ = ids_of(renderer, tiles, scene, offsets)
        b, _ = ids_of(renderer, pixels, scene, offsets)
        covered = a >= 0
        assert covered.mean() > 0.2, "the sheet covers too little to compare"
        assert np.array_equal(covered, b >= 0)
        assert np.array_equal(a, b), f"{int((a != b).sum())} samples differ between the kernels"
        if copy == "same":
            assert (a[covered] < m).all(), f"tile kernel: {int((a[covered] >= m).sum())} ties to the higher id"
            assert (b[covered] < m).all(), f"pixel kernel: {int((b[covered] >= m).sum())} ties to the higher id"
