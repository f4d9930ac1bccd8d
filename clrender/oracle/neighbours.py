"""The float64 oracle of the ``edges = "neighbours"`` policy: every footprint sample the pixel's own
triangle does not hold is traced along its own window ray against the triangles of the pixel's
3 x 3 neighbourhood and their edge neighbours (a watertight test), then by a walk across the
edge adjacency; the nearest hit is shaded with its own triangle's field (docs/method.md, "Edges").
Built from the description, not from kernels/neighbours.h, on the helpers of clrender/oracle/core.py.
"""
from __future__ import annotations

import numpy as np

from clrender.scene import Scene
from clrender.oracle.core import (FlatGeometry, _dot, _f64, _facing, _footprint_normals, _plane_points,
                                  _raw_rays, _shade_faces, concentric_disk, flatten_scene, footprint_samples,
                                  render_footprint, signed_barycentrics, view_vectors)


def edge_neighbours(geo: FlatGeometry) -> np.ndarray:
    """(F, 3): the face across the edge opposite corner k (k = 0: BC, 1: CA, 2: AB) of each
    face, matching edges by their corners' exact positions; -1 where the edge has one face,
    -2 where it has more than two."""
    corners = np.stack([geo.A, geo.B, geo.C], axis=1)
    edges: dict = {}
    for f in range(geo.n_faces):
        for k in range(3):
            p, q = tuple(corners[f, (k + 1) % 3]), tuple(corners[f, (k + 2) % 3])
            if p != q:
                edges.setdefault(frozenset((p, q)), []).append((f, k))
    adj = np.full((geo.n_faces, 3), -1, dtype=np.int64)
    for owners in edges.values():
        for f, k in owners:
            if len(owners) == 2:
                adj[f, k] = owners[0][0] if owners[1][0] == f else owners[1][0]
            elif len(owners) > 2:
                adj[f, k] = -2
    return adj


def watertight_hits(o, d, A, B, C):
    """Woop, Benthin and Wald's watertight ray/triangle test, two-sided (float64).

    Rays (N, 3) against triangles (N, M, 3): (hit (N, M) bool, t (N, M)), ``t > 0`` along d."""
    kz = np.argmax(np.abs(d), axis=-1)
    kx, ky = (kz + 1) % 3, (kz + 2) % 3
    flip = np.take_along_axis(d, kz[:, None], -1)[:, 0] < 0.0
    kx, ky = np.where(flip, ky, kx), np.where(flip, kx, ky)

    def comp(v, k):
        return np.take_along_axis(v, np.broadcast_to(k.reshape((-1,) + (1,) * (v.ndim - 1)), v.shape[:-1] + (1,)),
                                  -1)[..., 0]

    dz = comp(d, kz)
    Sx, Sy, Sz = comp(d, kx) / dz, comp(d, ky) / dz, 1.0 / dz
    rel = [X - o[:, None, :] for X in (A, B, C)]
    z = [comp(v, kz) for v in rel]
    xy = [(comp(v, kx) - Sx[:, None] * zz, comp(v, ky) - Sy[:, None] * zz) for v, zz in zip(rel, z)]
    (ax, ay), (bx, by), (cx, cy) = xy
    U, V, W = cx * by - cy * bx, ax * cy - ay * cx, bx * ay - by * ax
    mixed = ((U < 0) | (V < 0) | (W < 0)) & ((U > 0) | (V > 0) | (W > 0))
    det = U + V + W
    with np.errstate(invalid="ignore", divide="ignore"):
        t = Sz[:, None] * (U * z[0] + V * z[1] + W * z[2]) / det
    hit = ~mixed & (det != 0.0) & np.isfinite(t) & (t > 0.0)
    return hit, np.where(hit, t, np.inf)


