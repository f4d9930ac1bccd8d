"""Adaptive footprint sampling (clrender/adaptive.py, kernels/shade.cl shade_pilot / shade_refine)."""
from __future__ import annotations

import numpy as np
import pytest

from clrender import meshes
from clrender.errors import OptionError
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

from conftest import assert_finite


def wavy(size=48, n=80.0) -> Scene:
    """A wavy plane seen obliquely: smooth shading near the eye, sub-pixel ripples far away."""
    mesh = meshes.wavy_plane(size=8.0, resolution=64, amplitude=0.05, frequency=8.0)
    return Scene([SceneObject(mesh, Material(color=(0.8, 0.5, 0.3), ka=0.2, kd=0.6, ks=0.6, n=n), "wavy")],
                 [Light(direction=(0.0, -1.0, -0.6))],  # the sun ahead: the highlight in view
                 Camera(position=(0.0, -4.5, 1.6), focal_point=(0.0, 0.5, 0.0), view_up=(0, 0, 1),
                        view_angle=45.0),
                 render=RenderSettings(size, size))


def rmse(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, float) - b) ** 2)))


@pytest.mark.parametrize("footprint", ["quad", "ellipse"])
def test_tolerance_zero_equals_fixed_sampling(renderer, footprint):
    scene = wavy(40).with_shading(footprint=footprint)
    fixed = renderer.render(scene, mode="footprint", samples=16)
    adaptive = renderer.render(scene, mode="footprint", samples=16, adaptive=0.0)
    assert_finite(adaptive.rgb)
    assert np.array_equal(adaptive.rgb, fixed.rgb)
    assert adaptive.info["refined_fraction"] == 1.0
    assert adaptive.info["mean_samples"] == 16 + 5  # pilot + the full count everywhere


def test_tolerance_zero_equals_fixed_float64_and_generic(default_renderer):
    scene = wavy(24).with_shading(precision="float64")
    for specialize in (True, False):
        fixed = default_renderer.render(scene, mode="footprint", samples=9, specialize=specialize)
        adaptive = default_renderer.render(scene, mode="footprint", samples=9, adaptive=0.0,
                                           specialize=specialize)
        assert np.array_equal(adaptive.rgb_native, fixed.rgb_native)


def test_mean_samples_fall_with_the_tolerance(renderer):
    scene = wavy(40)
    means = []
    for tol in (0.0, 0.002, 0.02, 0.2, 1e9):
        res = renderer.render(scene, mode="footprint", samples=16, adaptive=tol)
        assert_finite(res.rgb)
        means.append(res.info["mean_samples"])
        assert 0.0 <= res.info["refined_fraction"] <= 1.0
        assert res.info["covered_pixels"] > 0.5 * 40 * 40
    assert all(a >= b for a, b in zip(means, means[1:])), means
    assert means[0] == 21 and means[-1] < means[1] < means[0]
    assert means[-1] >= 5  # the pilot is always shaded


def test_smooth_pixels_keep_the_pilot(renderer):
    """A flat plane lit by a directional light, parallel view: the shading is constant, so the
    pilot is exact, nothing is refined at any positive tolerance, and the image equals fixed's."""
    scene = Scene([SceneObject(meshes.plane(size=4.0, resolution=4), Material(n=20))],
                  [Light(direction=(0.2, 0.1, -1.0))],
                  Camera(position=(0, 0, 3), projection="parallel", parallel_scale=1.0),
                  render=RenderSettings(32, 32))
    fixed = renderer.render(scene, mode="footprint", samples=16)
    res = renderer.render(scene, mode="footprint", samples=16, adaptive=1e-4)
    assert res.info["refined_fraction"] == 0.0 and res.info["mean_samples"] == 5
    assert np.abs(res.rgb - fixed.rgb).max() <= 1e-6


def test_error_close_to_fixed_16(default_renderer):
    """Against footprint sampling with 256 samples, adaptive at a moderate tolerance is as
    accurate as fixed 16 (within 5%) with fewer samples, pilot included; refining only where
    the pilot is rejected (an infinite tolerance) is measurably worse: the criterion matters."""
    scene = wavy(64)
    ref = default_renderer.render(scene, mode="footprint", samples=256).rgb
    err = lambda **kw: rmse(default_renderer.render(scene, mode="footprint", **kw).rgb, ref)
    adaptive = default_renderer.render(scene, mode="footprint", samples=16, adaptive=0.02)
    e_fixed, e_one = err(samples=16), err(samples=1)
    e_adaptive, e_pilot_only = rmse(adaptive.rgb, ref), err(samples=16, adaptive=1e9)
    assert e_fixed < 0.5 * e_one  # a scene where the footprint's samples matter
    assert e_adaptive <= 1.05 * e_fixed, (e_adaptive, e_fixed)
    assert e_pilot_only > 1.03 * e_fixed, (e_pilot_only, e_fixed)
    assert adaptive.info["mean_samples"] < 16


def test_region_matches_the_whole_image(default_renderer):
    scene = wavy(40)
    whole = default_renderer.render(scene, mode="footprint", samples=16, adaptive=0.004)
    part = default_renderer.render(scene, mode="footprint", samples=16, adaptive=0.004, region=(8, 20, 24, 12))
    assert np.array_equal(part.rgb, whole.rgb[20:32, 8:32])


@pytest.mark.parametrize("tol", [-0.1, float("nan"), float("inf"), "big"])
def test_bad_tolerance_is_an_option_error(default_renderer, tol):
    with pytest.raises(OptionError, match="--adaptive"):
        default_renderer.render(wavy(8), mode="footprint", samples=4, adaptive=tol)


def test_adaptive_needs_footprint_mode(default_renderer):
    with pytest.raises(OptionError, match="footprint"):
        default_renderer.render(wavy(8), mode="supersample", samples=4, adaptive=0.01)


def test_cli_flag(tmp_path):
    from clrender.cli import main

    path = tmp_path / "w.toml"
    path.write_text('[render]\nwidth = 24\nheight = 16\n[camera]\nposition = [0.0, -4.0, 2.0]\n'
                    'view_up = [0.0, 0.0, 1.0]\n[[object]]\nmesh = "wavy_plane"\n'
                    'params = { size = 6.0, resolution = 16 }\n')
    out = tmp_path / "o.npy"
    assert main(["render", str(path), "--mode", "footprint", "--samples", "16", "--adaptive", "0.01",
                 "-o", str(out)]) == 0
    img = np.load(out)
    assert img.shape == (16, 24, 3)
    assert_finite(img)
    assert main(["render", str(path), "--mode", "phong", "--adaptive", "0.01", "-o", str(tmp_path / "x.npy")]) == 2
    assert not (tmp_path / "x.npy").exists()
