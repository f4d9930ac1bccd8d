"""The benchmark's references (clrender/bench/ground_truth.py): cross-checked against the kernels, the
numpy oracle of clrender/oracle/ and the analytic surfaces; the disk cache's keys."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from clrender import meshes
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject
from conftest import assert_finite

W = H = 24


def _scene(mesh, n=60.0, size=(W, H), position=(0.3, -0.4, 3.2), lights=None):
    return Scene(objects=[SceneObject(mesh, Material(color=(1.0, 0.6, 0.3), ka=0.2, kd=0.6, ks=0.5, n=n))],
                 lights=lights or [Light("directional", direction=(-1.0, 1.0, -1.0)),
                                   Light("point", position=(2.0, -3.0, 3.0), intensity=0.5,
                                         attenuation=(1.0, 0.05, 0.0))],
                 camera=Camera(position=position, view_up=(0.0, 0.0, 1.0), view_angle=40.0),
                 ambient=0.2, render=RenderSettings(*size, background=(0.05, 0.1, 0.15)))


@pytest.fixture
def no_cache():
    from clrender.bench.ground_truth import ReferenceCache

    return ReferenceCache(None)


def test_numpy_pass_reproduces_the_kernels_model_reference(default_renderer, no_cache):
    """The host shading of the sample pass with mesh normals equals the kernel's float64 supersample:
    the surface reference's visibility, plane hits, barycentrics and shading are those of the kernels."""
    from clrender.bench.ground_truth import model_reference, reference_precision, sample_pass

    if reference_precision(default_renderer) != "float64":
        pytest.skip("the device has no float64")
    scene = _scene(meshes.uv_sphere(segments=10, rings=5))
    passed = sample_pass(default_renderer, scene, ("linear", "quadratic"), no_cache)
    for normals in ("linear", "quadratic"):
        kernel, info = model_reference(default_renderer, scene, normals, no_cache)
        assert not info["cached"]
        assert_finite(kernel)
        assert kernel.shape == (H, W, 3)
        np.testing.assert_allclose(passed[normals], kernel, rtol=0, atol=1e-9)
    assert np.ptp(kernel) > 0.3  # a lit sphere on a background, not a flat image


def test_model_reference_matches_the_numpy_oracle(default_renderer, no_cache):
    """Against clrender/oracle/'s own ray casting (float64, Moller-Trumbore): the raster pass
    may give a sample on a shared edge to the other triangle, so compare away from silhouettes."""
    from clrender import oracle as oracle
    from clrender.bench.ground_truth import REFERENCE_SAMPLES, compute_references
    from clrender.scene import ShadingOptions

    scene = _scene(meshes.uv_sphere(segments=8, rings=4), size=(16, 16))
    refs = compute_references(default_renderer, scene, normals=("linear",), cache=no_cache, surface=False)
    want = oracle.render_supersample(scene, ShadingOptions(mode="supersample", samples=REFERENCE_SAMPLES,
                                                           normals="linear"))["rgb"]
    interior = (refs.coverage == 1.0) & ~refs.silhouette
    assert interior.sum() > 40
    np.testing.assert_allclose(refs.model["linear"][interior], want[interior], rtol=0, atol=2e-5)
    background = refs.coverage == 0.0
    np.testing.assert_allclose(refs.model["linear"][background], want[background], atol=1e-12)


def test_icosphere_surface_reference_is_the_linear_model(default_renderer, no_cache):
    """An icosphere's parameters are its vertex directions: interpolated and normalised they are
    exactly Phong's linear normal, so the surface reference must equal the linear model there."""
    from clrender.bench.ground_truth import compute_references

    scene = _scene(meshes.icosphere(subdivisions=1))
    refs = compute_references(default_renderer, scene, normals=("linear", "quadratic"), cache=no_cache)
    assert refs.surface is not None
    assert_finite(refs.surface)
    np.testing.assert_allclose(refs.surface, refs.model["linear"], rtol=0, atol=1e-9)
    assert np.abs(refs.surface - refs.model["quadratic"]).max() > 1e-4  # eq. (2) is another field


