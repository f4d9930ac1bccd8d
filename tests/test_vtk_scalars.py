"""What PyVista users render, against VTK's own screenshots (offscreen, MSAA off), every device:
colour from data (point and cell scalars, both interpolation modes, three colormaps with clim
and NaN colour, log scale, n_colors, RGB colours, vector magnitude), culling, unlit actors, a
MultiBlock, a mixed scene of surfaces, points, lines and axes, a lazy pipeline read before the
first render.  Pixels more than 2 px from a silhouette: mean |diff| below 0.5/255 and at least
99.9% within 1/255.  Also: every ignored property's warning and info["ignored"] (translucent
colours among them), the skipped actors' one warning (volumes, text, point glyphs, wireframes,
silhouettes, cube axes), the closed plotter's message."""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from conftest import assert_finite
from test_vtk_crosscheck import compared_pixels, dilate, object_ids, pytestmark  # noqa: F401

pv = pytest.importorskip("pyvista")

from clrender.errors import SceneError  # noqa: E402
from clrender.output import to_uint8  # noqa: E402
from clrender.plotter.convert import PlotterWarning, from_plotter  # noqa: E402

W, H = 160, 120
MARGIN = 2


def _plotter(lighting="light kit"):
    p = pv.Plotter(off_screen=True, window_size=(W, H), lighting=lighting)
    p.disable_anti_aliasing()
    p.set_background((0.2, 0.4, 0.6))
    return p


def _sphere(res=(24, 16)):
    s = pv.Sphere(radius=0.8, theta_resolution=res[0], phi_resolution=res[1])
    s["height"] = s.points[:, 2].copy()
    s["wave"] = np.sin(3.0 * s.points[:, 0]) * np.cos(2.0 * s.points[:, 1])
    return s


VIEW = [(1.6, 1.1, 2.4), (0, 0, 0), (0, 1, 0)]


def case_point_interp():
    """Point scalars mapped per sample (interpolate_before_map, PyVista's default), clim, NaN."""
    p = _plotter()
    s = _sphere()
    s["height"][::11] = np.nan
    p.add_mesh(s, scalars="height", cmap="viridis", clim=(-0.6, 0.5), nan_color="red", smooth_shading=True,
               specular=0.5, specular_power=20, show_scalar_bar=False)
    p.camera_position = VIEW
    return p


def case_point_vertex():
    """Colours mapped per vertex, interpolated (interpolate_before_map=False), n_colors, below/above."""
    p = _plotter()
    p.add_mesh(_sphere(), scalars="wave", cmap="coolwarm", clim=(-0.5, 0.5), n_colors=16, below_color="black",
               above_color="white", interpolate_before_map=False, smooth_shading=True, specular=0.3,
               show_scalar_bar=False)
    p.camera_position = VIEW
    return p


def case_cell_log():
    """Cell scalars, log scale, a third colormap."""
    p = _plotter()
    s = _sphere((16, 10))
    s.cell_data["size"] = 1.0 + 10.0 ** np.linspace(0, 2, s.n_cells)
    p.add_mesh(s, scalars="size", cmap="plasma", log_scale=True, smooth_shading=True, specular=0.4,
               show_scalar_bar=False)
    p.camera_position = VIEW
    return p


def case_rgb_and_vectors():
    """Direct RGB colours (rgb=True) beside vector magnitude."""
    p = _plotter()
    a = _sphere((20, 12))
    a["colors"] = (np.abs(a.points) / 0.8 * 255).astype(np.uint8)
    p.add_mesh(a.translate((-0.9, 0, 0), inplace=False), scalars="colors", rgb=True, smooth_shading=True)
    b = _sphere((20, 12))
    b["vec"] = b.points * np.array([1.0, 2.0, 0.5])
    p.add_mesh(b.translate((0.9, 0, 0), inplace=False), scalars="vec", cmap="viridis", smooth_shading=True,
               show_scalar_bar=False)
    p.camera_position = [(0, 0.5, 5.0), (0, 0, 0), (0, 1, 0)]
    return p