def _candidates(face, adj):
    """Per pixel (H, W, 36): the distinct ids of its 3 x 3 neighbourhood inside the image, then
    their edge neighbours (-1 pads); whether the neighbourhood holds background or leaves the
    image (bg); whether all of it inside the image sees one face (uniform)."""
    H, W = face.shape
    cand = np.full((H, W, 36), -1, dtype=np.int64)
    bg = np.zeros((H, W), dtype=bool)
    uniform = np.zeros((H, W), dtype=bool)
    for j in range(H):
        for i in range(W):
            ids = []
            for dj in (-1, 0, 1):
                for di in (-1, 0, 1):
                    jj, ii = j + dj, i + di
                    if not (0 <= jj < H and 0 <= ii < W):
                        bg[j, i] = True
                    elif face[jj, ii] < 0:
                        bg[j, i] = True
                    elif face[jj, ii] not in ids:
                        ids.append(int(face[jj, ii]))
            uniform[j, i] = len(ids) == 1 and not any(face[max(j - 1, 0):j + 2, max(i - 1, 0):i + 2].ravel() < 0)
            for f in list(ids):
                ids += [int(n) for n in adj[f] if n >= 0 and n not in ids]
            cand[j, i, :len(ids)] = ids
    return cand, bg, uniform


def _window_of(scene: Scene, P):
    """Window coordinates (x, y) of points P (..., 3) and whether each lies in front of the eye
    (always, when parallel): the inverse of the camera rays (:func:`_raw_rays`), which are affine
    in (x, y): directions in perspective, origins when parallel."""
    z = np.zeros(1)
    o0, d0 = _raw_rays(scene, z, z)
    ox, dx = _raw_rays(scene, z + 1.0, z)
    oy, dy = _raw_rays(scene, z, z + 1.0)
    o0, d0, ox, dx, oy, dy = o0[0], d0[0], ox[0], dx[0], oy[0], dy[0]
    if scene.camera.projection == "parallel":
        ex, ey = ox - o0, oy - o0
        v = P - o0
        nx, ny = np.cross(ey, d0), np.cross(d0, ex)
        return _dot(v, nx) / np.dot(ex, nx), _dot(v, ny) / np.dot(ey, ny), np.ones(P.shape[:-1], bool)
    ex, ey = dx - d0, dy - d0
    v = P - o0
    nz = np.cross(ex, ey)
    w = _dot(v, nz)
    front = w * np.dot(d0, nz) > 0.0
    with np.errstate(invalid="ignore", divide="ignore"):
        return _dot(v, np.cross(ey, d0)) / w, _dot(v, np.cross(d0, ex)) / w, front


NB_MARGIN = 1e-5  # kernels/neighbours.h: of the window coordinates' magnitude


