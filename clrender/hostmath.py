"""Host numerics of the per-frame path where numpy's general routines are slow for the shape:
one 3-vector (the camera frame, camera lights) and a long narrow array summed down its columns
(the finiteness check, the neighbours rule's counters).

np.cross costs 10 to 20 us a call on one 3-vector (it moves axes and broadcasts), several times a
frame; cross3 does the same IEEE operations in the same order on Python floats, so its results are
numpy's bit for bit.  numpy sums a narrow array down axis 0 row by row; column_totals puts
``fold`` rows side by side first, so the sum runs along wide rows in SIMD.
"""
from __future__ import annotations

import numpy as np


def cross3(a, b) -> np.ndarray:
    """a x b for two 3-vectors, as float64: each component one product minus another, rounded
    as np.cross rounds them (no fused multiply-add in either)."""
    a0, a1, a2 = (float(c) for c in a)
    b0, b1, b2 = (float(c) for c in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def column_totals(rows: np.ndarray, fold: int = 64, dtype=np.int64) -> np.ndarray:
    """The column sums of an (n, k) array in ``dtype`` (None: the array's own).  ``fold`` rows side
    by side make one wide row, summed as vectors; the last n % fold rows are added after.  The
    neighbours rule's counters: 0.7 against 5.2 ms for 307k rows of 5 as np.sum(axis=0)."""
    n, k = rows.shape
    whole = n - n % fold
    head = rows[:whole].reshape(-1, fold * k).sum(axis=0, dtype=dtype).reshape(fold, k).sum(axis=0)
    return head + rows[whole:].sum(axis=0, dtype=dtype)