def test_surface_reference_converges_with_tessellation(default_renderer, no_cache):
    """The mesh's normal model approaches the true sphere as the tessellation refines."""
    from clrender.bench.metrics import error_stats
    from clrender.bench.ground_truth import compute_references

    errors = []
    for segments in (8, 16, 48):
        scene = _scene(meshes.uv_sphere(segments=segments, rings=segments // 2), n=40.0, size=(32, 32))
        refs = compute_references(default_renderer, scene, normals=("linear",), cache=no_cache)
        interior = (refs.coverage == 1.0) & ~refs.silhouette
        errors.append(error_stats(refs.surface, refs.model["linear"], interior)["rmse"])
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.25 * errors[0]


def test_silhouettes_partial_coverage_and_occlusion(default_renderer, no_cache):
    from clrender.bench.ground_truth import sample_pass

    sphere = sample_pass(default_renderer, _scene(meshes.uv_sphere(segments=12, rings=6), size=(32, 32)),
                         (), no_cache)
    cov, sil = sphere["coverage"], sphere["silhouette"]
    partial = (cov > 0) & (cov < 1)
    assert partial.sum() > 20 and np.all(sil[partial])
    assert (cov == 1).sum() > 200 and not sil[16, 16]
    # a convex sphere occludes nothing of itself: every flagged pixel is next to a partial one
    near = np.zeros_like(partial)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near |= np.roll(np.roll(partial, dy, 0), dx, 1)
    assert np.all(near[sil])
    # a torus seen from low down hides part of itself: fully covered pixels on an occluding edge
    torus = sample_pass(default_renderer, _scene(meshes.torus(segments=24, rings=12), size=(48, 48),
                                                 position=(0.0, -3.6, 1.1)), (), no_cache)
    cov, sil = torus["coverage"], torus["silhouette"]
    partial = (cov > 0) & (cov < 1)
    occluding = sil & (cov == 1)
    far = occluding.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            far &= ~np.roll(np.roll(partial, dy, 0), dx, 1)
    assert far.sum() > 5


def test_cache_keys_and_hits(default_renderer, tmp_path):
    from clrender.bench.ground_truth import ReferenceCache, compute_references, reference_key

    scene = _scene(meshes.uv_sphere(segments=8, rings=4), size=(16, 16))
    settings = {"kind": "model", "normals": "linear"}
    key = reference_key(scene, settings)
    assert key == reference_key(_scene(meshes.uv_sphere(segments=8, rings=4), size=(16, 16)), settings)
    assert key != reference_key(scene, {**settings, "normals": "quadratic"})
    assert key != reference_key(scene.with_size(17, 16), settings)
    shinier = replace(scene, objects=[replace(scene.objects[0], material=Material(n=61.0))])
    assert key != reference_key(shinier, settings)
    moved = meshes.uv_sphere(segments=8, rings=4)
    moved.vertices[0, 2] += 1e-9
    assert key != reference_key(replace(scene, objects=[SceneObject(moved, scene.objects[0].material)]), settings)

    cache = ReferenceCache(tmp_path / "refs")
    first = compute_references(default_renderer, scene, normals=("linear",), cache=cache)
    assert cache.hits == 0 and len(list((tmp_path / "refs").glob("*.npz"))) == 2  # model + sample pass
    again = compute_references(default_renderer, scene, normals=("linear",), cache=cache)
    assert cache.hits == 2 and again.info["model_linear"]["cached"] and again.info["pass"]["cached"]
    np.testing.assert_array_equal(again.model["linear"], first.model["linear"])
    np.testing.assert_array_equal(again.surface, first.surface)
    np.testing.assert_array_equal(again.silhouette, first.silhouette)
    # a damaged entry is recomputed, never trusted
    for p in (tmp_path / "refs").glob("*.npz"):
        p.write_bytes(b"not a zip")
    third = compute_references(default_renderer, scene, normals=("linear",), cache=cache)
    assert not third.info["model_linear"]["cached"]
    np.testing.assert_array_equal(third.model["linear"], first.model["linear"])
    assert not list((tmp_path / "refs").glob(".*part*"))  # no temporary file left behind


def test_scene_file_keys_ignore_the_shading_table(default_renderer, tmp_path):
    """Two scene files that differ only in [shading] share their references (the method is keyed apart)."""
    from clrender.bench.ground_truth import reference_key

    text = ('[render]\nwidth = 16\nheight = 16\n[[object]]\nmesh = "uv_sphere"\n'
            'params = { segments = 8, rings = 4 }\n')
    (tmp_path / "a.toml").write_text(text)
    (tmp_path / "b.toml").write_text(text + '[shading]\nmode = "footprint"\nsamples = 16\n')
    a, b = Scene.from_file(tmp_path / "a.toml"), Scene.from_file(tmp_path / "b.toml")
    assert reference_key(a, {"k": 1}) == reference_key(b, {"k": 1})


def test_normal_model_of_each_mode():
    from clrender.options import normal_model
    from clrender.scene import ShadingOptions

    assert normal_model(ShadingOptions(mode="phong")) == "linear"
    assert normal_model(ShadingOptions(mode="gouraud")) == "linear"
    assert normal_model(ShadingOptions(mode="quadratic")) == "quadratic"
    assert normal_model(ShadingOptions(mode="footprint")) == "quadratic"  # the default normals
    assert normal_model(ShadingOptions(mode="supersample", normals="linear")) == "linear"
    assert normal_model(ShadingOptions(mode="toksvig", normals="linear")) == "linear"