def _projections(scene: Scene, geo: FlatGeometry):
    """Per face, its projection (kernels/shade.cl nb_project, computed here in float64): valid (every
    corner in front of the eye), box (F, 4) x min, x max, y min, y max, mag (the largest |coordinate|),
    edges (F, 3, 3): per edge opposite corner k, the unit inward normal and offset d of the line
    (n . (x, y) = d), or (0, 0, -inf) where the projected area is not far above its rounding."""
    xs, ys, fr = zip(*(_window_of(scene, X) for X in (geo.A, geo.B, geo.C)))
    x, y = np.stack(xs, -1), np.stack(ys, -1)  # (F, 3)
    valid = np.all(fr, axis=0) & np.all(np.isfinite(x) & np.isfinite(y), axis=-1)
    x, y = np.where(valid[:, None], x, 0.0), np.where(valid[:, None], y, 0.0)
    box = np.stack([x.min(-1), x.max(-1), y.min(-1), y.max(-1)], -1)
    mag = np.abs(box).max(-1)
    area2 = (x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0]) - (y[:, 1] - y[:, 0]) * (x[:, 2] - x[:, 0])
    a, b = [1, 2, 0], [2, 0, 1]  # edge k runs from corner a[k] to b[k]
    ex, ey = x[:, b] - x[:, a], y[:, b] - y[:, a]
    length = np.hypot(ex, ey)
    oriented = np.abs(area2) > 10.0 * NB_MARGIN * (1.0 + mag) * length.max(-1)
    sgn = np.where(area2 > 0.0, 1.0, -1.0)[:, None]
    keep = oriented[:, None] & (length > 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        nx = np.where(keep, -sgn * ey / length, 0.0)
        ny = np.where(keep, sgn * ex / length, 0.0)
    d = np.where(keep, nx * x[:, a] + ny * y[:, a], -np.inf)
    return valid, box, mag, np.stack([nx, ny, d], -1)


def _cover(scene: Scene, geo: FlatGeometry, face, cand, reach):
    """Per pixel and candidate (H, W, 36): whether the candidate's projection may meet the
    footprint's window box (centre +- reach): false only where it is valid and its bounding box or
    one of its edge lines lies apart from the box by more than NB_MARGIN (1 + |x| + |y| + mag)."""
    H, W = face.shape
    valid, box, mag, edges = _projections(scene, geo)
    cs = np.where(cand >= 0, cand, 0)
    xc = np.arange(W)[None, :, None] + 0.5
    yc = (H - 1 - np.arange(H))[:, None, None] + 0.5
    m = NB_MARGIN * (1.0 + np.abs(xc) + np.abs(yc) + mag[cs])
    bx = box[cs]
    r = reach + m
    apart = ((bx[..., 1] < xc - r) | (bx[..., 0] > xc + r) | (bx[..., 3] < yc - r) | (bx[..., 2] > yc + r))
    e = edges[cs]  # (H, W, 36, 3, 3)
    nx, ny, d = e[..., 0], e[..., 1], e[..., 2]
    dist = nx * xc[..., None] + ny * yc[..., None] - d + reach * (np.abs(nx) + np.abs(ny))
    apart |= np.any(dist < -m[..., None], axis=-1)
    return (cand >= 0) & ~(valid[cs] & apart)


def _alone(may, face, cand):
    """Per pixel: whether the centre face is the only candidate that may cover the footprint
    (:func:`_cover`)."""
    return (may.sum(-1) == 1) & np.any(may & (cand == face[..., None]), axis=-1)


def _walk_edges(c, nb, prev):
    """The edge each walk crosses: the most negative barycentric (the first of equal ones)
    whose neighbour is not the face it came from (-1 none: the ray passes a fold there)."""
    allowed = (c < 0.0) & ((nb < 0) | (nb != prev[:, None]))
    k = np.argmin(np.where(allowed, c, np.inf), axis=-1)
    return np.where(allowed.any(axis=-1), k, -1)


def _walk(geo: FlatGeometry, adj, start, o, d, max_walk):
    """The walk across edges from faces ``start`` (N,) for rays (N, 3), never straight back
    over the edge it came across: (status (N,) 1 hit, 2 background (a boundary edge), 0
    nothing; face; point)."""
    n = start.shape[0]
    status = np.zeros(n, dtype=np.int64)
    cur = start.copy()
    prev = np.full(n, -1, dtype=np.int64)
    P = np.zeros((n, 3))
    live = cur >= 0
    for step in range(max_walk + 1):
        idx = np.nonzero(live)[0]
        if idx.size == 0:
            break
        f = cur[idx]
        Pp, ok = _plane_points(o[idx], d[idx], geo.A[f], geo.Ng[f])
        ok &= _dot(d[idx], geo.Ng[f]) != 0.0
        c = signed_barycentrics(Pp, geo.A[f], geo.B[f], geo.C[f])
        inside = ok & np.all(c >= 0.0, axis=-1)
        status[idx[inside]] = 1
        P[idx[inside]] = Pp[inside]
        live[idx[~ok | inside]] = False
        go = ok & ~inside
        if step == max_walk:
            live[idx[go]] = False
            break
        k = _walk_edges(c, adj[f], prev[idx])
        fold = go & (k < 0)
        nb = adj[f, np.maximum(k, 0)]
        go &= ~fold
        boundary = go & (nb == -1)
        status[idx[boundary]] = 2
        live[idx[fold | boundary | (go & (nb < -1))]] = False
        step_on = go & (nb >= 0)
        prev[idx[step_on]] = f[step_on]
        cur[idx[step_on]] = nb[step_on]
    return status, cur, P


def render_neighbours(scene: Scene, options=None, meshes=None, face=None) -> dict:
    """Footprint shading under ``edges = "neighbours"`` (clrender/neighbours.py), in float64.

    Every footprint sample (:func:`footprint_samples`) that the pixel's face contains (signed
    barycentrics, the ray meeting its plane) is shaded as in :func:`render_footprint` where
    nothing can occlude it: the neighbourhood sees that face alone, or no other candidate's
    projection (bounding box and edge lines, :func:`_cover`) may meet the footprint's window box
    (:func:`_alone`).  Any other
    sample's camera ray (through its window position, as supersampling's) is tested
    (:func:`watertight_hits`) against the candidates: the distinct faces of the
    pixel's 3 x 3 neighbourhood in ``face`` (the one-sample visibility, default the centre rays'
    nearest faces) and their edge neighbours (:func:`edge_neighbours`).  The nearest hit (ties:
    the lower id) is shaded with its own face's field, facing and view vector.  Else a walk
    from the candidate nearest to holding the ray (the largest smallest barycentric of its plane
    point) crosses, at most ``max_walk`` times, the edge of the most negative barycentric (not
    straight back to the face it came from) until a face holds the ray's plane point; a boundary
    edge makes the sample background.  Else the sample is background where the neighbourhood
    holds background, else today's rule (the centre face's field, eq. (3) against the enlarged
    triangle).  Background samples count in the mean.  Background pixels beside a face resolve
    their samples (window rays) the same way where some candidate's projection may meet their
    footprint; the others stay background.  With one sample at the pixel's centre (both
    patterns at one sample) the sample's ray is the one-sample visibility's own: the rule is
    today's footprint x1 there, no ray tests.

    Returns
    -------
    dict
        ``rgb`` (H, W, 3); ``face``; ``stats``: tested / off_centre / walked / background /
        fallback sample counts.
    """
    opts = (scene.shading if options is None else options).with_(edges="enlarged")  # the fallback's test
    max_walk = int((scene.shading if options is None else options).max_walk)
    geo = flatten_scene(scene, meshes)
    fp = footprint_samples(scene, opts, meshes, geometry=geo, face=face)
    face = fp["face"]
    H, W = face.shape
    S = fp["offsets"].shape[0]
    bgc = _f64(scene.render.background)
    adj = edge_neighbours(geo)
    cand, bg_near, uniform = _candidates(face, adj)
    reach = 1.0 / np.sqrt(np.pi) if opts.footprint == "ellipse" else 0.5
    may = _cover(scene, geo, face, cand, reach)
    alone = uniform | _alone(may, face, cand)
    P, valid = fp["P"], fp["valid"]
    hit = face >= 0
    col = np.zeros((H, W, S, 3))
    counted = np.zeros((H, W, S), dtype=bool)
    stats = dict.fromkeys(("tested", "off_centre", "walked", "background", "fallback"), 0)
    # contained samples: today's shading on the centre face
    fh = np.where(hit, face, 0)
    c_all = signed_barycentrics(np.where(valid[..., None], P, 0.0), geo.A[fh][:, :, None], geo.B[fh][:, :, None],
                                geo.C[fh][:, :, None])
    contained = (hit & alone)[..., None] & valid & np.all(c_all >= 0.0, axis=-1)
    s_face = _facing(geo, fh, view_vectors(scene, geo.A[fh]))  # (H, W, 1)

    def today(mask):
        """Today's rule at the samples ``mask`` (H, W, S): (colour, accepted)."""
        j, i, s = np.nonzero(mask)
        f = face[j, i]
        N, acc = _footprint_normals(opts, geo, f, P[j, i, s][:, None, :], s_face[j, i][:, None, :])
        Pp = P[j, i, s][:, None, :]
        colr = _shade_faces(scene, geo, f[:, None], Pp, N, view_vectors(scene, Pp), opts)[:, 0]
        return (j, i, s), colr, acc[:, 0] & valid[j, i, s]

    if S == 1 and np.all(fp["offsets"] == 0.5):
        # one sample, at the pixel's centre: its ray is the one-sample visibility's, which lands
        # on `face` by definition (or on nothing): today's footprint x1, the centre's shading
        where, colr, _ = today(hit[..., None])
        rgb = np.empty((H, W, 3))
        rgb[...] = bgc
        rgb[where[0], where[1]] = colr
        return {"rgb": rgb, "face": face, "stats": stats}
    where, colr, _ = today(contained)
    col[where], counted[where] = colr, True
    # the rest: rays resolved against the candidates
    # background pixels whose footprint no candidate may reach stay background, untested
    todo = (hit[..., None] & ~contained) | ((~hit & may.any(-1))[..., None] & np.ones(S, bool))
    j, i, s = np.nonzero(todo)
    stats["tested"] = int(j.size)
    if j.size:
        # each sample's own window ray, as supersampling traces it (not the ray through its
        # plane point, which the anisotropy clamp pulls towards the pixel's centre)
        off = fp["offsets"][s]
        if opts.footprint == "ellipse":
            off = 0.5 + concentric_disk(off) / np.sqrt(np.pi)
        o, d = _raw_rays(scene, i + off[:, 0], (H - 1 - j) + off[:, 1])
        cf = cand[j, i]  # (N, 36)
        cs = np.where(cf >= 0, cf, 0)
        hitm, t = watertight_hits(o, d, geo.A[cs], geo.B[cs], geo.C[cs])
        hitm &= cf >= 0
        t = np.where(hitm, t, np.inf)
        tmin = t.min(axis=1)
        best = np.where(hitm & (t == tmin[:, None]), cf, np.iinfo(np.int64).max).min(axis=1)
        found = np.isfinite(tmin)
        res_face = np.where(found, best, -1)
        res_P = o + np.where(found, tmin, 0.0)[:, None] * d
        # the walk, for the rays no candidate holds
        rest = np.nonzero(~found)[0]
        status = np.where(found, 1, 0)
        walked = np.zeros(j.size, bool)
        if rest.size:
            # the start: the candidate nearest to holding the ray (the largest smallest
            # signed barycentric of its plane point; the first of equal ones)
            cr = cs[rest]
            Pl, okp = _plane_points(o[rest][:, None, :], d[rest][:, None, :], geo.A[cr], geo.Ng[cr])
            okp &= cf[rest] >= 0
            low = signed_barycentrics(Pl, geo.A[cr], geo.B[cr], geo.C[cr]).min(axis=-1)
            low = np.where(okp, low, -np.inf)
            first = np.argmax(low, axis=1)
            start = np.where(okp.any(axis=1), cf[rest][np.arange(rest.size), first], -1)
            st, wf, wP = _walk(geo, adj, start, o[rest], d[rest], max_walk)
            status[rest] = st
            res_face[rest] = np.where(st == 1, wf, -1)
            res_P[rest] = wP
            walked[rest] = st == 1
        # shading of the resolved samples
        got = status == 1
        if np.any(got):
            f = res_face[got]
            Pp = res_P[got][:, None, :]
            sf = _facing(geo, f, view_vectors(scene, geo.A[f]))[:, None, :]
            N, _ = _footprint_normals(opts, geo, f, Pp, sf)
            col[j[got], i[got], s[got]] = _shade_faces(scene, geo, f[:, None], Pp, N, view_vectors(scene, Pp),
                                                        opts)[:, 0]
            counted[j[got], i[got], s[got]] = True
        background = ~got & ((status == 2) | bg_near[j, i])
        col[j[background], i[background], s[background]] = bgc
        counted[j[background], i[background], s[background]] = True
        fall = ~got & ~background
        if np.any(fall):
            mask = np.zeros((H, W, S), bool)
            mask[j[fall], i[fall], s[fall]] = True
            where, colr, acc = today(mask)
            col[where] = colr
            counted[where] = acc
        stats.update(off_centre=int(np.count_nonzero(got & (res_face != face[j, i]))),
                     walked=int(np.count_nonzero(walked)), background=int(np.count_nonzero(background)),
                     fallback=int(np.count_nonzero(fall)))
    cnt = counted.sum(axis=2)
    with np.errstate(invalid="ignore"):
        mean = np.where(counted[..., None], col, 0.0).sum(axis=2) / np.maximum(cnt, 1)[..., None]
    rgb = np.empty((H, W, 3))
    rgb[...] = bgc
    rgb[hit | (cnt > 0)] = mean[hit | (cnt > 0)]
    none = hit & (cnt == 0)
    if np.any(none):  # no sample counted: the centre sample's shading, as render_footprint
        centre = render_footprint(scene, opts.with_(samples=1), meshes)["rgb"]
        rgb[none] = centre[none]
    return {"rgb": rgb, "face": face, "stats": stats}
