"""The genuine VTK Gouraud panel (clrender/plotter/gouraud.py) takes colour from data at the vertices:
per-vertex RGB and a colour table as the ambient and diffuse colour, a texture's texel times the lit
colour; checked against an independent numpy computation at the corners, and in the rendered panel."""
from __future__ import annotations

import numpy as np
import pytest

from clrender import Light, Material, Scene, SceneObject, meshes
from clrender.plotter.gouraud import corner_colors
from clrender.scene import Camera, ColorData, RenderSettings

KA, KD, KS, NEXP, IA = 0.2, 0.7, 0.5, 10.0, 0.3
BASE = (0.9, 0.8, 0.7)
LIGHT = np.array([-1.0, -0.5, -1.0])
EYE = np.array([0.3, 0.6, 3.5])


def _mesh():
    return meshes.uv_sphere(segments=10, rings=5)


def _scene(colors, model="vtk", ks=KS):
    mat = Material(color=BASE, ka=KA, kd=KD, ks=ks, n=NEXP, specular_color=(1.0, 1.0, 1.0))
    return Scene(objects=[SceneObject(_mesh(), mat, colors=colors)], lights=[Light(direction=tuple(LIGHT))],
                 camera=Camera(position=tuple(EYE)), ambient=IA, render=RenderSettings(40, 40),
                 lighting_model=model)


def _expected(mesh, data_colour=None, texel=None, back_base=None):
    """Each corner lit by hand: VTK's two-sided per-triangle normal, N.L diffuse, R.V specular in
    white, the data colour as ambient and diffuse colour (else BASE, or ``back_base`` on a triangle
    seen from behind), times the texel."""
    f = np.asarray(mesh.faces).reshape(-1, 3)
    v = np.asarray(mesh.vertices, float)
    nrm = np.asarray(mesh.normals, float)
    out = np.zeros((f.size, 3))
    L = -LIGHT / np.linalg.norm(LIGHT)
    for t, tri in enumerate(f):
        a, b, c = v[tri]
        front = np.dot(np.cross(b - a, c - a), EYE - (a + b + c) / 3.0) >= 0
        for k, vid in enumerate(tri):
            i = 3 * t + k
            N = nrm[vid] if front else -nrm[vid]
            Vv = (EYE - v[vid]) / np.linalg.norm(EYE - v[vid])
            base = BASE if front or back_base is None else back_base
            C = np.array(base) if data_colour is None else data_colour[i]
            ndl = float(N @ L)
            df = max(0.0, ndl)
            R = 2.0 * ndl * N - L
            sf = max(float(R @ Vv), 1e-5) ** NEXP if df > 0 else 0.0
            out[i] = IA * KA * C + KD * C * df + KS * np.ones(3) * sf  # specular white: not the data's
            if texel is not None:
                out[i] *= texel[i]
    return out


def _corner_values(mesh, values):
    return np.asarray(values, float)[np.asarray(mesh.faces).reshape(-1)]


def test_rgb_per_vertex_enters_the_lighting():
    mesh = _mesh()
    v = np.asarray(mesh.vertices, float)
    rgb = np.clip(0.5 + 0.7 * v, 0.0, 1.0)  # some channels clamp at 0 and 1
    rgb[0] = (1.4, -0.2, 0.5)  # out of range: clamped as the kernels clamp
    scene = _scene(ColorData("rgb", rgb))
    got = corner_colors(scene, scene.objects[0])
    want = _expected(mesh, np.clip(_corner_values(mesh, rgb), 0.0, 1.0))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
    plain = corner_colors(_scene(None), _scene(None).objects[0])
    assert np.abs(got - plain).max() > 0.3  # the data shows


