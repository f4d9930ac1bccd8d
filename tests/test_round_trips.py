"""Round trips between PyVista and clrender (issue 16): camera-relative light kits through
to_plotter, Scene.to_file, and scene files without [camera] framed as VTK's ResetCamera."""
from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from conftest import assert_finite

pv = pytest.importorskip("pyvista")

from clrender import Scene  # noqa: E402
from clrender.output import to_uint8  # noqa: E402
from clrender.plotter.convert import camera_from_vtk, from_plotter, to_plotter  # noqa: E402
from test_vtk_crosscheck import SIZE, _plotter, compared_pixels, object_ids, pytestmark  # noqa: E402,F401


def _agree(renderer, scene, vtk_img):
    """(mean |diff| in 1/255, share within 1/255) of clrender phong against VTK on interior pixels."""
    result = renderer.render(scene, mode="phong")
    assert_finite(result.rgb)
    mask = compared_pixels(object_ids(renderer, scene), vtk_img, scene.render.background)
    assert mask.sum() > 0.2 * SIZE * SIZE
    d = np.abs(to_uint8(result.rgb).astype(int) - vtk_img[..., :3].astype(int))[mask]
    return d.mean(), (d.max(axis=1) <= 1).mean()


def _kit_scene():
    p = _plotter()  # PyVista's light kit: camera lights
    p.add_mesh(pv.Sphere(radius=0.8, theta_resolution=24, phi_resolution=16), color=(0.9, 0.6, 0.3),
               smooth_shading=True, ambient=0.1, diffuse=0.8, specular=0.6, specular_power=20, name="ball")
    p.render()
    scene = from_plotter(p)
    p.close()
    return scene


def test_light_kit_stays_camera_relative_through_to_plotter(renderer):
    """from_plotter keeps the light kit's camera lights; to_plotter gives them back as camera lights,
    so an orbit of the new plotter matches clrender's render of the orbited scene (before: 14.5/255)."""
    scene = _kit_scene()
    kit = [light for light in scene.lights if light.camera_light]
    assert len(kit) >= 3
    p = to_plotter(scene, off_screen=True)
    lights = [p.renderer.GetLights().GetItemAsObject(k) for k in range(p.renderer.GetLights().GetNumberOfItems())]
    assert sum(light.LightTypeIsCameraLight() for light in lights) == len(kit)
    cam = p.renderer.GetActiveCamera()
    cam.Azimuth(70.0)
    cam.Elevation(35.0)
    cam.OrthogonalizeViewUp()
    p.render()
    img = p.screenshot(return_img=True)
    orbited = replace(scene, camera=camera_from_vtk(cam, 1.0))
    p.close()
    mean, within = _agree(renderer, orbited, img)
    assert mean < 0.5 and within >= 0.999, (mean, within)
    # the same orbit with the lights frozen in the world (what to_plotter did before) is far off
    frozen = replace(orbited, lights=[replace(light, camera_light=False, direction=tuple(d), position=tuple(q))
                                      for light, d, q in _world(scene)])
    assert _agree(renderer, frozen, img)[0] > 2.0


def _world(scene):
    from clrender.scene import world_lights

    return [(light, w.direction, w.position) for light, w in zip(scene.lights, world_lights(scene))]


def test_to_file_runs_from_the_cli(default_renderer, tmp_path, capsys):
    """A scene built in PyVista, written by Scene.to_file (TOML + its meshes as .vtp), renders from
    the CLI as the scene itself does; materials, names and camera lights come back."""
    from clrender.cli.main import main

    scene = _kit_scene().with_shading(mode="phong")
    path = scene.to_file(tmp_path / "kit.toml")
    assert path.is_file() and (tmp_path / "kit.1.vtp").is_file()
    back = Scene.from_file(path)
    assert [o.name for o in back.objects] == [o.name for o in scene.objects] == ["ball"]
    assert back.objects[0].material == scene.objects[0].material
    assert back.lights == scene.lights and back.lighting_model == "vtk" and back.camera == scene.camera
    out = tmp_path / "kit.npy"
    assert main(["render", str(path), "-o", str(out), "--device", str(default_renderer.device_index)]) == 0, \
        capsys.readouterr().err
    direct = default_renderer.render(scene).rgb
    assert_finite(direct)
    assert np.abs(np.load(out) - direct).max() <= 1.0 / 255.0
    # a path that is not a scene file is refused in one line, nothing written
    from clrender.errors import SceneError

    with pytest.raises(SceneError, match=r"no\.vtp: a scene file must end in \.toml"):
        scene.to_file(tmp_path / "no.vtp")
    assert not (tmp_path / "no.vtp").exists()


