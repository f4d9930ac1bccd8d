"""Error metrics (clrender/bench/metrics.py) on images whose errors are known by construction."""
from __future__ import annotations

import numpy as np
import pytest

from clrender.bench import metrics


def _masks(H=16, W=16):
    coverage = np.ones((H, W))
    coverage[:, :4] = 0.0
    coverage[:, 4] = 0.5
    silhouette = np.zeros((H, W), bool)
    silhouette[:, 3:6] = True
    return metrics.region_masks(coverage, silhouette)


def test_region_masks_split_covered_pixels():
    m = _masks()
    assert m["interior"].sum() == 16 * 10 and m["silhouette"].sum() == 16 * 3
    assert not (m["interior"] & m["silhouette"]).any()


def test_error_stats_known_values(rng):
    ref = rng.random((8, 8, 3))
    test = ref.copy()
    test[0, 0, 1] += 0.3
    test[5, 2, 0] -= 0.4
    s = metrics.error_stats(ref, test)
    assert s["rmse"] == pytest.approx(np.sqrt((0.09 + 0.16) / 192))
    assert s["max_abs"] == pytest.approx(0.4)
    assert s["psnr"] == pytest.approx(10 * np.log10(192 / 0.25))
    assert s["pixels"] == 64
    empty = metrics.error_stats(ref, test, np.zeros((8, 8), bool))
    assert empty == {"rmse": None, "max_abs": None, "psnr": None, "pixels": 0}


def test_identical_images_have_zero_error_and_finite_psnr(rng):
    ref = rng.random((16, 16, 3))
    m = metrics.compare(ref, ref.copy(), _masks())
    assert m["rmse"] == 0 and m["max_abs"] == 0 and m["rmse_silhouette"] == 0
    assert m["psnr"] == pytest.approx(200.0)  # the MSE floor, not inf
    if metrics.flip_available():
        assert m["flip"] == 0.0 and m["flip_silhouette"] == 0.0
    else:
        assert m["flip"] is None and metrics.FLIP_NOTE


def test_regions_are_reported_apart(rng):
    ref = rng.random((16, 16, 3)) * 0.8
    test = ref.copy()
    test[:, 3:6] += 0.1  # error on the silhouette columns only
    m = metrics.compare(ref, test, _masks(), prefix="surface_")
    assert m["surface_rmse"] == 0.0
    assert m["surface_rmse_silhouette"] == pytest.approx(0.1)
    assert m["surface_pixels_interior"] == 160 and m["surface_pixels_silhouette"] == 48
    if metrics.flip_available():
        assert m["surface_flip"] < m["surface_flip_silhouette"]


@pytest.mark.skipif(not metrics.flip_available(), reason="flip_evaluator not installed")
def test_flip_grows_with_the_error_and_clamps(rng):
    ref = rng.random((32, 32, 3)) * 0.5 + 0.25
    small = metrics.flip_map(ref, ref + 0.02)
    large = metrics.flip_map(ref, ref + 0.2)
    assert small.shape == (32, 32) and np.isfinite(large).all()
    assert 0 < small.mean() < large.mean() <= 1
    # LDR: values above 1 are shown as 1, so they cost nothing more
    np.testing.assert_allclose(metrics.flip_map(ref * 0 + 1, ref * 0 + 3), 0.0)


def test_heatmap_range_and_scale():
    err = np.array([[0.0, 0.05], [0.1, 1.0]])
    img = metrics.heatmap(err, vmax=0.1)
    assert img.shape == (2, 2, 3) and img.min() >= 0 and img.max() <= 1
    np.testing.assert_allclose(img[1, 0], img[1, 1])  # saturates at vmax
    assert img[0, 0].sum() < img[0, 1].sum() < img[1, 0].sum()
    e = metrics.error_image(np.zeros((2, 2, 3)), np.array([[[0, 0.2, -0.3]] * 2] * 2))
    np.testing.assert_allclose(e, 0.3)
