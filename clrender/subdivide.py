"""The 90-degree rule's conforming edge subdivision (docs/method.md, "the enlarged triangle").

Equation (2) evaluated on the enlarged triangle A'B'C' (eq. (4)) with its
extrapolated normals (eq. (5)) reaches the pole of the spherical midpoints
when those normals are too far apart, so the paper subdivides a triangle
whose enlarged vertex normals are more than 90 degrees apart first.

The subdivision splits *edges*, never single triangles (docs/design.md,
Numerics): every edge of an offending triangle is marked, each marked edge is
split once at its midpoint, and every triangle touching a split edge -- the
offender and its neighbours alike -- is re-triangulated from its 1, 2 or 3
split edges into 2, 3 or 4 children of the parent's orientation.  Both sides
of an edge therefore get the same midpoint and no T-junction appears, so the
rasterizer stays watertight.  Rounds repeat until no triangle breaks the rule
or the depth limit is reached.

Edges are identified by their end *positions* (vertices with bit-identical
positions, such as a generator's seam and pole copies, count as one), so a
seam is split on both sides; new vertices are made per *vertex-index* pair,
so each side keeps its own normals (a hard edge stays hard).  Midpoints are
``(Pa + Pb) / 2``, which is bit-identical for position-identical copies.
"""
from __future__ import annotations

import numpy as np

from clrender.errors import OptionError

MAX_SUBDIVIDED_TRIANGLES = 1 << 22
"""The subdivision's triangle budget (4.2 M): a tiny subdivide_angle at depth 16 would
otherwise quadruple a mesh 16 times (an icosphere reached 5 M triangles at round 8,
then exhausted the memory)."""

#: |Ni + Nj| below this: the normals are (numerically) antipodal and the
#: spherical midpoint is undefined; see :func:`spherical_midpoints`.
ANTIPODAL_EPS = 1e-9


def extrapolate_normals(NA, NB, NC):
    """Eq. (5), reflection form: N_B' = 2(N_A.N_B) N_B - N_A (and cyclically)."""
    def reflect(n_from, n_about):
        return 2.0 * np.sum(n_from * n_about, axis=-1, keepdims=True) * n_about - n_from

    return reflect(NC, NA), reflect(NA, NB), reflect(NB, NC)


def _unit_rows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(x, axis=-1)
    return x / np.where(length > 0.0, length, 1.0)[:, None], length


def enlarged_normals(faces, normals):
    """Eq. (5), reflection form, per face: (N_A', N_B', N_C') each (m, 3).

    N_B' = 2(N_A.N_B) N_B - N_A, N_C' = 2(N_B.N_C) N_C - N_B, N_A' = 2(N_C.N_A) N_A - N_C
    (:func:`extrapolate_normals`).
    """

    NA, NB, NC = (normals[faces[:, k]] for k in range(3))
    return extrapolate_normals(NA, NB, NC)


def enlarged_spread(faces, normals) -> np.ndarray:
    """Largest pairwise angle (degrees) between each face's enlarged vertex normals."""
    E = enlarged_normals(np.asarray(faces), np.asarray(normals, float))
    dots = [np.sum(E[i] * E[j], axis=-1) for i, j in ((0, 1), (1, 2), (2, 0))]
    lengths = [np.linalg.norm(e, axis=-1) for e in E]
    cos = [d / np.maximum(lengths[i] * lengths[j], 1e-300)
           for d, (i, j) in zip(dots, ((0, 1), (1, 2), (2, 0)))]
    return np.degrees(np.arccos(np.clip(np.minimum(np.minimum(cos[0], cos[1]), cos[2]), -1.0, 1.0)))


def rule_breakers(faces, normals, angle_deg: float = 90.0) -> np.ndarray:
    """Boolean per face: its enlarged vertex normals are more than ``angle_deg`` apart."""
    return enlarged_spread(faces, normals) > angle_deg


