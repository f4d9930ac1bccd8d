"""Hard cases stay numerically stable (datasets/hardcases/, issue 8).

Every scene of datasets/hardcases/ is rendered in every variant (each mode,
and footprint with each normal field, the side-length barycentrics, the
ellipse and clipping) on every OpenCL device, and must be

* finite: no NaN or Inf anywhere;
* accurate: float32 within the case's stated tolerance of float64 (the table
  in datasets/hardcases/README.md, written from generate.py's CASES);
* repeatable: a second render on the same device is bitwise identical.

The scale and offset cases must also reproduce the unit scene (an independent
check: a similarity changes no pixel), and the cases with degenerate
geometry are also rendered raw, without clean_mesh, through the Python API.
"""
from __future__ import annotations

import importlib.util
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from clrender.mesh import Mesh
from clrender.scene import Scene, SceneObject
from conftest import DEVICES, assert_finite

HARDCASES = Path(__file__).resolve().parent.parent / "datasets" / "hardcases"


def _load_generator():
    spec = importlib.util.spec_from_file_location("hardcases_generate", HARDCASES / "generate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


G = _load_generator()
VARIANTS = dict(G.VARIANTS)
_scenes: dict = {}


def scene_of(name: str) -> Scene:
    """The case's scene file, loaded once per session (meshes are cached by the renderer per object)."""
    if name not in _scenes:
        _scenes[name] = Scene.from_file(HARDCASES / f"{name}.toml")
    return _scenes[name]


def options(variant: str, samples: int) -> dict:
    over = dict(VARIANTS[variant])
    if variant not in G.CLASSIC:
        over["samples"] = samples
    return over


def runs(case):
    """(variant, samples) pairs the case renders."""
    out = []
    for variant, _ in G.VARIANTS:
        if case.variants is not None and variant not in case.variants:
            continue
        for s in ((1,) if variant in G.CLASSIC else case.samples):
            out.append((variant, s))
    return out


PARAMS = [pytest.param(c.name, v, s, id=f"{c.name}-{v}-{s}") for c in G.CASES if c.devices == "all"
          for v, s in runs(c)]


def check_f32_against_f64(case, variant, f32, f64, raw=False):
    """The case's tolerance: every pixel within `tol`, or, for a tolerance given
    as (tol, fraction, bound), all but `fraction` of the pixels within tol and
    every pixel within `bound` (sample decisions at edges, see README)."""
    err = np.abs(f32.astype(np.float64) - f64).max(axis=-1)
    t = case.tol(variant, raw)
    if isinstance(t, tuple):
        tol, fraction, bound = t
        over = float(np.mean(err > tol))
        assert over <= fraction, (f"{case.name} {variant}: {over:.1%} of pixels beyond {tol:g} "
                                  f"(allowed {fraction:.1%}); max {err.max():.3g}")
        assert err.max() <= bound, f"{case.name} {variant}: max |f32 - f64| {err.max():.3g} > {bound:g}"
    else:
        worst = np.unravel_index(np.argmax(err), err.shape)
        assert err.max() <= t, (f"{case.name} {variant}: max |f32 - f64| {err.max():.3g} > {t:g} "
                                f"at pixel (row, col) {tuple(int(i) for i in worst)}")


def render_checked(renderer, scene, over, what):
    res = renderer.render(scene, **over)
    assert_finite(res.rgb, what)
    return res


def test_generated_files_are_current():
    """The scenes, meshes and README table are what generate.py writes (the table is the spec)."""
    stale = [rel for rel, text in G.outputs().items()
             if not (HARDCASES / rel).is_file() or (HARDCASES / rel).read_text() != text]
    assert not stale, f"run python datasets/hardcases/generate.py: stale {stale}"


@pytest.mark.parametrize("name, variant, samples", PARAMS)
def test_hard_case(renderer, name, variant, samples):
    case = G.case(name)
    scene = scene_of(name)
    over = options(variant, samples)
    what = f"{name} {variant} x{samples}"
    f32 = render_checked(renderer, scene, over, what + " float32")
    if "float64" in case.precisions:
        f64 = renderer.render(scene, precision="float64", **over)
        assert_finite(f64.rgb_native, what + " float64")
        check_f32_against_f64(case, variant, f32.rgb, f64.rgb_native)
    again = renderer.render(scene, **over)
    assert f32.rgb.tobytes() == again.rgb.tobytes(), f"{what}: two renders on one device differ"


def test_every_case_shows_something(default_renderer):
    """No case passes vacuously: each image has pixels other than the background."""
    for case in G.CASES:
        if case.name == "image_4096":
            continue
        scene = scene_of(case.name)
        rgb = default_renderer.render(scene, mode="phong").rgb
        seen = np.any(np.abs(rgb - np.asarray(scene.render.background, np.float32)) > 1e-3, axis=-1)
        assert seen.any(), f"{case.name}: the image is all background"


@pytest.mark.parametrize("name", G.SIMILAR_TO_UNIT)
@pytest.mark.parametrize("variant", ["flat", "gouraud", "quadratic", "supersample", "footprint-enlarged",
                                     "footprint-ellipse-clip"])
def test_similar_scene_reproduces_the_unit_scene(renderer, name, variant):
    """Moved 1e6 from the origin or scaled by 1e-6 / 1e6, the unit scene renders the same image:
    float64 to 1e-9, float32 within the case's tolerance of the unit scene's float64."""
    over = options(variant, 4)
    unit64 = renderer.render(scene_of("unit"), precision="float64", **over).rgb_native
    other64 = renderer.render(scene_of(name), precision="float64", **over).rgb_native
    assert_finite(other64)
    np.testing.assert_allclose(other64, unit64, atol=1e-9, err_msg=f"{name} {variant} float64 vs unit")
    other32 = render_checked(renderer, scene_of(name), over, f"{name} {variant}").rgb
    check_f32_against_f64(G.case(name), variant, other32, unit64)


RAW_CASES = [c.name for c in G.CASES if c.raw]


def raw_scene(name: str) -> Scene:
    """The case's scene with its mesh as generated, not cleaned: zero-area triangles and zero,
    tiny or huge normals reach the kernels (the Python API does not clean meshes)."""
    scene = scene_of(name)
    vertices, faces, normals = G.raw_mesh(name)
    mesh = Mesh(np.asarray(vertices, float), np.asarray(faces, np.int32), np.asarray(normals, float), name=name)
    return replace(scene, objects=[SceneObject(mesh, scene.objects[0].material, name)])


@pytest.mark.parametrize("name", RAW_CASES)
def test_raw_degenerate_meshes_stay_finite(renderer, name):
    scene = raw_scene(name)
    cleaned = scene_of(name).objects[0].mesh
    assert scene.objects[0].mesh.n_faces > cleaned.n_faces or name == "bad_normals"
    for variant, _ in G.VARIANTS:
        over = options(variant, 4)
        f32 = render_checked(renderer, scene, over, f"raw {name} {variant}")
        f64 = renderer.render(scene, precision="float64", **over).rgb_native
        assert_finite(f64, f"raw {name} {variant} float64")
        check_f32_against_f64(G.case(name), variant, f32.rgb, f64, raw=True)
        again = renderer.render(scene, **over).rgb
        assert f32.rgb.tobytes() == again.tobytes(), f"raw {name} {variant}: not repeatable"


def test_degenerate_file_drops_exactly_the_zero_area_faces():
    """clean_mesh drops the 4 zero-area faces and the one 0.1x below its tolerance, keeps the 10x one."""
    mesh = scene_of("degenerate").objects[0].mesh
    assert mesh.info["dropped_faces"] == 5
    assert mesh.n_faces == 32 + 1


def test_bad_normals_are_repaired_to_unit_length():
    mesh = scene_of("bad_normals").objects[0].mesh
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-12)
    assert mesh.info["normals_computed"] >= 1


