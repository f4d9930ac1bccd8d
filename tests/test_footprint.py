"""The footprint mode (issue 3, "Done when"): the paper's method as rendered by the kernels.

* one sample at the pixel centre: footprint == quadratic (normals quadratic) and == phong
  (normals linear);
* parallel projection onto a plane facing the camera: the footprint is the pixel square
  (checked against the shading function averaged over the square's points, computed here);
* every --field x --edges x --normals combination, the ellipse and the r2 pattern against
  clrender.oracle.render_reference on a coarse sphere, on the same (subdivided) mesh;
* convergence against a 256-sample supersample (figures printed with pytest -s);
* a mesh whose vertex normals are 100 degrees apart: subdivided, watertight, finite.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.camera import ray_camera
from clrender.mesh import Mesh
from clrender.patterns import sample_offsets
from clrender.scene import Camera, Light, Material, Scene, SceneObject
from conftest import assert_finite
from test_subdivide import bipyramid

# an asymmetric view: no sample lies exactly on an edge by symmetry (ties would make the
# float32 kernel and the float64 reference legitimately disagree on whole samples)
CAMERA = Camera(position=(0.9, 0.7, 3.4), focal_point=(0.05, -0.03, 0.0), view_up=(0.1, 1.0, 0.0))
LIGHT = Light("directional", direction=(-1.0, -1.0, -1.5))


def sphere_scene(size=32, n=100.0, segments=12, rings=6):
    mat = Material(color=(0.9, 0.6, 0.3), ka=0.2, kd=0.7, ks=0.5, n=n)
    return Scene(objects=[SceneObject(meshes.uv_sphere(segments=segments, rings=rings), mat)], lights=[LIGHT],
                 camera=CAMERA).with_size(size, size)


def centre_faces(renderer, scene, opts):
    """The kernel's visible triangle per pixel (the raster pass at the pixel centre)."""
    import pyopencl as cl

    W, H = scene.render.width, scene.render.height
    prepared = renderer.prepare(scene, opts)
    vis, _, _ = renderer.rasterizer.visibility(prepared, ray_camera(scene, W, H), W, H,
                                               np.array([[0.5, 0.5]], np.float32))
    ids = np.empty(W * H, np.int32)
    cl.enqueue_copy(renderer.queue, ids, vis)
    return ids.reshape(H, W)


def prepared_mesh(renderer, scene, opts):
    """The mesh the kernels render (subdivided when the field needs it), for the reference."""
    p = renderer.prepare(scene, opts)
    return Mesh(p.vertices, p.faces, p.normals, name="prepared"), p


# --------------------------------------------------------------------------
# one sample: footprint reduces to the classic modes
# --------------------------------------------------------------------------
@pytest.mark.parametrize("field, edges, footprint", [("extend", "enlarged", "quad"), ("extend", "clip", "quad"),
                                                     ("hybrid", "enlarged", "quad"),
                                                     ("extend", "enlarged", "ellipse")])
def test_one_centre_sample_is_phong_or_quadratic(renderer, field, edges, footprint):
    scene = sphere_scene(size=24)
    opts = scene.shading.with_(mode="footprint", samples=1, field=field)
    mesh, _ = prepared_mesh(renderer, scene, opts)  # hybrid: the subdivided mesh, which obeys the rule
    scene = Scene(objects=[SceneObject(mesh, scene.objects[0].material)], lights=scene.lights,
                  camera=scene.camera).with_size(24, 24)
    for normals, classic in (("quadratic", "quadratic"), ("linear", "phong")):
        fp = renderer.render(scene, mode="footprint", samples=1, field=field, edges=edges, footprint=footprint,
                             normals=normals)
        assert fp.info.get("triangles_added", 0) == 0, "the mesh already obeys the rule"
        cl = renderer.render(scene, mode=classic)
        assert_finite(fp.rgb), assert_finite(cl.rgb)
        assert np.count_nonzero(cl.rgb.sum(axis=2) > 0) > 200
        np.testing.assert_allclose(fp.rgb, cl.rgb, rtol=0, atol=1e-6, err_msg=f"{normals} vs {classic}")