def position_ids(vertices: np.ndarray) -> np.ndarray:
    """One id per distinct position (bit-identical coordinates; -0.0 counts as 0.0)."""
    _, inverse = np.unique(np.asarray(vertices, float) + 0.0, axis=0, return_inverse=True)
    return inverse.reshape(-1)


def _any_perpendicular(n: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each unit row of ``n`` (deterministic)."""
    axis = np.zeros_like(n)
    axis[np.arange(n.shape[0]), np.argmin(np.abs(n), axis=1)] = 1.0
    return _unit_rows(np.cross(n, axis))[0]


def spherical_midpoints(Ni: np.ndarray, Nj: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """(Ni + Nj)/|Ni + Nj| per row, eq. (2)'s M_ij, with a finite value at the pole.

    Where ``|Ni + Nj| < ANTIPODAL_EPS`` every vector perpendicular to Ni is a
    midpoint of the great circle; the one nearest ``hint`` (the adjacent faces'
    geometric normal) is taken: ``hint - (hint.Ni) Ni``, normalised, and if
    that vanishes too any unit vector perpendicular to Ni.
    """
    M, length = _unit_rows(Ni + Nj)
    pole = length < ANTIPODAL_EPS
    if np.any(pole):
        n = _unit_rows(Ni[pole])[0]
        h = hint[pole]
        p, plen = _unit_rows(h - np.sum(h * n, axis=1, keepdims=True) * n)
        p = np.where((plen > 1e-12)[:, None], p, _any_perpendicular(n))
        M[pole] = p
    return M


# Children of a triangle (v0, v1, v2) with midpoints m0 on v0v1, m1 on v1v2, m2 on v2v0,
# after rotating it so that the split edges come first.  Columns index [v0, v1, v2, m0, m1, m2].
_ONE = np.array([[0, 3, 2], [3, 1, 2]])                        # e0 split
_TWO_A = np.array([[3, 1, 4], [0, 3, 4], [0, 4, 2]])           # e0, e1 split; diagonal v0-m1
_TWO_B = np.array([[3, 1, 4], [0, 3, 2], [3, 4, 2]])           # e0, e1 split; diagonal m0-v2
_THREE = np.array([[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]])


def _rotate(a: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Row k's three entries rotated left by r[k] (orientation is kept)."""
    idx = (r[:, None] + np.arange(3)[None, :]) % 3
    return np.take_along_axis(a, idx, axis=1)


def _corner_nodes(X: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Per face, the corner data of the six nodes [v0, v1, v2, m0, m1, m2] after the rotation ``r``:
    the corners' own, then each edge midpoint's (X_k + X_k+1) / 2, the linear interpolation at
    the point (1/2, 1/2) of the edge -- where :func:`_split_round` puts the new vertex.  Selection
    and one average, no product with a zero weight, so an infinite corner stays confined to the
    children that touch it."""
    idx = (r[:, None] + np.arange(3)[None, :]) % 3
    Xr = np.take_along_axis(X, idx[:, :, None], axis=1)            # (m, 3, d)
    return np.concatenate([Xr, 0.5 * (Xr + np.roll(Xr, -1, axis=1))], axis=1)


def _split_round(V, F, N, mat, bad, corners=None):
    """One round: split every edge of the ``bad`` faces; re-triangulate all faces touching one.
    ``corners`` (m, 3, d), optional: data per face corner, carried to the children (linear)."""
    m = F.shape[0]
    pid = position_ids(V)
    ev = np.stack([F, np.roll(F, -1, axis=1)], axis=-1)          # (m, 3, 2): edge k = (v_k, v_k+1)
    pkey = np.sort(pid[ev], axis=-1).reshape(-1, 2)
    _, pinv = np.unique(pkey, axis=0, return_inverse=True)
    pinv = pinv.reshape(m, 3)
    marked = np.zeros(pinv.max() + 1, bool)
    marked[pinv[bad].ravel()] = True
    split = marked[pinv]                                         # (m, 3): edge k of face f split

    # one new vertex per split vertex-index pair
    vkey = np.sort(ev, axis=-1)[split]                           # (s, 2)
    pairs, vinv = np.unique(vkey, axis=0, return_inverse=True)
    a, b = pairs[:, 0], pairs[:, 1]
    A, B, C = (V[F[:, k]] for k in range(3))
    face_n = np.cross(B - A, C - A)
    hint = np.zeros((pairs.shape[0], 3))
    np.add.at(hint, vinv.reshape(-1), np.repeat(face_n, 3, axis=0)[split.reshape(-1)])
    newP = 0.5 * (V[a] + V[b])
    newN = spherical_midpoints(N[a], N[b], hint)
    mid = np.full((m, 3), -1, np.int64)
    mid[split] = V.shape[0] + vinv.reshape(-1)

    nsplit = split.sum(axis=1)
    # rotation: 1 split -> it becomes e0; 2 splits -> the unsplit edge becomes e2
    r = np.where(nsplit == 1, np.argmax(split, axis=1), (np.argmin(split, axis=1) + 1) % 3)
    r = np.where((nsplit == 0) | (nsplit == 3), 0, r)
    nodes = np.concatenate([_rotate(F.astype(np.int64), r), _rotate(mid, r)], axis=1)  # (m, 6)

    Vall = np.concatenate([V, newP])
    pieces, parents = [nodes[nsplit == 0][:, :3]], [np.flatnonzero(nsplit == 0)]
    # the children's corners as columns of their parent's six nodes (for the corner data)
    columns = [np.broadcast_to(np.arange(3), (parents[0].size, 3))]
    two = nsplit == 2
    if np.any(two):  # the quad (v0, m0, m1, v2): cut along its shorter diagonal
        q = nodes[two]
        d_a = np.linalg.norm(Vall[q[:, 0]] - Vall[q[:, 4]], axis=1)
        d_b = np.linalg.norm(Vall[q[:, 3]] - Vall[q[:, 2]], axis=1)
        use_b = d_b < d_a
    for count, table in ((1, _ONE), (3, _THREE)):
        sel = np.flatnonzero(nsplit == count)
        for row in table:
            pieces.append(nodes[sel][:, row])
            parents.append(sel)
            columns.append(np.broadcast_to(row, (sel.size, 3)))
    if np.any(two):
        sel = np.flatnonzero(two)
        for ra, rb in zip(_TWO_A, _TWO_B):
            col = np.where(use_b[:, None], rb[None, :], ra[None, :])
            pieces.append(np.take_along_axis(nodes[sel], col, axis=1))
            parents.append(sel)
            columns.append(col)
    faces = np.concatenate(pieces)
    parent = np.concatenate(parents)
    order = np.argsort(parent, kind="stable")                    # children stay where the parent was
    carried = None
    if corners is not None:
        node_data = _corner_nodes(corners, r)                    # (m, 6, d)
        col = np.concatenate(columns)[order]
        carried = np.take_along_axis(node_data[parent[order]], col[:, :, None], axis=1)
    return Vall, faces[order], np.concatenate([N, newN]), mat[parent[order]], carried


def subdivide_for_enlarged(vertices, faces, normals, tri_mat, angle_deg: float = 90.0,
                           max_depth: int = 4):
    """Apply the 90-degree rule by conforming edge subdivision.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int, orientation kept by every child
    normals : (n, 3) float, unit vertex normals (kept per original vertex)
    tri_mat : (m,) int, material index per face (children inherit it)
    angle_deg : float, default 90.0
        A face breaks the rule when the largest pairwise angle between its
        enlarged vertex normals (eq. (5)) exceeds this.
    max_depth : int, default 4
        Rounds of subdivision at most (0: only count the rule breakers).

    Returns
    -------
    vertices (n', 3) float64, faces (m', 3) int32, normals (n', 3) float64, tri_mat (m',) int32, info
        ``info`` = {"triangles_added": m' - m, "rule_breakers_left": faces still breaking the
        rule, "rounds": rounds that split something}.  New vertices are appended after the
        old ones; each parent's children replace it in place, in a fixed order, so the result
        is deterministic.

    Examples
    --------
    >>> from clrender import meshes
    >>> m = meshes.uv_sphere(segments=12, rings=6)
    >>> v, f, n, t, info = subdivide_for_enlarged(m.vertices, m.faces, m.normals, [0] * m.n_faces)
    >>> info["rule_breakers_left"]
    0
    """
    V, F, N, mat, _, info = subdivide_with_corners(vertices, faces, normals, tri_mat, None, angle_deg, max_depth)
    return V, F, N, mat, info


def subdivide_with_corners(vertices, faces, normals, tri_mat, corners, angle_deg: float = 90.0,
                           max_depth: int = 4):
    """:func:`subdivide_for_enlarged` that also carries data per face corner to the children.

    ``corners`` (m, 3, d) float (or None): any data given at each face's three corners and
    meant to be interpolated linearly over the face (the colour attributes of
    clrender/layout.py's ATTRIBUTES record: RGB, colour-table or texture coordinates; a cell
    value repeated at the three corners).  A child's corner gets the parent's linear
    interpolation at that point -- the parent's own corner, or the average of the two corners
    of the edge whose midpoint it is -- so the data at every point of the surface is the
    parent's (exactly: the children lie in the parent's plane and the interpolation is linear
    in barycentrics).  Data is per face, not per vertex: two faces sharing a vertex keep
    their own values there (a cell scalar's jump stays sharp).

    Returns
    -------
    vertices, faces, normals, tri_mat, corners (m', 3, d) float64 or None, info
    """
    if not (isinstance(angle_deg, (int, float, np.floating, np.integer)) and 0.0 < angle_deg <= 180.0):
        raise OptionError(f"subdivide_angle {angle_deg!r}: must be a number of degrees in (0, 180]")
    if not isinstance(max_depth, (int, np.integer)) or isinstance(max_depth, bool) or not 0 <= max_depth <= 16:
        raise OptionError(f"subdivide_depth {max_depth!r}: must be an integer between 0 and 16")
    V = np.array(vertices, dtype=np.float64).reshape(-1, 3)
    F = np.array(faces, dtype=np.int64).reshape(-1, 3)
    N = np.array(normals, dtype=np.float64).reshape(-1, 3)
    mat = np.array(tri_mat, dtype=np.int64).reshape(-1)
    X = None if corners is None else np.array(corners, dtype=np.float64).reshape(F.shape[0], 3, -1)
    m0 = F.shape[0]
    rounds = 0
    bad = rule_breakers(F, N, angle_deg) if m0 else np.zeros(0, bool)
    while rounds < max_depth and np.any(bad):
        # a breaker splits its 3 edges, each also splitting the face across: <= 4 faces gain <= 3
        if F.shape[0] + 12 * int(np.count_nonzero(bad)) > MAX_SUBDIVIDED_TRIANGLES:
            raise OptionError(
                f"subdivide_angle {angle_deg:g}, subdivide_depth {max_depth}: the 90-degree rule's "
                f"subdivision would pass {MAX_SUBDIVIDED_TRIANGLES} triangles (round {rounds + 1}: "
                f"{int(np.count_nonzero(bad))} of {F.shape[0]} faces to split); raise subdivide_angle "
                f"or lower subdivide_depth")
        V, F, N, mat, X = _split_round(V, F, N, mat, bad, X)
        rounds += 1
        bad = rule_breakers(F, N, angle_deg)
    info = {"triangles_added": int(F.shape[0] - m0), "rule_breakers_left": int(np.count_nonzero(bad)),
            "rounds": rounds}
    return V, F.astype(np.int32), N, mat.astype(np.int32), X, info