def case_culling():
    """Back faces culled: through the open hemisphere the ground shows."""
    p = _plotter()
    hemi = pv.Sphere(radius=1.0, theta_resolution=24, phi_resolution=16, start_phi=0, end_phi=100)
    p.add_mesh(hemi, color=(0.3, 0.7, 0.9), smooth_shading=True, culling="back")
    p.add_mesh(pv.Plane(center=(0, 0, -1.2), direction=(0, 0, 1), i_size=4, j_size=4), color="tan")
    p.camera_position = [(1.2, -1.0, -3.6), (0, 0, 0.2), (0, 1, 0)]
    return p


def case_backface():
    """The inside of an open hemisphere in the back-face property's colours and coefficients."""
    p = _plotter()
    hemi = pv.Sphere(radius=1.0, theta_resolution=24, phi_resolution=16, start_phi=0, end_phi=100)
    actor = p.add_mesh(hemi, color=(0.3, 0.7, 0.9), smooth_shading=True, specular=0.4)
    actor.backface_prop = pv.Property(color=(0.9, 0.3, 0.2), ambient=0.2, diffuse=0.6, specular=0.8,
                                      specular_power=8)
    p.camera_position = [(1.2, -1.0, -3.6), (0, 0, 0.2), (0, 1, 0)]
    return p


def case_unlit():
    """lighting=False beside a lit actor; and the data colour unlit."""
    p = _plotter()
    p.add_mesh(_sphere().translate((-0.9, 0, 0), inplace=False), color=(0.9, 0.5, 0.2), lighting=False,
               ambient=0.2, diffuse=0.8)
    p.add_mesh(_sphere().translate((0.9, 0, 0), inplace=False), scalars="height", lighting=False,
               show_scalar_bar=False)
    p.camera_position = [(0, 0.5, 5.0), (0, 0, 0), (0, 1, 0)]
    return p


def case_no_lights():
    """A plotter with no light: VTK shows every actor unlit."""
    p = _plotter(lighting="none")
    p.add_mesh(_sphere(), color=(0.8, 0.8, 0.3), smooth_shading=True)
    p.camera_position = VIEW
    return p


def case_multiblock():
    blocks = pv.MultiBlock([_sphere((16, 10)).translate((-0.9, 0, 0), inplace=False),
                            pv.Cube(center=(0.9, 0, 0), x_length=1.0, y_length=1.0, z_length=1.0)])
    p = _plotter()
    p.add_mesh(blocks, color=(0.6, 0.8, 0.4), specular=0.3)
    p.camera_position = [(1.0, 2.0, 5.0), (0, 0, 0), (0, 1, 0)]
    return p


def case_mixed():
    """Surfaces with points, lines, feature edges and axes: the surfaces are rendered."""
    p = _plotter()
    s = _sphere()
    p.add_mesh(s, scalars="wave", smooth_shading=True, show_scalar_bar=False)
    p.add_mesh(pv.PolyData(np.random.default_rng(1).uniform(-1.5, 1.5, (30, 3))), color="white", point_size=3)
    p.add_mesh(pv.Line((-1.5, -1.2, 0), (1.5, -1.2, 0)), color="yellow", line_width=2)
    p.add_mesh(pv.Cube(center=(0, 0, -1.3), x_length=3, y_length=3, z_length=0.2).extract_feature_edges(),
               color="black")
    p.add_axes_at_origin(labels_off=True)
    p.camera_position = VIEW
    return p


def case_lazy_hills():
    """from_plotter before the first render (PyVista's lazy scalar pipeline), default add_mesh."""
    p = _plotter()
    from pyvista import examples

    p.add_mesh(examples.load_random_hills(), show_scalar_bar=False)
    return p


def case_lazy_hexbeam():
    """An UnstructuredGrid (its surface extracted) read before the first render."""
    p = _plotter()
    from pyvista import examples

    p.add_mesh(examples.load_hexbeam(), show_scalar_bar=False)
    p.camera_position = [(2.0, 1.5, 9.0), (0.5, 0.5, 2.0), (0, 1, 0)]
    return p


