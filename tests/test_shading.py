"""The shading pass (clrender/shade.py, kernels/shade.cl) on every device.

(a) a quad facing a parallel camera, compared pixel by pixel with the
shading function of docs/design.md written out below in float64 (no clrender
code involved), in every mode; (b) a sphere against the independent numpy
reference (clrender/oracle/) away from triangle edges; (c) float32 vs
float64; (d) one pixel per work-item vs SIMD lanes; (e) every output finite.
"""
from __future__ import annotations

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.scene import Camera, ColorData, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions
from clrender.devices import default_lanes

from conftest import assert_finite

ALL_MODES = ("flat", "gouraud", "phong", "quadratic", "footprint", "supersample")
BACKGROUND = (0.05, 0.1, 0.15)
MATERIAL = Material(color=(0.9, 0.55, 0.25), ka=0.3, kd=0.65, ks=0.45, n=24.0)

# --------------------------------------------------------------------------
# (a) the quad: W x H = 40 x 32, parallel scale 1, so window x = 16 X + 20, y = 16 Y + 16
# --------------------------------------------------------------------------
W, H = 40, 32
QUAD_SIZE, QUAD_RES = 1.5, 2   # spans window x in [8, 32], y in [4, 28]: edges on pixel borders


def quad_scene(lights, specular="blinn"):
    cam = Camera(position=(0.0, 0.0, 3.0), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 1.0, 0.0),
                 projection="parallel", parallel_scale=1.0)
    scene = Scene(objects=[SceneObject(meshes.plane(size=QUAD_SIZE, resolution=QUAD_RES), MATERIAL)],
                  lights=lights, camera=cam, ambient=0.25, render=RenderSettings(W, H, BACKGROUND))
    return scene.with_shading(specular=specular)


def hand_shading(P, lights, specular, mat=MATERIAL, ambient=0.25):
    """docs/design.md's shading function for the quad: N = +z, V = +z (parallel view along -z).

    I = Ia ka C + sum_l Il Lc (kd C max(0, N.L) + [N.L > 0] ks max(0, s)^n),
    s = N.H with H = normalize(L + V) (blinn) or R.V with R = 2 (N.L) N - L (phong)."""
    P = np.asarray(P, np.float64)
    N = np.array([0.0, 0.0, 1.0])
    V = np.array([0.0, 0.0, 1.0])
    C = np.array(mat.color)
    I = np.broadcast_to(ambient * mat.ka * C, P.shape).copy()
    for light in lights:
        att = np.ones(P.shape[:-1] + (1,))
        if light.type == "directional":
            L = -np.asarray(light.direction, float) / np.linalg.norm(light.direction)
            L = np.broadcast_to(L, P.shape)
        elif light.type == "headlight":
            L = np.broadcast_to(V, P.shape)  # travels along the view direction -z
        else:
            D = np.asarray(light.position, float) - P
            dist = np.linalg.norm(D, axis=-1, keepdims=True)
            L = D / dist
            a0, a1, a2 = light.attenuation
            att = 1.0 / (a0 + a1 * dist + a2 * dist * dist)
        ndl = L @ N
        if specular == "blinn":
            Hv = L + V
            s = (Hv @ N) / np.linalg.norm(Hv, axis=-1)
        else:
            s = (2.0 * ndl[..., None] * N - L) @ V
        spec = np.where(ndl > 0, mat.ks * np.maximum(s, 0.0) ** mat.n, 0.0)
        diffuse = mat.kd * np.maximum(ndl, 0.0)[..., None] * C
        I += np.asarray(light.color) * light.intensity * att * (diffuse + spec[..., None])
    return I


def window_to_plane(x, y):
    """Window coordinates (y up) -> the point on the quad's plane z = 0."""
    return np.stack([(x - 20.0) / 16.0, (y - 16.0) / 16.0, np.zeros(np.broadcast(x, y).shape)], axis=-1)


def stratified(k):
    g = (np.arange(k) + 0.5) / k
    return np.array([(ox, oy) for oy in g for ox in g])


def pixel_windows(offsets):
    """(H, W, S) window x, y of every sample: image row r spans window y in [H-1-r, H-r)."""
    offsets = np.asarray(offsets, float)
    x = np.arange(W)[None, :, None] + offsets[None, None, :, 0]
    y = (H - 1 - np.arange(H))[:, None, None] + offsets[None, None, :, 1]
    return np.broadcast_arrays(x, y)


