"""Three-vector helpers for the host's per-frame set-up (camera frames, camera lights).

numpy's general routines cost 10 to 20 us a call on one 3-vector (np.cross moves axes and
broadcasts), several times a frame; these are the same IEEE operations in the same order on
Python floats, so their results are numpy's bit for bit.
"""
from __future__ import annotations

import numpy as np


def cross3(a, b) -> np.ndarray:
    """a x b for two 3-vectors, as float64: each component one product minus another, rounded
    as np.cross rounds them (no fused multiply-add in either)."""
    a0, a1, a2 = (float(c) for c in a)
    b0, b1, b2 = (float(c) for c in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