def _nan_sphere():
    s = _sphere()
    s["height"][::9] = np.nan
    return s


def case_cmap_coolwarm_nan():
    """The second of three colormaps with clim and a NaN colour (with case_point_interp's viridis)."""
    p = _plotter()
    p.add_mesh(_nan_sphere(), scalars="height", cmap="coolwarm", clim=(-0.5, 0.6), nan_color="magenta",
               smooth_shading=True, specular=0.3, show_scalar_bar=False)
    p.camera_position = VIEW
    return p


def case_cmap_plasma_nan_vertex():
    """The third colormap with clim and a NaN colour, its colours mapped per vertex."""
    p = _plotter()
    p.add_mesh(_nan_sphere(), scalars="height", cmap="plasma", clim=(-0.4, 0.7), nan_color=(0.1, 0.9, 0.1),
               interpolate_before_map=False, smooth_shading=True, specular=0.3, show_scalar_bar=False)
    p.camera_position = VIEW
    return p


def case_cell_vertex_mode():
    """Cell scalars with interpolate_before_map off (the other of VTK's two modes)."""
    p = _plotter()
    s = _sphere((16, 10))
    s.cell_data["band"] = np.arange(s.n_cells) % 7 - 3.0
    p.add_mesh(s, scalars="band", cmap="viridis", clim=(-2.5, 2.5), interpolate_before_map=False,
               smooth_shading=True, specular=0.4, show_scalar_bar=False)
    p.camera_position = VIEW
    return p


def case_categories_and_component():
    """Categories (one colour per distinct value) beside one vector component mapped."""
    p = _plotter()
    a = _sphere((20, 12))
    a["kind"] = (np.arange(a.n_points) % 4).astype(float)
    p.add_mesh(a.translate((-0.9, 0, 0), inplace=False), scalars="kind", categories=True, cmap="Set1",
               smooth_shading=True, show_scalar_bar=False)
    b = _sphere((20, 12))
    b["vec"] = b.points * np.array([1.0, 2.0, 0.5])
    p.add_mesh(b.translate((0.9, 0, 0), inplace=False), scalars="vec", component=1, cmap="magma",
               smooth_shading=True, show_scalar_bar=False)
    p.camera_position = [(0, 0.5, 5.0), (0, 0, 0), (0, 1, 0)]
    return p


CASES = {"point-interp": case_point_interp, "point-vertex": case_point_vertex, "cell-log": case_cell_log,
         "rgb-vectors": case_rgb_and_vectors, "culling-back": case_culling,
         "backface": case_backface, "unlit": case_unlit,
         "no-lights": case_no_lights, "multiblock": case_multiblock, "mixed": case_mixed,
         "lazy-hills": case_lazy_hills, "lazy-hexbeam": case_lazy_hexbeam,
         "cmap-coolwarm-nan": case_cmap_coolwarm_nan, "cmap-plasma-nan-vertex": case_cmap_plasma_nan_vertex,
         "cell-vertex-mode": case_cell_vertex_mode, "categories-component": case_categories_and_component}


