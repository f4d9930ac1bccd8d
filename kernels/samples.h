/* samples.h: supersample's samples of a pixel in the order of their triangles (MODE_SUPERSAMPLE
 * with SAMPLE_SORT, set by clrender/shade.py where every id fits the key below).
 *
 * The shading loop gathers the lanes' triangles again wherever some lane's id differs from the
 * previous sample's (shade.cl).  In the pattern's order that is 59 % of the covered samples at
 * 100k triangles, 1024x1024, x16: a pixel on an edge changes triangle at every row of its
 * stratified grid.  Each lane (pixel) takes its samples in blocks of SORT_BLOCK, sorted by
 * (triangle id, sample index): one run per triangle, so the lanes change triangle at most once
 * per triangle they hold, 30 % of the covered samples on the same frame (docs/profile.md,
 * "Seventh step").  A sample is shaded exactly as before (the same id, the same offsets); only
 * the order of the pixel's sum changes, a rounding-level difference of the image. */
#ifndef CLR_SAMPLES_H
#define CLR_SAMPLES_H
#include "common.h"
#include "transpose.h"

#if VW == 8 && !defined(CLR_NO_TRANSPOSE)
CLR_DEFINE_LOAD_TRANSPOSE8(load_transpose8_int, int, vload4)
#endif

#define SORT_BLOCK 16
/* (id + 1, s) as one int: background (-1) first, then the ids ascending, each run in sample
 * order; the host keeps every key below SORT_PAD (options.py SAMPLE_SORT_MAX_TRIANGLES). */
#define SORT_KEY(id, s) (((id) + (int_v)(1)) * (int_v)(SORT_BLOCK) + (s))
#define SORT_ID(key) (((key) >> 4) - (int_v)(1))
#define SORT_SAMPLE(key) ((key) & (int_v)(SORT_BLOCK - 1))
#define SORT_PAD INT_MAX /* a block's samples past n_samples: after every real key */

/* A compare-exchange of keys a < b on every lane, and Batcher's odd-even merge sort of 16 (63
 * of them): two sorts of 8 (19 each) and their merge (25); a block of 8 or fewer samples takes
 * the first sort alone (its pads sort last).  Checked on every 0-1 input (the 0-1 principle) by
 * tests/test_shading.py test_sort_network. */
#define CE(a, b) { int_v lo_ = min(k[a], k[b]); k[b] = max(k[a], k[b]); k[a] = lo_; }
#define SORT8(o) CE(o + 0, o + 1) CE(o + 2, o + 3) CE(o + 4, o + 5) CE(o + 6, o + 7) CE(o + 0, o + 2) \
    CE(o + 1, o + 3) CE(o + 4, o + 6) CE(o + 5, o + 7) CE(o + 1, o + 2) CE(o + 5, o + 6) CE(o + 0, o + 4) \
    CE(o + 1, o + 5) CE(o + 2, o + 6) CE(o + 3, o + 7) CE(o + 2, o + 4) CE(o + 3, o + 5) CE(o + 1, o + 2) \
    CE(o + 3, o + 4) CE(o + 5, o + 6)
#define MERGE16 CE(0, 8) CE(1, 9) CE(2, 10) CE(3, 11) CE(4, 12) CE(5, 13) CE(6, 14) CE(7, 15) CE(4, 8) \
    CE(5, 9) CE(6, 10) CE(7, 11) CE(2, 4) CE(3, 5) CE(6, 8) CE(7, 9) CE(10, 12) CE(11, 13) CE(1, 2) \
    CE(3, 4) CE(5, 6) CE(7, 8) CE(9, 10) CE(11, 12) CE(13, 14)

CLR_INLINE_HOT
inline void sort_keys(int_v *k, int n)
{
    SORT8(0)
    if (n > 8) {
        SORT8(8)
        MERGE16
    }
}