# --------------------------------------------------------------------------
# parallel projection facing the camera: the pixel square
# --------------------------------------------------------------------------
def test_parallel_facing_footprint_is_the_pixel_square(renderer):
    W = H = 20
    s = 1.0
    v = np.array([[-4.0, -4.0, 0.0], [4.0, -4.0, 0.0], [0.0, 4.0, 0.0]])
    nrm = np.array([[-0.9, -0.6, 1.0], [0.9, -0.5, 1.0], [0.1, 0.9, 1.0]])
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    tri = Mesh(v, np.array([[0, 1, 2]], np.int32), nrm, name="triangle")
    mat = Material(color=(0.8, 0.7, 0.6), ka=0.1, kd=0.7, ks=0.6, n=200.0)
    scene = Scene(objects=[SceneObject(tri, mat)], lights=[Light("directional", direction=(0.05, 0.05, -1.0))],
                  camera=Camera(position=(0.0, 0.0, 5.0), projection="parallel", parallel_scale=s)).with_size(W, H)
    S = 16
    fp = renderer.render(scene, mode="footprint", samples=S, normals="linear", field="extend")
    ss = renderer.render(scene, mode="supersample", samples=S, normals="linear")
    assert_finite(fp.rgb)
    # the pixel square on the plane z = 0, from the camera's definition (ndc = 2x/W - 1):
    # pixel (col i, row j) spans x in [i, i+1), y in [H-1-j, H-j) of window coordinates
    off = sample_offsets("stratified", S).astype(np.float64)
    i, j = np.meshgrid(np.arange(W), np.arange(H))
    wx = i[..., None] + off[:, 0]
    wy = (H - 1 - j)[..., None] + off[:, 1]
    aspect = W / H
    P = np.stack([(2 * wx / W - 1) * s * aspect, (2 * wy / H - 1) * s, np.zeros_like(wx)], axis=-1)
    c = ref.signed_barycentrics(P, v[0], v[1], v[2])
    N = ref.linear_normal(c, nrm[0], nrm[1], nrm[2])
    V = np.broadcast_to([0.0, 0.0, 1.0], P.shape)
    box = ref.shade(P, N, V, mat.color, mat.ka, mat.kd, mat.ks, mat.n, scene.lights, scene.ambient).mean(axis=2)
    np.testing.assert_allclose(fp.rgb, box, atol=1e-5)
    np.testing.assert_allclose(fp.rgb, ss.rgb, atol=1e-5)
    # and it is not the centre value: the test can tell the square from a point
    centre = renderer.render(scene, mode="phong").rgb
    assert np.abs(centre - box).max() > 2e-3


# --------------------------------------------------------------------------
# the kernel against the float64 reference, every option combination
# --------------------------------------------------------------------------
COMBOS = [dict(field=f, edges=e, normals=n) for f, e, n in
          itertools.product(["extend", "hybrid", "enlarged"], ["enlarged", "clip"], ["linear", "quadratic"])]
COMBOS += [dict(field="extend", edges="enlarged", normals="quadratic", footprint="ellipse"),
           dict(field="hybrid", edges="enlarged", normals="quadratic", footprint="ellipse"),
           dict(field="hybrid", edges="enlarged", normals="quadratic", pattern="r2"),
           dict(field="extend", edges="enlarged", normals="linear", barycentric="kahan"),
           dict(field="extend", edges="enlarged", normals="quadratic", max_anisotropy=2.0)]
_references: dict = {}


def _combo_id(c):
    return "-".join(str(v) for v in c.values())


@pytest.mark.parametrize("combo", COMBOS, ids=[_combo_id(c) for c in COMBOS])
def test_footprint_matches_reference(renderer, combo):
    """16 samples on a coarse sphere (subdivided where the field needs it, the same mesh given to
    the reference): within 1e-4 on every pixel whose visible triangle both agree on."""
    scene = sphere_scene(size=32)
    opts = scene.shading.with_(mode="footprint", samples=16, **combo)
    res = renderer.render(scene, mode="footprint", samples=16, **combo)
    assert_finite(res.rgb)
    mesh, prepared = prepared_mesh(renderer, scene, opts)
    if combo["field"] != "extend":
        assert res.info["triangles_added"] > 0 and res.info["rule_breakers_left"] == 0
    key = _combo_id(combo)
    if key not in _references:
        _references[key] = ref.render_reference(scene, opts, meshes=[mesh])
    want = _references[key]
    faces = centre_faces(renderer, scene, opts)
    agree = faces == want["face"]
    assert agree.mean() > 0.99, "the raster and the reference see different triangles"
    covered = agree & (faces >= 0)
    assert covered.sum() > 500
    err = np.abs(res.rgb - want["rgb"]).max(axis=2)
    assert err[agree].max() < 1e-4, f"max error {err[agree].max():.2e}"


