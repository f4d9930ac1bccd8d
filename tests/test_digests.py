"""The prepared-mesh cache's digests (clrender/digests.py): a remembered digest is only ever
returned for the same bytes, dtype and shape, so a mesh changed in place is hashed again."""
from __future__ import annotations

import numpy as np

from clrender.digests import DigestCache, array_digest, same_bytes


def test_a_seen_array_is_compared_not_hashed():
    cache = DigestCache()
    a = np.arange(3000, dtype=np.float64).reshape(1000, 3)
    d = cache.digest(a)
    assert d == array_digest(a) and cache.hashed == 1
    assert cache.digest(a) == d and cache.hashed == 1


def test_a_change_in_place_is_hashed_again():
    cache = DigestCache()
    for change in (lambda a: a.__imul__(0.5), lambda a: a.__setitem__((999, 2), 7.0),
                   lambda a: a.__setitem__((0, 0), -0.0)):  # -0.0 is another bit pattern than 0.0
        a = np.arange(3000, dtype=np.float64).reshape(1000, 3)
        before = cache.digest(a)
        change(a)
        after = cache.digest(a)
        assert after != before and after == array_digest(a)


def test_same_bytes_means_dtype_shape_and_bits():
    a = np.zeros((4, 3))
    assert same_bytes(a, a.copy())
    assert not same_bytes(a, a.reshape(3, 4).copy())        # same bytes, another shape
    assert not same_bytes(a, np.zeros((4, 3), np.int64))    # same bytes, another dtype
    b = a.copy(); b[1, 1] = -0.0
    assert not same_bytes(a, b)
    n = np.full(5, np.nan)
    assert same_bytes(n, n.copy())                          # NaN compared as bits
    odd = np.arange(7, dtype=np.uint8)                      # not a multiple of 8 bytes
    assert same_bytes(odd, odd.copy()) and not same_bytes(odd, odd[::-1].copy())


def test_another_array_with_a_reused_id_is_not_trusted():
    """A key is an array's id, which Python reuses for new arrays: the bytes decide."""
    cache = DigestCache()
    for k in range(50):
        a = np.full((100, 3), float(k))  # the previous a is freed: its id is often reused
        assert cache.digest(a) == array_digest(a)


def test_the_copies_stay_within_their_budget():
    cache = DigestCache(max_bytes=10_000, max_entries=3)
    arrays = [np.full(500, float(k)) for k in range(6)]  # 4000 bytes each
    for a in arrays:
        cache.digest(a)
    assert cache._bytes <= 10_000 and len(cache._entries) <= 3
    big = np.zeros(2000)  # 16000 bytes: hashed, never copied
    assert cache.digest(big) == array_digest(big) and id(big) not in cache._entries