def test_4096_image_flat_one_sample(default_renderer):
    """A 4096 x 4096 image (cheap mode, float32, the default device only): finite,
    repeatable, and tiles rendered alone (region=) equal the whole image's pixels."""
    scene = scene_of("image_4096")
    res = render_checked(default_renderer, scene, {"mode": "flat"}, "4096 x 4096 flat")
    assert res.rgb.shape == (4096, 4096, 3)
    seen = np.any(np.abs(res.rgb - np.asarray(scene.render.background, np.float32)) > 1e-3, axis=-1)
    assert 0.05 < seen.mean() < 0.95
    for col0, row0 in ((0, 0), (2040, 2030), (4096 - 24, 4096 - 16)):
        tile = default_renderer.render(scene, mode="flat", region=(col0, row0, 24, 16)).rgb
        assert tile.tobytes() == res.rgb[row0:row0 + 16, col0:col0 + 24].tobytes(), (col0, row0)
    again = default_renderer.render(scene, mode="flat").rgb
    assert res.rgb.tobytes() == again.tobytes()


@pytest.mark.parametrize("name", [c.name for c in G.CASES if c.devices == "all"])
def test_hard_case_adaptive_pilot_stays_finite(renderer, name):
    """The adaptive pilot (its footprint bound and its points without rays) on every hard case:
    no NaN or Inf in either precision, and repeatable."""
    scene = scene_of(name)
    over = {"mode": "footprint", "samples": 4, "adaptive": 0.05}
    first = render_checked(renderer, scene, over, f"{name} adaptive float32")
    assert first.rgb.tobytes() == renderer.render(scene, **over).rgb.tobytes()
    if "float64" in G.case(name).precisions:
        assert_finite(renderer.render(scene, precision="float64", **over).rgb_native, f"{name} adaptive float64")


# ---------------------------------------------------------------- against independent truths
# The tests above compare the code with itself (float32 with float64, a device with another); these
# compare it with clrender/oracle/'s float64 render and with values computed by hand, so a formula
# wrong in both precisions alike (a dropped d^2 in kernels/lighting.h) fails here.

ORACLE_CASES = ["normals_spread", "needles", "degenerate", "bad_normals", "grazing_80", "grazing_89", "inside",
                "near_plane", "unit", "far_origin", "scale_small", "scale_large", "exponents", "image_1x1"]
