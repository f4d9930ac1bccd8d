/* footprint.h: camera rays and the pixel footprint on a triangle's plane
 * (docs/method.md, "The whole method", step 3).
 *
 * The camera is affine in window coordinates (x, y): a ray is
 *   O(x, y) = O0 + x Ox + y Oy,   D(x, y) = D0 + x Dx + y Dy
 * (perspective: Ox = Oy = 0; parallel: Dx = Dy = 0), packed by
 * clrender/camera.py as CAM_* offsets into one buffer.
 */
#ifndef CLR_FOOTPRINT_H
#define CLR_FOOTPRINT_H
#include "common.h"

#define CAM_O0 0
#define CAM_OX 3
#define CAM_OY 6
#define CAM_D0 9
#define CAM_DX 12
#define CAM_DY 15
#define CAM_EYE 18
#define CAM_F 21
#define CAM_SIZE 24

inline vec3 cam_vec(global const real *cam, int k) { return v3_splat(cam[k], cam[k + 1], cam[k + 2]); }

inline vec3 ray_origin(global const real *cam, real_v x, real_v y)
{
#ifdef PARALLEL
    vec3 o = v3_madd(cam_vec(cam, CAM_O0), x, cam_vec(cam, CAM_OX));
    return v3_madd(o, y, cam_vec(cam, CAM_OY));
#else
    return cam_vec(cam, CAM_O0);
#endif
}

inline vec3 ray_direction(global const real *cam, real_v x, real_v y)
{
#ifdef PARALLEL
    return cam_vec(cam, CAM_D0);
#else
    vec3 d = v3_madd(cam_vec(cam, CAM_D0), x, cam_vec(cam, CAM_DX));
    return v3_madd(d, y, cam_vec(cam, CAM_DY));
#endif
}

/* V, the unit vector from P towards the observer: per point in perspective
 * (the "observer position" of the paper's title), constant when parallel. */
inline vec3 view_vector(global const real *cam, vec3 P)
{
#ifdef PARALLEL
    return v3_neg(cam_vec(cam, CAM_F));
#else
    return v3_normalize(v3_sub(cam_vec(cam, CAM_EYE), P));
#endif
}

/* V at a point P = O + t D (t > 0) of the ray with direction D: in perspective O is the
 * eye, so eye - P = -t D and V = -D / |D|, which neither waits for t nor carries P's
 * rounding (|D| >= 1: D's component along the view direction f is 1, clrender/camera.py);
 * parallel: -f, as view_vector. */
inline vec3 view_along_ray(global const real *cam, vec3 D)
{
#ifdef PARALLEL
    return v3_neg(cam_vec(cam, CAM_F));
#else
    return v3_scale(D, R(-1.0) / v3_len(D));
#endif
}

/* Ray/plane intersection P = O + t D with the plane through A with normal Ng.
 * `ok` is false where the ray is (nearly) parallel to the plane or the hit is
 * behind the origin: grazing rays never produce Inf or NaN. */
inline vec3 ray_plane(vec3 O, vec3 D, vec3 A, vec3 Ng, mask_v *ok, real_v *t_out)
{
    real_v denom = v3_dot(Ng, D);
    real_v num = v3_dot(Ng, v3_sub(A, O));
    /* |denom| > 1e-12 |D| |Ng|, squared: no square root per footprint sample */
    mask_v hit = denom * denom > (real_v)(R(1e-24)) * v3_dot(D, D) * v3_dot(Ng, Ng);
    real_v t = num / SEL((real_v)(R(1.0)), denom, hit);
    hit = hit && (t > (real_v)(R(0.0)));
    t = SEL((real_v)(R(0.0)), t, hit);
    *ok = hit;
    *t_out = t;
    return v3_madd(O, t, D);
}

/* ray_plane's t and test, given num = Ng.(A - O) and NgNg = Ng.Ng (rays from one origin:
 * per triangle, not per sample) and with the test's select after the division, off the
 * division's chain: the same t (0 where the test fails; a zero denom's Inf or NaN is never
 * kept). */
inline real_v ray_plane_t(real_v num, vec3 D, vec3 Ng, real_v NgNg, mask_v *ok)
{
    real_v denom = v3_dot(Ng, D);
    real_v t = num / denom;
    mask_v hit = (denom * denom > (real_v)(R(1e-24)) * v3_dot(D, D) * NgNg) && (t > (real_v)(R(0.0)));
    *ok = hit;
    return SEL((real_v)(R(0.0)), t, hit);
}