def gouraud_by_hand(x, y, lights, specular):
    """Light the quad's vertices, interpolate linearly over the triangle holding each point."""
    m = meshes.plane(size=QUAD_SIZE, resolution=QUAD_RES)
    vcol = hand_shading(m.vertices, lights, specular)
    p = np.stack([(x - 20.0) / 16.0, (y - 16.0) / 16.0], axis=-1)
    out = np.full(p.shape[:-1] + (3,), np.nan)
    for f in m.faces:
        a, b, c = m.vertices[f, :2]
        T = np.column_stack([b - a, c - a])
        uv = (p - a) @ np.linalg.inv(T).T
        w = np.concatenate([1.0 - uv.sum(-1, keepdims=True), uv], axis=-1)
        inside = (w >= -1e-12).all(-1)
        out[inside] = w[inside] @ vcol[f]
    return out


def expected_quad(mode, lights, specular, samples):
    """The image of the quad, built from the hand shading above."""
    inside_px = np.zeros((H, W), bool)
    inside_px[H - 28:H - 4, 8:32] = True           # window y in [4, 28) -> rows 4..27, x in [8, 32)
    offsets = stratified(int(round(np.sqrt(samples)))) if mode in ("footprint", "supersample") else [[0.5, 0.5]]
    x, y = pixel_windows(offsets)
    if mode == "gouraud":
        col = gouraud_by_hand(x, y, lights, specular)
    else:
        col = hand_shading(window_to_plane(x, y), lights, specular)
    img = col.mean(axis=2)
    img[~inside_px] = BACKGROUND
    return img


QUAD_LIGHTS = {
    "directional": ([Light("directional", direction=(-0.3, -0.4, -1.0), color=(1.0, 0.95, 0.9))], "blinn"),
    "point": ([Light("point", position=(0.3, 0.2, 0.9), intensity=1.4, attenuation=(0.6, 0.3, 0.2))], "blinn"),
    "several-phong": ([Light("directional", direction=(0.5, -0.2, -1.0), intensity=0.6),
                       Light("point", position=(-0.4, 0.5, 1.2), color=(0.8, 0.9, 1.0), attenuation=(1.0, 0.2, 0.0)),
                       Light("headlight", intensity=0.3),
                       Light("directional", direction=(0.0, 0.0, 1.0))],  # from behind: adds nothing
                      "phong"),
}


@pytest.mark.parametrize("mode", ALL_MODES)
@pytest.mark.parametrize("lighting", sorted(QUAD_LIGHTS))
def test_quad_matches_hand_computed_shading(renderer, mode, lighting):
    lights, specular = QUAD_LIGHTS[lighting]
    samples = 4 if mode in ("footprint", "supersample") else None
    res = renderer.render(quad_scene(lights, specular), mode=mode, samples=samples)
    assert res.rgb.shape == (H, W, 3) and res.rgb.dtype == np.float32
    assert_finite(res.rgb)
    want = expected_quad(mode, lights, specular, samples or 1)
    err = np.abs(res.rgb - want)
    assert err.max() <= 1e-5, f"{mode}/{lighting}: max error {err.max():.2e} at {np.unravel_index(err.argmax(), err.shape)}"
    if lighting != "directional":   # the point lights make the image vary: the test sees position errors
        assert np.ptp(want[10:20, 12:28], axis=(0, 1)).max() > 0.02


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong", "footprint"])
def test_back_face_is_lit_with_the_flipped_normal(renderer, mode):
    """Two-sided lighting: the quad wound the other way with normals -z, seen from +z, shades
    exactly as the front face (N is flipped towards the viewer)."""
    lights, specular = QUAD_LIGHTS["point"]
    scene = quad_scene(lights, specular)
    m = scene.objects[0].mesh
    m.faces = np.ascontiguousarray(m.faces[:, ::-1])
    m.normals = -m.normals
    samples = 4 if mode == "footprint" else None
    res = renderer.render(scene, mode=mode, samples=samples)
    assert_finite(res.rgb)
    err = np.abs(res.rgb - expected_quad(mode, lights, specular, samples or 1))
    assert err.max() <= 1e-5, f"{mode}: back face max error {err.max():.2e}"


# --------------------------------------------------------------------------
# (b) a sphere against the float64 numpy reference
# --------------------------------------------------------------------------
def sphere_scene(projection, W=64, H=56):
    cam = Camera(position=(1.2, -2.6, 2.2), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0),
                 view_angle=35.0, projection=projection, parallel_scale=1.15)
    lights = [Light("directional", direction=(-0.6, 0.5, -0.7)),
              Light("point", position=(2.0, -1.0, 2.5), intensity=0.5, color=(0.7, 0.8, 1.0))]
    return Scene(objects=[SceneObject(meshes.uv_sphere(1.0, 10, 5), Material((0.8, 0.4, 0.3), 0.2, 0.7, 0.6, 30.0))],
                 lights=lights, camera=cam, ambient=0.2, render=RenderSettings(W, H, BACKGROUND))