def test_colour_table_nearest_texel_clamped():
    mesh = _mesh()
    v = np.asarray(mesh.vertices, float)
    rng = np.random.default_rng(3)
    table = rng.uniform(0.0, 1.0, (2, 6, 3))
    # u beyond both ends (clamped to the end texels) and v in row 0 or row 1 (the NaN colour)
    u = 1.4 * (v[:, 2] + 1.0) / 2.0 - 0.2
    vv = np.where(v[:, 0] > 0.5, 0.75, 0.25)
    scene = _scene(ColorData("table", np.stack([u, vv, 0 * u], 1), table))
    U, W = _corner_values(mesh, u), _corner_values(mesh, vv)
    cols = [min(max(int(np.floor(x * 6)), 0), 5) for x in U]
    rows = [min(max(int(np.floor(y * 2)), 0), 1) for y in W]
    data = np.array([table[r, c] for r, c in zip(rows, cols)])
    assert U.min() < 0.0 and U.max() > 1.0 and {0, 5} <= set(cols) and len(set(cols)) >= 4 and len(set(rows)) == 2
    np.testing.assert_allclose(corner_colors(scene, scene.objects[0]), _expected(mesh, data), rtol=1e-12,
                               atol=1e-12)


@pytest.mark.parametrize("repeat", [True, False])
def test_texture_multiplies_the_lit_corner(repeat):
    mesh = _mesh()
    v = np.asarray(mesh.vertices, float)
    image = np.array([[[1.0, 0.1, 0.1], [0.1, 1.0, 0.1], [0.1, 0.1, 1.0]],
                      [[1.0, 1.0, 0.1], [0.1, 1.0, 1.0], [0.5, 0.5, 0.5]]])  # 2 rows x 3 columns
    u = 2.3 * (v[:, 0] + 1.0) / 2.0 - 0.4 + 0.013  # off texel edges at the vertices
    w = 1.7 * (v[:, 2] + 1.0) / 2.0 - 0.3 + 0.011
    scene = _scene(ColorData("texture", np.stack([u, w, 0 * u], 1), image, repeat=repeat, interpolate=False))
    U, Wc = _corner_values(mesh, u), _corner_values(mesh, w)
    if repeat:
        col, row = np.floor(U * 3).astype(int) % 3, np.floor(Wc * 2).astype(int) % 2
    else:
        col = np.clip(np.floor(np.clip(U, 0, 1) * 3), 0, 2).astype(int)
        row = np.clip(np.floor(np.clip(Wc, 0, 1) * 2), 0, 1).astype(int)
    texel = image[row, col]
    got = corner_colors(scene, scene.objects[0])
    np.testing.assert_allclose(got, _expected(mesh, texel=texel), rtol=1e-12, atol=1e-12)
    assert np.abs(got - corner_colors(_scene(None), _scene(None).objects[0])).max() > 0.3


def test_bilinear_texture_at_a_vertex():
    """interpolate = True: at a corner's (u, v) the four texels around it, weighted bilinearly."""
    mesh = _mesh()
    nv = len(mesh.vertices)
    image = np.array([[[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]], [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]])
    uv = np.tile([[0.5, 0.375, 0.0]], (nv, 1))  # s = 1 - 1/2 = 0.5 between columns, t = 0.25 between rows
    scene = _scene(ColorData("texture", uv, image, repeat=False, interpolate=True))
    # u: halfway between columns 0 and 1; v: s = 0.75 - 0.5 = 0.25 of the way from row 0 to row 1
    texel = 0.75 * (0.5 * image[0, 0] + 0.5 * image[0, 1]) + 0.25 * (0.5 * image[1, 0] + 0.5 * image[1, 1])
    got = corner_colors(scene, scene.objects[0])
    np.testing.assert_allclose(got, _expected(mesh, texel=np.tile(texel, (got.shape[0], 1))), atol=1e-12)


def test_back_face_material_unlit_and_culling():
    """A triangle seen from behind takes the back-face material's colour (none is seen from outside a
    closed sphere, but its far triangles are lit too); lighting off gives ka C + kd C with the data
    colour; the actor culls what the material culls."""
    from dataclasses import replace

    mesh = _mesh()
    scene = _scene(None)
    back = (0.1, 0.3, 0.9)
    mat = scene.objects[0].material
    scene.objects[0].material = replace(mat, backface=replace(mat, color=back))
    got = corner_colors(scene, scene.objects[0])
    np.testing.assert_allclose(got, _expected(mesh, back_base=back), rtol=1e-12, atol=1e-12)
    assert np.abs(got - corner_colors(_scene(None), _scene(None).objects[0])).max() > 0.1

    rgb = np.clip(0.5 + 0.7 * np.asarray(mesh.vertices, float), 0.0, 1.0)
    unlit = _scene(ColorData("rgb", rgb))
    unlit.objects[0].material = replace(mat, lighting=False)
    np.testing.assert_allclose(corner_colors(unlit, unlit.objects[0]), (KA + KD) * _corner_values(mesh, rgb),
                               rtol=1e-12, atol=1e-12)

    pv = pytest.importorskip("pyvista")
    from clrender.plotter.gouraud import add_gouraud_actors

    culled = _scene(None)
    culled.objects[0].material = replace(mat, culling="front")
    pl = pv.Plotter(off_screen=True, window_size=(16, 16))
    prop = add_gouraud_actors(pl, culled).actors[0].GetProperty()
    assert prop.GetFrontfaceCulling() and not prop.GetBackfaceCulling()
    pl.close()


