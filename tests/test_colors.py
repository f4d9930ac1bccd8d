"""Colour from data (kernels/colors.h) and the material's own colours against the float64
reference (clrender/oracle/), every mode, every device: per-vertex RGB interpolated,
a colour table looked up per sample (nearest texel, clamped), an unlit object, separate
ambient and specular colours.  The crosscheck against VTK's own rendering is
tests/test_vtk_scalars.py."""
from __future__ import annotations

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.scene import Camera, ColorData, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions

from conftest import assert_finite

BACKGROUND = (0.05, 0.1, 0.15)


def _table(width=24):
    """A 2-row table: a ramp with distinct end texels, and a NaN row."""
    t = np.linspace(0.0, 1.0, width)
    row0 = np.stack([t, 1.0 - t, 0.5 + 0.4 * np.sin(6.0 * t)], axis=1)
    row0[0], row0[-1] = (0.0, 0.0, 1.0), (1.0, 1.0, 1.0)
    row1 = np.tile([1.0, 0.0, 0.0], (width, 1))
    return np.stack([row0, row1])


def color_scene(W=112, H=84, projection="perspective"):
    a = meshes.uv_sphere(0.7, 10, 6)
    b = meshes.uv_sphere(0.55, 8, 5)
    b.vertices = b.vertices + np.array([1.25, 0.1, 0.0])
    c = meshes.uv_sphere(0.45, 8, 5)
    c.vertices = c.vertices + np.array([-1.2, -0.1, 0.2])
    va = a.vertices
    rgb = np.clip(0.5 + 0.6 * va / 0.7, 0.0, 1.0)
    u = (b.vertices[:, 2] + 0.7) / 1.4  # some u below 0 and above 1: the end texels
    v = np.where(np.arange(b.n_vertices) % 7 == 3, 1.0, 0.49)  # a few NaN vertices
    uv = np.stack([u * 1.3 - 0.15, v, np.zeros_like(u)], axis=1)
    objs = [SceneObject(a, Material((0.8, 0.4, 0.3), 0.2, 0.7, 0.5, 20.0, specular_color=(0.9, 0.9, 0.2)),
                        "rgb", ColorData("rgb", rgb)),
            SceneObject(b, Material((0.3, 0.3, 0.3), 0.3, 0.6, 0.4, 12.0), "table",
                        ColorData("table", uv, _table())),
            SceneObject(c, Material((0.2, 0.7, 0.4), 0.3, 0.5, 0.6, 10.0, ambient_color=(0.9, 0.1, 0.1),
                                    lighting=False), "unlit")]
    cam = Camera(position=(0.4, -3.6, 1.6), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0),
                 view_angle=40.0, projection=projection, parallel_scale=1.2)
    lights = [Light("directional", direction=(-0.6, 0.5, -0.7)),
              Light("point", position=(2.0, -1.0, 2.5), intensity=0.5, color=(0.7, 0.8, 1.0))]
    return Scene(objects=objs, lights=lights, camera=cam, ambient=0.3, render=RenderSettings(W, H, BACKGROUND))


def away_from_edges(face):
    h, w = face.shape
    pad = np.pad(face, 1, mode="constant", constant_values=-2)
    same = np.ones((h, w), bool)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            same &= pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] == face
    return same & (face >= 0)


_refs: dict = {}

MODES = [("phong", {}), ("gouraud", {}), ("flat", {}), ("quadratic", {}),
         ("footprint", {"samples": 4}), ("supersample", {"samples": 4})]


