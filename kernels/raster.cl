/* raster.cl: the visibility pass.  Triangles are rasterised in homogeneous
 * window coordinates h = (x w, y w, w) (Olano and Greer's 2D homogeneous
 * rasterisation), which needs no clipping: a triangle crossing the eye plane
 * or behind the eye is tested exactly, and the near plane is a per-sample
 * depth test.  Stages, all on the device, no atomics, deterministic:
 *
 *   transform_vertices -> setup_triangles (edge functions, the pixel box of
 *   every sample the edge test can accept) -> count_bins -> bin_totals ->
 *   scan_bins -> bin_offsets -> scatter_bins (per tile, its triangles in id
 *   order: a counting sort by (tile, chunk of triangle ids)) ->
 *   rasterize_tiles (CPUs: one work-item walks a tile's list and, per
 *   triangle, only the pixels of its box) or rasterize_pixels (GPUs,
 *   RASTER_PER_PIXEL: one work-item per pixel of a TILE x TILE work-group).
 *
 * Every (pixel, sample) gets the triangle with the smallest depth > near that
 * passes the three edge tests, ties to the lowest id (lists are in id order,
 * the depth compare is strict).  Which samples are tested depends only on the
 * sample and the triangle, never on the tile, the region or the variant, and
 * the edge value is always e.x * sx + e.y * sy + e.z from the same stored
 * coefficients: a region of the image is bit-identical to the whole.
 *
 * Watertight: a shared edge's function is cross(h_a, h_b) in one triangle and
 * cross(h_b, h_a) in the other, exact negatives of each other as long as no
 * multiply-add is fused (FP_CONTRACT OFF); ties (a sample exactly on the
 * edge) go to the side the edge normal points into by a fixed rule.
 */
#pragma OPENCL FP_CONTRACT OFF

#ifndef TILE
#define TILE 16
#endif
#ifndef RASTER_SAMPLES
#define RASTER_SAMPLES 1
#endif
#define RS RASTER_SAMPLES

#if defined(cl_khr_fp64) && !defined(BOX_FLOAT)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double breal;
typedef double3 breal3;
typedef double4 breal4;
#define BOX_SLACK 1e-3
#else
typedef float breal;
typedef float3 breal3;
typedef float4 breal4;
#define BOX_SLACK 0.25f /* float box vertices: about 1e-4 px of rounding at 4k, kept far inside */
#endif

/* h = M (v, 1) row by row; M's rows: x w, y w, w, depth along the view axis. */
__kernel void transform_vertices(global const float *verts, int n, global const float *M,
                                 global float4 *hom)
{
    int i = get_global_id(0);
    if (i >= n) return;
    float x = verts[3 * i], y = verts[3 * i + 1], z = verts[3 * i + 2];
    float4 h;
    h.x = M[0] * x + M[1] * y + M[2] * z + M[3];
    h.y = M[4] * x + M[5] * y + M[6] * z + M[7];
    h.z = M[8] * x + M[9] * y + M[10] * z + M[11];
    h.w = M[12] * x + M[13] * y + M[14] * z + M[15];
    hom[i] = h;
}