# ---------------------------------------------------------------- the rendered panel


def _vtk_works() -> bool:
    try:
        import pyvista as pv

        p = pv.Plotter(off_screen=True, window_size=(16, 16))
        p.add_mesh(pv.Sphere())
        ok = p.screenshot(return_img=True) is not None
        p.close()
        return ok
    except Exception:
        return False


def _interior(covered: np.ndarray, margin: int = 2) -> np.ndarray:
    near = np.zeros_like(covered)
    for dy in range(-margin, margin + 1):
        for dx in range(-margin, margin + 1):
            near |= np.roll(np.roll(covered, dy, 0), dx, 1) != covered
    return covered & ~near


def _coloured_scenes():
    mesh = meshes.uv_sphere(segments=12, rings=6)
    v = np.asarray(mesh.vertices, float)
    rgb = ColorData("rgb", np.clip(0.5 + 0.6 * v, 0.0, 1.0))
    checker = np.array([[[1.0, 1.0, 1.0], [0.1, 0.2, 0.9]], [[0.1, 0.2, 0.9], [1.0, 1.0, 1.0]]])
    uv = np.stack([(v[:, 0] + 1.0) * 1.5 + 0.013, (v[:, 2] + 1.0) * 1.5 + 0.011, 0 * v[:, 0]], 1)  # off texel edges
    tex = ColorData("texture", uv, checker, repeat=True, interpolate=False)
    return {"rgb": rgb, "texture": tex}


@pytest.mark.parametrize("kind", ["rgb", "texture"])
def test_panel_shows_the_data_and_matches_clrender_gouraud(kind, default_renderer):
    """The VTK Gouraud panel of a coloured sphere is coloured: it agrees with clrender's own gouraud
    mode (which also takes the data per vertex) within rounding, and is far from the uncoloured
    panel.  ks = 0.2 keeps every vertex colour below 1: the panel's uint8 vertex colours are clamped
    before VTK interpolates them, clrender's gouraud interpolates unclamped colours and clamps the
    pixel, so the two differ where a vertex is brighter than white (a highlight)."""
    if not _vtk_works():
        pytest.skip("VTK cannot render offscreen here")
    from clrender.output import to_uint8
    from clrender.plotter.compare import vtk_panels

    cd = _coloured_scenes()[kind]
    scene = _scene(cd, ks=0.2).with_size(64, 64)
    scene.objects[0].mesh = meshes.uv_sphere(segments=12, rings=6)
    assert corner_colors(scene, scene.objects[0]).max() < 1.0
    plain = _scene(None, ks=0.2).with_size(64, 64)
    plain.objects[0].mesh = scene.objects[0].mesh
    vtk_g = vtk_panels(scene)[0].image.astype(int)
    vtk_plain = vtk_panels(plain)[0].image.astype(int)
    own = default_renderer.render(scene, mode="gouraud").rgb
    assert np.isfinite(own).all()
    own = to_uint8(own).astype(int)
    inside = _interior(~np.all(own == 0, axis=2))
    d = np.abs(vtk_g - own).max(axis=2)[inside]
    assert inside.sum() > 1500 and d.mean() < 1.0 and (d <= 1).mean() >= 0.99, (d.mean(), (d <= 1).mean())
    assert np.abs(vtk_g - vtk_plain).max(axis=2)[inside].mean() > 20.0  # fails if the data is ignored