@pytest.fixture(scope="module")
def vtk_renders():
    out = {}
    for name, make in CASES.items():
        p = make()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            if name.startswith("lazy"):
                scene = from_plotter(p)  # before the first render
        p.render()
        img = p.screenshot(return_img=True)
        with warnings.catch_warnings(record=True) as caught2:
            warnings.simplefilter("always")
            if not name.startswith("lazy"):
                scene = from_plotter(p)
        out[name] = (scene, img, [str(w.message) for w in caught + caught2 if w.category is PlotterWarning])
        if name == "mixed":  # where VTK drew points, lines or axes: VTK's image with them hidden differs
            for actor in list(p.renderer.actors.values())[1:]:
                actor.SetVisibility(False)
            p.render()
            out["mixed-overdrawn"] = np.any(p.screenshot(return_img=True) != img, axis=2)
        p.close()
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_equals_vtk(renderer, vtk_renders, case):
    scene, vtk_img, _ = vtk_renders[case]
    result = renderer.render(scene, mode="phong")
    assert_finite(result.rgb)
    mine = to_uint8(result.rgb).astype(int)
    ids = object_ids(renderer, scene)
    mask = compared_pixels(ids, vtk_img, scene.render.background)
    assert mask.sum() > 0.15 * W * H, "too few pixels compared"
    vtk_covered = ~np.all(vtk_img == to_uint8(np.asarray(scene.render.background)), axis=2)
    far = ~(dilate(ids > 0, MARGIN) & dilate(ids == 0, MARGIN))
    if case == "mixed":  # the points, lines and axes VTK draws are not compared
        drawn = dilate(vtk_renders["mixed-overdrawn"], MARGIN)
        mask &= ~drawn
        far &= ~drawn
    assert (vtk_covered[far] == (ids > 0)[far]).mean() > 0.999
    diff = np.abs(mine - vtk_img.astype(int))[mask]
    mean, within = diff.mean(), (diff.max(axis=1) <= 1).mean()
    assert mean < 0.5, f"{case}: mean |diff| {mean:.3f}/255"
    assert within >= 0.999, f"{case}: only {within:.4%} of pixels within 1/255"


def test_the_data_colours_show(vtk_renders):
    """The cases are colourful: the property colour alone would be far off (the test can fail)."""
    scene, img, _ = vtk_renders["point-interp"]
    assert scene.objects[0].colors is not None and scene.objects[0].colors.kind == "table"
    assert vtk_renders["point-vertex"][0].objects[0].colors.kind == "rgb"
    assert vtk_renders["cell-log"][0].objects[0].mesh.info["colors"] == "cell colours"
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200
    assert [o.name.endswith(("[1]", "[2]")) for o in vtk_renders["multiblock"][0].objects] == [True, True]


def test_non_surfaces_skipped_with_one_warning(vtk_renders):
    scene, _, caught = vtk_renders["mixed"]
    assert len(scene.objects) == 1
    skipped = [w for w in caught if w.startswith("not rendered, no surface")]
    assert len(skipped) == 1 and "axes" in skipped[0] and skipped[0].count("(points or lines)") == 3, skipped


def test_lazy_pipeline_and_culling_read(vtk_renders):
    assert vtk_renders["lazy-hills"][0].objects[0].colors is not None  # the Elevation scalars
    assert vtk_renders["culling-back"][0].objects[0].material.culling == "back"
    assert not vtk_renders["no-lights"][0].objects[0].material.lighting


def test_closed_plotter_message():
    p = _plotter()
    p.add_mesh(pv.Sphere())
    p.show(auto_close=True)
    with pytest.raises(SceneError, match="the plotter was closed; call from_plotter before show()"):
        from_plotter(p)


IGNORED = {
    "opacity": dict(opacity=0.5),
    "pbr": dict(pbr=True),
    "edges": dict(show_edges=True),
    "texture wrap": dict(texture="mirrored"),
    "texture alpha": dict(texture="alpha"),
    "texture mipmaps": dict(texture="mipmap"),
}
"""The texture itself is rendered (tests/test_vtk_crosscheck.py); these of its settings are not."""


@pytest.mark.parametrize("what", list(IGNORED) + ["shadows", "SSAO", "eye-dome lighting"])
def test_ignored_property_warns_and_is_listed(default_renderer, what):
    p = _plotter()
    mesh = pv.Plane(i_resolution=2, j_resolution=2).texture_map_to_plane()
    kwargs = dict(IGNORED.get(what, {}))
    if kwargs.get("texture"):
        how = kwargs["texture"]
        tex = pv.Texture(np.full((4, 4, 4 if how == "alpha" else 3), 128, np.uint8))
        if how == "mirrored":
            tex.SetWrap(tex.MirroredRepeat)
        elif how == "mipmap":
            tex.interpolate, tex.mipmap = True, True
        kwargs["texture"] = tex
    actor = p.add_mesh(mesh, name="plate", **kwargs)
    if what == "shadows":
        p.enable_shadows()
    elif what == "SSAO":
        p.enable_ssao()
    elif what == "eye-dome lighting":
        p.enable_eye_dome_lighting()
    with pytest.warns(PlotterWarning, match=f"{what} ignored"):
        scene = from_plotter(p)
    p.close()
    owner = "the renderer" if what in ("shadows", "SSAO", "eye-dome lighting") else "plate"
    assert f"{owner}: {what}" in scene.ignored
    assert f"{owner}: {what}" in default_renderer.render(scene.with_size(32, 24), mode="phong").info["ignored"]


