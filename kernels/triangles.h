/* triangles.h: per-triangle shading data, packed by clrender/prepare.py.
 * TRI_STRIDE reals per triangle: vertices A B C, vertex normals, the enlarged
 * triangle A' B' C' (eq. (4)), its extrapolated normals (eq. (5)), and the unit
 * geometric normal Ng.  Materials: MAT_STRIDE reals (colour, ka, kd, ks, n). */
#ifndef CLR_TRIANGLES_H
#define CLR_TRIANGLES_H
#include "common.h"
#include "lighting.h"
#include "transpose.h"

#define TRI_STRIDE 40
#define TRI_A 0
#define TRI_B 3
#define TRI_C 6
#define TRI_NA 9
#define TRI_NB 12
#define TRI_NC 15
#define TRI_NG 18 /* reals 0 .. 20: what every mode reads, one span */
#define TRI_EA 21
#define TRI_EB 24
#define TRI_EC 27
#define TRI_ENA 30
#define TRI_ENB 33
#define TRI_ENC 36 /* 39 unused */

/* The enlarged triangle's signed barycentrics come from the original's
 * (bary_enlarged, eq. (4)); only the paper's side-length test reads its vertices. */
#if defined(NEED_ENLARGED) && !defined(EDGES_CLIP) && (defined(BARY_SIDES) || defined(BARY_KAHAN))
#define NEED_ENLARGED_VERTICES
#endif

typedef struct {
    vec3 A, B, C, NA, NB, NC, Ng;
#ifdef NEED_ENLARGED_VERTICES
    vec3 EA, EB, EC;
#endif
#if defined(FIELD_ENLARGED) || defined(FIELD_HYBRID) /* the only readers of the enlarged normals */
    vec3 ENA, ENB, ENC;
#endif
    material_v m;
#ifdef COLOR_DATA /* kernels/colors.h */
    vec3 XA, XB, XC;                /* the corners' colour attributes */
    real_v ckind, cfirst, cw, crows; /* the material's colour data */
    global const real *table;       /* every colour table's texels, RGB */
#ifdef COLOR_TEXTURE
    real_v crepeat, cinterp;        /* the texture's wrap and filter (kernels/texture.h) */
#endif
#endif
} tri_v;

#if VW > 1
/* Lane l's record reals [k0, k0 + n) into rows[j][l]: one pass over the lanes, each
 * reading a contiguous span of its record, where a gather per real passes over the
 * lanes once per real (the same loads and values, about half the instructions). */
#define TRI_SPAN_MAX 21
inline void gather_span(global const real *tris, const int *ids, int k0, int n, real rows[TRI_SPAN_MAX][VW])
{
    for (int l = 0; l < VW; ++l) {
        global const real *p = tris + ids[l] * TRI_STRIDE + k0;
        for (int j = 0; j < n; ++j)
            rows[j][l] = p[j];
    }
}

inline vec3 span_vec3(real rows[TRI_SPAN_MAX][VW], int j)
{
    return v3(VLOAD(rows[j]), VLOAD(rows[j + 1]), VLOAD(rows[j + 2]));
}
#endif

#if VW == 16 && !defined(CLR_NO_TRANSPOSE)
/* Reals [k0, k0 + 16) of every lane's record as one vector per real, out[j]
 * holding real k0 + j of each lane: one vector load per lane, then an
 * in-register transpose, four rounds of zipping vector i with vector i + 8 (a
 * perfect shuffle: after log2(16) of them row l, column j sits at row j,
 * column l).  Written out in full: PoCL keeps the vectors in registers only
 * unrolled.  Measured on this machine: Debian's PoCL 3.1 (AVX-512) spends
 * 5.7 ms of a 1024x1024 frame's CPU time on it against the span copies' 9.3.
 * 8 lanes: the block below; other widths keep the copies. */
#define TRI_TRANSPOSE
#ifdef REAL_DOUBLE
typedef ulong16 lane_mask_t;
#else
typedef uint16 lane_mask_t;
#endif
#define ZIP_LO ((lane_mask_t)(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23))
#define ZIP_HI ((lane_mask_t)(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31))
#define CLR_ZIP(a, b, w, i) w[2 * (i)] = shuffle2(a, b, ZIP_LO); w[2 * (i) + 1] = shuffle2(a, b, ZIP_HI);
#define CLR_ZIP_ROUND(v, w) CLR_ZIP(v[0], v[8], w, 0) CLR_ZIP(v[1], v[9], w, 1) CLR_ZIP(v[2], v[10], w, 2) \
    CLR_ZIP(v[3], v[11], w, 3) CLR_ZIP(v[4], v[12], w, 4) CLR_ZIP(v[5], v[13], w, 5) \
    CLR_ZIP(v[6], v[14], w, 6) CLR_ZIP(v[7], v[15], w, 7)
