/* barycentric.h: barycentric coordinates of a point in a triangle's plane.
 *
 * Signed areas with FMA differences of products are the default: robust for
 * needles and slivers, and outside the triangle some coordinate is negative.
 * The paper's side-length ("accelerated") form and its Kahan-stabilised
 * variant are kept for comparison (docs/method.md, eq. (3)); they are unsigned, so
 * they decide the rejection test only and the normal field always uses the
 * signed coordinates.
 */
#ifndef CLR_BARYCENTRIC_H
#define CLR_BARYCENTRIC_H
#include "common.h"

/* Signed barycentrics of P w.r.t. (A, B, C), areas measured along the
 * triangle's normal Ng (any length): c1 = [PBC]/[ABC] and cyclically. */
inline vec3 bary_signed(vec3 P, vec3 A, vec3 B, vec3 C, vec3 Ng)
{
    vec3 a = v3_sub(A, P), b = v3_sub(B, P), c = v3_sub(C, P);
    real_v w1 = v3_dot(v3_cross_fma(b, c), Ng);
    real_v w2 = v3_dot(v3_cross_fma(c, a), Ng);
    real_v w3 = v3_dot(v3_cross_fma(a, b), Ng);
    real_v sum = w1 + w2 + w3;
    mask_v ok = fabs(sum) > (real_v)(REAL_TINY);
    real_v inv = R(1.0) / SEL((real_v)(R(1.0)), sum, ok);
    vec3 r = v3(w1 * inv, w2 * inv, w3 * inv);
    return v3_select(v3_splat(R(1.0), R(0.0), R(0.0)), r, ok);
}

/* The signed barycentrics as affine functions of the plane point, for the many
 * samples of one footprint: c(P) = c0 + (G1.d, G2.d, G3.d), d = P - P0.
 * w1 = Ng.((B - P) x (C - P)) has the gradient Ng x (C - B) (and cyclically)
 * and w1 + w2 + w3 = Ng.((B - A) x (C - A)) does not depend on P, so a sample
 * costs three dot products where bary_signed costs three cross products.  c0
 * is bary_signed's at P0 (the footprint's centre), so d stays small. */
typedef struct { vec3 P0, c0, G1, G2, G3; } bary_affine;

/* The gradients G1, G2, G3 of bary_affine. */
inline void bary_gradients(bary_affine *b, vec3 A, vec3 B, vec3 C, vec3 Ng)
{
    real_v sum = v3_dot(v3_cross_fma(v3_sub(B, A), v3_sub(C, A)), Ng);
    mask_v ok = fabs(sum) > (real_v)(REAL_TINY);
    real_v inv = SEL((real_v)(R(0.0)), R(1.0) / SEL((real_v)(R(1.0)), sum, ok), ok);
    b->G1 = v3_scale(v3_cross(Ng, v3_sub(C, B)), inv); /* degenerate: G = 0, c stays c0 = (1, 0, 0) */
    b->G2 = v3_scale(v3_cross(Ng, v3_sub(A, C)), inv);
    b->G3 = v3_scale(v3_cross(Ng, v3_sub(B, A)), inv);
}

inline bary_affine bary_affine_at(vec3 P0, vec3 A, vec3 B, vec3 C, vec3 Ng)
{
    bary_affine b;
    b.P0 = P0;
    b.c0 = bary_signed(P0, A, B, C, Ng);
    bary_gradients(&b, A, B, C, Ng);
    return b;
}

/* The affine form about vertex A, where c = (1, 0, 0) exactly: no bary_signed to set
 * up, for the supersample loop, which sets it up at every change of triangle (about
 * 60 % of its samples at 100k triangles, 1024x1024, x16) and evaluates it per sample
 * (3 dot products where bary_signed takes 3 FMA cross products and a division). */
inline bary_affine bary_affine_vertex(vec3 A, vec3 B, vec3 C, vec3 Ng)
{
    bary_affine b;
    b.P0 = A;
    b.c0 = v3_splat(R(1.0), R(0.0), R(0.0));
    bary_gradients(&b, A, B, C, Ng);
    return b;
}

inline vec3 bary_eval(bary_affine b, vec3 P)
{
    vec3 d = v3_sub(P, b.P0);
    return v3(b.c0.x + v3_dot(b.G1, d), b.c0.y + v3_dot(b.G2, d), b.c0.z + v3_dot(b.G3, d));
}

