/* raster.cl: the visibility pass.  Triangles are rasterised in homogeneous
 * window coordinates h = (x w, y w, w) (Olano and Greer's 2D homogeneous
 * rasterisation), which needs no clipping: a triangle crossing the eye plane
 * or behind the eye is tested exactly, and the near plane is a per-sample
 * depth test.  Stages, all on the device, no atomics, deterministic:
 *
 *   transform_vertices -> setup_triangles (edge functions, a depth bound, the
 *   pixel box of every sample the edge test can accept) -> count_bins ->
 *   bin_totals -> scan_bins -> bin_offsets -> scatter_bins (per tile and
 *   orientation, its triangles in id order: a counting sort by (bin, chunk of
 *   triangle ids))
 *   -> rasterize_tiles (CPUs: one work-item walks a tile's list and, per
 *   triangle, only the rows of its box, RVW pixels at a time; front faces
 *   first, then the others unless hidden behind the tile's farthest depth)
 *   or rasterize_pixels (GPUs, RASTER_PER_PIXEL: one work-item per pixel of a
 *   TILE x TILE work-group).
 *
 * Every (pixel, sample) gets the triangle with the smallest depth > near that
 * passes the three edge tests, ties to the lowest id (the order-free minimum
 * of (depth, id)).  Which samples are tested depends only on the sample and
 * the triangle, never on the tile, the region or the kernel, and an edge's
 * value at a sample is always e.x (sx - o.x) + e.y (sy - o.y) + e.z, from the
 * same stored coefficients and origin o: a region of the image is
 * bit-identical to the whole, and the two kernels to each other.
 *
 * Watertight: a shared edge's function is cross(h_a, h_b) in one triangle and
 * cross(h_b, h_a) in the other (both relative to the pixel of the edge's lower
 * vertex index), exact negatives of each other as long as no multiply-add is
 * fused (FP_CONTRACT OFF); ties (a sample exactly on the edge) go to the side
 * the edge normal points into by a fixed rule.
 */
#pragma OPENCL FP_CONTRACT OFF
#include "builtins.h" /* CLR_INLINE_BUILTINS: the wheel's PoCL gets inline builtins */
#include "transpose.h"

#ifndef TILE
#define TILE 16
#endif
#ifndef RASTER_SAMPLES
#define RASTER_SAMPLES 1
#endif
#define RS RASTER_SAMPLES
#define CLR_CAT_(a, b) a##b
#define CLR_CAT(a, b) CLR_CAT_(a, b)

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

/* h = M (v, 1) row by row; M's rows: x w, y w, w, depth along the view axis.
 * vpos: the window position h.xy / h.z and its rounded pixel, the origin of the
 * edge functions of the edges the vertex starts (setup_triangles); zero behind
 * the eye. */
__kernel void transform_vertices(global const float *verts, int n, global const float *M,
                                 global float4 *hom, global float4 *vpos)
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
    float4 v = (float4)(0.0f);
    if (h.z > 0.0f) {
        float2 p = (float2)(h.x / h.z, h.y / h.z);
        /* rint by the 1.5 * 2^23 trick (|p| <= 2^22, round to nearest even): builtin rint is a call */
        if (isfinite(p.x) && isfinite(p.y)) v = (float4)(p, (clamp(p, -4194304.0f, 4194304.0f) + 12582912.0f) - 12582912.0f);
    }
    vpos[i] = v;
}

