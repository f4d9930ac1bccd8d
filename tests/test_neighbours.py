"""edges = "neighbours" (issue 15): footprint samples shaded on the triangle they land on.

* the host's edge adjacency (clrender/adjacency.py) equals the reference's own
  (clrender.oracle.edge_neighbours, edges matched by corner positions);
* the kernels match the float64 reference (clrender.oracle.render_neighbours, given the
  kernel's one-sample visibility buffer, which the rule is defined on) within 1e-5 in float32
  and 1e-9 in float64, on both normal fields, quad and ellipse footprints, both patterns, both
  projections, the anisotropy clamp, and a wavy plane whose samples need the walk;
* on a coarse sphere, interior pixels (every pixel of the 3 x 3 neighbourhood covered) equal
  supersampling with the same pattern and count (an independent truth: per-sample raster);
* colour from data (RGB, colour tables) and back-face materials match the reference too;
* hard cases stay finite and repeat bit for bit; region tiles are bit-identical to the whole
  image; the new kernel runs clean under Oclgrind; bad options are one-line errors.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.adjacency import edge_adjacency
from clrender.errors import ClrenderError, OptionError
from clrender.mesh import Mesh
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject
from clrender.scenefile import load_scene
from conftest import assert_finite
from test_footprint import CAMERA, LIGHT, centre_faces, prepared_mesh, sphere_scene

HARDCASES = Path(__file__).resolve().parent.parent / "datasets" / "hardcases"
BENCH = HARDCASES.parent / "bench"
NB = dict(mode="footprint", samples=16, edges="neighbours")


def interior(face):
    """Pixels whose whole 3 x 3 neighbourhood is inside the image and covered."""
    H, W = face.shape
    ok = np.zeros_like(face, dtype=bool)
    cov = face >= 0
    ok[1:-1, 1:-1] = np.all([cov[1 + dj:H - 1 + dj, 1 + di:W - 1 + di] for dj in (-1, 0, 1) for di in (-1, 0, 1)],
                            axis=0)
    return ok


def on_prepared(renderer, scene, opts):
    """The scene with its mesh replaced by the prepared (possibly subdivided) one: the reference
    renders exactly the triangles, and the ids, the kernels do."""
    mesh, _ = prepared_mesh(renderer, scene, opts)
    return Scene(objects=[SceneObject(mesh, scene.objects[0].material)], lights=scene.lights,
                 camera=scene.camera).with_size(scene.render.width, scene.render.height)


def wavy_scene(size=24):
    plane = meshes.wavy_plane(3.0, 24, 0.08, 2.0)
    mat = Material(color=(0.3, 0.7, 0.9), ka=0.1, kd=0.6, ks=0.6, n=60.0)
    cam = Camera(position=(0.0, -3.2, 1.6), focal_point=(0.0, 0.3, 0.0), view_up=(0.0, 0.0, 1.0))
    return Scene(objects=[SceneObject(plane, mat)], lights=[LIGHT], camera=cam).with_size(size, size)


# ---------------------------------------------------------------- adjacency
@pytest.mark.parametrize("mesh, boundary", [(meshes.uv_sphere(segments=12, rings=6), 0),
                                            (meshes.wavy_plane(2.0, 6, 0.1, 2.0), 4 * 6)],
                         ids=["sphere-seams", "plane-boundary"])
def test_adjacency_equals_the_reference(mesh, boundary):
    host = edge_adjacency(mesh.vertices, mesh.faces)
    scene = Scene(objects=[SceneObject(mesh)])
    want = ref.edge_neighbours(ref.flatten_scene(scene))
    assert np.array_equal(host, want)
    # symmetric: t's neighbour across edge k has t as a neighbour
    t, k = np.nonzero(host >= 0)
    assert np.all(np.any(host[host[t, k]] == t[:, None], axis=1))
    # the sphere is closed (its seam's duplicated vertices welded); the 6 x 6 plane's rim has 24 edges
    assert np.count_nonzero(host == -1) == boundary and np.count_nonzero(host == -2) == 0


def test_adjacency_after_subdivision(default_renderer):
    """Built on the prepared mesh (the 90-degree rule's subdivision included): every edge of a
    closed mesh finds its partner, T-junction free."""
    scene = sphere_scene(size=16)
    opts = scene.shading.with_(field="hybrid", **NB)
    prepared = default_renderer.prepare(scene, opts)
    from clrender.neighbours import prepared_adjacency

    adj = prepared_adjacency(prepared)
    assert prepared.info.get("triangles_added", 0) > 0
    assert adj.shape == (prepared.n_triangles, 3) and np.all(adj >= 0)
    assert prepared_adjacency(prepared) is adj, "built once per prepared mesh"


# ---------------------------------------------------------------- kernel vs reference
CASES = [dict(field="extend", normals="quadratic"),
         dict(field="extend", normals="linear", pattern="r2"),
         dict(field="hybrid", normals="quadratic"),
         dict(field="extend", normals="quadratic", footprint="ellipse"),
         dict(field="extend", normals="quadratic", max_anisotropy=2.0),
         dict(field="extend", normals="quadratic", parallel=True)]


def _scene_for(case, size=32):
    scene = sphere_scene(size=size)
    if case.get("parallel"):
        cam = Camera(position=CAMERA.position, focal_point=CAMERA.focal_point, view_up=CAMERA.view_up,
                     projection="parallel", parallel_scale=1.1)
        scene = Scene(objects=scene.objects, lights=scene.lights, camera=cam).with_size(size, size)
    return scene


def _check_against_reference(renderer, scene, over, precision, atol):
    opts = scene.shading.with_(**NB, **over)
    scene = on_prepared(renderer, scene, opts)
    res = renderer.render(scene, precision=precision, **NB, **over)
    img = res.rgb_native if precision == "float64" else res.rgb
    assert_finite(img)
    want = ref.render_neighbours(scene, opts, face=centre_faces(renderer, scene, opts))
    err = np.abs(img - want["rgb"]).max()
    assert err < atol, f"max error {err:.2e}"
    got = res.info["neighbour_samples"]
    assert got == want["stats"], (got, want["stats"])
    assert got["off_centre"] > 0 and res.info["neighbour_pixels"] > 0
    return got


@pytest.mark.parametrize("case", CASES, ids=["-".join(f"{v}" for v in c.values()) for c in CASES])
def test_kernel_matches_reference_float32(renderer, case):
    over = {k: v for k, v in case.items() if k != "parallel"}
    _check_against_reference(renderer, _scene_for(case), over, "float32", 1e-5)


@pytest.mark.parametrize("case", CASES[:1] + CASES[3:4], ids=["quad", "ellipse"])
def test_kernel_matches_reference_float64(renderer, case):
    _check_against_reference(renderer, _scene_for(case), case, "float64", 1e-9)


def test_wavy_plane_walks(default_renderer):
    """A plane of many small triangles: samples beyond the candidates are found by the walk
    (the reference agrees on every count, the walk's included), and a boundary edge gives
    background."""
    stats = _check_against_reference(default_renderer, wavy_scene(), dict(field="extend"), "float32", 1e-5)
    assert stats["walked"] > 0


def test_teapot_walks_past_folds(default_renderer):
    """The bench's teapot, whose spout and knob hold triangles smaller than a pixel that no pixel
    centre sees: the walk starts on the candidate nearest to holding the ray and does not cross
    back over a fold; the reference agrees on the image and on every count."""
    scene = load_scene(BENCH / "teapot.toml").with_size(40, 40)
    stats = _check_against_reference(default_renderer, scene, {}, "float32", 1e-5)
    assert stats["walked"] > 0


# ---------------------------------------------------------------- colour data, back-face materials
def _check_colours(renderer, scene, precision, atol, step=0.0):
    """The kernel against the reference on every pixel, the kernel's visibility given: within
    atol, except where a colour table's texel boundary falls either side of a sample in the
    kernel's precision (one texel step, at most 1% of the pixels; step 0: none allowed)."""
    opts = scene.shading.with_(**NB)
    assert renderer.prepare(scene, opts).info.get("triangles_added", 0) == 0  # the reference's triangles
    want = ref.render_neighbours(scene, opts, face=centre_faces(renderer, scene, opts))
    res = renderer.render(scene, precision=precision, **NB)
    img = res.rgb_native if precision == "float64" else res.rgb
    assert_finite(img)
    err = np.abs(img - want["rgb"]).max(axis=-1)
    if step:
        assert (err <= atol).mean() >= 0.99, f"{(err > atol).mean():.3%} off, max {err.max():.2e}"
        assert err.max() <= step + 1e-4, f"max error {err.max():.3f}"
    else:
        assert err.max() < atol, f"max error {err.max():.2e}"
    assert res.info["neighbour_samples"] == want["stats"]
    assert want["stats"]["off_centre"] > 0
    return img


@pytest.mark.parametrize("precision, atol", [("float32", 1e-5), ("float64", 1e-9)])
def test_colour_data_matches_the_reference(renderer, precision, atol):
    """Per-vertex RGB, a colour table (nearest texel, clamped, a NaN row), an unlit object and
    separate ambient and specular colours (tests/test_colors.py's scene): the samples shaded on
    another triangle take that triangle's colour data at their own barycentrics."""
    from test_colors import _table, color_scene

    scene = color_scene(W=56, H=42)
    img = _check_colours(renderer, scene, precision, atol, step=np.abs(np.diff(_table()[0], axis=0)).max())
    plain = Scene(**{**scene.__dict__, "objects": [SceneObject(o.mesh, o.material, o.name) for o in scene.objects]})
    assert np.abs(renderer.render(plain, precision=precision, **NB).rgb - img).max() > 0.3  # the data shows


@pytest.mark.parametrize("precision, atol", [("float32", 1e-5), ("float64", 1e-9)])
def test_back_face_material_matches_the_reference(renderer, precision, atol):
    """A wavy plane seen from below (tests/test_colors.py's): hits seen from the back take the
    back-face material (VTK's backface property), the walk's included."""
    from test_colors import BACKGROUND

    back = Material((0.9, 0.2, 0.1), 0.3, 0.5, 0.8, 6.0, specular_color=(0.2, 0.9, 0.2))
    obj = SceneObject(meshes.wavy_plane(size=3.0, resolution=12, amplitude=0.1),
                      Material((0.2, 0.5, 0.9), 0.2, 0.7, 0.3, 30.0, backface=back), "plate")
    scene = Scene(objects=[obj], lights=[Light("directional", direction=(0.3, -0.2, 1.0))],
                  camera=Camera(position=(0.4, -1.2, -4.0), focal_point=(0, 0, 0), view_up=(0, 1, 0)),
                  ambient=0.3, render=RenderSettings(48, 36, BACKGROUND))
    img = _check_colours(renderer, scene, precision, atol)
    front = Scene(**{**scene.__dict__, "objects": [SceneObject(obj.mesh, Material((0.2, 0.5, 0.9), 0.2, 0.7, 0.3,
                                                                                  30.0))]})
    assert np.abs(renderer.render(front, precision=precision, **NB).rgb - img).max() > 0.2  # the back shows


def test_one_centre_sample_is_todays_footprint(renderer):
    """At one sample (the pixel's centre, both patterns) the sample's ray is the one-sample
    visibility's own, so the rule is today's footprint x1: nothing listed, the same image as
    edges = "enlarged", and the reference agrees."""
    scene = sphere_scene(size=32)
    opts = scene.shading.with_(mode="footprint", samples=1, edges="neighbours")
    for pattern in ("stratified", "r2"):
        nb = renderer.render(scene, mode="footprint", samples=1, edges="neighbours", pattern=pattern)
        fp = renderer.render(scene, mode="footprint", samples=1, edges="enlarged", pattern=pattern)
        assert_finite(nb.rgb)
        assert nb.info["neighbour_pixels"] == 0
        assert np.abs(nb.rgb - fp.rgb).max() < 1e-6
    want = ref.render_neighbours(scene, opts, face=centre_faces(renderer, scene, opts))
    assert np.abs(nb.rgb - want["rgb"]).max() < 1e-5
    assert not np.array_equal(nb.rgb, renderer.render(scene, **NB).rgb)  # more samples: the rule


# ---------------------------------------------------------------- the independent truth
@pytest.mark.parametrize("pattern, samples", [("stratified", 16), ("r2", 8), ("stratified", 4)])
def test_interior_equals_supersample(renderer, pattern, samples):
    """Coarse sphere, interior pixels: every sample lands on a triangle seen at a neighbouring
    pixel centre, so the rule shades each on the triangle its own ray hits, as supersampling does
    (the clamp off: the footprint's points are then the pixel's rays)."""
    scene = sphere_scene(size=40)
    kw = dict(pattern=pattern, samples=samples, normals="quadratic")
    nb = renderer.render(scene, mode="footprint", edges="neighbours", field="extend", max_anisotropy=1e9, **kw)
    ss = renderer.render(scene, mode="supersample", **kw)
    fp = renderer.render(scene, mode="footprint", field="extend", **kw)
    assert_finite(nb.rgb)
    inner = interior(centre_faces(renderer, scene, scene.shading.with_(mode="footprint")))
    assert inner.sum() > 600
    err = np.abs(nb.rgb - ss.rgb).max(axis=2)[inner]
    assert err.max() < 1e-5, f"max {err.max():.2e}"
    # and the test can tell: today's rule differs from supersampling there
    assert np.abs(fp.rgb - ss.rgb).max(axis=2)[inner].max() > 1e-3


@pytest.mark.parametrize("samples", [4, 16])
def test_silhouettes_equal_supersample(renderer, samples):
    """The bench's coarse sphere (convex: every sample's ray hits a triangle seen at a
    neighbouring pixel centre, or nothing), with the default anisotropy clamp: silhouette pixels
    equal supersampling too, because a tested sample traces its own window ray (the ray through
    its clamped plane point lands on the sphere where the sample's own ray sees background)."""
    scene = load_scene(BENCH / "coarse_sphere.toml").with_size(48, 48)
    kw = dict(pattern="stratified", samples=samples)
    nb = renderer.render(scene, mode="footprint", edges="neighbours", **kw)
    ss = renderer.render(scene, mode="supersample", **kw)
    assert_finite(nb.rgb)
    face = centre_faces(renderer, scene, scene.shading.with_(mode="footprint"))
    edge = ~interior(face) & (np.abs(ss.rgb - scene.render.background).max(axis=2) > 0)
    assert edge.sum() > 150
    err = np.abs(nb.rgb - ss.rgb).max(axis=2)
    assert err[edge].max() < 1e-5, f"silhouettes: max {err[edge].max():.2e}"
    assert err.max() < 1e-4, f"max {err.max():.2e}"


# ---------------------------------------------------------------- tiles, hard cases
@pytest.mark.parametrize("over", [{}, {"footprint": "ellipse", "precision": "float64"}], ids=["quad", "ellipse64"])
def test_tiles_are_bit_identical(renderer, over):
    scene = sphere_scene(size=30)
    whole = renderer.render(scene, **NB, **over)
    for region in ((0, 0, 13, 11), (13, 0, 17, 11), (0, 11, 30, 19), (7, 9, 5, 6), (29, 29, 1, 1)):
        c0, r0, w, h = region
        part = renderer.render(scene, region=region, **NB, **over)
        assert part.rgb.tobytes() == np.ascontiguousarray(whole.rgb[r0:r0 + h, c0:c0 + w]).tobytes(), region


HARD = ["grazing_89_9", "grazing_89_99", "needles", "needles_zoom", "far_origin", "degenerate", "on_vertex",
        "on_plane", "scale_large", "scale_small", "inside", "near_plane", "image_1x1", "normals_spread"]


@pytest.mark.parametrize("name", HARD)
def test_hard_cases_finite_and_repeatable(renderer, name):
    scene = Scene.from_file(HARDCASES / f"{name}.toml")
    for over in ({}, {"footprint": "ellipse", "field": "hybrid"}):
        a = renderer.render(scene, **NB, **over)
        assert_finite(a.rgb, f"{name} {over}")
        b = renderer.render(scene, **NB, **over)
        assert a.rgb.tobytes() == b.rgb.tobytes(), f"{name} {over}: two renders differ"
        assert a.info["neighbour_samples"] == b.info["neighbour_samples"]


def test_adaptive(renderer):
    """--adaptive: the pilot hands the pixels with more than one id around to the rule; at
    tolerance 0 every other covered pixel is refined, and the image equals fixed sampling."""
    scene = sphere_scene(size=32)
    fixed = renderer.render(scene, **NB)
    zero = renderer.render(scene, adaptive=0.0, **NB)
    assert zero.rgb.tobytes() == fixed.rgb.tobytes()
    assert zero.info["neighbour_samples"] == fixed.info["neighbour_samples"]
    loose = renderer.render(scene, adaptive=0.05, **NB)
    assert_finite(loose.rgb)
    assert loose.info["neighbour_pixels"] == fixed.info["neighbour_pixels"]
    assert loose.info["refined_fraction"] < zero.info["refined_fraction"]
    inner = interior(centre_faces(renderer, scene, scene.shading.with_(mode="footprint")))
    assert np.abs(loose.rgb - fixed.rgb).max(axis=2)[~inner].max() < 0.05  # the edges keep the rule


# ---------------------------------------------------------------- options
def test_bad_options_are_one_line_errors(default_renderer):
    scene = sphere_scene(size=8)
    with pytest.raises(OptionError, match="max-walk"):
        default_renderer.render(scene, max_walk=-1, **NB)
    with pytest.raises(OptionError, match="footprint"):
        default_renderer.render(scene, mode="supersample", samples=4, edges="neighbours")


def test_scene_file_and_cli(tmp_path):
    text = (HARDCASES.parent / "sphere.toml").read_text()
    assert "[shading]" in text
    scene_text = text.replace("[shading]", '[shading]\nedges = "neighbours"\nmax_walk = 9', 1)
    path = tmp_path / "nb.toml"
    path.write_text(scene_text)
    scene = Scene.from_file(path)
    assert scene.shading.edges == "neighbours" and scene.shading.max_walk == 9
    path.write_text(text.replace("[shading]", '[shading]\nmax_walk = "x"', 1))
    with pytest.raises(ClrenderError, match="max_walk"):
        Scene.from_file(path)


def test_oclgrind_clean(tmp_path):
    """The passes (pass 1 and 2a in SIMD lanes, 2b one pixel per work-item) behind the real
    raster pass, under Oclgrind's access and race checks (its uninitialised-value plugin crashes on raster.cl, so
    that check runs in tests/test_oclgrind.py's shade-only job, which includes this policy)."""
    from test_oclgrind import OCLGRIND, RACES, assert_no_reports, run_under_oclgrind

    if OCLGRIND is None:
        pytest.skip("oclgrind is not installed")
    result, report = run_under_oclgrind("neighbours", tmp_path, RACES)
    assert_no_reports(report, "edges neighbours under --data-races")
    assert {"shade", "shade_neighbours", "shade_neighbours_hard"} <= set(result["ran"]), result["ran"]
    assert len(result["finite"]) == 8 and all(result["finite"].values()), result["finite"]