/* The block's keys: samples s0 .. s0 + n - 1 of each lane's pixel (vis holds n_samples ids per
 * pixel, pixel after pixel), SORT_PAD past n.  `blocks`: all VW = 8 lanes in the image and n a
 * multiple of 8 (CLR_NO_TRANSPOSE: never), so 8 vector loads of one lane's 8 consecutive ids
 * and the 8 x 8 transpose of transpose.h (the same ids as the per-sample gather, perf: about
 * 40 instructions less per sample at x16). */
CLR_INLINE_HOT
inline void sample_keys(global const int *vis, int_v pix, int first_pix, int n_samples, int s0, int n,
                        bool blocks, int_v *key)
{
#if VW == 8 && !defined(CLR_NO_TRANSPOSE)
    if (blocks) {
        for (int b = 0; b < n; b += 8) {
            global const int *rows[8];
            for (int l = 0; l < 8; ++l)
                rows[l] = vis + (first_pix + l) * n_samples + s0 + b;
            load_transpose8_int(rows, key + b);
        }
    } else
#endif
    {
        for (int j = 0; j < n; ++j)
            key[j] = gather_int(vis, pix * n_samples + s0 + j, 1, 0);
    }
    for (int j = 0; j < SORT_BLOCK; ++j)
        key[j] = j < n ? SORT_KEY(key[j], (int_v)(j)) : (int_v)(SORT_PAD);
#if defined(__AVX2__) && !defined(CLR_EXP_NOPF)
    /* the next work-item's ids (PoCL runs a work-group's items in turn): their cache lines were
     * written by the raster pass and are out of cache at 1024 x 1024 x 16 (perf: the first
     * id load of a work-item took 5 % of the kernel's samples) */
    global const char *next = (global const char *)(vis + (first_pix + VW) * n_samples + s0);
    for (int b = 0; b < VW * n * 4; b += 64)
        __builtin_prefetch(next + b);
#endif
}

/* t[s] on each lane, s < 16 (a block's sample offsets, a private table): two permutes and a
 * select where the device has AVX2's vpermps at 8 float lanes, else a lookup per lane. */
#if VW == 8 && !defined(REAL_DOUBLE) && defined(__AVX2__) && !defined(CLR_NO_PERMUTE)
typedef struct { float8 lo, hi; } pick_table;
inline pick_table pick_table_of(const float *t)
{
    pick_table p = {vload8(0, t), vload8(1, t)};
    return p;
}
/* A full block's x (k = 0) or y (k = 1) offsets from the interleaved (x, y) pairs: 4 vector loads
 * and the even or odd elements, where the table was 16 scalar loads. */
inline pick_table pick_table_full(global const float *pairs, int k)
{
    float8 a = vload8(0, pairs), b = vload8(1, pairs), c = vload8(2, pairs), d = vload8(3, pairs);
    pick_table p;
    if (k == 0) {
        p.lo = __builtin_shufflevector(a, b, 0, 2, 4, 6, 8, 10, 12, 14);
        p.hi = __builtin_shufflevector(c, d, 0, 2, 4, 6, 8, 10, 12, 14);
    } else {
        p.lo = __builtin_shufflevector(a, b, 1, 3, 5, 7, 9, 11, 13, 15);
        p.hi = __builtin_shufflevector(c, d, 1, 3, 5, 7, 9, 11, 13, 15);
    }
    return p;
}
#define CLR_PICK_FULL
inline real_v lane_pick(pick_table p, int_v s)
{
    return select(__builtin_ia32_permvarsf256(p.lo, s), __builtin_ia32_permvarsf256(p.hi, s), s > (int_v)(7));
}
#else
typedef const float *pick_table;
inline pick_table pick_table_of(const float *t) { return t; }
inline real_v lane_pick(pick_table t, int_v s)
{
#if VW == 1
    return (real)t[s];
#else
    int si[VW];
    real r[VW];
    VSTORE(s, si);
    for (int l = 0; l < VW; ++l)
        r[l] = (real)t[si[l]];
    return VLOAD(r);
#endif
}
#endif

#endif /* CLR_SAMPLES_H */