inline float3 cross_exact(float3 a, float3 b)
{
    return (float3)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

inline breal3 cross_b(breal3 a, breal3 b)
{
    return (breal3)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

/* A float window coordinate -> a pixel index, clamped first so the conversion cannot overflow. */
inline int pixel_floor(breal v, int lo, int hi)
{
    return (int)floor(clamp(v, (breal)(lo - 1), (breal)(hi + 1)));
}

/* The box of every sample the edge test can accept, in pixels of the full image.
 * For a sample p inside the image (|sx| <= xlim, |sy| <= ylim) the float value
 * fl(e.x sx + e.y sy + e.z) differs from the exact one by at most
 * rho = 4u (|e.x| xlim + |e.y| ylim + |e.z|) (three roundings, u = 2^-24), so
 * "fl >= 0" implies e.p + rho >= 0: the triangle of the three lines moved out
 * by rho contains every accepted sample.  Its corners are the lines' pairwise
 * crossings.  It is bounded iff each corner lies on the inner side of the third
 * line (det(l0, l1, l2) / corner.z > 0); else (a sliver whose float edges do not
 * form a triangle) the caller falls back to the projected vertices' box.  The
 * vertices' own box is not enough: e.z loses up to ~|h|^2 u to cancellation, so
 * the float edges of a small triangle far from the window origin sit up to a
 * pixel away from h.xy / h.z. */
inline int edge_box(float4 e0, float4 e1, float4 e2, float xlim, float ylim, breal4 *box)
{
    const breal u4 = (breal)(4.0 / 16777216.0);
    breal3 l0 = (breal3)((breal)e0.x, (breal)e0.y, (breal)e0.z);
    breal3 l1 = (breal3)((breal)e1.x, (breal)e1.y, (breal)e1.z);
    breal3 l2 = (breal3)((breal)e2.x, (breal)e2.y, (breal)e2.z);
    l0.z += u4 * (fabs(l0.x) * xlim + fabs(l0.y) * ylim + fabs(l0.z)) + (breal)1e-30;
    l1.z += u4 * (fabs(l1.x) * xlim + fabs(l1.y) * ylim + fabs(l1.z)) + (breal)1e-30;
    l2.z += u4 * (fabs(l2.x) * xlim + fabs(l2.y) * ylim + fabs(l2.z)) + (breal)1e-30;
    breal3 c2 = cross_b(l0, l1), c0 = cross_b(l1, l2), c1 = cross_b(l2, l0);
    breal D = dot(l2, c2);
    int ok = (D > 0 && c0.z > 0 && c1.z > 0 && c2.z > 0) || (D < 0 && c0.z < 0 && c1.z < 0 && c2.z < 0);
    if (!ok) return 0;
    breal x0 = c0.x / c0.z, x1 = c1.x / c1.z, x2 = c2.x / c2.z;
    breal y0 = c0.y / c0.z, y1 = c1.y / c1.z, y2 = c2.y / c2.z;
    *box = (breal4)(fmin(x0, fmin(x1, x2)), fmin(y0, fmin(y1, y2)), fmax(x0, fmax(x1, x2)),
                    fmax(y0, fmax(y1, y2)));
    return isfinite(box->x) && isfinite(box->y) && isfinite(box->z) && isfinite(box->w);
}

/* Per triangle: the three oriented edge functions (w holds the opposite
 * vertex's depth) and the pixels to test: an int4 (x0, y0, x1, y1) of full-image
 * window pixels (y up) clamped to the region, empty when x1 < x0.  A pixel's
 * samples lie in [px, px + 1] x [py, py + 1]. */
__kernel void setup_triangles(global const float4 *hom, global const int *faces, int n_tri,
                              float near_depth, int wx0, int wy0, int W, int H, float xlim, float ylim,
                              global float4 *edges, global int4 *rect)
{
    int t = get_global_id(0);
    if (t >= n_tri) return;
    float4 h0 = hom[faces[3 * t]], h1 = hom[faces[3 * t + 1]], h2 = hom[faces[3 * t + 2]];
    float3 e0 = cross_exact(h1.xyz, h2.xyz);
    float3 e1 = cross_exact(h2.xyz, h0.xyz);
    float3 e2 = cross_exact(h0.xyz, h1.xyz);
    float det = dot(h0.xyz, e0);
    int4 r = (int4)(0, 0, -1, -1);
    int in_front = (h0.w > near_depth) || (h1.w > near_depth) || (h2.w > near_depth);
    int xa = wx0, ya = wy0, xb = wx0 + W - 1, yb = wy0 + H - 1; /* the region, full-image pixels */
    if (det != 0.0f && isfinite(det) && in_front) {
        float sgn = det > 0.0f ? 1.0f : -1.0f; /* orient the edges inwards */
        float4 f0 = (float4)(sgn * e0, h0.w), f1 = (float4)(sgn * e1, h1.w), f2 = (float4)(sgn * e2, h2.w);
        edges[3 * t] = f0;
        edges[3 * t + 1] = f1;
        edges[3 * t + 2] = f2;
        if (h0.z > 0.0f && h1.z > 0.0f && h2.z > 0.0f) {
            breal4 b;
            breal slack = BOX_SLACK;
            if (!edge_box(f0, f1, f2, xlim, ylim, &b)) {
                /* fallback: the projected vertices, a pixel wider */
                float x0 = h0.x / h0.z, x1 = h1.x / h1.z, x2 = h2.x / h2.z;
                float y0 = h0.y / h0.z, y1 = h1.y / h1.z, y2 = h2.y / h2.z;
                b = (breal4)(fmin(x0, fmin(x1, x2)), fmin(y0, fmin(y1, y2)), fmax(x0, fmax(x1, x2)),
                             fmax(y0, fmax(y1, y2)));
                slack = (breal)1.0;
            }
            if (isfinite(b.x) && isfinite(b.y) && isfinite(b.z) && isfinite(b.w))
                r = (int4)(max(pixel_floor(b.x - slack, xa, xb), xa), max(pixel_floor(b.y - slack, ya, yb), ya),
                           min(pixel_floor(b.z + slack, xa, xb), xb), min(pixel_floor(b.w + slack, ya, yb), yb));
        } else if (h0.z > 0.0f || h1.z > 0.0f || h2.z > 0.0f) {
            r = (int4)(xa, ya, xb, yb); /* crosses the eye plane: every pixel */
        }
        if (r.z < r.x || r.w < r.y) r = (int4)(0, 0, -1, -1);
    }
    rect[t] = r;
}

/* A triangle's pixel box -> its rectangle of region tiles (empty: x1 < x0). */
inline int4 tile_rect(int4 r, int wx0, int wy0)
{
    if (r.z < r.x) return (int4)(0, 0, -1, -1);
    return (int4)((r.x - wx0) / TILE, (r.y - wy0) / TILE, (r.z - wx0) / TILE, (r.w - wy0) / TILE);
}

/* Binning, a counting sort without atomics: chunk c (one work-item) counts its
 * triangles [c chunk, (c + 1) chunk) per tile into cnt[tile][c]. */
__kernel void count_bins(global const int4 *rect, int n_tri, int chunk, int n_tx, int n_tiles, int n_chunks,
                         int wx0, int wy0, global int *cnt)
{
    int c = get_global_id(0);
    if (c >= n_chunks) return;
    for (int k = 0; k < n_tiles; ++k) cnt[k * n_chunks + c] = 0;
    int end = min(n_tri, (c + 1) * chunk);
    for (int t = c * chunk; t < end; ++t) {
        int4 tr = tile_rect(rect[t], wx0, wy0);
        for (int ty = tr.y; ty <= tr.w; ++ty)
            for (int tx = tr.x; tx <= tr.z; ++tx) cnt[(ty * n_tx + tx) * n_chunks + c] += 1;
    }
}

__kernel void bin_totals(global const int *cnt, int n_tiles, int n_chunks, global int *tile_first)
{
    int k = get_global_id(0);
    if (k >= n_tiles) return;
    int sum = 0;
    for (int c = 0; c < n_chunks; ++c) sum += cnt[k * n_chunks + c];
    tile_first[k + 1] = sum;
}

/* One work-item: tile_first[k] = pairs in tiles before k (tile_first[n_tiles]: all). */
__kernel void scan_bins(global int *tile_first, int n_tiles)
{
    if (get_global_id(0) != 0) return;
    int run = 0;
    tile_first[0] = 0;
    for (int k = 1; k <= n_tiles; ++k) {
        run += tile_first[k];
        tile_first[k] = run;
    }
}

/* cnt[tile][c] -> where chunk c's first triangle of that tile goes. */
__kernel void bin_offsets(global int *cnt, global const int *tile_first, int n_tiles, int n_chunks)
{
    int k = get_global_id(0);
    if (k >= n_tiles) return;
    int run = tile_first[k];
    for (int c = 0; c < n_chunks; ++c) {
        int n = cnt[k * n_chunks + c];
        cnt[k * n_chunks + c] = run;
        run += n;
    }
}

/* Each chunk writes its triangles, in id order, into the tiles' lists: per tile,
 * chunk by chunk, so a tile's list ascends in triangle id. */
__kernel void scatter_bins(global const int4 *rect, int n_tri, int chunk, int n_tx, int n_chunks,
                           int wx0, int wy0, global int *cnt, global int *tile_tris)
{
    int c = get_global_id(0);
    if (c >= n_chunks) return;
    int end = min(n_tri, (c + 1) * chunk);
    for (int t = c * chunk; t < end; ++t) {
        int4 tr = tile_rect(rect[t], wx0, wy0);
        for (int ty = tr.y; ty <= tr.w; ++ty)
            for (int tx = tr.x; tx <= tr.z; ++tx) {
                int slot = (ty * n_tx + tx) * n_chunks + c;
                tile_tris[cnt[slot]] = t;
                cnt[slot] += 1;
            }
    }
}

/* Edge test with the tie rule: on the edge, inside iff the edge normal points
 * to +x (or, vertical edge... to +y), so exactly one of two neighbours wins. */
inline int edge_inside(float s, float4 e)
{
    return s > 0.0f || (s == 0.0f && (e.x > 0.0f || (e.x == 0.0f && e.y > 0.0f)));
}

/* One sample against one triangle: hit = the edge tests and the near plane
 * accept it, at depth d.  q_i = e_i.y * sy, so s_i is exactly
 * e_i.x * sx + e_i.y * sy + e_i.z as written. */
#define SAMPLE_TEST(sx, q0, q1, q2, hit, d)                                                   \
    do {                                                                                      \
        float s0_ = e0.x * (sx) + (q0) + e0.z;                                                \
        float s1_ = e1.x * (sx) + (q1) + e1.z;                                                \
        float s2_ = e2.x * (sx) + (q2) + e2.z;                                                \
        (hit) = 0;                                                                            \
        if (edge_inside(s0_, e0) && edge_inside(s1_, e1) && edge_inside(s2_, e2)) {           \
            float sum_ = s0_ + s1_ + s2_;                                                     \
            if (sum_ > 0.0f) {                                                                \
                (d) = (s0_ * e0.w + s1_ * e1.w + s2_ * e2.w) / sum_;                          \
                (hit) = (d) > near_depth;                                                     \
            }                                                                                 \
        }                                                                                     \
    } while (0)

#ifndef RASTER_PER_PIXEL
/* CPUs: worker w handles tiles w, w + n_workers, ...; per tile it walks the
 * tile's triangles and, per triangle, only the pixels of its box.  Depth and
 * id live in the worker's own TILE x TILE x RS scratch (no other work-item
 * touches them), written out to the image when the tile is done. */
__kernel void rasterize_tiles(global const int *tile_first, global const int *tile_tris,
                              global const float4 *edges, global const int4 *rect,
                              global const float *offsets, int sample_base, int n_samples_total,
                              float near_depth, int W, int H, int wx0, int wy0, int n_tx, int n_tiles,
                              global float *zscratch, global int *iscratch, global int *vis
#ifdef COUNT_COVERAGE
                              , global int *hscratch, global int *coverage
#endif
                              )
{
    int worker = get_global_id(0), n_workers = get_global_size(0);
    global float *zb = zscratch + (size_t)worker * (TILE * TILE * RS);
    global int *ib = iscratch + (size_t)worker * (TILE * TILE * RS);
#ifdef COUNT_COVERAGE
    global int *hb = hscratch + (size_t)worker * (TILE * TILE * RS);
#endif
    float ox[RS], oy[RS];
    for (int s = 0; s < RS; ++s) {
        ox[s] = offsets[2 * (sample_base + s)];
        oy[s] = offsets[2 * (sample_base + s) + 1];
    }
    for (int tile = worker; tile < n_tiles; tile += n_workers) {
        int lx0 = (tile % n_tx) * TILE, ly0 = (tile / n_tx) * TILE;
        int tw = min(TILE, W - lx0), th = min(TILE, H - ly0);
        int ax0 = wx0 + lx0, ay0 = wy0 + ly0; /* full-image pixel of the tile's corner */
        for (int i = 0; i < TILE * TILE * RS; ++i) {
            zb[i] = INFINITY;
            ib[i] = -1;
#ifdef COUNT_COVERAGE
            hb[i] = 0;
#endif
        }
        int end = tile_first[tile + 1];
        for (int k = tile_first[tile]; k < end; ++k) {
            int t = tile_tris[k];
            int4 r = rect[t];
            int x0 = max(r.x, ax0), x1 = min(r.z, ax0 + tw - 1);
            int y0 = max(r.y, ay0), y1 = min(r.w, ay0 + th - 1);
            float4 e0 = edges[3 * t], e1 = edges[3 * t + 1], e2 = edges[3 * t + 2];
            for (int py = y0; py <= y1; ++py) {
                float q0[RS], q1[RS], q2[RS];
                for (int s = 0; s < RS; ++s) {
                    float sy = (float)py + oy[s];
                    q0[s] = e0.y * sy;
                    q1[s] = e1.y * sy;
                    q2[s] = e2.y * sy;
                }
                int cell = ((py - ay0) * TILE + (x0 - ax0)) * RS;
                for (int px = x0; px <= x1; ++px, cell += RS) {
                    for (int s = 0; s < RS; ++s) {
                        float depth;
                        int hit;
                        SAMPLE_TEST((float)px + ox[s], q0[s], q1[s], q2[s], hit, depth);
                        if (hit) {
#ifdef COUNT_COVERAGE
                            hb[cell + s] += 1;
#endif
                            if (depth < zb[cell + s]) {
                                zb[cell + s] = depth;
                                ib[cell + s] = t;
                            }
                        }
                    }
                }
            }
        }
        for (int ly = 0; ly < th; ++ly) {
            /* image rows run downwards */
            size_t out = ((size_t)(H - 1 - (ly0 + ly)) * W + lx0) * n_samples_total + sample_base;
            int cell = ly * TILE * RS;
            for (int lx = 0; lx < tw; ++lx, out += n_samples_total, cell += RS)
                for (int s = 0; s < RS; ++s) {
                    vis[out + s] = ib[cell + s];
#ifdef COUNT_COVERAGE
                    coverage[out + s] = hb[cell + s];
#endif
                }
        }
    }
}
#else
/* GPUs: one work-group per TILE x TILE tile, one work-item per pixel, its
 * samples in registers; a triangle whose box misses the pixel is skipped. */
__kernel void rasterize_pixels(global const int *tile_first, global const int *tile_tris,
                               global const float4 *edges, global const int4 *rect,
                               global const float *offsets, int sample_base, int n_samples_total,
                               float near_depth, int W, int H, int wx0, int wy0, int n_tx, int n_tiles,
                               global int *vis
#ifdef COUNT_COVERAGE
                               , global int *coverage
#endif
                               )
{
    int lx = get_global_id(0), ly = get_global_id(1);
    int px = wx0 + lx, py = wy0 + ly;
    int tile = get_group_id(1) * n_tx + get_group_id(0);
    float sx[RS], sy[RS], best[RS];
    int id[RS];
#ifdef COUNT_COVERAGE
    int hits[RS];
#endif
    for (int s = 0; s < RS; ++s) {
        sx[s] = (float)px + offsets[2 * (sample_base + s)];
        sy[s] = (float)py + offsets[2 * (sample_base + s) + 1];
        best[s] = INFINITY;
        id[s] = -1;
#ifdef COUNT_COVERAGE
        hits[s] = 0;
#endif
    }
    int end = tile_first[tile + 1];
    for (int k = tile_first[tile]; k < end; ++k) {
        int t = tile_tris[k];
        int4 r = rect[t];
        if (px < r.x || px > r.z || py < r.y || py > r.w) continue;
        float4 e0 = edges[3 * t], e1 = edges[3 * t + 1], e2 = edges[3 * t + 2];
        for (int s = 0; s < RS; ++s) {
            float depth;
            int hit;
            SAMPLE_TEST(sx[s], e0.y * sy[s], e1.y * sy[s], e2.y * sy[s], hit, depth);
            if (hit) {
#ifdef COUNT_COVERAGE
                hits[s] += 1;
#endif
                if (depth < best[s]) { best[s] = depth; id[s] = t; }
            }
        }
    }
    if (lx >= W || ly >= H) return;
    size_t out = ((size_t)(H - 1 - ly) * W + lx) * n_samples_total + sample_base; /* rows run downwards */
    for (int s = 0; s < RS; ++s) {
        vis[out + s] = id[s];
#ifdef COUNT_COVERAGE
        coverage[out + s] = hits[s];
#endif
    }
}
#endif