ORACLE_MODES = [("flat", {}), ("gouraud", {}), ("phong", {}), ("quadratic", {}),
                ("footprint", {"samples": 4, "field": "extend"}), ("supersample", {"samples": 4})]
ORACLE_TOLERANCE = 1e-4  # float64 kernels against the float64 oracle (tests/test_portability.py's bound)


def tiny(scene: Scene, side: int = 20) -> Scene:
    """The case at a tiny size (the oracle casts rays in numpy), its aspect ratio kept."""
    W, H = scene.render.width, scene.render.height
    k = max(W, H) / float(side)
    return scene.with_size(max(1, round(W / k)), max(1, round(H / k))) if k > 1 else scene


@pytest.mark.parametrize("mode, over", ORACLE_MODES, ids=[m for m, _ in ORACLE_MODES])
@pytest.mark.parametrize("name", ORACLE_CASES)
def test_hard_case_against_the_float64_oracle(default_renderer, name, mode, over):
    """The default device's float64 render of the case equals the oracle's on the covered pixels
    (a ray on a face boundary may take the neighbouring face in one of the two: 95% of them)."""
    from clrender import oracle

    scene = tiny(scene_of(name), 48 if name == "exponents" else 20)  # exponents: a small object
    if "float64" not in G.case(name).precisions:
        pytest.skip(f"{name}: float32 only")
    got = default_renderer.render(scene, mode=mode, precision="float64", **over).rgb_native
    assert_finite(got, f"{name} {mode}")
    opts = scene.shading.with_(mode=mode, **over)
    if mode in G.CLASSIC or mode in ("flat", "gouraud", "phong", "quadratic"):
        opts = opts.with_(samples=1)
    want = oracle.render_reference(scene, opts)
    covered = want["face"] >= 0
    assert covered.any(), f"{name}: the oracle sees nothing"
    err = np.abs(got - want["rgb"]).max(axis=2)
    share = float((err[covered] < ORACLE_TOLERANCE).mean())
    assert share >= 0.95, (f"{name} {mode}: {share:.1%} of {int(covered.sum())} covered pixels within "
                           f"{ORACLE_TOLERANCE:g} of the oracle (max {err[covered].max():.3g})")


def _attenuation_scene(attenuation, d, W=10, H=8, s=1.5):
    """A plane z = 0 (normals +z), a point light at (0, 0, d), a parallel view down -z: only the
    attenuated diffuse term, I = (N.L) / (a0 + a1 r + a2 r^2), r the light's distance."""
    from clrender.scene import Camera, Light, Material, RenderSettings

    v = np.array([[-4, -4, 0], [4, -4, 0], [4, 4, 0], [-4, 4, 0]], float)
    mesh = Mesh(v, np.array([[0, 1, 2], [0, 2, 3]], np.int32), np.tile([0.0, 0.0, 1.0], (4, 1)), name="plane")
    return Scene(objects=[SceneObject(mesh, Material(color=(1.0, 1.0, 1.0), ka=0.0, kd=1.0, ks=0.0, n=1.0))],
                 lights=[Light(type="point", position=(0.0, 0.0, d), attenuation=attenuation)],
                 camera=Camera(position=(0.0, 0.0, 10.0), projection="parallel", parallel_scale=s),
                 ambient=0.0, render=RenderSettings(W, H))


def _attenuation_by_hand(attenuation, d, W=10, H=8, s=1.5):
    """Pixel centres of the parallel view: x = (2 (i + 1/2) / W - 1) s W / H, y likewise with s.
    The image is symmetric in x and y, so neither axis' direction matters."""
    a0, a1, a2 = attenuation
    x = (2 * (np.arange(W) + 0.5) / W - 1) * s * W / H
    y = (2 * (np.arange(H) + 0.5) / H - 1) * s
    r = np.sqrt(x[None, :] ** 2 + y[:, None] ** 2 + d * d)
    return (d / r) / (a0 + a1 * r + a2 * r * r)


@pytest.mark.parametrize("attenuation", [(0.0, 0.0, 1.0), (1.0, 0.5, 0.25), (0.0, 1.0, 0.0), (0.2, 0.0, 3.0)])
@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("mode", ["phong", "footprint"])
def test_point_light_attenuation_by_hand(renderer, attenuation, precision, mode):
    """1/(a0 + a1 d + a2 d^2) times N.L, computed by hand per pixel (kernels/lighting.h): dropping
    any term, or d^2 for d, moves every pixel."""
    scene = _attenuation_scene(attenuation, 2.0)
    over = {"samples": 1} if mode == "footprint" else {}
    res = renderer.render(scene, mode=mode, precision=precision, **over)
    got = res.rgb_native if res.rgb_native is not None else res.rgb.astype(np.float64)
    want = _attenuation_by_hand(attenuation, 2.0)
    tol = 1e-5 if precision == "float32" else 1e-9
    for c in range(3):
        np.testing.assert_allclose(got[..., c], want, rtol=tol, atol=tol, err_msg=f"channel {c}")
