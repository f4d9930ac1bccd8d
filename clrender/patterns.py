"""Sample patterns inside the unit pixel square (offsets (ox, oy), oy upwards)."""
from __future__ import annotations

import functools
import math

import numpy as np

from clrender.errors import OptionError
from clrender.options import check_samples

PLASTIC = 1.32471795724474602596  # R2 sequence's generalised golden ratio


def stratified(samples: int) -> np.ndarray:
    """k x k cell centres, rows (j) outer and columns (i) inner."""
    k = math.isqrt(samples)
    if k * k != samples:
        raise OptionError(f"--samples {samples}: the stratified pattern needs a square count (1, 4, 9, 16, ...)")
    j, i = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")
    return np.stack([(i.ravel() + 0.5) / k, (j.ravel() + 0.5) / k], axis=1)


def r2(samples: int) -> np.ndarray:
    """Roberts' R2 low-discrepancy sequence, started at the pixel centre."""
    m = np.arange(samples, dtype=float)
    return np.stack([np.mod(0.5 + m / PLASTIC, 1.0), np.mod(0.5 + m / PLASTIC**2, 1.0)], axis=1)


def sample_offsets(pattern: str, samples: int) -> np.ndarray:
    """(S, 2) float32 offsets; raster and shading both use these exact values."""
    check_samples(samples)
    if not isinstance(pattern, str) or pattern not in PATTERNS:
        raise OptionError(f"--pattern {pattern!r}: expected 'stratified' or 'r2'")
    return _offsets(pattern, int(samples)).copy()  # a copy: the kept one is every frame's


@functools.lru_cache(maxsize=64)
def _offsets(pattern: str, samples: int) -> np.ndarray:
    """sample_offsets' arrays, made once per pattern and count (40 us a frame otherwise)."""
    return PATTERNS[pattern](samples).astype(np.float32)


PATTERNS = {"stratified": stratified, "r2": r2}
