"""`clrender compare`: the labelled grid for every scene under datasets/ (whatever *.toml are
there, at a small --size), and its panels checked against direct renders."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import DEVICES, assert_finite, NO_DEVICE

pv = pytest.importorskip("pyvista")

from clrender.cli.main import main  # noqa: E402

DATASETS = Path(__file__).resolve().parent.parent / "datasets"
SIZE = (48, 40)

SCENE = """
[render]
width = 256
height = 256
background = [0.2, 0.4, 0.6]
[camera]
position = [0.3, 0.6, 3.5]
focal_point = [0.0, 0.0, 0.0]
view_angle = 40.0
[[light]]
type = "directional"
direction = [-1.0, -0.5, -1.0]
[[light]]
type = "headlight"
intensity = 0.4
[[object]]
mesh = "uv_sphere"
params = { radius = 1.0, segments = 12, rings = 6 }
material = { color = [1.0, 0.6, 0.2], ka = 0.2, kd = 0.7, ks = 0.5, n = 30 }
"""


def _vtk_works() -> bool:
    try:
        p = pv.Plotter(off_screen=True, window_size=(16, 16))
        p.add_mesh(pv.Sphere())
        ok = p.screenshot(return_img=True) is not None
        p.close()
        return ok
    except Exception:
        return False


pytestmark = [pytest.mark.skipif(not _vtk_works(), reason="VTK cannot render offscreen here"),
              pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)]


@pytest.fixture(scope="module")
def own_scene(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scene") / "sphere.toml"
    path.write_text(SCENE)
    return path


def _scenes():
    found = sorted(DATASETS.rglob("*.toml")) if DATASETS.is_dir() else []
    ids = [str(p.relative_to(DATASETS).with_suffix("")) for p in found]
    return [pytest.param(p, id=i) for p, i in zip(found, ids)] + [pytest.param(None, id="test-sphere")]


@pytest.mark.parametrize("scene_path", _scenes())
def test_compare_writes_the_grid(scene_path, own_scene, tmp_path, capsys):
    from PIL import Image

    path = scene_path or own_scene
    out = tmp_path / "grid.png"
    code = main(["compare", str(path), "-o", str(out), "--size", f"{SIZE[0]}x{SIZE[1]}",
                 "--reference-samples", "4"])
    printed = capsys.readouterr()
    assert code == 0, printed.err
    grid = np.asarray(Image.open(out).convert("RGB"))
    assert grid.shape[0] > SIZE[1] and grid.shape[1] >= 5 * SIZE[0]
    assert grid.std() > 5.0  # not blank
    for title in ("VTK Gouraud (genuine)", "VTK Phong", "clrender phong", "clrender "):
        assert title in printed.out
    assert "VTK model (R.V)" in printed.out and "clrender model" not in printed.out
    assert "ms" in printed.out and not list(tmp_path.glob(".*.part"))


def test_panels_agree_with_direct_renders(own_scene, default_renderer):
    """The clrender panel is the direct render; VTK's camera (to_plotter) sees what clrender sees."""
    from clrender import Scene
    from clrender.plotter.compare import compare_panels, compose
    from clrender.output import to_uint8

    scene = Scene.from_file(own_scene).with_size(*SIZE)
    panels = compare_panels(scene, default_renderer.device_index, diff="vtk", lighting="clrender")
    assert [p.title for p in panels][:3] == ["VTK Gouraud (genuine)", "VTK Phong", "clrender phong"]
    assert all(p.image.shape == (SIZE[1], SIZE[0], 3) and p.ms is not None and p.ms >= 0 for p in panels)
    direct = default_renderer.render(scene, mode="phong")
    assert_finite(direct.rgb)
    np.testing.assert_array_equal(panels[2].image, to_uint8(direct.rgb))
    bg = to_uint8(np.asarray(scene.render.background))
    covered = {p.title: ~np.all(p.image == bg, axis=2) for p in panels[:3]}
    mine = covered["clrender phong"]
    # away from the silhouette (2 px) VTK covers exactly the same pixels
    near = np.zeros_like(mine)
    for dy in range(-2, 3):
        for dx in range(-2, 3):
            near |= np.roll(np.roll(mine, dy, 0), dx, 1) != mine
    for title in ("VTK Gouraud (genuine)", "VTK Phong"):
        assert np.array_equal(covered[title][~near], mine[~near]), title
    # the independent expectation of the VTK Phong panel: clrender in VTK's lighting model, which
    # tests/test_vtk_crosscheck.py holds to VTK within 0.5/255.  Without the specular term (whose
    # mapping by to_plotter differs in the highlight: measured 5% of pixels, up to 98/255, noted in
    # issue 18) the panel must match it; a vertically flipped panel measured 19.8/255 mean, 1.5% within 1/255.
    from dataclasses import replace

    interior = ~near & mine
    assert interior.sum() > 0.2 * interior.size
    matte = replace(scene, objects=[replace(o, material=replace(o.material, ks=0.0)) for o in scene.objects])
    vtk_panel = compare_panels(matte, default_renderer.device_index, diff="vtk")[1].image
    vtk_model = to_uint8(default_renderer.render(replace(matte, lighting_model="vtk"), mode="phong").rgb)
    d = np.abs(vtk_panel.astype(int) - vtk_model.astype(int)).max(axis=-1)[interior]
    assert d.mean() < 0.5 and (d <= 1).mean() >= 0.99, (d.mean(), (d <= 1).mean())
    # and the model difference (Blinn vs VTK's R.V) is visible in the panels
    diff = np.abs(panels[1].image.astype(int) - panels[2].image.astype(int))[interior]
    assert diff.mean() > 1.0
    assert compose(panels).shape[1] >= 5 * SIZE[0]


