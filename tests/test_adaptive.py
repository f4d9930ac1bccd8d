"""Adaptive footprint sampling (clrender/adaptive.py, kernels/shade.cl shade_pilot / shade_refine)."""
from __future__ import annotations

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as reference
from clrender.adaptive import PILOT_SAMPLES
from clrender.errors import OptionError
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

from conftest import assert_finite, needs_device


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
    assert adaptive.info["mean_samples"] == 16 + PILOT_SAMPLES  # pilot + the full count everywhere
    assert adaptive.info["refined_mask"].sum() == adaptive.info["covered_pixels"]


@pytest.mark.parametrize("case", ["near_plane", "torus_grazing"])
def test_tolerance_zero_equals_fixed_where_the_loops_mix(renderer, case):
    """Footprints whose rays miss or are clamped take the general loop, the others the projective
    one: a pixel's value must not depend on which pixels share its SIMD lanes, since the refine
    pass packs the listed pixels, not the image's rows (kernels/shade.cl footprint_average)."""
    from pathlib import Path

    from clrender.scene import Scene

    root = Path(__file__).resolve().parent.parent / "datasets"
    path = root / ("hardcases/near_plane.toml" if case == "near_plane" else "bench/torus_grazing.toml")
    scene = Scene.from_file(path).with_size(48, 36)
    fixed = renderer.render(scene, mode="footprint", samples=4)
    adaptive = renderer.render(scene, mode="footprint", samples=4, adaptive=0.0)
    assert_finite(adaptive.rgb)
    assert adaptive.info["refined_fraction"] == 1.0
    assert np.array_equal(adaptive.rgb, fixed.rgb)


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
    for tol in (0.0, 0.02, 0.1, 0.5, 1e9):
        res = renderer.render(scene, mode="footprint", samples=16, adaptive=tol)
        assert_finite(res.rgb)
        means.append(res.info["mean_samples"])
        assert 0.0 <= res.info["refined_fraction"] <= 1.0
        assert res.info["covered_pixels"] > 0.5 * 40 * 40
    assert all(a >= b for a, b in zip(means, means[1:])), means
    assert means[0] == 16 + PILOT_SAMPLES and means[-1] < means[1] < means[0]
    assert means[-1] >= PILOT_SAMPLES  # the pilot is always shaded


def test_smooth_pixels_keep_the_pilot(renderer):
    """A flat plane lit by a directional light, parallel view: the shading is constant, so the
    pilot is exact, nothing is refined at any positive tolerance, and the image equals fixed's."""
    scene = Scene([SceneObject(meshes.plane(size=4.0, resolution=4), Material(n=20))],
                  [Light(direction=(0.2, 0.1, -1.0))],
                  Camera(position=(0, 0, 3), projection="parallel", parallel_scale=1.0),
                  render=RenderSettings(32, 32))
    fixed = renderer.render(scene, mode="footprint", samples=16)
    res = renderer.render(scene, mode="footprint", samples=16, adaptive=1e-4)
    assert res.info["refined_fraction"] == 0.0 and res.info["mean_samples"] == PILOT_SAMPLES
    assert np.abs(res.rgb - fixed.rgb).max() <= 1e-6


def test_pilot_rule_is_exact_for_quadratics():
    """Independent of the kernels: 3 points 120 degrees apart at the reference pilot's radius
    (which the kernels match, test_pilot_matches_the_float64_reference) about the centre of the
    unit pixel square, at any rotation, average every quadratic exactly (the square's mean of
    x^2 and y^2 is 1/12, of xy 0); and so do 3 points at its ellipse radius on the disk of radius
    r = 1/sqrt(pi) (mean r^2/4).  A cubic odd along the rule's mirror axis is exact too."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        c = rng.normal(size=6)  # 1, x, y, x^2, xy, y^2
        f = lambda x, y: c[0] + c[1] * x + c[2] * y + c[3] * x * x + c[4] * x * y + c[5] * y * y
        rot = rng.uniform(0, 2 * np.pi)
        a = rot + np.radians([0.0, 120.0, -120.0])
        square_mean = c[0] + (c[3] + c[5]) / 12.0
        rq = reference.PILOT_RADII["quad"]
        assert np.isclose(f(rq * np.cos(a), rq * np.sin(a)).mean(), square_mean)
        r = 1.0 / np.sqrt(np.pi)
        disk_mean = c[0] + (c[3] + c[5]) * r * r / 4.0
        rho = reference.PILOT_RADII["ellipse"]
        assert np.isclose(f(rho * np.cos(a), rho * np.sin(a)).mean(), disk_mean)
    a = np.radians([0.0, 120.0, -120.0])  # the mirror axis along x: y and y^3 integrate to 0
    assert np.isclose((np.sin(a) ** 3).sum(), 0.0) and np.isclose((np.cos(a) ** 2 * np.sin(a)).sum(), 0.0)


@pytest.mark.parametrize("footprint", ["quad", "ellipse"])
def test_pilot_matches_the_float64_reference(default_renderer, footprint):
    """The pixels the pilot keeps hold clrender.oracle.footprint_pilot's mean of its 3 points
    (float64 kernels: 1e-9), and only pixels whose whole footprint eq. (3) accepts, by the
    reference's exact test at the footprint's corners, are kept; the kernel's bound for that
    refines at most a tenth more than the exact test would (4% here)."""
    scene = wavy(40).with_shading(footprint=footprint, precision="float64")
    res = default_renderer.render(scene, mode="footprint", samples=16, adaptive=1e9)
    ref = reference.footprint_pilot(scene.with_shading(mode="footprint"))
    assert_finite(res.rgb)
    covered = ref["face"] >= 0
    kept = covered & ~res.info["refined_mask"]
    assert not np.any(kept & ~ref["contained"])
    assert kept.sum() >= 0.9 * ref["contained"].sum() > 0.25 * covered.sum()
    err = np.abs(res.rgb_native.astype(float) - ref["rgb"])[kept]
    assert err.max() <= 1e-9, err.max()


def test_error_close_to_fixed_16(default_renderer):
    """Against footprint sampling with 256 samples, adaptive at a moderate tolerance is as
    accurate as fixed 16 (within 5%) with fewer samples, pilot included; refining only where
    the pilot is rejected (an infinite tolerance) is measurably worse: the criterion matters."""
    scene = wavy(64)
    ref = default_renderer.render(scene, mode="footprint", samples=256).rgb
    err = lambda **kw: rmse(default_renderer.render(scene, mode="footprint", **kw).rgb, ref)
    adaptive = default_renderer.render(scene, mode="footprint", samples=16, adaptive=0.05)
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


@needs_device
def test_cli_flag(tmp_path):
    from clrender.cli.main import main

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
