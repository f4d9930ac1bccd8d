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

#endif