#define CLR_TRANSPOSE(v, w) CLR_ZIP_ROUND(v, w) CLR_ZIP_ROUND(w, v) CLR_ZIP_ROUND(v, w) CLR_ZIP_ROUND(w, v)

#define CLR_TRANSPOSED v /* an even number of rounds: the result is back in v */
#endif

#if VW == 8 && !defined(CLR_NO_TRANSPOSE)
/* The same at 8 lanes (kernels/transpose.h).  Against the span copies (perf on Debian's PoCL
 * 3.1: a third of a phong x1 frame's shading went to their extract-and-store loop). */
#define TRI_TRANSPOSE
#define CLR_TRANSPOSE(v, w) CLR_TRANSPOSE8(v, w)
#define CLR_TRANSPOSED w /* three rounds: the result is in w */
#endif

#ifdef TRI_TRANSPOSE
#if VW == 8
CLR_DEFINE_LOAD_TRANSPOSE8(load_transpose8_real, REAL_NAME, vload4)
#endif

CLR_INLINE_HOT
inline void gather_block(global const real *tris, const int *ids, int k0, real_v *out)
{
#if VW == 8 /* the loads fused with the transpose (kernels/transpose.h) */
    global const real *rows[8];
#pragma unroll
    for (int l = 0; l < 8; ++l)
        rows[l] = tris + ids[l] * TRI_STRIDE + k0;
    load_transpose8_real(rows, out);
#else
    real_v v[VW], w[VW];
#pragma unroll
    for (int l = 0; l < VW; ++l)
        v[l] = VLOAD(tris + ids[l] * TRI_STRIDE + k0);
    CLR_TRANSPOSE(v, w)
#pragma unroll
    for (int l = 0; l < VW; ++l)
        out[l] = CLR_TRANSPOSED[l];
#endif
}
#endif

/* The triangle records of the row's next VW pixels (vis[first .. first + n)), ahead of the next
 * work-item's gather (PoCL runs a work-group's items in turn along the row).  A frame's first
 * touch of a record misses the cache (16 MB of records at 100k triangles), and the gather's
 * first load of each lane was the shading's hottest instruction (perf annotate, phong x1).
 * The reals every mode reads (0 .. 20) span two cache lines in float32: the record's first and
 * real 20's.  Prefetches change no value. */
#if defined(__AVX2__) && VW > 1 && !defined(CLR_NO_TRI_PREFETCH)
#define TRI_PREFETCH
inline void prefetch_triangles(global const real *tris, global const int *vis, int first, int n)
{
    for (int l = 0; l < n; ++l) {
        int id = max(vis[first + l], 0); /* background: triangle 0's, harmless; no branch to mispredict */
        global const char *p = (global const char *)(tris + (size_t)id * TRI_STRIDE);
        __builtin_prefetch(p);
        __builtin_prefetch(p + 20 * sizeof(real));
    }
}
#endif

/* Each lane's material record (MAT_*, clrender/layout.py MATERIAL); also the back-face
 * material's (kernels/colors.h).  Forced inline, as gather_triangle below. */
CLR_INLINE_HOT
inline material_v gather_material(global const real *mats, int_v mid)
{
    material_v m;
    m.color = gather_vec3(mats, mid, MAT_STRIDE, MAT_COLOR);
    m.ka = gather_real(mats, mid, MAT_STRIDE, MAT_KA);
    m.kd = gather_real(mats, mid, MAT_STRIDE, MAT_KD);
    m.ks = gather_real(mats, mid, MAT_STRIDE, MAT_KS);
    m.n = gather_real(mats, mid, MAT_STRIDE, MAT_N);
    m.unlit = gather_real(mats, mid, MAT_STRIDE, MAT_UNLIT);
    m.ca = gather_vec3(mats, mid, MAT_STRIDE, MAT_CA);
    m.cs = gather_vec3(mats, mid, MAT_STRIDE, MAT_CS);
    return m;
}

/* Forced inline: PoCL keeps it out of line otherwise, returning the whole lane struct (about
 * 0.8 kB at 8 lanes) through memory, and no caller's unused fields are dropped (perf: 11 % of a
 * phong x1 frame in gather_triangle itself on Debian's PoCL 3.1). */