# --------------------------------------------------------------------------
# convergence
# --------------------------------------------------------------------------
def _truth_regions(renderer, scene, opts, offsets):
    """Interior pixels (every truth sample sees the mesh, eroded by one pixel: no silhouettes),
    split into those whose samples all see one triangle and those that straddle an edge."""
    import pyopencl as cl

    W, H = scene.render.width, scene.render.height
    prepared = renderer.prepare(scene, opts)
    vis, _, _ = renderer.rasterizer.visibility(prepared, ray_camera(scene, W, H), W, H, offsets)
    ids = np.empty(W * H * offsets.shape[0], np.int32)
    cl.enqueue_copy(renderer.queue, ids, vis)
    ids = ids.reshape(H, W, -1)
    full = np.all(ids >= 0, axis=2)
    inner = np.zeros_like(full)
    inner[1:-1, 1:-1] = (full[1:-1, 1:-1] & full[:-2, 1:-1] & full[2:, 1:-1] & full[1:-1, :-2]
                         & full[1:-1, 2:])
    one = inner & np.all(ids == ids[:, :, :1], axis=2)
    return {"interior": inner, "one triangle": one, "edge": inner & ~one}


def _rmse(a, b, mask):
    return float(np.sqrt(np.mean((a[mask] - b[mask]) ** 2)))


def test_convergence_against_high_count_supersample(renderer):
    """Coarse sphere (12 x 6), sharp highlight (n = 200), 48 x 48, linear normals throughout.
    Truth: supersample with 16 x 16 stratified samples, interior pixels.

    Footprint and supersample errors fall as the sample count grows.  The footprint converges to
    its own limit, not to the mesh's supersample: where a pixel straddles a triangle edge it
    shades the visible triangle's field continued past the edge (--field extend), not the
    neighbour's.  On pixels inside one triangle it follows the supersample; the edge pixels set
    its floor.  Footprint x16 has clearly (about 2x) lower interior error than phong x1."""
    scene = sphere_scene(size=48, n=200.0)
    normals = "linear"
    truth = renderer.render(scene, mode="supersample", samples=256, normals=normals)
    assert_finite(truth.rgb)
    regions = _truth_regions(renderer, scene, scene.shading.with_(mode="supersample"),
                             sample_offsets("stratified", 256))
    assert regions["interior"].sum() > 1500 and regions["one triangle"].sum() > 800
    phong_img = renderer.render(scene, mode="phong").rgb
    phong = {k: _rmse(phong_img, truth.rgb, m) for k, m in regions.items()}
    counts = (1, 4, 16, 64)
    errs = {(mode, k): [] for mode in ("footprint", "supersample") for k in regions}
    for S in counts:
        for mode in ("footprint", "supersample"):
            res = renderer.render(scene, mode=mode, samples=S, normals=normals)
            assert_finite(res.rgb)
            for k, m in regions.items():
                errs[(mode, k)].append(_rmse(res.rgb, truth.rgb, m))
    print(f"\nconvergence on {renderer.device_label}\n  RMSE vs supersample x256, sphere 12x6, n=200, "
          f"48x48, linear normals; pixels: " + ", ".join(f"{k} {int(m.sum())}" for k, m in regions.items()))
    for k in regions:
        print(f"  [{k}] phong x1 {phong[k]:.3e}")
        for mode in ("footprint", "supersample"):
            print(f"    {mode:12s}" + "  ".join(f"x{S}: {v:.3e}" for S, v in zip(counts, errs[(mode, k)])))
    ss, fp = errs[("supersample", "interior")], errs[("footprint", "interior")]
    assert all(b < a for a, b in zip(ss, ss[1:])), f"supersample error does not fall: {ss}"
    assert fp[1] < fp[0] and fp[2] < fp[1] and fp[3] <= fp[2] * 1.001, f"footprint error does not fall: {fp}"
    fp_one = errs[("footprint", "one triangle")]
    assert all(b < 0.5 * a for a, b in zip(fp_one, fp_one[1:])), f"inside one triangle: {fp_one}"
    assert fp[0] == pytest.approx(phong["interior"], rel=1e-6, abs=1e-7), "x1 footprint is phong"
    assert fp[2] < 0.6 * phong["interior"], "footprint x16 must clearly beat phong x1"
    assert fp_one[2] < 0.1 * phong["one triangle"]