def _interior(covered: np.ndarray, margin: int = 2) -> np.ndarray:
    """Covered pixels at least ``margin`` pixels from the silhouette."""
    near = np.zeros_like(covered)
    for dy in range(-margin, margin + 1):
        for dx in range(-margin, margin + 1):
            near |= np.roll(np.roll(covered, dy, 0), dx, 1) != covered
    return covered & ~near


@pytest.mark.parametrize("size", [SIZE, (96, 80)])
def test_like_against_like_by_default(own_scene, default_renderer, size):
    """By default clrender's panels light with the VTK panels' model (R.V, VTK_LIGHTING): VTK Phong and
    clrender phong then agree on interior pixels within the cross-check's bound (mean < 0.5/255, 99.9%
    within 1/255); in clrender's model (Blinn) they do not.  Each caption names its model."""
    from clrender import Scene
    from clrender.output import to_uint8
    from clrender.plotter.compare import compare_panels, with_lighting

    scene = Scene.from_file(own_scene).with_size(*size)
    assert scene.lighting_model == "clrender"
    bg = to_uint8(np.asarray(scene.render.background))
    stats = {}
    for lighting in ("vtk", "clrender"):
        panels = compare_panels(scene, default_renderer.device_index, diff="vtk", lighting=lighting)
        vtk, mine = panels[1].image.astype(int), panels[2].image.astype(int)
        inside = _interior(~np.all(panels[2].image == bg, axis=2))
        assert inside.sum() > 200
        d = np.abs(vtk - mine).max(axis=2)[inside]
        stats[lighting] = (d.mean(), (d <= 1).mean())
        assert "VTK model (R.V)" in panels[0].caption() and "VTK model (R.V)" in panels[1].caption()
        expected = "VTK model (R.V)" if lighting == "vtk" else "clrender model (Blinn N.H)"
        assert expected in panels[2].caption() and expected in panels[3].caption()
        # the clrender panel is a direct render of the scene in that model
        direct = default_renderer.render(with_lighting(scene, lighting), mode="phong")
        assert_finite(direct.rgb)
        np.testing.assert_array_equal(panels[2].image, to_uint8(direct.rgb))
    assert stats["vtk"][0] < 0.5 and stats["vtk"][1] >= 0.999, stats
    assert stats["clrender"][0] > 2.0, stats  # Blinn's N.H against VTK's R.V: the highlight differs


def test_with_lighting_keeps_the_look_in_vtk():
    """The VTK model keeps a clrender scene's white specular (and a back face's); a VTK scene taken to
    the clrender model keeps VTK's tinted specular; the VTK panels' lighting is unchanged."""
    from clrender import Light, Material, Scene, SceneObject, meshes
    from clrender.plotter.compare import with_lighting
    from clrender.plotter.gouraud import corner_colors

    m = Material(color=(0.9, 0.3, 0.1), ks=0.8, n=12, backface=Material(color=(0.1, 0.2, 0.9)))
    scene = Scene(objects=[SceneObject(meshes.uv_sphere(segments=8, rings=4), m, name="ball")],
                  lights=[Light(direction=(-1.0, -1.0, -1.0))])
    vtk = with_lighting(scene, "vtk")
    assert vtk.lighting_model == "vtk" and vtk.objects[0].name == "ball"
    assert vtk.objects[0].material.specular_color == (1.0, 1.0, 1.0)
    assert vtk.objects[0].material.backface.specular_color == (1.0, 1.0, 1.0)
    np.testing.assert_allclose(corner_colors(vtk, vtk.objects[0]), corner_colors(scene, scene.objects[0]))
    back = with_lighting(replace_model(scene, "vtk"), "clrender", specular="phong")
    assert back.lighting_model == "clrender" and back.shading.specular == "phong"
    assert back.objects[0].material.specular_color == m.color
    assert with_lighting(vtk, "vtk") is vtk


