"""Issue 18: tests against an independent truth for the mutants the suite used to miss."""
from __future__ import annotations

import numpy as np
import pytest

import importlib

from clrender import meshes
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

from conftest import assert_finite
from test_reliability import small_scene

render_module = importlib.import_module("clrender.render")  # clrender.render is also the function


def test_chunked_supersample_equals_unchunked(default_renderer, monkeypatch):
    """MAX_VIS_ENTRIES forced down so that 9 samples go in chunks of 2, 2, 2, 2, 1: weights
    2/9 and 1/9.  The unchunked render is the truth (1/len(chunks) weights were off by 0.126)."""
    scene = small_scene()
    whole = default_renderer.render(scene, mode="supersample", samples=9, precision="float64").rgb
    W, H = scene.render.width, scene.render.height
    monkeypatch.setattr(render_module, "MAX_VIS_ENTRIES", 2 * W * H)
    chunked = default_renderer.render(scene, mode="supersample", samples=9, precision="float64").rgb
    assert_finite(chunked)
    assert np.abs(chunked - whole).max() < 1e-6


@pytest.mark.parametrize("mode,samples", [("phong", None), ("footprint", 4), ("supersample", 4)])
def test_a_black_glossy_material_keeps_its_white_highlight(default_renderer, mode, samples):
    """Hand-computed: colour 0, ka 0, ks 0.8, a plane facing a parallel camera and a light along the
    view axis: N.L = N.H = 1, so eq. (1) gives 0 + 0 * kd + 0.8 * 1^n = 0.8 in every channel."""
    scene = Scene(objects=[SceneObject(meshes.plane(size=4.0), Material(color=(0.0, 0.0, 0.0), ka=0.0, kd=0.7,
                                                                       ks=0.8, n=5.0))],
                  lights=[Light(direction=(0.0, 0.0, -1.0))],
                  camera=Camera(position=(0.0, 0.0, 3.0), projection="parallel", parallel_scale=1.0),
                  render=RenderSettings(8, 8), ambient=0.3)
    rgb = default_renderer.render(scene, mode=mode, samples=samples).rgb
    np.testing.assert_allclose(rgb, 0.8, atol=2e-6)


def test_the_adaptive_pilot_at_a_width_not_a_multiple_of_the_lanes(default_renderer):
    """W = 45 (lanes are 8 or 16): tolerance 0 refines everywhere, so the image equals fixed
    footprint sampling; the right edge's partial lane group must be shaded like the rest."""
    scene = small_scene(size=(45, 13))
    fixed = default_renderer.render(scene, mode="footprint", samples=9).rgb
    adaptive = default_renderer.render(scene, mode="footprint", samples=9, adaptive=0.0).rgb
    assert_finite(adaptive)
    np.testing.assert_allclose(adaptive, fixed, atol=1e-6)
    assert (adaptive[:, -1].sum(-1) >= 0).all()


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_point_light_attenuation_hand_computed(default_renderer, precision):
    """One pixel at the plane's centre, a point light 2 above it: N.L = 1 and
    att = 1 / (0.5 + 0.25 * 2 + 0.125 * 2^2) = 1 / 1.5, so the pixel is kd / 1.5 (ka = ks = 0).
    (test_hard_case compared the code with itself: a dropped d^2 passed all its cases.)"""
    scene = Scene(objects=[SceneObject(meshes.plane(size=4.0), Material(ka=0.0, kd=0.7, ks=0.0))],
                  lights=[Light(type="point", position=(0.0, 0.0, 2.0), attenuation=(0.5, 0.25, 0.125))],
                  camera=Camera(position=(0.0, 0.0, 3.0), projection="parallel", parallel_scale=1.0),
                  render=RenderSettings(1, 1))
    rgb = default_renderer.render(scene, mode="phong", precision=precision).rgb
    np.testing.assert_allclose(rgb[0, 0], 0.7 / 1.5, rtol=1e-6)
