"""Error metrics of a rendered image against a reference, per class of pixels.

Pixels are classed by the reference's sample pass
(:mod:`clrender.bench.ground_truth`): **interior** (fully covered, no silhouette in
the 3 x 3 neighbourhood) and **silhouette** (partially covered, an occluding
edge inside, or next to such a pixel).  Silhouettes are reported apart: there
a one-sample method's error is dominated by the edge's aliasing, which no
shading method changes, while the interior shows what the shading costs.

RMSE, max abs error and PSNR are taken on the linear RGB values as rendered
(unclamped: the shading function's own error); mean FLIP (NVIDIA's
perceptual difference, pip ``flip-evaluator``, LDR) needs values in [0, 1]
and gets them clamped, as a display would.  Without flip-evaluator
installed, FLIP is None and :data:`FLIP_NOTE` says why.

Examples
--------
>>> import numpy as np
>>> ref = np.zeros((8, 8, 3)); test = ref + 0.1
>>> m = compare(ref, test, {"interior": np.ones((8, 8), bool)})
>>> round(m["rmse"], 6), round(m["psnr"], 3)
(0.1, 20.0)
"""
from __future__ import annotations

from typing import Optional

import numpy as np

MSE_FLOOR = 1e-20
"""PSNR = 10 log10(1 / max(MSE, MSE_FLOOR)): identical images give a finite 200 dB."""

REGIONS = ("interior", "silhouette")

try:  # optional: pip install flip-evaluator (the [flip] extra)
    import flip_evaluator as _flip
    FLIP_NOTE = ""
except ImportError:  # pragma: no cover - depends on the environment
    _flip = None
    FLIP_NOTE = "FLIP not computed: flip_evaluator is not installed (pip install flip-evaluator)"


def flip_available() -> bool:
    return _flip is not None


def region_masks(coverage: np.ndarray, silhouette: np.ndarray) -> dict:
    """The pixel classes: interior (covered, away from silhouettes) and silhouette."""
    silhouette = np.asarray(silhouette, bool)
    return {"interior": (np.asarray(coverage) >= 1.0) & ~silhouette, "silhouette": silhouette}


def error_stats(ref: np.ndarray, test: np.ndarray, mask: Optional[np.ndarray] = None) -> dict:
    """RMSE, max abs error and PSNR (peak 1) over the pixels of ``mask`` (all channels).

    Returns None values when the mask selects no pixel.
    """
    diff = np.asarray(test, np.float64) - np.asarray(ref, np.float64)
    if mask is not None:
        diff = diff[np.asarray(mask, bool)]
    if diff.size == 0:
        return {"rmse": None, "max_abs": None, "psnr": None, "pixels": 0}
    mse = float(np.mean(diff * diff))
    return {"rmse": float(np.sqrt(mse)), "max_abs": float(np.max(np.abs(diff))),
            "psnr": float(10.0 * np.log10(1.0 / max(mse, MSE_FLOOR))), "pixels": int(diff.size // 3)}


def flip_map(ref: np.ndarray, test: np.ndarray) -> Optional[np.ndarray]:
    """Per-pixel FLIP error (H, W), inputs linear RGB clamped to [0, 1]; None without flip_evaluator."""
    if _flip is None:
        return None
    r = np.ascontiguousarray(np.clip(ref, 0.0, 1.0), np.float32)
    t = np.ascontiguousarray(np.clip(test, 0.0, 1.0), np.float32)
    err, _, _ = _flip.evaluate(r, t, "LDR", inputsRGB=False, applyMagma=False, computeMeanError=True)
    return np.asarray(err, np.float64).reshape(r.shape[:2])


def compare(ref: np.ndarray, test: np.ndarray, masks: dict, flip: bool = True, prefix: str = "") -> dict:
    """Every metric for every region: ``rmse``, ``max_abs``, ``psnr``, ``flip`` (interior, the headline),
    ``rmse_silhouette`` ... (silhouette), ``pixels_*`` counts; keys prefixed by ``prefix``.

    Parameters
    ----------
    ref, test : (H, W, 3) arrays, linear RGB
    masks : dict region name -> (H, W) bool, as :func:`region_masks` makes
    flip : bool, default True
        Compute FLIP (about as costly as the rest together).
    prefix : str
        Prepended to every key (e.g. "surface_").
    """
    fmap = flip_map(ref, test) if flip else None
    out = {}
    for region, mask in masks.items():
        tail = "" if region == "interior" else f"_{region}"
        stats = error_stats(ref, test, mask)
        for name in ("rmse", "max_abs", "psnr"):
            out[f"{prefix}{name}{tail}"] = stats[name]
        out[f"{prefix}pixels{tail or '_interior'}"] = stats["pixels"]
        if fmap is not None and stats["pixels"]:
            out[f"{prefix}flip{tail}"] = float(np.mean(fmap[np.asarray(mask, bool)]))
        else:
            out[f"{prefix}flip{tail}"] = None
    return out


def error_image(ref: np.ndarray, test: np.ndarray) -> np.ndarray:
    """(H, W) absolute error, the largest over the three channels."""
    return np.max(np.abs(np.asarray(test, np.float64) - np.asarray(ref, np.float64)), axis=-1)


def heatmap(err: np.ndarray, vmax: float, cmap: str = "magma") -> np.ndarray:
    """An (H, W) error as an (H, W, 3) float RGB image in [0, 1], ``vmax`` at the top of the colour map."""
    from matplotlib import colormaps

    scaled = np.clip(np.asarray(err, np.float64) / max(float(vmax), 1e-12), 0.0, 1.0)
    return colormaps[cmap](scaled)[..., :3]