def test_three_colormaps_with_clim_and_nan_colour(vtk_renders):
    """The three colormap cases use three tables, and each shows its NaN colour (the crosscheck
    above then holds on them): the NaN texel is the one given, and VTK's image has it."""
    nan_colours = {"point-interp": (255, 0, 0), "cmap-coolwarm-nan": (255, 0, 255),
                   "cmap-plasma-nan-vertex": (26, 230, 26)}
    tables = []
    for case, rgb in nan_colours.items():
        scene, img, _ = vtk_renders[case]
        colors = scene.objects[0].colors
        if colors.kind == "table":
            np.testing.assert_allclose(colors.table[1, 0] * 255, rgb, atol=1)
            tables.append(colors.table[0])
        else:  # per vertex: the NaN points carry the NaN colour
            assert (np.abs(colors.values * 255 - rgb).max(axis=1) < 1).sum() > 10
        lit = img[..., :3].astype(int)
        hue = lit / np.maximum(lit.max(axis=2, keepdims=True), 1)
        want = np.array(rgb) / max(rgb)
        assert (np.abs(hue - want).max(axis=2) < 0.05).sum() > 20, f"{case}: VTK shows no NaN colour"
    assert len(tables) == 2 and np.abs(tables[0][1:-1].mean(axis=0) - tables[1][1:-1].mean(axis=0)).max() > 0.05


def test_cell_scalars_in_both_modes_read(vtk_renders):
    assert vtk_renders["cell-vertex-mode"][0].objects[0].mesh.info["colors"] == "cell colours"
    assert vtk_renders["cell-log"][0].objects[0].mesh.info["colors"] == "cell colours"
    assert vtk_renders["point-vertex"][0].objects[0].colors.kind == "rgb"
    assert vtk_renders["point-interp"][0].objects[0].colors.kind == "table"


TRANSLUCENT = {
    "opacity transfer function": dict(scalars="height", opacity="linear"),
    "nan_opacity": dict(scalars="height", nan_opacity=0.3),
    "per-vertex opacity": dict(scalars="height", opacity="sigmoid", interpolate_before_map=False),
    "RGBA scalars": dict(scalars="rgba", rgb=True),
}


@pytest.mark.parametrize("how", list(TRANSLUCENT))
def test_translucent_colours_warn_as_opacity(how):
    """An alpha below 1 in the colours (VTK then draws the actor translucent) is named like the
    property's opacity; the same scalars without it give no warning."""
    s = _sphere((12, 8))
    rgba = np.full((s.n_points, 4), 200, np.uint8)
    rgba[::3, 3] = 100
    s["rgba"] = rgba
    for kwargs, warned in ((TRANSLUCENT[how], True), ({"scalars": TRANSLUCENT[how]["scalars"],
                                                       "rgb": TRANSLUCENT[how].get("rgb", False)}, False)):
        if not warned and how == "RGBA scalars":
            s["rgba"] = rgba[:, :3].copy()
        p = _plotter()
        p.add_mesh(s, name="ball", show_scalar_bar=False, **kwargs)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            scene = from_plotter(p)
        p.close()
        messages = [str(w.message) for w in caught if w.category is PlotterWarning]
        assert (("ball: opacity" in scene.ignored) == warned
                and any("ball:" in m and "(opacity ignored)" in m for m in messages) == warned), (how, messages)