def away_from_edges(face):
    """Pixels whose 3x3 neighbourhood sees the same triangle in the reference's face map."""
    h, w = face.shape
    pad = np.pad(face, 1, mode="constant", constant_values=-2)
    same = np.ones((h, w), bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            same &= pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] == face
    return same & (face >= 0)


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
@pytest.mark.parametrize("mode", ["phong", "gouraud", "quadratic"])
def test_sphere_matches_numpy_reference(renderer, mode, projection):
    scene = sphere_scene(projection)
    res = renderer.render(scene, mode=mode)
    assert_finite(res.rgb)
    want = ref.render_reference(scene, ShadingOptions(mode=mode))
    interior = away_from_edges(want["face"])
    assert interior.sum() > 400
    err = np.abs(res.rgb - want["rgb"]).max(axis=-1)
    assert err[interior].max() <= 1e-4, f"{mode}/{projection}: max error {err[interior].max():.2e}"
    # and the background is the background
    bg = want["face"] < 0
    assert np.allclose(res.rgb[away_from_edges(np.where(bg, 0, -1))], BACKGROUND)


def test_reference_modes_differ_on_the_sphere():
    """The comparison above can tell the modes apart (so it would catch a swapped mode)."""
    scene = sphere_scene("perspective")
    imgs = {m: ref.render_reference(scene, ShadingOptions(mode=m)) for m in ("phong", "gouraud", "quadratic")}
    interior = away_from_edges(imgs["phong"]["face"])
    for a, b in (("phong", "gouraud"), ("phong", "quadratic")):
        assert np.abs(imgs[a]["rgb"] - imgs[b]["rgb"])[interior].max() > 1e-3


# --------------------------------------------------------------------------
# (c) float32 vs float64, (d) lanes, (e) finiteness
# --------------------------------------------------------------------------
@pytest.mark.parametrize("mode,samples", [("phong", None), ("gouraud", None), ("footprint", 4)])
def test_float32_matches_float64(renderer, mode, samples):
    from clrender.devices import list_devices

    if not list_devices()[renderer.device_index].fp64:
        pytest.skip("device has no fp64")
    scene = sphere_scene("perspective")
    f32 = renderer.render(scene, mode=mode, samples=samples, precision="float32")
    f64 = renderer.render(scene, mode=mode, samples=samples, precision="float64")
    assert_finite(f32.rgb)
    assert_finite(f64.rgb_native)
    assert f64.rgb_native.dtype == np.float64
    err = np.abs(f32.rgb - f64.rgb_native)
    assert err.max() <= 1e-5, f"{mode}: float32 vs float64 max {err.max():.2e}"


@pytest.mark.parametrize("mode,samples", [("phong", None), ("footprint", 4)])
def test_one_lane_matches_simd_lanes(renderer, mode, samples):
    lanes = default_lanes(renderer.device, "float32")
    if lanes == 1:
        pytest.skip("this device shades one pixel per work-item already")
    scene = sphere_scene("perspective", W=45, H=20)  # 45: a partial vector at each row's end
    wide = renderer.render(scene, mode=mode, samples=samples)
    one = renderer.render(scene, mode=mode, samples=samples, lanes=1)
    assert_finite(wide.rgb)
    assert_finite(one.rgb)
    err = np.abs(wide.rgb - one.rgb)
    assert err.max() <= 1e-6, f"{mode}: VW=1 vs VW={lanes} max {err.max():.2e}"
    assert (one.rgb != np.float32(BACKGROUND)).any()


@pytest.mark.parametrize("mode,samples", [("phong", None), ("footprint", 4), ("supersample", 4),
                                          ("supersample", 16)])
def test_256_and_512_bit_lanes_agree(renderer, mode, samples):
    """Each mode at 8 and at 16 lanes, whichever of the two default_lanes picks for it on this
    device (clrender/devices.py NARROW_LANE_WORK), on devices that take 16-lane programs."""
    if default_lanes(renderer.device, "float32", "footprint") < 16:
        pytest.skip("16 lanes only on AVX-512 PoCL releases that run them (clrender/devices.py)")
    scene = sphere_scene("perspective", W=45, H=20)  # 45: a partial vector at each row's end
    images = {lanes: renderer.render(scene, mode=mode, samples=samples, lanes=lanes).rgb for lanes in (8, 16)}
    for image in images.values():
        assert_finite(image)
    assert (images[8] != np.float32(BACKGROUND)).any()
    err = np.abs(images[8] - images[16])
    assert err.max() <= 1e-6, f"{mode}: VW=8 vs VW=16 max {err.max():.2e}"


