/* transpose.h: the 8 x 8 in-register transpose of 8-lane vectors, shared by the raster set-up
 * (kernels/raster.cl: vertex loads and record stores) and the shading gathers
 * (kernels/triangles.h: triangle records, supersample ids).
 *
 * Three rounds of zipping vector i with vector i + 4, written with clang's
 * __builtin_shufflevector (a plain LLVM shufflevector: no builtin call on the wheel's PoCL,
 * whose shuffle2 is one).  Data movement only: the same bits as scalar loads and inserts.
 * After CLR_TRANSPOSE8(v, w), w[j][l] = v[l][j] (three rounds: the result is in w). */
#ifndef CLR_TRANSPOSE_H
#define CLR_TRANSPOSE_H

#define CLR_ZIP8(a, b, w, i) w[2 * (i)] = __builtin_shufflevector(a, b, 0, 8, 1, 9, 2, 10, 3, 11); \
    w[2 * (i) + 1] = __builtin_shufflevector(a, b, 4, 12, 5, 13, 6, 14, 7, 15);
#define CLR_ZIP8_ROUND(v, w) CLR_ZIP8(v[0], v[4], w, 0) CLR_ZIP8(v[1], v[5], w, 1) CLR_ZIP8(v[2], v[6], w, 2) \
    CLR_ZIP8(v[3], v[7], w, 3)
#define CLR_TRANSPOSE8(v, w) CLR_ZIP8_ROUND(v, w) CLR_ZIP8_ROUND(w, v) CLR_ZIP8_ROUND(v, w)

/* The same transpose fused with the loads of 8 rows of 8 elements from memory: after
 * NAME(p, out), out[j][l] = p[l][j].  Vector i < 4 holds elements 0..3 of rows i and i + 4,
 * vector 4 + i their elements 4..7 (a 4-element load and a 128-bit insert: vmovups and
 * vinsertf128 on AVX), so what is left are two rounds of shuffles within 128-bit halves
 * (vunpcklps / vunpckhps, then vshufps): 8 loads, 8 inserts and 16 shuffles, where whole-row
 * loads and CLR_TRANSPOSE8's 24 zips across the halves took about 70 instructions (perf
 * annotate on Debian's PoCL 3.1: LLVM lowers each zip to 128-bit pieces).  Data movement
 * only: the same bits. */
#define CLR_LO2(a, b) __builtin_shufflevector(a, b, 0, 8, 1, 9, 4, 12, 5, 13)
#define CLR_HI2(a, b) __builtin_shufflevector(a, b, 2, 10, 3, 11, 6, 14, 7, 15)
#define CLR_LO4(a, b) __builtin_shufflevector(a, b, 0, 1, 8, 9, 4, 5, 12, 13)
#define CLR_HI4(a, b) __builtin_shufflevector(a, b, 2, 3, 10, 11, 6, 7, 14, 15)
#define CLR_DEFINE_LOAD_TRANSPOSE8(NAME, T, LOAD4)                                                  \
    inline void NAME(global const T *const *p, CLR_CAT(T, 8) *out)                                        \
    {                                                                                            \
        CLR_CAT(T, 8) t[8];                                                                               \
        _Pragma("unroll") for (int i = 0; i < 4; ++i) {                                          \
            t[i] = (CLR_CAT(T, 8))(LOAD4(0, p[i]), LOAD4(0, p[i + 4]));                                   \
            t[i + 4] = (CLR_CAT(T, 8))(LOAD4(1, p[i]), LOAD4(1, p[i + 4]));                               \
        }                                                                                        \
        _Pragma("unroll") for (int h = 0; h < 8; h += 4) {                                       \
            CLR_CAT(T, 8) u0 = CLR_LO2(t[h], t[h + 1]), u1 = CLR_HI2(t[h], t[h + 1]);                     \
            CLR_CAT(T, 8) u2 = CLR_LO2(t[h + 2], t[h + 3]), u3 = CLR_HI2(t[h + 2], t[h + 3]);             \
            out[h] = CLR_LO4(u0, u2);                                                            \
            out[h + 1] = CLR_HI4(u0, u2);                                                        \
            out[h + 2] = CLR_LO4(u1, u3);                                                        \
            out[h + 3] = CLR_HI4(u1, u3);                                                        \
        }                                                                                        \
    }

#endif
