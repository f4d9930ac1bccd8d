"""Textures (kernels/texture.h, colour kind "texture") against the float64 oracle
(clrender/oracle/texture.py), every device: the sampling function on hard cases (texel edges,
u = 1, huge and negative u with repeat, a 1 x 1 image) in float32 (1e-5) and float64 (1e-9),
the oracle itself against OpenGL's rules worked by hand, and whole renders in every mode
(footprint and supersample included).  Against VTK's own screenshots:
tests/test_vtk_crosscheck.py."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.errors import SceneError
from clrender.layout import COLOR_KINDS, MATERIAL
from clrender.oracle.texture import sample_texture
from clrender.prepare import pack_materials, prepare_scene
from clrender.scene import Camera, ColorData, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions
from clrender.scenefile import load_scene, to_file
from clrender.shade import color_defines
from clrender.textureio import read_image, write_png

from conftest import assert_finite
from test_colors import MODES, away_from_edges, interior_errors
from test_footprint import centre_faces
from test_subdivide_colors import object_meshes

FLAGS = [(r, i) for r in (True, False) for i in (True, False)]
FLAG_IDS = [f"{'repeat' if r else 'clamp'}-{'linear' if i else 'nearest'}" for r, i in FLAGS]

def _image(rows, width, seed=0):
    return np.random.default_rng(seed).uniform(0.0, 1.0, (rows, width, 3))


def _hard_uv(rows, width):
    """Texel edges and centres, 0 and 1, just inside and outside, negative, huge (all exact in
    float32 for power-of-two sizes: the kernel and the oracle see the same numbers)."""
    edges_u = np.arange(-width, 2 * width + 1) / width
    centres_u = (np.arange(-width, 2 * width) + 0.5) / width
    special = np.array([0.0, 1.0, -1.0, 2.0, 1.0 - 2.0 ** -20, 2.0 ** -20, -2.0 ** -20, 1.0 + 2.0 ** -20,
                        1e6 + 0.25, -1e6 - 0.375, 4096.0 + 1.0 / 8, -3.75, 12345.5, -65536.0])
    u = np.concatenate([edges_u, centres_u, special])
    v = np.concatenate([np.arange(-rows, 2 * rows + 1) / rows, (np.arange(-rows, 2 * rows) + 0.5) / rows, special])
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu.ravel(), vv.ravel()], axis=1)


TOL = {"float32": 1e-5, "float64": 1e-9}


@pytest.mark.parametrize("size", [(1, 1), (4, 8), (2, 1), (16, 4)])
@pytest.mark.parametrize("repeat,interp", FLAGS, ids=FLAG_IDS)
def test_sampling_hard_cases_match_the_oracle(mk, size, repeat, interp):
    img = _image(*size)
    uv = _hard_uv(*size)
    got = mk.texture(img, uv, repeat, interp)
    assert_finite(got, "texels")
    u = uv.astype(mk.dtype).astype(np.float64)
    want = sample_texture(img.astype(mk.dtype).astype(np.float64), u[:, 0], u[:, 1], repeat, interp)
    err = np.abs(got - want).max()
    assert err <= TOL[mk.precision], f"{size} {repeat} {interp}: {err:.3g}"


@pytest.mark.parametrize("size", [(3, 5), (7, 1), (5, 13)])
@pytest.mark.parametrize("repeat,interp", FLAGS, ids=FLAG_IDS)
def test_sampling_random_uv_matches_the_oracle(mk, size, repeat, interp):
    """Sizes that are not powers of two, u anywhere in [-4, 5] and up to 1e4 (repeat)."""
    rng = np.random.default_rng(3)
    uv = np.concatenate([rng.uniform(-4.0, 5.0, (400, 2)), rng.uniform(-1e4, 1e4, (100, 2))])
    img = _image(*size, seed=1)
    got = mk.texture(img, uv, repeat, interp)
    assert_finite(got, "texels")
    u = uv.astype(mk.dtype).astype(np.float64)
    want = sample_texture(img.astype(mk.dtype).astype(np.float64), u[:, 0], u[:, 1], repeat, interp)
    # float32: a u within an ulp of a texel edge may fall either side (nearest): at most a handful
    bad = np.abs(got - want).max(axis=1) > TOL[mk.precision]
    assert bad.sum() <= (0 if mk.precision == "float64" else 2), f"{bad.sum()} samples off"


def test_the_oracle_follows_opengls_rules():
    """Worked by hand from the GL spec (section 8.14), independent of both implementations."""
    img = np.arange(2 * 4 * 3, dtype=float).reshape(2, 4, 3) / 24.0  # rows 0..1, columns 0..3
    t = lambda u, v, r, i: sample_texture(img, np.array([u]), np.array([v]), r, i)[0]
    # nearest: texel floor(u w), row floor(v h); u = 1 clamps to the last column, repeats to the first
    np.testing.assert_array_equal(t(0.3, 0.2, False, False), img[0, 1])
    np.testing.assert_array_equal(t(1.0, 1.0, False, False), img[1, 3])
    np.testing.assert_array_equal(t(1.0, 1.0, True, False), img[0, 0])
    np.testing.assert_array_equal(t(-0.1, 0.7, True, False), img[1, 3])
    np.testing.assert_array_equal(t(-5.0, 7.0, False, False), img[1, 0])
    np.testing.assert_array_equal(t(1e6 + 0.375, 0.0, True, False), img[0, 1])
    # bilinear: texel centres give the texel; half way between two centres their mean
    np.testing.assert_allclose(t(1.5 / 4, 0.25, False, True), img[0, 1], atol=1e-15)
    np.testing.assert_allclose(t(2.0 / 4, 0.25, False, True), 0.5 * (img[0, 1] + img[0, 2]), atol=1e-15)
    # at u = 0: clamp gives column 0 alone, repeat averages column 0 with the last one
    np.testing.assert_allclose(t(0.0, 0.25, False, True), img[0, 0], atol=1e-15)
    np.testing.assert_allclose(t(0.0, 0.25, True, True), 0.5 * (img[0, 0] + img[0, 3]), atol=1e-15)
    np.testing.assert_allclose(t(0.0, 0.0, True, True), 0.25 * (img[0, 0] + img[0, 3] + img[1, 0] + img[1, 3]),
                               atol=1e-15)
    # a 1 x 1 image is constant
    one = np.array([[[0.2, 0.4, 0.6]]])
    for r, i in FLAGS:
        np.testing.assert_allclose(sample_texture(one, np.array([-7.3, 0.0, 1.0, 55.5]), np.zeros(4), r, i),
                                   np.tile(one[0, 0], (4, 1)), atol=1e-15)


def _checker(n=8, rows=None):
    rows = rows or n
    j, i = np.mgrid[0:rows, 0:n]
    img = np.where(((i + j) % 2 == 0)[..., None], [0.95, 0.9, 0.8], [0.15, 0.25, 0.5])
    img[0, 0] = (1.0, 0.0, 0.0)  # the (0, 0) corner texel marks the image's orientation
    return img


def texture_scene(W=96, H=72, projection="perspective", repeat=(True, False), interp=(True, False)):
    """A textured plane (uv beyond [0, 1]) and a textured sphere (dyadic uv, power-of-two image:
    texel edges are exact in float32), plus an untextured object beside them."""
    p = meshes.plane(2.4, 4)
    s = meshes.uv_sphere(0.55, 16, 8, center=(0.3, 0.1, 0.6))
    b = meshes.uv_sphere(0.3, 8, 4, center=(-0.8, 0.6, 0.35))
    uv_p = np.c_[p.uv * 1.3 + 0.2, np.zeros(p.n_vertices)]
    uv_s = np.c_[s.uv * [1.5, 1.0] - [0.25, 0.0], np.zeros(s.n_vertices)]  # dyadic: u = k / 16
    objs = [SceneObject(p, Material((0.9, 0.8, 0.7), 0.2, 0.7, 0.5, 20.0), "plane",
                        ColorData("texture", uv_p, _image(4, 8), repeat=repeat[0], interpolate=interp[0])),
            SceneObject(s, Material((1.0, 1.0, 1.0), 0.2, 0.6, 0.6, 30.0, specular_color=(1.0, 0.9, 0.8)), "ball",
                        ColorData("texture", uv_s, _checker(8, 4), repeat=repeat[1], interpolate=interp[1])),
            SceneObject(b, Material((0.3, 0.6, 0.9), 0.3, 0.6, 0.4, 10.0), "plain")]
    cam = Camera(position=(0.5, -2.6, 2.4), focal_point=(0.0, 0.0, 0.2), view_up=(0.0, 0.0, 1.0), view_angle=42.0,
                 projection=projection, parallel_scale=1.0)
    lights = [Light("directional", direction=(-0.3, 0.4, -1.0)),
              Light("point", position=(1.5, -1.5, 2.0), intensity=0.6, color=(1.0, 0.9, 0.8))]
    return Scene(objects=objs, lights=lights, camera=cam, ambient=0.3, render=RenderSettings(W, H, (0.1, 0.1, 0.1)))


_refs: dict = {}


@pytest.mark.parametrize("mode,kw", MODES, ids=[m for m, _ in MODES])
@pytest.mark.parametrize("projection", ["perspective", "parallel"])
def test_textured_render_matches_the_reference(renderer, mode, kw, projection):
    scene = texture_scene(projection=projection)
    err = interior_errors(renderer, scene, mode, kw, _refs, (mode, projection), 600)
    # float32: a sample within rounding of a nearest texel's edge may take the neighbour texel
    assert (err <= 1e-4).mean() >= 0.995, f"{mode}: {(err > 1e-4).mean():.3%} off, max {err.max():.2e}"
    assert np.median(err) < 1e-5


def test_textured_render_float64_matches_the_reference(default_renderer):
    """float64 renders: within 2e-7, the bound of the untextured scene too (the frame's sample
    offsets travel as float32: 6e-8 measured without textures); the sampling alone is within
    1e-9 (test_sampling_*)."""
    scene = texture_scene(64, 48)
    want = ref.render_reference(scene, ShadingOptions(mode="footprint", samples=4))
    res = default_renderer.render(scene, mode="footprint", samples=4, precision="float64")
    assert_finite(res.rgb)
    interior = away_from_edges(want["face"])
    assert np.abs(res.rgb - want["rgb"]).max(axis=-1)[interior].max() < 2e-7


def _with_texture(scene, image, k=0):
    objs = list(scene.objects)
    c = objs[k].colors
    objs[k] = SceneObject(objs[k].mesh, objs[k].material, objs[k].name,
                          ColorData("texture", c.values, image, c.repeat, c.interpolate))
    return Scene(**{**scene.__dict__, "objects": objs})


def test_the_texel_multiplies_the_whole_lit_colour(default_renderer):
    """A white texture is no texture; a grey one g scales ambient, diffuse and specular alike
    (VTK's gl_FragData[0] * tcolor), so the image is g times the untextured one, highlight included."""
    base = texture_scene()
    plain = Scene(**{**base.__dict__, "objects": [SceneObject(o.mesh, o.material, o.name) for o in base.objects]})
    want = default_renderer.render(plain, mode="phong").rgb
    white = _with_texture(_with_texture(base, np.ones((2, 2, 3))), np.ones((1, 1, 3)), 1)
    np.testing.assert_allclose(default_renderer.render(white, mode="phong").rgb, want, atol=2e-6)
    grey = _with_texture(_with_texture(base, np.full((3, 2, 3), 0.5)), np.full((1, 1, 3), 0.5), 1)
    got = default_renderer.render(grey, mode="phong").rgb
    face = np.asarray(ref.render_reference(plain.with_size(96, 72), ShadingOptions(mode="phong"))["face"])
    on_textured = face >= 0
    on_textured &= face < base.objects[0].mesh.n_faces + base.objects[1].mesh.n_faces
    on_textured &= away_from_edges(face)
    np.testing.assert_allclose(got[on_textured], 0.5 * want[on_textured], atol=2e-6)
    assert want[on_textured].max() > 1.0  # the highlight is part of what is scaled (unclamped sums)
    textured = default_renderer.render(base, mode="phong").rgb
    assert np.abs(textured - want)[on_textured].max() > 0.3  # the test can fail: the texture shows


def test_the_texture_program_is_built_only_for_textures():
    scene = texture_scene()
    opts = ShadingOptions()
    prepared = prepare_scene(scene, opts)
    mats = pack_materials(scene)
    assert color_defines(prepared, mats).get("COLOR_TEXTURE")
    assert list(mats[:3, MATERIAL.COLOR_KIND]) == [COLOR_KINDS["texture"]] * 2 + [0]
    assert list(mats[:3, MATERIAL.TEX_REPEAT]) == [1.0, 0.0, 0.0]
    assert list(mats[:3, MATERIAL.TEX_INTERP]) == [1.0, 0.0, 0.0]
    table = Scene(**{**scene.__dict__, "objects": [
        SceneObject(o.mesh, o.material, o.name, ColorData("rgb", np.full((o.mesh.n_vertices, 3), 0.5)))
        for o in scene.objects]})
    d = color_defines(prepare_scene(table, opts), pack_materials(table))
    assert d.get("COLOR_DATA") and "COLOR_TEXTURE" not in d


@pytest.mark.parametrize("field", ["enlarged", "hybrid"])
def test_textures_through_the_90_degree_subdivision_match_the_oracle(renderer, field):
    """The subdivision carries the (u, v) corners (clrender/subdivide.py): the image matches the
    oracle rendering the same subdivided triangles with the texture coordinates it carries itself
    (clrender/oracle: found on the original faces by geometry)."""
    scene = texture_scene()
    opts = ShadingOptions(mode="footprint", samples=4, field=field)
    res = renderer.render(scene, mode="footprint", samples=4, field=field)
    assert_finite(res.rgb)
    assert res.info["triangles_added"] > 0
    prepared = renderer.prepare(scene, opts)
    want = ref.render_reference(scene, opts, meshes=object_meshes(prepared, len(scene.objects)))
    interior = (centre_faces(renderer, scene, opts) == want["face"]) & (want["face"] >= 0)
    assert interior.sum() > 2000
    err = np.abs(res.rgb - want["rgb"]).max(axis=-1)[interior]
    assert (err <= 1e-4).mean() >= 0.995, f"{(err > 1e-4).mean():.3%} off, max {err.max():.2e}"
    plain = Scene(**{**scene.__dict__, "objects": [SceneObject(o.mesh, o.material, o.name) for o in scene.objects]})
    assert np.abs(renderer.render(plain, mode="footprint", samples=4, field=field).rgb - res.rgb).max() > 0.3


def test_textures_under_the_neighbours_rule_match_the_oracle(renderer):
    """edges = "neighbours": a sample resolved on another triangle takes that triangle's texture
    coordinates at its hit point (kernels/colors.h through the neighbours passes), as in the
    float64 oracle's rule (clrender/oracle/neighbours.py)."""
    scene = texture_scene()
    opts = ShadingOptions(mode="footprint", samples=4, edges="neighbours")
    res = renderer.render(scene, mode="footprint", samples=4, edges="neighbours")
    assert_finite(res.rgb)
    assert res.info["neighbour_samples"]["off_centre"] > 500  # the rule really resolves samples
    want = ref.render_neighbours(scene, opts, face=centre_faces(renderer, scene, opts))
    covered = want["face"] >= 0
    err = np.abs(res.rgb - want["rgb"]).max(axis=-1)[covered]
    assert (err <= 1e-4).mean() >= 0.995, f"{(err > 1e-4).mean():.3%} off, max {err.max():.2e}"


# ---------------------------------------------------------------- scene files


SCENE = """[render]
width = 48
height = 36
[camera]
position = [0.0, -3.0, 2.0]
view_up = [0.0, 0.0, 1.0]
[[object]]
mesh = "{mesh}"
{params}
texture = {texture}
"""


def _scene_file(folder: Path, texture='{ image = "checker.png" }', mesh="plane", params="") -> Path:
    write_png(_checker(8, 4), folder / "checker.png")
    path = folder / "scene.toml"
    path.write_text(SCENE.format(mesh=mesh, params=params, texture=texture))
    return path


def test_scene_file_texture_reads_the_image_and_the_coordinates(tmp_path):
    scene = load_scene(_scene_file(tmp_path, '{ image = "checker.png", repeat = false, interpolate = true, '
                                             'scale = [4.0, 2.0], offset = [-0.5, 0.25] }',
                                   params="params = { size = 2.0, resolution = 2 }"))
    c = scene.objects[0].colors
    assert (c.kind, c.repeat, c.interpolate) == ("texture", False, True)
    np.testing.assert_array_equal(c.table, np.round(_checker(8, 4) * 255) / 255)  # row 0 stays row 0
    m = scene.objects[0].mesh
    corner = np.argmin(m.vertices[:, 0] + m.vertices[:, 1])  # the -x, -y corner: (0, 0) before scale, offset
    np.testing.assert_allclose(c.values[corner], [-0.5, 0.25, 0.0])
    far = np.argmax(m.vertices[:, 0] + m.vertices[:, 1])
    np.testing.assert_allclose(c.values[far], [3.5, 2.25, 0.0])


def test_scene_file_texture_from_a_mesh_file_and_to_file_round_trip(tmp_path, default_renderer):
    pv = pytest.importorskip("pyvista")
    pv.Sphere(theta_resolution=12, phi_resolution=8).texture_map_to_sphere(prevent_seam=False).save(
        str(tmp_path / "ball.vtp"))
    scene = load_scene(_scene_file(tmp_path, mesh="ball.vtp"))
    assert scene.objects[0].colors.values[:, :2].max() > 0.9
    want = default_renderer.render(scene, mode="phong").rgb
    out = tmp_path / "copy" / "again.toml"
    out.parent.mkdir()
    to_file(scene, out)
    assert 'image = "../checker.png"' in out.read_text()
    np.testing.assert_array_equal(default_renderer.render(load_scene(out), mode="phong").rgb, want)
    # a texture without a file behind it (built in Python): image and coordinates written beside
    obj = scene.objects[0]
    bare = Scene(**{**scene.__dict__, "objects": [SceneObject(
        type(obj.mesh)(obj.mesh.vertices, obj.mesh.faces, obj.mesh.normals), obj.material, "ball", obj.colors)]})
    to_file(bare, tmp_path / "bare.toml")
    assert (tmp_path / "bare.1.png").is_file() and (tmp_path / "bare.1.vtp").is_file()
    again = load_scene(tmp_path / "bare.toml")
    np.testing.assert_allclose(again.objects[0].colors.values, obj.colors.values, atol=1e-6)
    np.testing.assert_allclose(default_renderer.render(again, mode="phong").rgb, want, atol=1e-6)


BAD = [
    ('{ image = "missing.png" }', "", "plane", r"texture\.image: no such image file 'missing.png'"),
    ('{ image = "bad.png" }', "", "plane", r"texture\.image: 'bad.png' is not a readable PNG image"),
    ('{ image = "checker.gif" }', "", "plane", r"texture\.image: unsupported image format '.gif'"),
    ('{ repeat = true }', "", "plane", r"texture\.image: missing"),
    ('{ image = "checker.png", repeat = 1 }', "", "plane", r"texture\.repeat: expected true or false"),
    ('{ image = "checker.png", scale = [1.0] }', "", "plane", r"texture\.scale"),
    ('{ image = "checker.png", wrap = "mirror" }', "", "plane", r"texture\.wrap: unknown key"),
    ('{ image = "checker.png" }', "", "icosphere", r"texture: the generator 'icosphere' has no texture coordinates"),
    ('{ image = "checker.png" }', "", "flat.stl", r"texture: the mesh file 'flat.stl' has no texture coordinates"),
    ('"checker.png"', "", "plane", r"texture: expected a table"),
]


@pytest.mark.parametrize("texture,params,mesh,message", BAD, ids=[b[3][:40] for b in BAD])
def test_scene_file_texture_errors_name_the_file_and_key(tmp_path, texture, params, mesh, message):
    (tmp_path / "bad.png").write_bytes(b"not a png at all")
    (tmp_path / "flat.stl").write_text("solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                                       "vertex 0 1 0\nendloop\nendfacet\nendsolid t\n")
    path = _scene_file(tmp_path, texture, mesh, params)
    with pytest.raises(SceneError, match=r"scene\.toml: \[\[object\]\] #1 " + message) as err:
        load_scene(path)
    assert "\n" not in str(err.value)


def test_a_bad_texture_image_is_exit_2_without_a_traceback(tmp_path, capsys):
    from conftest import run_cli

    path = _scene_file(tmp_path, '{ image = "missing.png" }')
    rc, err, _ = run_cli(capsys, "render", str(path), "-o", str(tmp_path / "x.png"))
    assert rc == 2 and len(err) == 1 and "texture.image: no such image file 'missing.png'" in err[0], err


def test_read_image_keeps_vtks_row_order(tmp_path):
    """A PNG's top row is the image's last row (v near 1), as VTK's readers and pv.Texture put it."""
    pv = pytest.importorskip("pyvista")
    top_red = np.zeros((2, 3, 3), np.uint8)
    top_red[0, 0] = (255, 0, 0)  # numpy image: row 0 is the picture's top
    pv.ImageData(dimensions=(3, 2, 1))  # VTK is importable
    from PIL import Image

    Image.fromarray(top_red).save(tmp_path / "t.png")
    t = read_image(tmp_path / "t.png", "x")
    np.testing.assert_array_equal(t[1, 0], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(t[0, 0], [0.0, 0.0, 0.0])