/* ray_plane where the ray is known to meet the plane in front (pixel_rays_hit):
 * the same arithmetic, without the test. */
inline vec3 ray_plane_hit(vec3 O, vec3 D, vec3 A, vec3 Ng)
{
    return v3_madd(O, v3_dot(Ng, v3_sub(A, O)) / v3_dot(Ng, D), D);
}

/* Whether every ray through the pixel square [x, x + 1] x [y, y + 1] passes
 * ray_plane's test, by a wide margin: Ng.D and Ng.(A - O) are affine in the
 * window coordinates and one of them is constant (perspective: O; parallel:
 * D), so where t > 0 and |Ng.D| > 1e-6 |D| |Ng| at the four corners they hold
 * inside (|D| is convex: largest at a corner), and the per-sample test, 1e-12,
 * passes.  Such footprints skip it (shade.cl). */
inline mask_v pixel_rays_hit(global const real *cam, real_v x, real_v y, vec3 A, vec3 Ng)
{
    mask_v ok;
    for (int k = 0; k < 4; ++k) {
        real_v cx = x + (real)(k & 1), cy = y + (real)(k >> 1);
        vec3 O = ray_origin(cam, cx, cy), D = ray_direction(cam, cx, cy);
        real_v w = v3_dot(Ng, D), num = v3_dot(Ng, v3_sub(A, O));
        mask_v corner = (w * w > (real_v)(R(1e-12)) * v3_dot(D, D) * v3_dot(Ng, Ng)) && (num * w > (real_v)(R(0.0)));
        ok = k ? (ok && corner) : corner;
    }
    return ok;
}

/* dP/dx and dP/dy of the plane point under the pixel (ray differentials):
 *   dP/dx = Ox + t Dx - D (Ng.Ox + t Ng.Dx) / (Ng.D), likewise for y. */
inline void footprint_jacobian(global const real *cam, vec3 D, real_v t, vec3 Ng, vec3 *Jx, vec3 *Jy)
{
    vec3 Ox = cam_vec(cam, CAM_OX), Oy = cam_vec(cam, CAM_OY);
    vec3 Dx = cam_vec(cam, CAM_DX), Dy = cam_vec(cam, CAM_DY);
    real_v denom = v3_dot(Ng, D);
    denom = SEL(denom, (real_v)(R(1e-30)), fabs(denom) < (real_v)(R(1e-30)));
    vec3 gx = v3_madd(Ox, t, Dx), gy = v3_madd(Oy, t, Dy);
    *Jx = v3_sub(gx, v3_scale(D, v3_dot(Ng, gx) / denom));
    *Jy = v3_sub(gy, v3_scale(D, v3_dot(Ng, gy) / denom));
}

/* Anisotropy clamp: where the footprint's major axis exceeds max_aniso times
 * its minor axis, shrink it along the major axis u1 by the factor k:
 *   P' = P - k ((P - Pc).u1) u1,  k = 1 - max_aniso s2 / s1. */
/* J's columns in units of the longer: the eigenvector below is a product of
 * four J components and overflowed float32 at scale 1e6 (hard case
 * scale_large: |major|^2 = 1.6e39, u1 = 0, clamp lost); directions and the
 * ratio s2/s1 do not change. */
inline void footprint_unit_columns(vec3 *Jx, vec3 *Jy)
{
    real_v unit = fmax(fmax(v3_len(*Jx), v3_len(*Jy)), (real_v)(REAL_TINY));
    *Jx = v3_scale(*Jx, R(1.0) / unit);
    *Jy = v3_scale(*Jy, R(1.0) / unit);
}

/* The footprint's major axis in pixel offsets: (vx, vy), not normalised, the
 * eigenvector of J^T J of the larger eigenvalue l1 (returned), from whichever
 * row is better conditioned; (1, 0) where J is isotropic. */
inline real_v footprint_major_offsets(vec3 Jx, vec3 Jy, real_v *vx, real_v *vy)
{
    real_v a = v3_dot(Jx, Jx), b = v3_dot(Jx, Jy), c = v3_dot(Jy, Jy);
    real_v half_tr = R(0.5) * (a + c);
    real_v disc = sqrt(fmax(R(0.25) * (a - c) * (a - c) + b * b, (real_v)(R(0.0))));
    real_v l1 = half_tr + disc;
    real_v e1x = b, e1y = l1 - a, e2x = l1 - c, e2y = b;
    mask_v first = (e1x * e1x + e1y * e1y) >= (e2x * e2x + e2y * e2y);
    real_v x = SEL(e2x, e1x, first), y = SEL(e2y, e1y, first);
    mask_v iso = (x * x + y * y) <= (real_v)(REAL_TINY);
    *vx = SEL(x, (real_v)(R(1.0)), iso);
    *vy = SEL(y, (real_v)(R(0.0)), iso);
    return l1;
}

