"""Edge adjacency of a prepared mesh, for the ``edges = "neighbours"`` policy (kernels/neighbours.h).

Built once per prepared mesh, after the 90-degree subdivision: for triangle t with corners
(A, B, C), ``adjacency[t, k]`` is the triangle across the edge opposite corner k (k = 0: edge
BC, 1: CA, 2: AB), the edge the walk crosses when barycentric c_k is the most negative.
Vertices are welded by exact position first, so a seam of duplicated vertices (a UV sphere's)
is not a boundary.  ``BOUNDARY`` (-1): the edge has one triangle (a sample walking out there is
background); ``NON_MANIFOLD`` (-2): more than two (the walk gives up there).
"""
from __future__ import annotations

import numpy as np

BOUNDARY = -1
NON_MANIFOLD = -2


def edge_adjacency(vertices, faces) -> np.ndarray:
    """(m, 3) int32 neighbour ids of ``faces`` (m, 3) over ``vertices`` (n, 3)."""
    faces = np.asarray(faces, np.int64).reshape(-1, 3)
    m = faces.shape[0]
    adj = np.full((m, 3), BOUNDARY, np.int32)
    if m == 0:
        return adj
    _, weld = np.unique(np.asarray(vertices, np.float64), axis=0, return_inverse=True)
    f = weld.reshape(-1)[faces]
    # edge k of triangle t joins the two corners other than k
    a = np.concatenate([f[:, 1], f[:, 2], f[:, 0]])
    b = np.concatenate([f[:, 2], f[:, 0], f[:, 1]])
    tri = np.tile(np.arange(m), 3)
    slot = np.repeat(np.arange(3), m)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    real = lo != hi  # a degenerate triangle's collapsed edge joins nothing
    key = lo * (int(weld.max()) + 1) + hi
    order = np.argsort(key, kind="stable")
    order = order[real[order]]
    ks = key[order]
    first = np.r_[True, ks[1:] != ks[:-1]]
    group = np.cumsum(first) - 1
    size = np.bincount(group)[group]
    starts = np.flatnonzero(first)[group]
    pair = size == 2
    # in a group of two, each entry's partner is the other one
    partner = np.where(np.arange(order.size) == starts, starts + 1, starts)
    rows, cols = tri[order], slot[order]
    adj[rows[pair], cols[pair]] = tri[order[partner[pair]]]
    adj[rows[size > 2], cols[size > 2]] = NON_MANIFOLD
    return adj