def interior_errors(renderer, scene, mode, kw, refs, key, min_interior):
    """The kernel's render of ``scene`` (finite) against the oracle's, cached in ``refs`` under
    ``key``: the per-pixel max error over more than ``min_interior`` interior pixels."""
    opts = ShadingOptions(mode=mode, **kw)
    if key not in refs:
        refs[key] = ref.render_reference(scene, opts)
    want = refs[key]
    res = renderer.render(scene, mode=mode, **kw)
    assert_finite(res.rgb)
    interior = away_from_edges(want["face"])
    assert interior.sum() > min_interior
    return np.abs(res.rgb - want["rgb"]).max(axis=-1)[interior]


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
@pytest.mark.parametrize("mode,kw", MODES, ids=[m for m, _ in MODES])
def test_colour_data_matches_the_reference(renderer, mode, kw, projection):
    scene = color_scene(projection=projection)
    err = interior_errors(renderer, scene, mode, kw, _refs, (mode, projection), 500)
    # a table texel boundary may fall either side of a sample in float32: one texel step
    step = np.abs(np.diff(_table()[0], axis=0)).max()
    assert (err <= 1e-4).mean() >= 0.99, f"{mode}: {(err > 1e-4).mean():.3%} off, max {err.max():.2e}"
    assert err.max() <= step + 1e-4, f"{mode}: max error {err.max():.3f}"


def test_the_colours_show(default_renderer):
    """The data changes the image (against the property colours), and every feature is seen:
    the NaN row's red on the table sphere, the unlit sphere's ka Ca + kd C."""
    scene = color_scene()
    plain = Scene(**{**scene.__dict__, "objects": [SceneObject(o.mesh, o.material, o.name) for o in scene.objects]})
    a = default_renderer.render(scene, mode="phong").rgb
    b = default_renderer.render(plain, mode="phong").rgb
    assert np.abs(a - b).max() > 0.3
    want = ref.render_reference(scene, ShadingOptions(mode="phong"))
    unlit = np.asarray(want["face"]) >= scene.objects[0].mesh.n_faces + scene.objects[1].mesh.n_faces
    expected = 0.3 * np.array([0.9, 0.1, 0.1]) + 0.5 * np.array([0.2, 0.7, 0.4])
    np.testing.assert_allclose(a[unlit & away_from_edges(want["face"])], np.broadcast_to(expected, (1, 3))
                               .repeat((unlit & away_from_edges(want["face"])).sum(), 0), atol=1e-5)
    assert (np.abs(a - np.array([1.0, 0.0, 0.0]) * a.max(axis=-1, keepdims=True)).max(axis=-1) < 0.02).any()


@pytest.mark.parametrize("mode,kw", [("phong", {}), ("gouraud", {}), ("footprint", {"samples": 4})])
def test_back_face_material_matches_the_reference(renderer, mode, kw):
    """A wavy plane seen from below shows its back-face material (VTK's backface property)."""
    back = Material((0.9, 0.2, 0.1), 0.3, 0.5, 0.8, 6.0, specular_color=(0.2, 0.9, 0.2))
    obj = SceneObject(meshes.wavy_plane(size=3.0, resolution=6, amplitude=0.1),
                      Material((0.2, 0.5, 0.9), 0.2, 0.7, 0.3, 30.0, backface=back), "plate")
    scene = Scene(objects=[obj], lights=[Light("directional", direction=(0.3, -0.2, 1.0))],
                  camera=Camera(position=(0.4, -1.2, -4.0), focal_point=(0, 0, 0), view_up=(0, 1, 0)),
                  ambient=0.3, render=RenderSettings(80, 60, BACKGROUND))
    want = ref.render_reference(scene, ShadingOptions(mode=mode, **kw))
    res = renderer.render(scene, mode=mode, **kw)
    assert_finite(res.rgb)
    interior = away_from_edges(want["face"])
    assert interior.sum() > 1000
    assert np.abs(res.rgb - want["rgb"]).max(axis=-1)[interior].max() < 1e-4
    front = renderer.render(Scene(**{**scene.__dict__, "objects": [SceneObject(obj.mesh, Material(
        (0.2, 0.5, 0.9), 0.2, 0.7, 0.3, 30.0))]}), mode=mode, **kw).rgb
    assert np.abs(front - res.rgb)[interior].max() > 0.2  # the back material shows
