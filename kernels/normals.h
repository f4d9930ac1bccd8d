/* normals.h: the normal field across a triangle (docs/method.md eq. (2), (5)). */
#ifndef CLR_NORMALS_H
#define CLR_NORMALS_H
#include "common.h"

/* Spherical midpoint M_ij = (Ni + Nj)/|Ni + Nj| (eq. (2)), computed from the sum
 * directly: sqrt(2(1 + Ni.Nj)) loses 2% at 179.94 degrees in float32. At the
 * pole (antipodal normals) it falls back to Ni. */
inline vec3 spherical_midpoint(vec3 Ni, vec3 Nj)
{
    return v3_normalize_or(v3_add(Ni, Nj), Ni);
}

/* Eq. (5), reflection form: N_B' = 2(N_A.N_B) N_B - N_A, a unit vector. */
inline vec3 extrapolate_normal(vec3 NA, vec3 NB)
{
    return v3_sub(v3_scale(NB, R(2.0) * v3_dot(NA, NB)), NA);
}

/* The vertex normal of the largest weight: fallback where a blend cancels. */
inline vec3 dominant_normal(vec3 c, vec3 N1, vec3 N2, vec3 N3)
{
    mask_v one = (c.x >= c.y) && (c.x >= c.z);
    mask_v two = !one && (c.y >= c.z);
    return v3_select(v3_select(N3, N2, two), N1, one);
}

/* A unit normal as a vector and the reciprocal of its length, N = n inv: the lighting
 * takes N.L and N.V as (n.L) inv and (n.V) inv (lighting.h light_sums_point_scaled), so
 * the dot products do not wait for the square root and the division, which lie on the
 * sample's longest chain of dependent operations. */
typedef struct { vec3 n; real_v inv; } normal_s;

inline vec3 normal_unit(normal_s N) { return v3_scale(N.n, N.inv); }

inline normal_s normal_s_of(vec3 N)
{
    normal_s r;
    r.n = N;
    r.inv = (real_v)(R(1.0));
    return r;
}

/* The blend n with the reciprocal of its length; the dominant vertex normal (and 1) where
 * it cancels (only computed when some lane needs it: the blends run per sample). */
inline normal_s scale_or_dominant(vec3 n, vec3 c, vec3 N1, vec3 N2, vec3 N3)
{
    real_v len = v3_len(n);
    mask_v ok = len > (real_v)(R(1e-20));
    normal_s r;
    r.n = n;
    r.inv = R(1.0) / SEL((real_v)(R(1.0)), len, ok);
    if (!ALL(ok)) {
        r.n = v3_select(dominant_normal(c, N1, N2, N3), n, ok);
        r.inv = SEL((real_v)(R(1.0)), r.inv, ok);
    }
    return r;
}

/* The blend n normalised; the dominant vertex normal where it cancels. */
inline vec3 normalize_or_dominant(vec3 n, vec3 c, vec3 N1, vec3 N2, vec3 N3)
{
    return normal_unit(scale_or_dominant(n, c, N1, N2, N3));
}

/* Phong's normal: N1 c1 + N2 c2 + N3 c3, normalised (as a normal_s). */
inline normal_s normal_linear_s(vec3 c, vec3 N1, vec3 N2, vec3 N3)
{
    vec3 n = v3_scale(N1, c.x);
    n = v3_madd(n, c.y, N2);
    n = v3_madd(n, c.z, N3);
    return scale_or_dominant(n, c, N1, N2, N3);
}

inline vec3 normal_linear(vec3 c, vec3 N1, vec3 N2, vec3 N3) { return normal_unit(normal_linear_s(c, N1, N2, N3)); }

/* Eq. (2)'s spherical edge midpoints, which depend on the triangle only: a loop over
 * samples whose triangle can change from one sample to the next (supersample) takes them
 * once per change, not three normalisations per sample. */
typedef struct { vec3 M12, M23, M31; } edge_midpoints;

inline edge_midpoints spherical_midpoints(vec3 N1, vec3 N2, vec3 N3)
{
    edge_midpoints M;
    M.M12 = spherical_midpoint(N1, N2);
    M.M23 = spherical_midpoint(N2, N3);
    M.M31 = spherical_midpoint(N3, N1);
    return M;
}

/* Eq. (2): the 6-node quadratic triangle through the vertex normals and the
 * spherical edge midpoints M; its weights go negative, so normalise and guard. */
/* The blend itself, not normalised.  Summed as three pairs: two multiply-adds and two additions
 * deep, not six multiply-adds (the sample's longest dependent chain runs through N). */
CLR_INLINE_HOT /* per sample: the wheel's PoCL 3.0 left normal_quadratic out of line */
inline vec3 normal_quadratic_blend(vec3 c, vec3 N1, vec3 N2, vec3 N3, edge_midpoints M)
{
    vec3 n1 = v3_madd(v3_scale(N1, c.x * (R(2.0) * c.x - R(1.0))), R(4.0) * c.x * c.y, M.M12);
    vec3 n2 = v3_madd(v3_scale(N2, c.y * (R(2.0) * c.y - R(1.0))), R(4.0) * c.y * c.z, M.M23);
    vec3 n3 = v3_madd(v3_scale(N3, c.z * (R(2.0) * c.z - R(1.0))), R(4.0) * c.z * c.x, M.M31);
    return v3_add(v3_add(n1, n2), n3);
}

CLR_INLINE_HOT
inline normal_s normal_quadratic_at_s(vec3 c, vec3 N1, vec3 N2, vec3 N3, edge_midpoints M)
{
    return scale_or_dominant(normal_quadratic_blend(c, N1, N2, N3, M), c, N1, N2, N3);
}

CLR_INLINE_HOT
inline vec3 normal_quadratic_at(vec3 c, vec3 N1, vec3 N2, vec3 N3, edge_midpoints M)
{
    return normal_unit(normal_quadratic_at_s(c, N1, N2, N3, M));
}

inline vec3 normal_quadratic(vec3 c, vec3 N1, vec3 N2, vec3 N3)
{
    return normal_quadratic_at(c, N1, N2, N3, spherical_midpoints(N1, N2, N3));
}

/* The build's normal interpolation (--normals), with the triangle's midpoints M
 * (spherical_midpoints; unused by the linear field), as a normal_s. */
CLR_INLINE_HOT
inline normal_s normal_field_at_s(vec3 c, vec3 N1, vec3 N2, vec3 N3, edge_midpoints M)
{
#ifdef NORMALS_QUADRATIC
    return normal_quadratic_at_s(c, N1, N2, N3, M);
#else
    return normal_linear_s(c, N1, N2, N3);
#endif
}

CLR_INLINE_HOT
inline vec3 normal_field_at(vec3 c, vec3 N1, vec3 N2, vec3 N3, edge_midpoints M)
{
    return normal_unit(normal_field_at_s(c, N1, N2, N3, M));
}

/* The build's normal interpolation (--normals). */
inline vec3 normal_field(vec3 c, vec3 N1, vec3 N2, vec3 N3)
{
#ifdef NORMALS_QUADRATIC
    return normal_quadratic(c, N1, N2, N3);
#else
    return normal_linear(c, N1, N2, N3);
#endif
}

#endif /* CLR_NORMALS_H */