def test_cube_axes_skipped_with_the_warning():
    """show_grid's cube axes draw themselves (a vtkActor without a mapper): named as axes."""
    p = _plotter()
    p.add_mesh(_sphere((12, 8)), color="white")
    p.show_grid()
    with pytest.warns(PlotterWarning, match=r"not rendered, no surface: .*axes"):
        scene = from_plotter(p)
    p.close()
    assert len(scene.objects) == 1


def test_volumes_text_and_point_glyphs_skipped_with_one_warning(default_renderer):
    """The rest of the issue's list of actors without a surface -- a volume, text, points drawn as
    sphere glyphs, a wireframe, a silhouette read after a render -- beside a surface: one warning
    names each, the surface renders."""
    from pyvista import examples

    p = _plotter()
    p.add_mesh(_sphere((12, 8)), color="white", name="ball", silhouette=True)
    p.add_volume(examples.load_uniform(), opacity="linear", name="cloud", show_scalar_bar=False)
    p.add_text("hello", name="title")
    p.add_mesh(pv.PolyData(np.random.default_rng(0).uniform(-1, 1, (20, 3))), render_points_as_spheres=True,
               point_size=8, name="dots")
    p.add_mesh(pv.Cube(), style="wireframe", name="cage")
    p.render()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = from_plotter(p)
    p.close()
    skipped = [str(w.message) for w in caught if w.category is PlotterWarning
               and str(w.message).startswith("not rendered, no surface")]
    assert len(skipped) == 1, skipped
    for part in ("volume", "text", "dots (points or lines)", "cage (wireframe)", "silhouette (points or lines)"):
        assert part in skipped[0], (part, skipped[0])
    assert [o.name for o in scene.objects] == ["ball"]
    assert_finite(default_renderer.render(scene.with_size(32, 24), mode="phong").rgb)


@pytest.mark.parametrize("ext", ["vtk", "vtp", "vtu", "vtm"])
def test_scene_files_read_vtk_formats(tmp_path, ext):
    """.vtk/.vtp/.vtu/.vtm through pyvista.read: the surface extracted and triangulated."""
    from clrender.meshio import load_mesh

    sphere = pv.Sphere(theta_resolution=12, phi_resolution=8)
    data = {"vtp": sphere, "vtk": sphere, "vtu": sphere.cast_to_unstructured_grid(),
            "vtm": pv.MultiBlock([sphere, pv.Cube(center=(2, 0, 0))])}[ext]
    path = tmp_path / f"mesh.{ext}"
    data.save(str(path))
    mesh = load_mesh(path)
    n = sphere.triangulate().n_cells + (12 if ext == "vtm" else 0)
    assert mesh.n_faces == n and mesh.info["format"] == ext
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-9)
    scene_file = tmp_path / "scene.toml"
    scene_file.write_text(f"[[object]]\nmesh = \"mesh.{ext}\"\n")
    from clrender import Scene

    assert Scene.from_file(scene_file).objects[0].mesh.n_faces == n


def test_round_trip_keeps_colours_names_and_properties(vtk_renders):
    """scene -> plotter -> scene keeps specular and ambient colours, names, culling, lighting."""
    from dataclasses import replace

    from clrender.plotter.convert import to_plotter

    scene = vtk_renders["unlit"][0]
    obj = scene.objects[0]
    mat = replace(obj.material, specular_color=(1.0, 1.0, 1.0), ambient_color=(0.1, 0.2, 0.3), culling="back")
    scene = replace(scene, objects=[replace(obj, material=mat, name="ball", colors=None)])
    p = to_plotter(scene, off_screen=True)
    back = from_plotter(p)
    p.close()
    assert back.objects[0].name == "ball"
    assert back.objects[0].material == mat


# ---------------------------------------------------------------- scene files that colour by data
# A scene file's scalars/cmap/clim/nan_color... keys on a .vtp against VTK's screenshot of add_mesh
# with the same keywords on the same file (lights, camera and material taken from that plotter).