typedef struct { vec3 u1; real_v k; } aniso_clamp;

inline aniso_clamp footprint_clamp(vec3 Jx, vec3 Jy, real max_aniso)
{
    footprint_unit_columns(&Jx, &Jy);
    real_v vx, vy;
    real_v l1 = footprint_major_offsets(Jx, Jy, &vx, &vy);
    vec3 major = v3_add(v3_scale(Jx, vx), v3_scale(Jy, vy));
    aniso_clamp cl;
    cl.u1 = v3_normalize_or(major, v3_normalize(Jx));
    /* s1 s2 = |Jx x Jy| (the footprint's area): s2 from it, not sqrt(half_tr - disc),
     * which cancels (float32 k off by 2.6e-4 at anisotropy 25, tests/test_kernel_math.py) */
    real_v s1 = sqrt(l1);
    real_v s2 = v3_len(v3_cross(Jx, Jy)) / fmax(s1, (real_v)(REAL_TINY));
    mask_v clamp = s1 > (real_v)(max_aniso) * s2;
    real_v k = R(1.0) - (real_v)(max_aniso) * s2 / fmax(s1, (real_v)(REAL_TINY));
    cl.k = SEL((real_v)(R(0.0)), k, clamp);
    return cl;
}

/* footprint_clamp for a vector of pixels, most of them far from the clamp:
 * s1^2 <= |Jx|^2 + |Jy|^2 and s1 s2 = |Jx x Jy|, so (|Jx|^2 + |Jy|^2)^2 <=
 * max_aniso^2 |Jx x Jy|^2 proves s1 <= max_aniso s2 (k = 0) without the
 * eigenvector, which is skipped where every lane passes. */
inline aniso_clamp footprint_clamp_lanes(vec3 Jx, vec3 Jy, real max_aniso)
{
    real_v q = v3_dot(Jx, Jx) + v3_dot(Jy, Jy);
    vec3 n = v3_cross(Jx, Jy);
    real_v bound = (real_v)(max_aniso * max_aniso) * v3_dot(n, n);
    if (!ALL((q * q <= bound) && (bound < (real_v)(INFINITY))))
        return footprint_clamp(Jx, Jy, max_aniso);
    aniso_clamp cl;
    cl.u1 = Jx; /* unused: k = 0 leaves every point as it is */
    cl.k = (real_v)(R(0.0));
    return cl;
}

inline vec3 apply_clamp(aniso_clamp cl, vec3 P, vec3 Pc)
{
    real_v along = v3_dot(v3_sub(P, Pc), cl.u1);
    return v3_sub(P, v3_scale(cl.u1, cl.k * along));
}

/* The clamp of a difference vector (a column of J: the clamp is linear in
 * P - Pc), left as it is in lanes the clamp does not touch. */
inline vec3 clamp_vector(aniso_clamp cl, vec3 v)
{
    return v3_select(v, v3_sub(v, v3_scale(cl.u1, cl.k * v3_dot(v, cl.u1))), cl.k != (real_v)(R(0.0)));
}

/* Shirley-Chiu concentric map of the unit square onto the disk of one pixel's
 * area (radius 1/sqrt(pi)): the paper's ellipse is J applied to that disk. */
inline void concentric_disk(real ox, real oy, real *dx, real *dy)
{
    real a = R(2.0) * ox - R(1.0), b = R(2.0) * oy - R(1.0);
    real r, phi;
    const real quarter_pi = R(0.78539816339744830962);
    if (a == R(0.0) && b == R(0.0)) { *dx = R(0.0); *dy = R(0.0); return; }
    if (fabs(a) > fabs(b)) { r = a; phi = quarter_pi * (b / a); }
    else { r = b; phi = R(2.0) * quarter_pi - quarter_pi * (a / b); }
    const real radius = R(0.56418958354775628695); /* 1/sqrt(pi) */
    *dx = radius * r * cos(phi);
    *dy = radius * r * sin(phi);
}

#endif /* CLR_FOOTPRINT_H */