@pytest.mark.parametrize("mode,samples,footprint", [("phong", None, "quad"), ("footprint", 9, "quad"),
                                                    ("footprint", 4, "ellipse"), ("supersample", 4, "quad"),
                                                    ("supersample", 16, "quad")])
def test_fast_paths_give_the_same_image(renderer, mode, samples, footprint):
    """The shortcuts are exact: the transposed triangle gather (16 lanes) against the span
    copies, supersample's transposed blocks of 8 samples' ids (x16; 45 columns: a partial vector
    at each row's end takes the gather) against the per-sample gather, the lane-mask OR/AND trees
    against the any()/all() builtins, and the footprint loop without ray tests and clamp against the general loop, on a torus seen at grazing angles
    (footprints of both kinds side by side)."""
    cam = Camera(position=(0.0, -4.0, 0.6), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=45.0)
    scene = Scene(objects=[SceneObject(meshes.torus(1.0, 0.35, 24, 12), MATERIAL)],
                  lights=[Light("point", position=(0.0, -1.0, 0.0)), Light("headlight", intensity=0.5)],
                  camera=cam, render=RenderSettings(45, 30))
    kw = dict(mode=mode, samples=samples, footprint=footprint)
    fast = renderer.render(scene, extra_defines={"CLR_DIRECT_LOOP": True}, **kw).rgb
    slow = renderer.render(scene, extra_defines={"CLR_NO_TRANSPOSE": True, "CLR_BUILTIN_ANY": True,
                                                 "CLR_GENERAL_LOOP": True}, **kw).rgb
    assert_finite(fast, mode)
    assert (fast != np.float32(0.0)).any()
    np.testing.assert_array_equal(fast, slow)


PROJECTIVE_CASES = [dict(), dict(precision="float64", field="enlarged", edges="clip"),
                    dict(parallel=True, normals="linear", lights="directional", samples=9, pattern="r2"),
                    dict(colors="rgb"), dict(colors="texture", lights="directional"),
                    dict(colors="texture", precision="float64", parallel=True)]


def _projective_colors(mesh, kind):
    """Colour from data over the torus: smooth per-vertex colours, or a bilinear texture (the
    loops' barycentrics differ by rounding, which a nearest texel could turn into a step)."""
    v = np.asarray(mesh.vertices, np.float64)
    if kind == "rgb":
        return ColorData("rgb", 0.5 + 0.4 * np.sin(np.stack([3 * v[:, 0], 2 * v[:, 1] + 1, 5 * v[:, 2]], 1)))
    uv = np.stack([np.arctan2(v[:, 1], v[:, 0]) / (2 * np.pi) + 0.5, v[:, 2] + 0.5, 0 * v[:, 0]], 1)
    image = np.random.default_rng(5).uniform(0.2, 1.0, (6, 8, 3))
    return ColorData("texture", uv, image, repeat=True, interpolate=True)


@pytest.mark.parametrize("case", PROJECTIVE_CASES, ids=["-".join(f"{k}={v}" for k, v in c.items()) or "default"
                                                        for c in PROJECTIVE_CASES])