FILE_CASES = {
    "file-point-interp": ('scalars = "height"\ncmap = "viridis"\nclim = [-0.6, 0.5]\nnan_color = "red"',
                          dict(scalars="height", cmap="viridis", clim=(-0.6, 0.5), nan_color="red")),
    "file-point-vertex": ('scalars = "wave"\ncmap = "coolwarm"\nclim = [-0.5, 0.5]\nn_colors = 16\n'
                          'below_color = "black"\nabove_color = [1.0, 1.0, 1.0]\nnan_color = [0.1, 0.9, 0.1]\n'
                          'interpolate_before_map = false',
                          dict(scalars="wave", cmap="coolwarm", clim=(-0.5, 0.5), n_colors=16, below_color="black",
                               above_color=(1.0, 1.0, 1.0), nan_color=(0.1, 0.9, 0.1), interpolate_before_map=False)),
    "file-cell-log": ('scalars = "size"\ncmap = "plasma"\nlog_scale = true\nnan_color = "magenta"',
                      dict(scalars="size", cmap="plasma", log_scale=True, nan_color="magenta")),
    "file-rgb": ('scalars = "colors"\nrgb = true', dict(scalars="colors", rgb=True)),
    "file-component": ('scalars = "vec"\ncomponent = 1\ncmap = "magma"\nclim = [-1.0, 1.2]',
                       dict(scalars="vec", component=1, cmap="magma", clim=(-1.0, 1.2))),
}


def _data_sphere():
    s = _nan_sphere()
    s["vec"] = s.points * np.array([1.0, 2.0, 0.5])
    s["colors"] = (np.abs(s.points) / 0.8 * 255).clip(0, 255).astype(np.uint8)
    s.cell_data["size"] = 1.0 + 10.0 ** np.linspace(0, 2, s.n_cells)
    s.cell_data["size"][::13] = np.nan
    return s


def _file_scene(tmp_path, case):
    """(the scene file of FILE_CASES[case] read back, VTK's screenshot of add_mesh with its keywords,
    the plotter's scene as from_plotter reads it)."""
    from dataclasses import replace

    from clrender import Scene
    from clrender.scenefile import _material_dict, scene_to_dict, scene_toml

    toml_keys, kwargs = FILE_CASES[case]
    _data_sphere().save(str(tmp_path / "data.vtp"))
    p = _plotter()
    p.add_mesh(pv.read(str(tmp_path / "data.vtp")), smooth_shading=True, specular=0.4, specular_power=20,
               show_scalar_bar=False, **kwargs)
    p.camera_position = VIEW
    p.render()
    vtk_img = p.screenshot(return_img=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shown = from_plotter(p)
    p.close()
    doc = scene_to_dict(replace(shown, objects=[]))
    doc["object"] = [{"mesh": "data.vtp", "material": _material_dict(shown.objects[0].material)}]
    path = tmp_path / "scene.toml"
    path.write_text(scene_toml(doc) + toml_keys + "\n")
    return Scene.from_file(path), vtk_img, shown


def _equal_pixels(renderer, scene, vtk_img, case, what):
    """clrender's phong render of ``scene`` against ``vtk_img`` by the module's criterion; the mask."""
    result = renderer.render(scene, mode="phong")
    assert_finite(result.rgb)
    mine = to_uint8(result.rgb).astype(int)
    mask = compared_pixels(object_ids(renderer, scene), vtk_img, scene.render.background)
    assert mask.sum() > 0.15 * W * H, "too few pixels compared"
    diff = np.abs(mine - vtk_img[..., :3].astype(int))[mask]
    mean, within = diff.mean(), (diff.max(axis=1) <= 1).mean()
    assert mean < 0.5, f"{case}, {what}: mean |diff| {mean:.3f}/255"
    assert within >= 0.999, f"{case}, {what}: only {within:.4%} of pixels within 1/255"
    return mask


@pytest.mark.parametrize("case", list(FILE_CASES))
def test_scene_file_scalars_equal_vtk(renderer, tmp_path, case):
    from dataclasses import replace

    scene, vtk_img, shown = _file_scene(tmp_path, case)
    # the colours are those VTK drew: equal to what from_plotter reads from the drawn actor's mapper
    mine_c, drawn = scene.objects[0].colors, shown.objects[0].colors
    assert mine_c.kind == drawn.kind and np.array_equal(scene.objects[0].mesh.vertices, shown.objects[0].mesh.vertices)
    assert np.array_equal(mine_c.values, drawn.values)
    assert (mine_c.table is None) == (drawn.table is None)
    assert mine_c.table is None or np.array_equal(mine_c.table, drawn.table)
    mask = _equal_pixels(renderer, scene, vtk_img, case, "add_mesh")
    plain = replace(scene, objects=[replace(scene.objects[0], colors=None)])
    assert np.abs(to_uint8(renderer.render(plain, mode="phong").rgb).astype(int) - vtk_img)[mask].mean() > 10


@pytest.mark.parametrize("case", ["file-point-interp", "file-cell-log", "file-point-vertex"])
def test_to_plotter_gives_vtk_the_scene_file_keys(renderer, tmp_path, case):
    """The VTK panel of a scene file coloured by its mesh file's data (clrender compare, the GUI):
    to_plotter gives VTK the same add_mesh keys on the file's array, so its screenshot equals
    clrender's render of the scene, point scalars interpolated before mapping (kind "table",
    which an rgb round trip cannot give) and cell scalars alike; VTK drawing the property colour
    instead would be far off."""
    from dataclasses import replace

    from clrender.plotter.convert import to_plotter

    scene, _, _ = _file_scene(tmp_path, case)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlotterWarning)
        p = to_plotter(scene, off_screen=True)
    mapper = p.renderer.actors[scene.objects[0].name or "object 0"].GetMapper()
    assert mapper.GetArrayName() == scene.objects[0].mesh.info["spec"]["colors"]["scalars"]  # the keys, not rgb
    p.render()
    img = p.screenshot(return_img=True)
    p.close()
    mask = _equal_pixels(renderer, scene, img, case, "to_plotter")
    plain = replace(scene, objects=[replace(scene.objects[0], colors=None)])
    assert np.abs(to_uint8(renderer.render(plain, mode="phong").rgb).astype(int) - img[..., :3])[mask].mean() > 10