CLR_INLINE_HOT
inline tri_v gather_triangle(global const real *tris, global const int *tri_mat,
                             global const real *mats, int_v id)
{
    tri_v T;
#if VW > 1
    int ids[VW];
    real rows[TRI_SPAN_MAX][VW];
    VSTORE(id, ids);
#ifdef TRI_TRANSPOSE
    real_v f[32]; /* reals 0 .. 31: two blocks of 16 or three of 8 */
#pragma unroll
    for (int k0 = 0; k0 < 21; k0 += VW)
        gather_block(tris, ids, k0, f + k0);
    T.A = v3(f[0], f[1], f[2]);
    T.B = v3(f[3], f[4], f[5]);
    T.C = v3(f[6], f[7], f[8]);
    T.NA = v3(f[9], f[10], f[11]);
    T.NB = v3(f[12], f[13], f[14]);
    T.NC = v3(f[15], f[16], f[17]);
    T.Ng = v3(f[18], f[19], f[20]);
#else
    gather_span(tris, ids, TRI_A, 21, rows);
    T.A = span_vec3(rows, 0);
    T.B = span_vec3(rows, 3);
    T.C = span_vec3(rows, 6);
    T.NA = span_vec3(rows, 9);
    T.NB = span_vec3(rows, 12);
    T.NC = span_vec3(rows, 15);
    T.Ng = span_vec3(rows, 18);
#endif
#ifdef NEED_ENLARGED_VERTICES
    gather_span(tris, ids, TRI_EA, 9, rows);
    T.EA = span_vec3(rows, 0);
    T.EB = span_vec3(rows, 3);
    T.EC = span_vec3(rows, 6);
#endif
#if defined(FIELD_ENLARGED) || defined(FIELD_HYBRID)
    gather_span(tris, ids, TRI_ENA, 9, rows);
    T.ENA = span_vec3(rows, 0);
    T.ENB = span_vec3(rows, 3);
    T.ENC = span_vec3(rows, 6);
#endif
#else
    T.A = gather_vec3(tris, id, TRI_STRIDE, TRI_A);
    T.B = gather_vec3(tris, id, TRI_STRIDE, TRI_B);
    T.C = gather_vec3(tris, id, TRI_STRIDE, TRI_C);
    T.NA = gather_vec3(tris, id, TRI_STRIDE, TRI_NA);
    T.NB = gather_vec3(tris, id, TRI_STRIDE, TRI_NB);
    T.NC = gather_vec3(tris, id, TRI_STRIDE, TRI_NC);
    T.Ng = gather_vec3(tris, id, TRI_STRIDE, TRI_NG);
#ifdef NEED_ENLARGED_VERTICES
    T.EA = gather_vec3(tris, id, TRI_STRIDE, TRI_EA);
    T.EB = gather_vec3(tris, id, TRI_STRIDE, TRI_EB);
    T.EC = gather_vec3(tris, id, TRI_STRIDE, TRI_EC);
#endif
#if defined(FIELD_ENLARGED) || defined(FIELD_HYBRID)
    T.ENA = gather_vec3(tris, id, TRI_STRIDE, TRI_ENA);
    T.ENB = gather_vec3(tris, id, TRI_STRIDE, TRI_ENB);
    T.ENC = gather_vec3(tris, id, TRI_STRIDE, TRI_ENC);
#endif
#endif
#ifdef SINGLE_MATERIAL /* one material in the scene (clrender/effects.py): read once, not per lane */
    T.m.color = v3_splat(mats[MAT_COLOR], mats[MAT_COLOR + 1], mats[MAT_COLOR + 2]);
    T.m.ka = (real_v)(mats[MAT_KA]);
    T.m.kd = (real_v)(mats[MAT_KD]);
    T.m.ks = (real_v)(mats[MAT_KS]);
    T.m.n = (real_v)(mats[MAT_N]);
    T.m.unlit = (real_v)(mats[MAT_UNLIT]);
    T.m.ca = v3_splat(mats[MAT_CA], mats[MAT_CA + 1], mats[MAT_CA + 2]);
    T.m.cs = v3_splat(mats[MAT_CS], mats[MAT_CS + 1], mats[MAT_CS + 2]);
#else
    T.m = gather_material(mats, gather_int(tri_mat, id, 1, 0));
#endif
    return T;
}

#endif /* CLR_TRIANGLES_H */