def test_projective_footprint_loop_is_the_direct_loop(renderer, case):
    """kernels/projective.h: the footprint's samples as polynomials in the pixel offset (the
    default where every ray hits and no clamp applies) against the direct loop (ray, plane point,
    barycentrics, eq. (2) per sample, CLR_DIRECT_LOOP), on the torus at grazing angles (the
    clamped and missing footprints take the general loop in both) at 64x48: the same image to
    rounding (float32 2e-6 on all but a handful of pixels whose sample lies within rounding of an
    edge, float64 1e-12); and the projective loop ran on many covered pixels (CLR_PROJECTIVE_ZERO,
    a test build whose projective loop sums nothing, changes them).  The float64 reference
    comparisons of every option (tests/test_footprint.py) run it too, as the default."""
    case = dict(case)
    precision = case.pop("precision", "float32")
    parallel = case.pop("parallel", False)
    lights = ([Light(direction=(0.3, 0.8, -0.5)), Light(direction=(-0.6, 0.2, -0.7), intensity=0.6)]
              if case.pop("lights", None) else
              [Light("point", position=(0.0, -1.0, 0.0)), Light("headlight", intensity=0.5)])
    cam = Camera(position=(0.0, -4.0, 0.6), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=45.0,
                 projection="parallel" if parallel else "perspective", parallel_scale=1.6)
    mesh = meshes.torus(1.0, 0.35, 24, 12)
    colors = case.pop("colors", None)
    obj = SceneObject(mesh, MATERIAL, colors=_projective_colors(mesh, colors) if colors else None)
    scene = Scene(objects=[obj], lights=lights, camera=cam, render=RenderSettings(64, 48))
    kw = dict(mode="footprint", samples=case.pop("samples", 16), precision=precision, **case)
    new = renderer.render(scene, **kw).rgb
    old = renderer.render(scene, extra_defines={"CLR_DIRECT_LOOP": True}, **kw).rgb
    assert_finite(new, str(case))
    assert (new != np.float32(BACKGROUND)).any()
    err = np.abs(new.astype(np.float64) - old).max(axis=2)
    if not case:  # the default and the colour cases: the projective loop runs (COLOR_DATA included)
        zero = renderer.render(scene, extra_defines={"CLR_PROJECTIVE_ZERO": True}, **kw).rgb
        covered = np.any(old != np.float32(BACKGROUND), axis=2)
        assert np.any(zero != old, axis=2)[covered].mean() > 0.1  # 17 % here: grazing work-items clamp
    if precision == "float64":
        assert err.max() <= 1e-12, f"max {err.max():.2e}"
    else:
        assert (err > 2e-6).sum() <= 3 and err.max() < 5e-4, f"max {err.max():.2e}, {(err > 2e-6).sum()} pixels"


def test_every_mode_finite_at_grazing_angles(renderer):
    """A torus seen edge-on has grazing footprints and near-degenerate projections."""
    cam = Camera(position=(0.0, -4.0, 0.15), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=45.0)
    scene = Scene(objects=[SceneObject(meshes.torus(1.0, 0.35, 24, 12), MATERIAL)],
                  lights=[Light("point", position=(0.0, -1.0, 0.0)), Light("headlight", intensity=0.5)],
                  camera=cam, render=RenderSettings(36, 24))
    for mode in ALL_MODES:
        samples = 4 if mode in ("footprint", "supersample") else None
        res = renderer.render(scene, mode=mode, samples=samples)
        assert_finite(res.rgb, mode)
        assert np.isfinite(list(res.timings.values())).all()


@pytest.mark.parametrize("mode,samples,precision", [("phong", None, "float32"), ("gouraud", None, "float32"),
                                                    ("footprint", 9, "float32"), ("footprint", 4, "float64"),
                                                    ("supersample", 4, "float32"), ("toksvig", None, "float32")])
def test_inline_builtins_give_the_same_image(renderer, mode, samples, precision):
    """kernels/builtins.h (CLR_INLINE_BUILTINS, what the wheel's PoCL builds with) against the
    device's own builtins, in the whole shading kernel's lanes: the same image to 1e-6 (bit for
    bit on this machine's two PoCL builds), on the grazing torus and against the float64
    reference sphere of test_sphere_matches_numpy_reference."""
    from clrender.devices import list_devices

    if precision == "float64" and not list_devices()[renderer.device_index].fp64:
        pytest.skip("device has no fp64")
    cam = Camera(position=(0.0, -4.0, 0.6), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=45.0)
    torus = Scene(objects=[SceneObject(meshes.torus(1.0, 0.35, 24, 12), MATERIAL)],
                  lights=[Light("point", position=(0.0, -1.0, 0.0)), Light("headlight", intensity=0.5)],
                  camera=cam, render=RenderSettings(45, 30))
    for scene in (torus, sphere_scene("perspective", W=45, H=40)):
        kw = dict(mode=mode, samples=samples, precision=precision)
        imgs = {flag: renderer.render(scene, extra_defines={"CLR_INLINE_BUILTINS": flag}, **kw) for flag in (False, True)}
        for res in imgs.values():
            assert_finite(res.rgb, mode)
        err = np.abs(imgs[True].rgb - imgs[False].rgb).max()
        assert err <= 1e-6, f"{mode}/{precision}: inline builtins differ by {err:.2e}"
    if mode in ("phong", "gouraud"):
        want = ref.render_reference(scene, ShadingOptions(mode=mode))
        interior = away_from_edges(want["face"])
        assert np.abs(imgs[True].rgb - want["rgb"]).max(axis=-1)[interior].max() <= 1e-4