/* The affine form along rays from one origin O (supersample in perspective: the eye): for
 * P = O + t D, c(P) = cO + t (G1.D, G2.D, G3.D) with cO = c(O) = bary_eval(b, O), taken once
 * per triangle.  c is then one multiply-add after the ray's t, where bary_eval waited for P
 * and P - P0; the dot products with D do not wait for t. */
inline vec3 bary_along_ray(bary_affine b, vec3 cO, real_v t, vec3 D)
{
    return v3(cO.x + t * v3_dot(b.G1, D), cO.y + t * v3_dot(b.G2, D), cO.z + t * v3_dot(b.G3, D));
}

/* Barycentrics w.r.t. eq. (4)'s enlarged triangle A' = 2A - C, B' = 2B - A,
 * C' = 2C - B from those w.r.t. (A, B, C): P = e1 A' + e2 B' + e3 C' gives
 * c = M e with M = [[2, -1, 0], [0, 2, -1], [-1, 0, 2]] (det 7), so e = M^-1 c.
 * The enlarged triangle's vertices are never needed for its signed coordinates. */
inline vec3 bary_enlarged(vec3 c)
{
    const real s = R(1.0) / R(7.0);
    return v3((R(4.0) * c.x + R(2.0) * c.y + c.z) * s, (c.x + R(4.0) * c.y + R(2.0) * c.z) * s,
              (R(2.0) * c.x + c.y + R(4.0) * c.z) * s);
}

/* 4*Area from three side lengths, as the paper writes it: sqrt(4a²b² - (a²+b²-c²)²). */
inline real_v area4_heron_naive(real_v a, real_v b, real_v c)
{
    real_v a2 = a * a, b2 = b * b, c2 = c * c;
    real_v t = a2 + b2 - c2;
    return sqrt(fmax(R(4.0) * a2 * b2 - t * t, (real_v)(R(0.0))));
}

/* Kahan's stable Heron: sides sorted a >= b >= c, parentheses essential. */
inline real_v area4_heron_kahan(real_v a, real_v b, real_v c)
{
    real_v hi = fmax(a, fmax(b, c));
    real_v lo = fmin(a, fmin(b, c));
    real_v mid = a + b + c - hi - lo;
    a = hi; b = mid; c = lo;
    real_v p = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
    return sqrt(fmax(p, (real_v)(R(0.0))));
}

inline real_v area4_sides(real_v a, real_v b, real_v c)
{
#ifdef BARY_KAHAN
    return area4_heron_kahan(a, b, c);
#else
    return area4_heron_naive(a, b, c);
#endif
}

/* The paper's unsigned coordinates: sub-triangle areas over the whole, from side lengths. */
inline vec3 bary_sides(vec3 P, vec3 A, vec3 B, vec3 C)
{
    real_v ab = v3_len(v3_sub(A, B)), bc = v3_len(v3_sub(B, C)), ca = v3_len(v3_sub(C, A));
    real_v pa = v3_len(v3_sub(P, A)), pb = v3_len(v3_sub(P, B)), pc = v3_len(v3_sub(P, C));
    real_v whole = area4_sides(ab, bc, ca);
    mask_v ok = whole > (real_v)(REAL_TINY);
    real_v inv = R(1.0) / SEL((real_v)(R(1.0)), whole, ok);
    vec3 r = v3(area4_sides(pb, pc, bc) * inv, area4_sides(pc, pa, ca) * inv,
                area4_sides(pa, pb, ab) * inv);
    return v3_select(v3_splat(R(1.0), R(0.0), R(0.0)), r, ok);
}

#ifndef SIDES_TOLERANCE
#define SIDES_TOLERANCE R(1e-5)
#endif

/* Eq. (3) on signed barycentrics: no coordinate negative. */
inline mask_v inside_signed(vec3 c)
{
    return (c.x >= (real_v)(R(0.0))) && (c.y >= (real_v)(R(0.0))) && (c.z >= (real_v)(R(0.0)));
}

/* Is P inside (A, B, C)?  Signed: every coordinate >= 0.  Side lengths: eq. (3),
 * outside when c1 + c2 + c3 > 1 (a tolerance absorbs the rounding of the sum). */
inline mask_v inside_triangle(vec3 P, vec3 A, vec3 B, vec3 C, vec3 Ng, vec3 c_signed)
{
#if defined(BARY_SIDES) || defined(BARY_KAHAN)
    vec3 u = bary_sides(P, A, B, C);
    return (u.x + u.y + u.z) <= (real_v)(R(1.0) + SIDES_TOLERANCE);
#else
    return inside_signed(c_signed);
#endif
}

#endif /* CLR_BARYCENTRIC_H */