def test_toml_plotter_scene_keeps_specular_colours_and_names(tmp_path):
    """TOML -> to_plotter -> from_plotter: the clrender model's white specular becomes an explicit
    specular colour, names and the back-face material come back, camera lights stay camera lights."""
    path = tmp_path / "s.toml"
    path.write_text("""
[camera]
position = [0.0, 0.5, 4.0]
[[light]]
type = "directional"
direction = [-1.0, -1.0, -1.0]
camera_light = true
[[object]]
name = "red ball"
mesh = "uv_sphere"
params = { segments = 12, rings = 6 }
material = { color = [0.9, 0.1, 0.1], ks = 0.7, n = 25, culling = "front", backface = { color = [0.1, 0.2, 0.9] } }
[[object]]
name = "green ball"
mesh = "uv_sphere"
params = { radius = 0.5, segments = 12, rings = 6 }
material = { color = [0.1, 0.8, 0.2], specular_color = [0.5, 0.5, 1.0], ambient_color = [0.2, 0.2, 0.2] }
""")
    scene = Scene.from_file(path)
    assert scene.lights[0].camera_light
    p = to_plotter(scene, off_screen=True)
    back = from_plotter(p)
    p.close()
    assert [o.name for o in back.objects] == ["red ball", "green ball"]
    red, green = (o.material for o in back.objects)
    assert red.specular_color == (1.0, 1.0, 1.0) and red.culling == "front"
    assert red.backface is not None and red.backface.color == (0.1, 0.2, 0.9)
    assert green.specular_color == (0.5, 0.5, 1.0) and green.ambient_color == (0.2, 0.2, 0.2)
    assert [light.camera_light for light in back.lights] == [True]
    np.testing.assert_allclose(back.lights[0].direction, np.array([-1.0, -1.0, -1.0]) / np.sqrt(3.0), atol=1e-9)