inline float3 cross_exact(float3 a, float3 b)
{
    return (float3)(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

/* h relative to the window point o: (x - o.x w, y - o.y w, w). */
inline float3 moved(float4 h, float2 o)
{
    return (float3)(h.x - o.x * h.z, h.y - o.y * h.z, h.z);
}

/* The edge function of the edge a -> b, relative to the origin of its lower
 * vertex index: the triangle on the other side computes the same origin, the
 * same moved points and cross(b, a), the exact negative.  Relative to a point
 * next to the edge its coefficients keep float32's precision; relative to the
 * window corner e.z cancelled to about |h|^2 u, moving a small triangle's
 * edges up to a pixel at 2k resolution. */
inline float3 edge_function(float4 ha, float4 hb, float4 pa, float4 pb, int a, int b, float2 *o)
{
    *o = a < b ? pa.zw : pb.zw;
    return cross_exact(moved(ha, *o), moved(hb, *o));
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

/* The edge line e.(p - o, 1) = 0 as l.(p, 1) = 0, moved out by rho: the float
 * test fl(e.x (sx - o.x) + e.y (sy - o.y) + e.z) >= 0 at a sample within
 * reach of o (|p - o| <= reach) implies l.(p, 1) + rho >= 0, with rho bounding
 * four roundings, 5u (|e.x| reach + |e.y| reach + |e.z|), u = 2^-24. */
inline breal3 moved_out_line(float4 e, float2 o, breal reach)
{
    const breal u4 = (breal)(5.0 / 16777216.0); /* 4 roundings and then some */
    breal3 l = (breal3)((breal)e.x, (breal)e.y, (breal)e.z - (breal)e.x * o.x - (breal)e.y * o.y);
    l.z += u4 * ((fabs((breal)e.x) + fabs((breal)e.y)) * reach + fabs((breal)e.z)) + (breal)1e-30;
    return l;
}

/* The box of the triangle of three lines (inside: all >= 0); 0 if they bound none:
 * its corners are the pairwise crossings, and it is the lines' +++ cell iff each
 * corner lies on the inner side of the third line (det(l0, l1, l2) / corner.z > 0).
 * Branch-free, so that PoCL can run several work-items in SIMD lanes. */
__attribute__((always_inline)) inline int lines_box(breal3 l0, breal3 l1, breal3 l2, breal4 *box)
{
    breal3 c2 = cross_b(l0, l1), c0 = cross_b(l1, l2), c1 = cross_b(l2, l0);
    breal D = l2.x * c2.x + l2.y * c2.y + l2.z * c2.z;
    breal i0 = D / c0.z, i1 = D / c1.z, i2 = D / c2.z; /* > 0 iff the corner is on the inner side */
    int ok = i0 > 0 && i1 > 0 && i2 > 0;
    i0 = (breal)1 / c0.z;
    i1 = (breal)1 / c1.z;
    i2 = (breal)1 / c2.z;
    breal x0 = c0.x * i0, x1 = c1.x * i1, x2 = c2.x * i2;
    breal y0 = c0.y * i0, y1 = c1.y * i1, y2 = c2.y * i2;
    *box = (breal4)(fmin(x0, fmin(x1, x2)), fmin(y0, fmin(y1, y2)), fmax(x0, fmax(x1, x2)),
                    fmax(y0, fmax(y1, y2)));
    return ok && isfinite(box->x) && isfinite(box->y) && isfinite(box->z) && isfinite(box->w);
}

/* Per triangle: the three oriented edge functions (w holds the opposite
 * vertex's depth); aux: their origins o0 o1 | o2, the orientation (+-1: the
 * sign the edges were flipped by, which side faces the window) and zlo, a lower
 * bound of every depth the triangle's samples can get (0: none); and the pixels
 * to test: an int4 (x0, y0, x1, y1) of full-image window pixels (y up) clamped
 * to the region, empty when x1 < x0.  A pixel's samples lie in
 * [px, px + 1] x [py, py + 1].  The box is the float edges' own triangle,
 * moved out by the test's rounding (every sample the test accepts is inside
 * it), clipped to the projected vertices' box widened by its own size plus a
 * pixel: a degenerate sliver whose float edges cross far away is held to its
 * neighbourhood.  The same for every region: pixels are full-image pixels, the
 * box depends on the triangle only. */
__kernel void setup_triangles(global const float4 *hom, global const float4 *vpos, global const int *faces,
                              global const int *cull, int n_tri, float near_depth, int wx0, int wy0, int W, int H,
                              global float4 *edges, global float4 *aux, global int4 *rect)
{
    int t = get_global_id(0);
    if (t >= n_tri) return;
    int v0 = faces[3 * t], v1 = faces[3 * t + 1], v2 = faces[3 * t + 2];
    float4 h0 = hom[v0], h1 = hom[v1], h2 = hom[v2];
    float4 p0 = vpos[v0], p1 = vpos[v1], p2 = vpos[v2];
    float2 o0, o1, o2;
    float3 e0 = edge_function(h1, h2, p1, p2, v1, v2, &o0);
    float3 e1 = edge_function(h2, h0, p2, p0, v2, v0, &o1);
    float3 e2 = edge_function(h0, h1, p0, p1, v0, v1, &o2);
    float3 m0 = moved(h0, o0);
    float det = m0.x * e0.x + m0.y * e0.y + m0.z * e0.z;
    int in_front = (h0.w > near_depth) || (h1.w > near_depth) || (h2.w > near_depth);
    int valid = det != 0.0f && isfinite(det) && in_front;
    /* culling (VTK's, clrender/prepare.py CULL_CODES): 1 front faces, 2 back faces; the
     * front is counter-clockwise in the window (OpenGL's), det > 0 */
    int c = cull[t];
    if ((c == 1 && det > 0.0f) || (c == 2 && det < 0.0f)) valid = 0;
    float sgn = det > 0.0f ? 1.0f : -1.0f; /* orient the edges inwards */
    float4 f0 = (float4)(sgn * e0, h0.w), f1 = (float4)(sgn * e1, h1.w), f2 = (float4)(sgn * e2, h2.w);
    /* depth = sum s_i w_i / sum s_i with s_i >= 0: at least min w (1 - 6u) in float */
    float wmin = fmin(h0.w, fmin(h1.w, h2.w));
    float zlo = wmin > 0.0f && isfinite(wmin) ? wmin * (1.0f - 16.0f / 16777216.0f) : 0.0f;
    edges[3 * t] = f0;
    edges[3 * t + 1] = f1;
    edges[3 * t + 2] = f2;
    aux[2 * t] = (float4)(o0, o1);
    aux[2 * t + 1] = (float4)(o2, sgn, zlo);
    /* the box: all three vertices in front of the eye plane */
    breal4 v = (breal4)(fmin(p0.x, fmin(p1.x, p2.x)), fmin(p0.y, fmin(p1.y, p2.y)),
                        fmax(p0.x, fmax(p1.x, p2.x)), fmax(p0.y, fmax(p1.y, p2.y)));
    breal grow = fmax(v.z - v.x, v.w - v.y) + (breal)1.0;
    breal4 lim = v + (breal4)(-grow, -grow, grow, grow);
    breal reach = (breal)3.0 * grow + (breal)2.0; /* from any origin to any point of lim */
    breal4 b;
    int tight = lines_box(moved_out_line(f0, o0, reach), moved_out_line(f1, o1, reach),
                          moved_out_line(f2, o2, reach), &b);
    b = tight ? (breal4)(fmax(b.x, lim.x), fmax(b.y, lim.y), fmin(b.z, lim.z), fmin(b.w, lim.w)) : lim;
    b += (breal4)(-BOX_SLACK, -BOX_SLACK, BOX_SLACK, BOX_SLACK);
    int xa = wx0, ya = wy0, xb = wx0 + W - 1, yb = wy0 + H - 1; /* the region, full-image pixels */
    int4 r = (int4)(max(pixel_floor(b.x, xa, xb), xa), max(pixel_floor(b.y, ya, yb), ya),
                    min(pixel_floor(b.z, xa, xb), xb), min(pixel_floor(b.w, ya, yb), yb));
    int all_front = h0.z > 0.0f && h1.z > 0.0f && h2.z > 0.0f;
    int any_front = h0.z > 0.0f || h1.z > 0.0f || h2.z > 0.0f;
    int finite = isfinite(b.x) && isfinite(b.y) && isfinite(b.z) && isfinite(b.w);
    if (!(all_front && finite)) r = (int4)(0, 0, -1, -1);
    if (any_front && !all_front) r = (int4)(xa, ya, xb, yb); /* crosses the eye plane: every pixel */
    if (!valid || r.z < r.x || r.w < r.y) r = (int4)(0, 0, -1, -1);
    rect[t] = r;
}

#ifdef RVW
/* setup_triangles on RVW triangles per work-item in SIMD lanes (CPUs): PoCL's
 * work-group vectoriser leaves setup_triangles scalar (its float4 / double
 * arithmetic is vector-typed, which LLVM's loop vectoriser does not widen), a
 * latency-bound chain of about 500 scalar instructions per triangle.  Lane l
 * computes triangle t0 + l with the same IEEE operations in the same order
 * (FP_CONTRACT OFF), so the buffers are bit for bit setup_triangles' ones
 * (tests/test_raster.py compares them). */
/* forced inlining, not at -cl-opt-disable: the forced inliner's noalias scopes are what
 * Oclgrind 21.10 cannot run (as CLR_INLINE_HOT in common.h) */
#ifdef __OPTIMIZE__
#define LANES_INLINE __attribute__((always_inline))
#else
#define LANES_INLINE
#endif
/* double8 on AVX2 targets: "changes the ABI" of functions that are all inlined */
#pragma clang diagnostic ignored "-Wpsabi"
typedef CLR_CAT(float, RVW) sfloatv;
typedef CLR_CAT(int, RVW) sintv;
#if defined(cl_khr_fp64) && !defined(BOX_FLOAT)
typedef CLR_CAT(double, RVW) sbrealv;
typedef CLR_CAT(long, RVW) sbmaskv;
#define TO_BREALV CLR_CAT(CLR_BI(convert_double), RVW)
#define BMASK_TO_INT CLR_CAT(CLR_BI(convert_int), RVW)
#else
typedef sfloatv sbrealv;
typedef sintv sbmaskv;
#define TO_BREALV(x) (x)
#define BMASK_TO_INT(x) (x)
#endif
#define SVLOAD CLR_CAT(CLR_BI(vload), RVW)
#define SVSTORE CLR_CAT(CLR_BI(vstore), RVW)
#define TO_SINTV CLR_CAT(CLR_BI(convert_int), RVW)

/* base[idx[l] * stride + k] for the lanes */
inline sfloatv lanes_gather(global const float *base, const int *idx, int stride, int k)
{
    float tmp[RVW];
    for (int l = 0; l < RVW; ++l) tmp[l] = base[idx[l] * stride + k];
    return SVLOAD(0, tmp);
}

typedef struct { sfloatv x, y, z; } sv3;
typedef struct { sbrealv x, y, z; } sb3;

inline sv3 sv3_cross(sv3 a, sv3 b)
{
    sv3 c;
    c.x = a.y * b.z - a.z * b.y;
    c.y = a.z * b.x - a.x * b.z;
    c.z = a.x * b.y - a.y * b.x;
    return c;
}

inline sb3 sb3_cross(sb3 a, sb3 b)
{
    sb3 c;
    c.x = a.y * b.z - a.z * b.y;
    c.y = a.z * b.x - a.x * b.z;
    c.z = a.x * b.y - a.y * b.x;
    return c;
}

/* A vertex's h and vpos for the lanes (vertex indices v). */
typedef struct { sfloatv hx, hy, hz, hw, px, py, rx, ry; } svert;

#if RVW == 8 && !defined(CLR_NO_TRANSPOSE)
/* 8 lanes: one 8 x 8 in-register transpose (kernels/transpose.h) instead of scalar loads and
 * lane inserts (perf: the set-up's gathers and its lane-by-lane record stores were most of its
 * instructions).  Data movement only: the same bits. */
#define SETUP_TRANSPOSE
#define S_TRANSPOSE(v, w) CLR_TRANSPOSE8(v, w) /* w[j][l] = v[l][j] */
#define S_CAT8(a, b) __builtin_shufflevector(a, b, 0, 1, 2, 3, 4, 5, 6, 7) /* float4, float4 -> float8 */
#endif

LANES_INLINE inline svert lanes_vertex(global const float *hom, global const float *vpos, const int *v)
{
    svert a;
#ifdef SETUP_TRANSPOSE
    float8 r[8], c[8]; /* r[l]: lane l's h and vpos; c[j]: component j of every lane */
#pragma unroll
    for (int l = 0; l < 8; ++l)
        r[l] = S_CAT8(vload4(v[l], hom), vload4(v[l], vpos));
    S_TRANSPOSE(r, c)
    a.hx = c[0]; a.hy = c[1]; a.hz = c[2]; a.hw = c[3];
    a.px = c[4]; a.py = c[5]; a.rx = c[6]; a.ry = c[7];
#else
    a.hx = lanes_gather(hom, v, 4, 0); a.hy = lanes_gather(hom, v, 4, 1);
    a.hz = lanes_gather(hom, v, 4, 2); a.hw = lanes_gather(hom, v, 4, 3);
    a.px = lanes_gather(vpos, v, 4, 0); a.py = lanes_gather(vpos, v, 4, 1);
    a.rx = lanes_gather(vpos, v, 4, 2); a.ry = lanes_gather(vpos, v, 4, 3);
#endif
    return a;
}

/* edge_function for the lanes: origin of the lower vertex index (ia < ib per lane). */
inline sv3 lanes_edge(svert a, svert b, const int *ia, const int *ib, sfloatv *ox, sfloatv *oy)
{
    int lo[RVW];
    for (int l = 0; l < RVW; ++l) lo[l] = -(ia[l] < ib[l]);
    sintv a_lower = SVLOAD(0, lo);
    *ox = select(b.rx, a.rx, a_lower);
    *oy = select(b.ry, a.ry, a_lower);
    sv3 ma, mb;
    ma.x = a.hx - *ox * a.hz; ma.y = a.hy - *oy * a.hz; ma.z = a.hz;
    mb.x = b.hx - *ox * b.hz; mb.y = b.hy - *oy * b.hz; mb.z = b.hz;
    return sv3_cross(ma, mb);
}

/* moved_out_line for the lanes */
inline sb3 lanes_line(sv3 e, sfloatv ox, sfloatv oy, sbrealv reach)
{
    const sbrealv u4 = (sbrealv)((breal)(5.0 / 16777216.0));
    sbrealv ex = TO_BREALV(e.x), ey = TO_BREALV(e.y), ez = TO_BREALV(e.z);
    sb3 l;
    l.x = ex;
    l.y = ey;
    l.z = ez - ex * TO_BREALV(ox) - ey * TO_BREALV(oy);
    l.z += u4 * ((fabs(ex) + fabs(ey)) * reach + fabs(ez)) + (sbrealv)((breal)1e-30);
    return l;
}

/* lines_box for the lanes: its mask (-1 where the lines bound a cell) and box */
LANES_INLINE inline sbmaskv lanes_box(sb3 l0, sb3 l1, sb3 l2, sbrealv *bx0, sbrealv *by0,
                                                        sbrealv *bx1, sbrealv *by1)
{
    sb3 c2 = sb3_cross(l0, l1), c0 = sb3_cross(l1, l2), c1 = sb3_cross(l2, l0);
    sbrealv D = l2.x * c2.x + l2.y * c2.y + l2.z * c2.z;
    const sbrealv zero = (sbrealv)((breal)0), one = (sbrealv)((breal)1);
    sbmaskv ok = (D / c0.z > zero) & (D / c1.z > zero) & (D / c2.z > zero);
    sbrealv i0 = one / c0.z, i1 = one / c1.z, i2 = one / c2.z;
    sbrealv x0 = c0.x * i0, x1 = c1.x * i1, x2 = c2.x * i2;
    sbrealv y0 = c0.y * i0, y1 = c1.y * i1, y2 = c2.y * i2;
    *bx0 = fmin(x0, fmin(x1, x2));
    *by0 = fmin(y0, fmin(y1, y2));
    *bx1 = fmax(x0, fmax(x1, x2));
    *by1 = fmax(y0, fmax(y1, y2));
    return ok & isfinite(*bx0) & isfinite(*by0) & isfinite(*bx1) & isfinite(*by1);
}

inline sintv lanes_pixel_floor(sbrealv v, int lo, int hi)
{
    return TO_SINTV(floor(clamp(v, (breal)(lo - 1), (breal)(hi + 1))));
}

__kernel void setup_triangles_lanes(global const float4 *hom4, global const float4 *vpos4, global const int *faces,
                                    global const int *cull, int n_tri, float near_depth, int wx0, int wy0, int W, int H,
                                    global float4 *edges, global float4 *aux, global int4 *rect)
{
    int t0 = get_global_id(0) * RVW;
    if (t0 >= n_tri) return;
    global const float *hom = (global const float *)hom4, *vpos = (global const float *)vpos4;
    int i0[RVW], i1[RVW], i2[RVW], cc[RVW];
    for (int l = 0; l < RVW; ++l) { /* lanes past the end repeat the last triangle, stored by none */
        int t = min(t0 + l, n_tri - 1);
        i0[l] = faces[3 * t];
        i1[l] = faces[3 * t + 1];
        i2[l] = faces[3 * t + 2];
        cc[l] = cull[t];
    }
    svert a = lanes_vertex(hom, vpos, i0), b = lanes_vertex(hom, vpos, i1), c = lanes_vertex(hom, vpos, i2);
    sfloatv o0x, o0y, o1x, o1y, o2x, o2y;
    sv3 e0 = lanes_edge(b, c, i1, i2, &o0x, &o0y);
    sv3 e1 = lanes_edge(c, a, i2, i0, &o1x, &o1y);
    sv3 e2 = lanes_edge(a, b, i0, i1, &o2x, &o2y);
    sfloatv m0x = a.hx - o0x * a.hz, m0y = a.hy - o0y * a.hz;
    sfloatv det = m0x * e0.x + m0y * e0.y + a.hz * e0.z;
    const sfloatv fzero = (sfloatv)(0.0f);
    sintv in_front = (a.hw > near_depth) | (b.hw > near_depth) | (c.hw > near_depth);
    sintv valid = (det != fzero) & isfinite(det) & in_front;
    /* culling as setup_triangles': 1 front faces (det > 0), 2 back faces */
    sintv code = SVLOAD(0, cc);
    valid &= ~(((code == (sintv)(1)) & (det > fzero)) | ((code == (sintv)(2)) & (det < fzero)));
    sfloatv sgn = select((sfloatv)(-1.0f), (sfloatv)(1.0f), det > fzero);
    e0.x *= sgn; e0.y *= sgn; e0.z *= sgn;
    e1.x *= sgn; e1.y *= sgn; e1.z *= sgn;
    e2.x *= sgn; e2.y *= sgn; e2.z *= sgn;
    sfloatv wmin = fmin(a.hw, fmin(b.hw, c.hw));
    sfloatv zlo = select(fzero, wmin * (1.0f - 16.0f / 16777216.0f), (wmin > fzero) & isfinite(wmin));
    /* the box */
    sbrealv vx0 = TO_BREALV(fmin(a.px, fmin(b.px, c.px))), vy0 = TO_BREALV(fmin(a.py, fmin(b.py, c.py)));
    sbrealv vx1 = TO_BREALV(fmax(a.px, fmax(b.px, c.px))), vy1 = TO_BREALV(fmax(a.py, fmax(b.py, c.py)));
    sbrealv grow = fmax(vx1 - vx0, vy1 - vy0) + (sbrealv)((breal)1.0);
    sbrealv limx0 = vx0 + -grow, limy0 = vy0 + -grow, limx1 = vx1 + grow, limy1 = vy1 + grow;
    sbrealv reach = (sbrealv)((breal)3.0) * grow + (sbrealv)((breal)2.0);
    sbrealv bx0, by0, bx1, by1;
    sbmaskv tight = lanes_box(lanes_line(e0, o0x, o0y, reach), lanes_line(e1, o1x, o1y, reach),
                              lanes_line(e2, o2x, o2y, reach), &bx0, &by0, &bx1, &by1);
    bx0 = select(limx0, fmax(bx0, limx0), tight);
    by0 = select(limy0, fmax(by0, limy0), tight);
    bx1 = select(limx1, fmin(bx1, limx1), tight);
    by1 = select(limy1, fmin(by1, limy1), tight);
    bx0 += (sbrealv)(-BOX_SLACK); by0 += (sbrealv)(-BOX_SLACK);
    bx1 += (sbrealv)(BOX_SLACK); by1 += (sbrealv)(BOX_SLACK);
    int xa = wx0, ya = wy0, xb = wx0 + W - 1, yb = wy0 + H - 1;
    sintv rx = max(lanes_pixel_floor(bx0, xa, xb), (sintv)(xa)), ry = max(lanes_pixel_floor(by0, ya, yb), (sintv)(ya));
    sintv rz = min(lanes_pixel_floor(bx1, xa, xb), (sintv)(xb)), rw = min(lanes_pixel_floor(by1, ya, yb), (sintv)(yb));
    sintv all_front = (a.hz > fzero) & (b.hz > fzero) & (c.hz > fzero);
    sintv any_front = (a.hz > fzero) | (b.hz > fzero) | (c.hz > fzero);
    sintv finite = BMASK_TO_INT(isfinite(bx0) & isfinite(by0) & isfinite(bx1) & isfinite(by1));
    sintv empty = ~(all_front & finite), every = any_front & ~all_front;
    rx = select(select(rx, (sintv)(0), empty), (sintv)(xa), every);
    ry = select(select(ry, (sintv)(0), empty), (sintv)(ya), every);
    rz = select(select(rz, (sintv)(-1), empty), (sintv)(xb), every);
    rw = select(select(rw, (sintv)(-1), empty), (sintv)(yb), every);
    sintv none = ~valid | (rz < rx) | (rw < ry);
    rx = select(rx, (sintv)(0), none);
    ry = select(ry, (sintv)(0), none);
    rz = select(rz, (sintv)(-1), none);
    rw = select(rw, (sintv)(-1), none);
    int n = min(RVW, n_tri - t0);
#ifdef SETUP_TRANSPOSE
    /* lane l's 24 words (edges 12, aux 8, rect 4) as three rows of 8 */
    float8 v[8], w[8];
    v[0] = e0.x; v[1] = e0.y; v[2] = e0.z; v[3] = a.hw; v[4] = e1.x; v[5] = e1.y; v[6] = e1.z; v[7] = b.hw;
    S_TRANSPOSE(v, w)
#pragma unroll
    for (int l = 0; l < 8; ++l)
        if (l < n) vstore8(w[l], 0, (global float *)(edges + 3 * (t0 + l)));
    v[0] = e2.x; v[1] = e2.y; v[2] = e2.z; v[3] = c.hw; v[4] = o0x; v[5] = o0y; v[6] = o1x; v[7] = o1y;
    S_TRANSPOSE(v, w)
#pragma unroll
    for (int l = 0; l < 8; ++l)
        if (l < n) {
            edges[3 * (t0 + l) + 2] = w[l].lo;
            aux[2 * (t0 + l)] = w[l].hi;
        }
    v[0] = o2x; v[1] = o2y; v[2] = sgn; v[3] = zlo;
    v[4] = as_float8(rx); v[5] = as_float8(ry); v[6] = as_float8(rz); v[7] = as_float8(rw);
    S_TRANSPOSE(v, w)
#pragma unroll
    for (int l = 0; l < 8; ++l)
        if (l < n) {
            aux[2 * (t0 + l) + 1] = w[l].lo;
            rect[t0 + l] = as_int4(w[l].hi);
        }
#else
    /* lane by lane into the records */
    float f[27][RVW];
    int r4[4][RVW];
    SVSTORE(e0.x, 0, f[0]); SVSTORE(e0.y, 0, f[1]); SVSTORE(e0.z, 0, f[2]); SVSTORE(a.hw, 0, f[3]);
    SVSTORE(e1.x, 0, f[4]); SVSTORE(e1.y, 0, f[5]); SVSTORE(e1.z, 0, f[6]); SVSTORE(b.hw, 0, f[7]);
    SVSTORE(e2.x, 0, f[8]); SVSTORE(e2.y, 0, f[9]); SVSTORE(e2.z, 0, f[10]); SVSTORE(c.hw, 0, f[11]);
    SVSTORE(o0x, 0, f[12]); SVSTORE(o0y, 0, f[13]); SVSTORE(o1x, 0, f[14]); SVSTORE(o1y, 0, f[15]);
    SVSTORE(o2x, 0, f[16]); SVSTORE(o2y, 0, f[17]); SVSTORE(sgn, 0, f[18]); SVSTORE(zlo, 0, f[19]);
    SVSTORE(rx, 0, r4[0]); SVSTORE(ry, 0, r4[1]); SVSTORE(rz, 0, r4[2]); SVSTORE(rw, 0, r4[3]);
    for (int l = 0; l < n; ++l) {
        int t = t0 + l;
        edges[3 * t] = (float4)(f[0][l], f[1][l], f[2][l], f[3][l]);
        edges[3 * t + 1] = (float4)(f[4][l], f[5][l], f[6][l], f[7][l]);
        edges[3 * t + 2] = (float4)(f[8][l], f[9][l], f[10][l], f[11][l]);
        aux[2 * t] = (float4)(f[12][l], f[13][l], f[14][l], f[15][l]);
        aux[2 * t + 1] = (float4)(f[16][l], f[17][l], f[18][l], f[19][l]);
        rect[t] = (int4)(r4[0][l], r4[1][l], r4[2][l], r4[3][l]);
    }
#endif
}
#endif

/* A triangle's pixel box -> its rectangle of region tiles (empty: x1 < x0). */
inline int4 tile_rect(int4 r, int wx0, int wy0)
{
    if (r.z < r.x) return (int4)(0, 0, -1, -1);
    return (int4)((r.x - wx0) / TILE, (r.y - wy0) / TILE, (r.z - wx0) / TILE, (r.w - wy0) / TILE);
}

/* A triangle's bin in its tile: 0 for orientation +1, 1 for -1 (aux's sign), so that the tile
 * kernel reads the tile's front faces as one list and its back faces as another (issue 17: one
 * pass over each, no per-pair orientation branch; the per-pixel kernel reads both as one). */
inline int orientation_bin(global const float4 *aux, int t)
{
    return aux[2 * t + 1].z < 0.0f;
}

/* Binning, a counting sort without atomics: chunk c (one work-item) counts its
 * triangles [c chunk, (c + 1) chunk) per bin (2 tile + orientation_bin) into cnt[c][bin]. */
__kernel void count_bins(global const int4 *rect, global const float4 *aux, int n_tri, int chunk, int n_tx,
                         int n_bins16, int n_chunks, int wx0, int wy0, global int *cnt)
{
    int c = get_global_id(0);
    if (c >= n_chunks) return;
    global int *mine = cnt + (size_t)c * n_bins16;
    for (int k = 0; k < n_bins16; ++k) mine[k] = 0;
    int end = min(n_tri, (c + 1) * chunk);
    for (int t = c * chunk; t < end; ++t) {
        int4 tr = tile_rect(rect[t], wx0, wy0);
        int o = orientation_bin(aux, t);
        for (int ty = tr.y; ty <= tr.w; ++ty)
            for (int tx = tr.x; tx <= tr.z; ++tx) mine[2 * (ty * n_tx + tx) + o] += 1;
    }
}

/* Bin totals and offsets, 16 bins per work-item along rows of cnt (whose rows
 * are n_tiles16 = the bins rounded up to 16 long): cache lines, not strides.  Here
 * and in scan_bins a "tile" is a bin: the host passes 2 n_tiles of them.
 * Plain arrays, not int16: PoCL 3.0's LLVM cannot lower int16 here. */
__kernel void bin_totals(global const int *cnt, int n_tiles, int n_tiles16, int n_chunks, global int *tile_first)
{
    int k = 16 * get_global_id(0);
    if (k >= n_tiles) return;
    int sum[16];
    for (int j = 0; j < 16; ++j) sum[j] = 0;
    for (int c = 0; c < n_chunks; ++c) {
        global const int *row = cnt + (size_t)c * n_tiles16 + k;
        for (int j = 0; j < 16; ++j) sum[j] += row[j];
    }
    for (int j = 0; j < 16; ++j) tile_first[k + j + 1] = sum[j]; /* tile_first has n_tiles16 + 1 entries */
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

/* cnt[c][tile] -> where chunk c's first triangle of that tile goes. */
__kernel void bin_offsets(global int *cnt, global const int *tile_first, int n_tiles, int n_tiles16, int n_chunks)
{
    int k = 16 * get_global_id(0);
    if (k >= n_tiles) return;
    int run[16];
    for (int j = 0; j < 16; ++j) run[j] = tile_first[k + j];
    for (int c = 0; c < n_chunks; ++c) {
        global int *row = cnt + (size_t)c * n_tiles16 + k;
        for (int j = 0; j < 16; ++j) {
            int n = row[j];
            row[j] = run[j];
            run[j] += n;
        }
    }
}

/* Each chunk writes its triangles, in id order, into the bins' lists: per bin,
 * chunk by chunk, so a bin's list ascends in triangle id.  tile_zlo[k] is the
 * depth bound zlo of triangle tile_tris[k] (aux), so that the tile kernel skips a
 * hidden triangle by reading its list in order, without the triangle's records
 * (perf: a third of the skipped pairs' time was that random load). */
__kernel void scatter_bins(global const int4 *rect, global const float4 *aux, int n_tri, int chunk, int n_tx,
                           int n_bins16, int n_chunks, int wx0, int wy0, global int *cnt, global int *tile_tris,
                           global float *tile_zlo)
{
    int c = get_global_id(0);
    if (c >= n_chunks) return;
    global int *next = cnt + (size_t)c * n_bins16;
    int end = min(n_tri, (c + 1) * chunk);
    for (int t = c * chunk; t < end; ++t) {
        int4 tr = tile_rect(rect[t], wx0, wy0);
        float4 a1 = aux[2 * t + 1];
        int o = a1.z < 0.0f; /* orientation_bin */
        for (int ty = tr.y; ty <= tr.w; ++ty)
            for (int tx = tr.x; tx <= tr.z; ++tx) {
                int k = next[2 * (ty * n_tx + tx) + o]++;
                tile_tris[k] = t;
                tile_zlo[k] = a1.w;
            }
    }
}

/* Edge test with the tie rule: on the edge, inside iff the edge normal points
 * to +x (or, vertical edge... to +y), so exactly one of two neighbours wins. */
inline int edge_tie(float4 e)
{
    return e.x > 0.0f || (e.x == 0.0f && e.y > 0.0f);
}

#define EDGE_VALUE(e, o, sx, sy) ((e).x * ((sx) - (o).x) + (e).y * ((sy) - (o).y) + (e).z)

#ifndef RASTER_PER_PIXEL
/* CPUs: worker w handles tiles w, w + n_workers, ...; per tile it walks the
 * tile's triangles and, per triangle, only the rows of its box, RVW pixels of a
 * row at a time in SIMD lanes (PoCL does not vectorise this loop nest itself).
 * Depth and id live in the worker's own scratch, one TILE x TILE plane per
 * sample (no other work-item touches it), written out when the tile is done.
 * Lane for lane the arithmetic is the per-pixel kernel's, in the same order.
 *
 * Two passes, one per orientation bin of the tile (count_bins): first the
 * triangles whose orientation is front_sign (the side facing the eye on
 * closed meshes), then the others, skipping a triangle whose depth bound zlo
 * exceeds the tile's farthest depth so far (a hidden back face, usually).  The
 * result is the order-free minimum of (depth, id), as the per-pixel kernel's;
 * the coverage count visits every triangle. */
#ifndef RVW
#define RVW 8
#endif
#if TILE % RVW
#error "TILE must be a multiple of RVW"
#endif
#ifndef PREFETCH_AHEAD
#define PREFETCH_AHEAD 6
#endif
constant int LANE_INDEX[16] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15};
typedef CLR_CAT(float, RVW) floatv;
typedef CLR_CAT(int, RVW) intv;
#define CONVERT_FLOATV CLR_CAT(CLR_BI(convert_float), RVW)
#define VLOADV CLR_CAT(CLR_BI(vload), RVW)
#define VSTOREV CLR_CAT(CLR_BI(vstore), RVW)

/* max over RVW lanes */
inline float lanes_max(floatv v)
{
#if RVW == 16
    float8 a = fmax(v.lo, v.hi);
    float4 b = fmax(a.lo, a.hi);
#elif RVW == 8
    float4 b = fmax(v.lo, v.hi);
#elif RVW == 4
    float4 b = v;
#endif
#if RVW >= 4
    float2 c = fmax(b.lo, b.hi);
    return fmax(c.x, c.y);
#elif RVW == 2
    return fmax(v.x, v.y);
#else
    return v;
#endif
}

/* some lane's sign bit set: an OR tree and one branch.  PoCL 3.1's any() of an int8 tests the
 * lanes one by one, four extracts and four branches (perf annotate), in the hottest loop.
 * Where clang has its vector reductions, one OR reduction (kernels/common.h ANY). */
inline int lanes_any(intv m)
{
#if defined(CLR_MASK_REDUCE) && RVW > 1 && !defined(CLR_BUILTIN_ANY)
    return CLR_REDUCED_ANY(m);
#else
#if RVW == 16
    int8 a8 = m.lo | m.hi;
    int4 a = a8.lo | a8.hi;
#elif RVW == 8
    int4 a = m.lo | m.hi;
#elif RVW == 4
    int4 a = m;
#endif
#if RVW >= 4
    int2 b = a.lo | a.hi;
    return (b.x | b.y) < 0;
#elif RVW == 2
    return (m.x | m.y) < 0;
#else
    return m < 0;
#endif
#endif
}

__kernel void rasterize_tiles(global const int *tile_first, global const int *tile_tris, global const float *tile_zlo,
                              global const float4 *edges, global const float4 *aux, global const int4 *rect,
                              global const float *offsets, int sample_base, int n_samples_total,
                              float near_depth, int W, int H, int wx0, int wy0, int n_tx, int n_tiles,
                              float front_sign, global float *zscratch, global int *iscratch, global int *vis
#ifdef COUNT_COVERAGE
                              , global int *hscratch, global int *coverage
#endif
                              )
{
    const int plane = TILE * TILE;
    int worker = get_global_id(0), n_workers = get_global_size(0);
    global float *zb = zscratch + (size_t)worker * (plane * RS);
    global int *ib = iscratch + (size_t)worker * (plane * RS);
#ifdef COUNT_COVERAGE
    global int *hb = hscratch + (size_t)worker * (plane * RS);
#endif
    intv lane = VLOADV(0, LANE_INDEX);
    float ox[RS], oy[RS];
    for (int s = 0; s < RS; ++s) {
        ox[s] = offsets[2 * (sample_base + s)];
        oy[s] = offsets[2 * (sample_base + s) + 1];
    }
    for (int tile = worker; tile < n_tiles; tile += n_workers) {
        int lx0 = (tile % n_tx) * TILE, ly0 = (tile / n_tx) * TILE;
        int tw = min(TILE, W - lx0), th = min(TILE, H - ly0);
        int ax0 = wx0 + lx0, ay0 = wy0 + ly0; /* full-image pixel of the tile's corner */
        /* the tile's two bins (count_bins): orientation +1, then -1; front_sign's first */
        int b0 = tile_first[2 * tile], b1 = tile_first[2 * tile + 1], b2 = tile_first[2 * tile + 2];
        if (b0 == b2) { /* no triangle: background, without the scratch planes' set-up and scans */
            for (int ly = 0; ly < th; ++ly) {
                size_t out = ((size_t)(H - 1 - (ly0 + ly)) * W + lx0) * n_samples_total + sample_base;
                for (int lx = 0; lx < tw; ++lx, out += n_samples_total)
                    for (int s = 0; s < RS; ++s) {
                        vis[out + s] = -1;
#ifdef COUNT_COVERAGE
                        coverage[out + s] = 0;
#endif
                    }
            }
            continue;
        }
        for (int i = 0; i < plane * RS; i += RVW) {
            VSTOREV((floatv)INFINITY, 0, zb + i);
            VSTOREV((intv)(-1), 0, ib + i);
#ifdef COUNT_COVERAGE
            VSTOREV((intv)(0), 0, hb + i);
#endif
        }
        float zfar = INFINITY; /* the farthest depth in the tile after pass 0 */
        for (int pass = 0; pass < 2; ++pass) {
            int first_bin = (pass == 0) == (front_sign > 0.0f); /* 1: the +1 bin [b0, b1) */
            int first = first_bin ? b0 : b1, end = first_bin ? b1 : b2;
#ifdef EXP_SKIP_BACK
            if (pass == 1) end = first;
#endif
            for (int k = first; k < end; ++k) {
#ifndef COUNT_COVERAGE
                if (tile_zlo[k] > zfar) continue; /* every sample of it lies behind the tile's */
#endif
                int t = tile_tris[k];
#ifdef __OPTIMIZE__
                /* a later pair's records, ahead of their use: the loads of a pair's 96 bytes (three
                 * arrays, ids ascending but not adjacent) stalled its first compare (perf: 14 %);
                 * not for a pair that will be skipped as hidden */
                int kn = min(k + PREFETCH_AHEAD, end - 1);
                if (tile_zlo[kn] <= zfar) {
                    int tn = tile_tris[kn];
                    __builtin_prefetch(aux + 2 * tn);
                    __builtin_prefetch(edges + 3 * tn);
                    __builtin_prefetch(edges + 3 * tn + 2);
                    __builtin_prefetch(rect + tn);
                }
#endif
                float4 a0 = aux[2 * t], a1 = aux[2 * t + 1];
                int4 r = rect[t];
                int x0 = max(r.x, ax0), x1 = min(r.z, ax0 + tw - 1);
                int y0 = max(r.y, ay0), y1 = min(r.w, ay0 + th - 1);
                float4 e0 = edges[3 * t], e1 = edges[3 * t + 1], e2 = edges[3 * t + 2];
                float2 o0 = a0.xy, o1 = a0.zw, o2 = a1.xy;
                intv tie0 = (intv)(-edge_tie(e0)), tie1 = (intv)(-edge_tie(e1)), tie2 = (intv)(-edge_tie(e2));
                int c0 = (x0 - ax0) / RVW, c1 = (x1 - ax0) / RVW; /* lane groups of the row */
                for (int py = y0; py <= y1; ++py) {
                    for (int c = c0; c <= c1; ++c) {
                        intv px = (intv)(ax0 + c * RVW) + lane;
                        intv in_box = (px >= (intv)x0) & (px <= (intv)x1);
                        floatv fx = CONVERT_FLOATV(px);
                        int cell = (py - ay0) * TILE + c * RVW;
                        for (int s = 0; s < RS; ++s) {
                            float sy = (float)py + oy[s];
                            float q0 = e0.y * (sy - o0.y), q1 = e1.y * (sy - o1.y), q2 = e2.y * (sy - o2.y);
                            floatv sx = fx + ox[s];
                            floatv s0 = e0.x * (sx - o0.x) + q0 + e0.z;
                            floatv s1 = e1.x * (sx - o1.x) + q1 + e1.z;
                            floatv s2 = e2.x * (sx - o2.x) + q2 + e2.z;
                            intv m = in_box & ((s0 > 0.0f) | ((s0 == 0.0f) & tie0))
                                            & ((s1 > 0.0f) | ((s1 == 0.0f) & tie1))
                                            & ((s2 > 0.0f) | ((s2 == 0.0f) & tie2));
#ifndef EXP_NO_SKIP
                            if (!lanes_any(m)) continue;
#endif
                            floatv sum = s0 + s1 + s2;
                            floatv d = (s0 * e0.w + s1 * e1.w + s2 * e2.w) / sum;
                            m = m & (sum > 0.0f) & (d > near_depth);
                            int at = s * plane + cell;
#ifdef COUNT_COVERAGE
                            VSTOREV(VLOADV(0, hb + at) - m, 0, hb + at); /* m is -1 where hit */
#endif
                            floatv z = VLOADV(0, zb + at);
                            intv id = VLOADV(0, ib + at);
                            intv nearer = m & ((d < z) | ((d == z) & ((intv)t < id)));
                            VSTOREV(select(z, d, nearer), 0, zb + at);
                            VSTOREV(select(id, (intv)t, nearer), 0, ib + at);
                        }
                    }
                }
            }
            if (pass == 1)
                break; /* the last pass: no later one reads zfar */
            /* the farthest depth over the tile's samples (inf while one is empty) */
            zfar = -INFINITY;
            for (int s = 0; s < RS; ++s)
                for (int ly = 0; ly < th; ++ly)
                    for (int c = 0; c < TILE; c += RVW) {
                        floatv z = VLOADV(0, zb + s * plane + ly * TILE + c);
                        z = select(z, (floatv)(-INFINITY), (intv)(c) + lane >= (intv)tw);
                        zfar = fmax(zfar, lanes_max(z));
                    }
        }
        for (int ly = 0; ly < th; ++ly) {
            /* image rows run downwards */
            size_t out = ((size_t)(H - 1 - (ly0 + ly)) * W + lx0) * n_samples_total + sample_base;
            for (int lx = 0; lx < tw; ++lx, out += n_samples_total)
                for (int s = 0; s < RS; ++s) {
                    int at = s * plane + ly * TILE + lx;
                    vis[out + s] = ib[at];
#ifdef COUNT_COVERAGE
                    coverage[out + s] = hb[at];
#endif
                }
        }
    }
}
#else
/* GPUs: one work-group per TILE x TILE tile, one work-item per pixel, its
 * samples in registers; a triangle whose box misses the pixel is skipped. */
__kernel void rasterize_pixels(global const int *tile_first, global const int *tile_tris,
                               global const float4 *edges, global const float4 *aux, global const int4 *rect,
                               global const float *offsets, int sample_base, int n_samples_total,
                               float near_depth, int W, int H, int wx0, int wy0, int n_tx, int n_tiles,
                               float front_sign, global int *vis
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
    int end = tile_first[2 * tile + 2]; /* both orientation bins (count_bins), as one list */
    for (int k = tile_first[2 * tile]; k < end; ++k) {
        int t = tile_tris[k];
        int4 r = rect[t];
        if (px < r.x || px > r.z || py < r.y || py > r.w) continue;
        float4 e0 = edges[3 * t], e1 = edges[3 * t + 1], e2 = edges[3 * t + 2];
        float4 a0 = aux[2 * t], a1 = aux[2 * t + 1];
        float2 o0 = a0.xy, o1 = a0.zw, o2 = a1.xy;
        int tie0 = edge_tie(e0), tie1 = edge_tie(e1), tie2 = edge_tie(e2);
        for (int s = 0; s < RS; ++s) {
            float s0 = EDGE_VALUE(e0, o0, sx[s], sy[s]);
            float s1 = EDGE_VALUE(e1, o1, sx[s], sy[s]);
            float s2 = EDGE_VALUE(e2, o2, sx[s], sy[s]);
            if (!((s0 > 0.0f || (s0 == 0.0f && tie0)) && (s1 > 0.0f || (s1 == 0.0f && tie1))
                  && (s2 > 0.0f || (s2 == 0.0f && tie2))))
                continue;
            float sum = s0 + s1 + s2;
            float d = (s0 * e0.w + s1 * e1.w + s2 * e2.w) / sum;
            if (!(sum > 0.0f && d > near_depth)) continue;
#ifdef COUNT_COVERAGE
            hits[s] += 1;
#endif
            /* (depth, id) order: the two bins together are not in id order */
            if (d < best[s] || (d == best[s] && t < id[s])) { best[s] = d; id[s] = t; }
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