# --------------------------------------------------------------------------
# the 90-degree rule in the renderer: 100-degree normals
# --------------------------------------------------------------------------
@pytest.mark.parametrize("field", ["enlarged", "hybrid"])
def test_100_degree_normals_subdivided_watertight_finite(renderer, field):
    mesh = bipyramid(4, 10.0)
    angles = [np.degrees(np.arccos(np.clip(mesh.normals[a] @ mesh.normals[b], -1, 1)))
              for a, b, _ in mesh.faces]
    assert max(angles) == pytest.approx(100.0)
    W = H = 40
    scene = Scene(objects=[SceneObject(mesh, Material(n=60.0))], lights=[LIGHT],
                  camera=Camera(position=(1.2, 2.5, 2.2), view_up=(0, 0, 1))).with_size(W, H)
    res = renderer.render(scene, mode="footprint", samples=16, field=field)
    assert_finite(res.rgb)
    info = res.info
    print(f"\nbipyramid (100-degree normals), field {field}: {info}")
    assert info["triangles_in"] == 8 and info["triangles_added"] > 0 and info["rule_breakers_left"] == 0
    opts = scene.shading.with_(mode="footprint", samples=16, field=field)
    prepared = renderer.prepare(scene, opts)
    assert prepared.n_triangles == 8 + info["triangles_added"]
    offsets = sample_offsets("stratified", 16)
    _, coverage, _ = renderer.rasterizer.visibility(prepared, ray_camera(scene, W, H), W, H, offsets,
                                                    count_coverage=True)
    values = set(np.unique(coverage).tolist())
    assert values == {0, 2}, f"a convex closed mesh is covered 0 or 2 times per sample, got {values}"
    assert np.count_nonzero(coverage == 2) > 0.2 * coverage.size
    # and the kernel agrees with the reference on the subdivided mesh
    sub = Mesh(prepared.vertices, prepared.faces, prepared.normals)
    want = ref.render_reference(scene, opts, meshes=[sub])
    agree = centre_faces(renderer, scene, opts) == want["face"]
    assert agree.mean() > 0.99
    assert np.abs(res.rgb - want["rgb"]).max(axis=2)[agree].max() < 1e-4


def test_grazing_plane_finite_and_clamped(renderer):
    """A plane seen from 0.2 above: footprints stretch up to 35x (median 5x); the clamp (default
    16, and 1: every footprint) keeps them finite and the kernel agrees with the reference."""
    scene = Scene(objects=[SceneObject(meshes.wavy_plane(size=8.0, resolution=8, amplitude=0.05),
                                       Material(n=80.0))],
                  lights=[Light("directional", direction=(0.2, -0.3, -1.0))],
                  camera=Camera(position=(0.1, -4.5, 0.2), focal_point=(0.0, 4.0, -1.0),
                                view_up=(0, 0, 1), view_angle=40.0)).with_size(32, 24)
    for amax in (16.0, 1.0):
        opts = scene.shading.with_(mode="footprint", samples=16, max_anisotropy=amax)
        res = renderer.render(scene, mode="footprint", samples=16, max_anisotropy=amax)
        assert_finite(res.rgb)
        want = ref.render_reference(scene, opts)
        agree = (centre_faces(renderer, scene, opts) == want["face"]) & (want["face"] >= 0)
        assert agree.sum() > 300
        assert np.abs(res.rgb - want["rgb"]).max(axis=2)[agree].max() < 1e-4
        if amax == 16.0:
            J = ref.footprint_samples(scene, opts)["J"][want["face"] >= 0]
            sv = np.linalg.svd(J, compute_uv=False)
            assert np.max(sv[:, 0] / sv[:, 1]) > 25, "the scene must exercise the clamp"
