"""What PyVista users render, against VTK's own screenshots (offscreen, MSAA off), every device:
colour from data (point and cell scalars, both interpolation modes, three colormaps with clim
and NaN colour, log scale, n_colors, RGB colours, vector magnitude), culling, unlit actors, a
MultiBlock, a mixed scene of surfaces, points, lines and axes, a lazy pipeline read before the
first render.  Pixels more than 2 px from a silhouette: mean |diff| below 0.5/255 and at least
99.9% within 1/255.  Also: every ignored property's warning and info["ignored"], the closed
plotter's message."""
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


CASES = {"point-interp": case_point_interp, "point-vertex": case_point_vertex, "cell-log": case_cell_log,
         "rgb-vectors": case_rgb_and_vectors, "culling-back": case_culling,
         "backface": case_backface, "unlit": case_unlit,
         "no-lights": case_no_lights, "multiblock": case_multiblock, "mixed": case_mixed,
         "lazy-hills": case_lazy_hills, "lazy-hexbeam": case_lazy_hexbeam}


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