def test_scene_file_without_camera_frames_like_vtk_reset_camera(default_renderer, tmp_path):
    """No [camera]: VTK's ResetCamera framing (centre of the bounds, bounding-sphere distance, along
    +z, view-up +y): the same camera as a VTK plotter's reset_camera(), the whole mesh in view, and
    the same pixels covered."""
    mesh = pv.Sphere(radius=1.5, center=(3.0, -2.0, 1.0), theta_resolution=24, phi_resolution=16)
    mesh = mesh.compute_normals()
    mesh.save(str(tmp_path / "ball.vtp"))
    for W, H in ((SIZE, SIZE), (SIZE // 2, SIZE)):
        (tmp_path / "s.toml").write_text(f'[render]\nwidth = {W}\nheight = {H}\n'
                                         '[[object]]\nmesh = "ball.vtp"\n')
        scene = Scene.from_file(tmp_path / "s.toml")
        p = pv.Plotter(off_screen=True, window_size=(W, H))
        p.disable_anti_aliasing()
        p.add_mesh(mesh, smooth_shading=True)
        cam = p.renderer.GetActiveCamera()
        cam.SetPosition(0.0, 0.0, 1.0), cam.SetFocalPoint(0.0, 0.0, 0.0), cam.SetViewUp(0.0, 1.0, 0.0)
        p.renderer.ResetCamera()  # VTK's own (PyVista's first render would place its isometric view)
        p.renderer.camera_set = True
        p.render()
        img = p.screenshot(return_img=True)
        vtk_cam = camera_from_vtk(p.renderer.GetActiveCamera(), W / H)
        p.close()
        np.testing.assert_allclose(scene.camera.position, vtk_cam.position, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(scene.camera.focal_point, vtk_cam.focal_point, atol=1e-9)
        np.testing.assert_allclose(scene.camera.view_up, vtk_cam.view_up, atol=1e-9)
        assert scene.camera.view_angle == vtk_cam.view_angle == 30.0
        ids = object_ids(default_renderer, scene)
        covered = ids > 0
        assert covered.mean() > 0.1 and not covered[[0, -1], :].any() and not covered[:, [0, -1]].any()
        bg = img[0, 0, :3]
        vtk_cov = ~np.all(img[..., :3] == bg, axis=2)
        edge = compared_pixels(ids, img, np.asarray(bg) / 255.0)
        far = edge | ~covered & ~_near(covered)
        assert np.array_equal(vtk_cov[far], covered[far])


def _near(mask, r=2):
    from test_vtk_crosscheck import dilate

    return dilate(mask, r) & dilate(~mask, r)


# ---------------------------------------------------------------- colour from data through to_file

COLOUR_CASES = {"point-interp": "table", "point-vertex": "rgb", "cell-log": "rgb", "cell-vertex-mode": "rgb",
                "rgb-vectors": "rgb", "categories-component": "table"}
"""test_vtk_scalars' plotters: point scalars mapped per sample (a colour texture) and per vertex, cell
scalars in both interpolation modes, rgb=True beside a vector's magnitude, categories beside a component."""


@pytest.fixture(scope="module")
def coloured_scenes():
    import test_vtk_scalars as cases

    out = {}
    for name in COLOUR_CASES:
        p = cases.CASES[name]()
        p.render()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the cases' own warnings are test_vtk_scalars' business
            out[name] = from_plotter(p).with_size(80, 60)
        p.close()
    return out


@pytest.mark.parametrize("case", list(COLOUR_CASES))
def test_to_file_keeps_colour_data(renderer, coloured_scenes, tmp_path, case):
    """plotter -> Scene -> to_file -> from_file renders what the Scene renders, every colour kind:
    the ColorData (colour texture and coordinates, or colours per point or per cell) is stored in the
    .vtp and comes back bit for bit; without it the render would be far off."""
    scene = coloured_scenes[case]
    kinds = [o.colors.kind for o in scene.objects]
    assert COLOUR_CASES[case] in kinds
    path = scene.to_file(tmp_path / "c.toml")
    text = path.read_text()
    assert text.count("color_data = ") == len(scene.objects), text
    back = Scene.from_file(path)
    for mine, theirs in zip(back.objects, scene.objects):
        assert mine.colors.kind == theirs.colors.kind and mine.name == theirs.name
        assert np.array_equal(mine.colors.values, theirs.colors.values)
        if theirs.colors.table is not None:
            assert np.array_equal(mine.colors.table, theirs.colors.table)
    direct = renderer.render(scene, mode="phong").rgb
    again = renderer.render(back, mode="phong").rgb
    assert_finite(direct)
    assert_finite(again)
    assert np.array_equal(again, direct), np.abs(again - direct).max()  # the same inputs, bit for bit
    plain = replace(scene, objects=[replace(o, colors=None) for o in scene.objects])
    assert np.abs(renderer.render(plain, mode="phong").rgb - direct).mean() > 10.0 / 255.0  # the colours matter


def test_to_file_writes_back_the_scalars_keys(default_renderer, tmp_path):
    """A scene file that colours by its mesh file's scalars is written back with the same keys (the
    mesh file referenced, not copied) and renders the same."""
    import test_vtk_scalars as cases

    data = tmp_path / "data"
    data.mkdir()
    s = cases._nan_sphere()
    s.save(str(data / "ball.vtp"))
    src = data / "a.toml"
    src.write_text('[[object]]\nmesh = "ball.vtp"\nscalars = "height"\ncmap = "coolwarm"\nclim = [-0.5, 0.6]\n'
                   'nan_color = "magenta"\n[render]\nwidth = 48\nheight = 40\n')
    scene = Scene.from_file(src)
    path = scene.to_file(tmp_path / "b.toml")
    text = path.read_text()
    assert 'mesh = "data/ball.vtp"' in text and 'scalars = "height"' in text and 'nan_color = "magenta"' in text
    assert not list(tmp_path.glob("b.*.vtp"))
    back = Scene.from_file(path)
    assert np.array_equal(back.objects[0].colors.values, scene.objects[0].colors.values)
    direct, again = (default_renderer.render(x).rgb for x in (scene, back))
    assert_finite(direct)
    assert np.array_equal(direct, again)


@pytest.mark.parametrize("case", ["point-vertex", "cell-log"])
def test_to_plotter_shows_rgb_colour_data(renderer, coloured_scenes, case):
    """to_plotter gives VTK colours per point or per cell (kind "rgb") as uint8 RGB scalars: VTK's
    screenshot of it equals clrender's render of the scene (mean < 0.5/255, 99.9% within 1/255)."""
    scene = coloured_scenes[case]
    p = to_plotter(scene, off_screen=True)
    p.render()
    img = p.screenshot(return_img=True)
    p.close()
    result = renderer.render(scene, mode="phong")
    assert_finite(result.rgb)
    mask = compared_pixels(object_ids(renderer, scene), img, scene.render.background)
    assert mask.sum() > 0.15 * scene.render.width * scene.render.height
    d = np.abs(to_uint8(result.rgb).astype(int) - img[..., :3].astype(int))[mask]
    assert d.mean() < 0.5 and (d.max(axis=1) <= 1).mean() >= 0.999, (d.mean(), (d.max(axis=1) <= 1).mean())


def test_to_plotter_warns_about_a_colour_texture(coloured_scenes):
    from clrender.plotter.convert import PlotterWarning

    with pytest.warns(PlotterWarning, match="colour texture .* which to_plotter does not give VTK"):
        to_plotter(coloured_scenes["point-interp"], off_screen=True).close()