DROPPED_KEYS = {"log-no-clim": 'scalars = "size"\ncmap = "plasma"\nlog_scale = true\nnan_color = "magenta"',
                "categories": 'scalars = "k"\ncmap = "viridis"\ncategories = true'}


@pytest.mark.parametrize("keys", list(DROPPED_KEYS))
def test_to_plotter_keys_with_a_dropped_triangle(renderer, tmp_path, keys):
    """A mesh file whose cells include a zero-area triangle (dropped by the loader) holding the
    array's extreme value: the range and the number of categories add_mesh takes from the whole
    array are given to VTK too, so its panel still equals clrender's render (without them: 17/255
    and 49/255 mean off)."""
    from clrender import Scene
    from clrender.plotter.convert import to_plotter

    _file_scene(tmp_path, "file-cell-log")
    s = _data_sphere()
    faces = np.vstack([s.faces.reshape(-1, 4), [[3, 0, 0, 1]]])
    surface = pv.PolyData(s.points, faces.ravel())
    surface.cell_data["size"] = np.append(np.asarray(s.cell_data["size"]), 1e4)
    surface.cell_data["k"] = np.append(np.arange(s.n_cells) % 5, 40).astype(float)
    surface.save(str(tmp_path / "data.vtp"))
    path = tmp_path / "scene.toml"
    path.write_text(path.read_text().replace(FILE_CASES["file-cell-log"][0], DROPPED_KEYS[keys]))
    scene = Scene.from_file(path)
    assert scene.objects[0].mesh.n_faces == s.n_cells  # the loader dropped the zero-area triangle
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlotterWarning)
        p = to_plotter(scene, off_screen=True)
    p.render()
    img = p.screenshot(return_img=True)
    p.close()
    _equal_pixels(renderer, scene, img, keys, "to_plotter, a dropped triangle")