def replace_model(scene, model):
    from dataclasses import replace

    return replace(scene, lighting_model=model)


def test_compare_user_errors_write_nothing(own_scene, tmp_path, capsys):
    bad = tmp_path / "grid.jpg"
    assert main(["compare", str(own_scene), "-o", str(bad)]) == 2
    assert "grid.jpg" in capsys.readouterr().err and not bad.exists()
    out = tmp_path / "grid.png"
    assert main(["compare", str(own_scene), "-o", str(out), "--diff", "nope"]) == 2
    assert "--diff" in capsys.readouterr().err and not out.exists()
    assert main(["compare", str(tmp_path / "missing.toml"), "-o", str(out)]) == 2
    assert not out.exists()
    capsys.readouterr()
    assert main(["compare", str(own_scene), "-o", str(out), "--lighting", "blinn"]) == 2
    err = capsys.readouterr().err
    assert "--lighting 'blinn'" in err and "clrender, vtk" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_quickstart_compares_like_against_like(default_renderer):
    """The README's quick start (datasets/quickstart.toml): VTK Phong and clrender phong agree on
    interior pixels (its exponent is one VTK can show), while Gouraud loses the small highlight."""
    from clrender import Scene
    from clrender.output import to_uint8
    from clrender.plotter.compare import compare_panels

    scene = Scene.from_file(DATASETS / "quickstart.toml").with_size(96, 96)
    panels = compare_panels(scene, default_renderer.device_index, diff="vtk")
    bg = to_uint8(np.asarray(scene.render.background))
    inside = _interior(~np.all(panels[2].image == bg, axis=2))
    d = np.abs(panels[1].image.astype(int) - panels[2].image.astype(int)).max(axis=2)[inside]
    assert inside.sum() > 1000 and d.mean() < 0.5 and (d <= 1).mean() >= 0.999, (d.mean(), (d <= 1).mean())
    # the highlight: VTK Phong's brightest interior pixel far above genuine Gouraud's
    peak = {k: panels[k].image.astype(int).sum(axis=2)[inside].max() for k in (0, 1)}
    assert peak[1] - peak[0] > 100, peak


def test_vtk_clamped_exponent_is_warned():
    """VTK clamps the specular exponent at 128: to_plotter says so, naming the object."""
    from clrender import Material, Scene, SceneObject, meshes
    from clrender.plotter.convert import PlotterWarning, to_plotter

    scene = Scene(objects=[SceneObject(meshes.uv_sphere(segments=8, rings=4), Material(n=3000), name="shiny")])
    with pytest.warns(PlotterWarning, match=r"shiny: VTK clamps the specular exponent n = 3000 to 128"):
        pl = to_plotter(scene, off_screen=True)
    assert pl.renderer.GetActors().GetItemAsObject(0).GetProperty().GetSpecularPower() == 128.0
    pl.close()


def test_heatmap_scale_floor_is_one_step_of_255():
    """Hand-made images: the colour scale is the 99.5th percentile of |a - b| but never below 1/255,
    so differences under one 8-bit step are not stretched to the top of the colour map."""
    from matplotlib import colormaps

    from clrender.plotter.compare import heatmap

    magma = lambda x: np.round(np.asarray(colormaps["magma"](x))[:3] * 255.0).astype(np.uint8)
    a = np.full((20, 20, 3), 0.5)
    b = a.copy()
    img, stats = heatmap(a, b)  # equal: the floor, everything at the bottom of the map
    assert stats["scale"] == 1.0 / 255.0 and stats["max"] == 0.0
    assert (img == magma(0.0)).all()
    b[3, 4, 1] += 0.3 / 255.0  # one pixel, 0.3 of a step: the percentile (0) is below the floor
    img, stats = heatmap(a, b)
    assert stats["scale"] == 1.0 / 255.0
    np.testing.assert_array_equal(img[3, 4], magma(0.3))  # 0.3 of the map (no floor: its top)
    assert not np.array_equal(magma(0.3), magma(1.0))
    assert (np.delete(img.reshape(-1, 3), 3 * 20 + 4, axis=0) == magma(0.0)).all()
    b = a + 0.2  # above the floor: the scale is the percentile itself, 0.2
    b[0, 0] = a[0, 0] + 0.06
    img, stats = heatmap(a, b)
    assert np.isclose(stats["scale"], 0.2, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(img[0, 0], magma(0.3))
    np.testing.assert_array_equal(img[5, 5], magma(1.0))
