"""clrender/hostmath.py: cross3 gives np.cross's results bit for bit."""
from __future__ import annotations

import numpy as np
import pytest

from clrender.hostmath import cross3


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit, NaNs of either sign and payload counted equal."""
    both_nan = np.isnan(a) & np.isnan(b)
    return bool(np.all(both_nan | (a.view(np.uint64) == b.view(np.uint64))))


def test_cross3_is_numpys_cross_bit_for_bit():
    """Random vectors over 400 decades, so products overflow to Inf and underflow to subnormals
    and zero; each component must round as np.cross's does."""
    rng = np.random.default_rng(7)
    a = rng.normal(size=(20000, 3)) * 10.0 ** rng.uniform(-200, 200, (20000, 3))
    b = rng.normal(size=(20000, 3)) * 10.0 ** rng.uniform(-200, 200, (20000, 3))
    with np.errstate(all="ignore"):
        want = np.cross(a, b)
        got = np.array([cross3(x, y) for x, y in zip(a, b)])
    assert _same(got, want)
    assert not np.isfinite(want).all() and (want == 0).any()  # the hard cases were there


@pytest.mark.parametrize("a, b", [((1, 0, 0), (0, 1, 0)), ((0.0, -0.0, 0.0), (1.0, 2.0, 3.0)),
                                  ((np.inf, 1.0, 0.0), (0.0, 1.0, 0.0)), ((np.nan, 0.0, 0.0), (1.0, 1.0, 1.0)),
                                  ((1e308, 1e308, 1e308), (-1e308, 1e308, 1e-308))])
def test_cross3_on_special_values(a, b):
    """Integers, signed zeros, Inf, NaN, overflow: the same values (and zero signs) as np.cross."""
    with np.errstate(all="ignore"):
        want = np.cross(np.asarray(a, float), np.asarray(b, float))
        got = cross3(a, b)
    assert got.dtype == np.float64 and got.shape == (3,)
    assert _same(got, want)


@pytest.mark.parametrize("n", [0, 1, 63, 64, 65, 307109])
def test_column_totals_equal_numpys_sum(n):
    """hostmath.column_totals (the info's sample counters folded into wide rows) against numpy's
    plain int64 sum down axis 0, with counters large enough that an int32 total would overflow."""
    from clrender.hostmath import column_totals

    rows = np.random.default_rng(n).integers(0, 2**31 - 1, (n, 5), dtype=np.int64).astype(np.int32)
    got = column_totals(rows)
    assert got.dtype == np.int64
    np.testing.assert_array_equal(got, rows.astype(np.int64).sum(axis=0))
