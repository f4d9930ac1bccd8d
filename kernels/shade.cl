/* shade.cl: the shading pass.  One work-item shades VW consecutive pixels of a
 * row (lanes), looping over the pixel's samples.  Build-time switches select
 * the mode and docs/method.md's open choices (clrender/shade.py sets them):
 *
 *   MODE_FOOTPRINT   the paper's method: samples of the pixel's footprint on
 *                    the plane of the triangle seen at its centre, rejected by
 *                    eq. (3) against the enlarged (or original) triangle
 *   otherwise        per-sample visibility: every sample shades the triangle
 *                    the raster pass found for it (flat, gouraud, phong,
 *                    quadratic at one sample; supersample at many)
 *   MODE_SUPERSAMPLE the supersample mode (many samples): the barycentrics'
 *                    affine form, set up once per change of triangle
 *   MODE_TOKSVIG     one sample per pixel, Toksvig's exponent lowered by the
 *                    spread of the normal field over the footprint
 *   NORMALS_QUADRATIC, FIELD_{EXTEND,ENLARGED,HYBRID}, EDGES_CLIP,
 *   BARY_{SIDES,KAHAN}, FOOTPRINT_ELLIPSE, SPECULAR_PHONG, PARALLEL,
 *   SPEC_EXPONENT_INT, N_LIGHTS, LIGHT<k>_TYPE, NO_{AMBIENT,DIFFUSE,SPECULAR},
 *   COLOR_DATA (colour from data per sample, kernels/colors.h), COLOR_TEXTURE
 *   (a texture image multiplying the lit colour, kernels/texture.h),
 *   ONE_SIDED (scene specialisation, clrender/effects.py), VW, REAL_DOUBLE;
 *   CLR_NO_TRANSPOSE and CLR_GENERAL_LOOP turn the exact shortcuts off (the
 *   transposed triangle gather, the footprint loop without ray tests and
 *   clamp) for tests/test_shading.py to compare; CLR_DIRECT_LOOP keeps that
 *   loop direct (ray, plane point, barycentrics per sample) instead of
 *   projective (kernels/projective.h), CLR_PROJECTIVE_ZERO marks where the
 *   projective loop ran
 */
#if defined(MODE_FOOTPRINT) && !defined(FIELD_EXTEND) && !defined(FIELD_ENLARGED) && !defined(FIELD_HYBRID)
#error "MODE_FOOTPRINT needs one of FIELD_EXTEND, FIELD_ENLARGED, FIELD_HYBRID (clrender/shade.py sets it)"
#endif
#if defined(MODE_TOKSVIG) && defined(SPEC_EXPONENT_INT)
#undef SPEC_EXPONENT_INT /* Toksvig lowers the exponent per pixel: no build-time constant */
#endif
#include "common.h"
#include "barycentric.h"
#include "normals.h"
#include "lighting.h"
#include "footprint.h"
#include "projective.h"
#include "triangles.h"
#include "colors.h"
#ifdef SAMPLE_SORT
#include "samples.h"
#endif
#ifdef EDGES_NEIGHBOURS
#include "neighbours.h"
#endif

#ifndef MAX_ANISOTROPY
#define MAX_ANISOTROPY max_aniso
#endif

/* Make `N` face the observer: two-sided lighting flips back faces.  ONE_SIDED
 * (only where clrender/effects.py proves no back face can be seen) skips it. */
inline vec3 face_viewer(vec3 N, vec3 Ng, vec3 V)
{
#ifdef ONE_SIDED
    return N;
#else
    mask_v back = v3_dot(Ng, V) < (real_v)(R(0.0));
    return v3_select(N, v3_neg(N), back);
#endif
}

#ifdef MODE_FOOTPRINT
/* face_viewer once per pixel: every point P of T's plane has Ng.(eye - P) =
 * Ng.(eye - A), so whether the observer sees T's back does not change over the
 * footprint; a back face's vertex normals are flipped instead of every
 * sample's normal (the field is linear in its node normals and eq. (2)'s
 * midpoints flip with them, so N comes out exactly negated). */
inline tri_v facing_observer(tri_v T, global const real *cam)
{
#ifndef ONE_SIDED
    mask_v back = v3_dot(T.Ng, view_vector(cam, T.A)) < (real_v)(R(0.0));
    T.NA = v3_select(T.NA, v3_neg(T.NA), back);
    T.NB = v3_select(T.NB, v3_neg(T.NB), back);
    T.NC = v3_select(T.NC, v3_neg(T.NC), back);
#if defined(FIELD_ENLARGED) || defined(FIELD_HYBRID)
    T.ENA = v3_select(T.ENA, v3_neg(T.ENA), back);
    T.ENB = v3_select(T.ENB, v3_neg(T.ENB), back);
    T.ENC = v3_select(T.ENC, v3_neg(T.ENC), back);
#endif
#endif
    return T;
}

/* The pixel's triangle, facing the observer. */
inline tri_v footprint_triangle(global const real *tris, global const int *tri_mat, global const real *mats,
                                global const real *attr, global const real *table, int_v id,
                                global const real *cam)
{
    tri_v T = gather_triangle(tris, tri_mat, mats, max(id, (int_v)(0)));
    T = FACING_MATERIAL(T, mats, tri_mat, id, v3_dot(T.Ng, view_vector(cam, T.A)) < (real_v)(R(0.0)));
    return facing_observer(WITH_COLOUR_DATA(T, attr, table, tri_mat, mats, id), cam);
}

/* The pixel's footprint on the plane of T (docs/method.md, the whole method, step 3):
 * the centre point, the Jacobian of the plane point under the pixel, the
 * anisotropy clamp, and the signed barycentrics as affine functions of the
 * plane point, which every sample of the footprint shares. */
typedef struct { vec3 Pc, Jx, Jy; aniso_clamp clamp; mask_v centre_ok; bary_affine bary; } footprint_v;

inline footprint_v pixel_footprint(tri_v T, global const real *cam, real_v px, real_v py, real max_aniso)
{
    footprint_v F;
    real_v xc = px + R(0.5), yc = py + R(0.5);
    vec3 Dc = ray_direction(cam, xc, yc);
    real_v tc;
    F.Pc = ray_plane(ray_origin(cam, xc, yc), Dc, T.A, T.Ng, &F.centre_ok, &tc);
    footprint_jacobian(cam, Dc, tc, T.Ng, &F.Jx, &F.Jy);
    F.clamp = footprint_clamp_lanes(F.Jx, F.Jy, max_aniso);
    F.bary = bary_affine_at(F.Pc, T.A, T.B, T.C, T.Ng);
    return F;
}

/* Eq. (3): whether plane point P, with signed barycentrics c w.r.t. (A, B, C),
 * counts: inside the enlarged triangle, or the original one under EDGES_CLIP. */
inline mask_v footprint_accepts(tri_v T, vec3 P, vec3 c)
{
#if defined(EDGES_CLIP)
    return inside_triangle(P, T.A, T.B, T.C, T.Ng, c);
#elif defined(NEED_ENLARGED_VERTICES) /* the paper's side-length test */
    return inside_triangle(P, T.EA, T.EB, T.EC, T.Ng, bary_enlarged(c));
#else
    return inside_signed(bary_enlarged(c));
#endif
}

/* The nodes of the footprint's normal field that depend on the triangle only: eq. (2)'s
 * spherical midpoints, of the original normals and (FIELD_ENLARGED, FIELD_HYBRID) of the
 * enlarged ones.  footprint_sum takes them once per pixel: the wheel's PoCL 3.0 kept
 * normal_quadratic out of line, so it normalised the three midpoints again per sample
 * (22 % of a footprint frame's perf samples there, in normal_quadratic). */
typedef struct {
    edge_midpoints M;
#if defined(FIELD_ENLARGED) || defined(FIELD_HYBRID)
    edge_midpoints EM;
#endif
} field_nodes;

inline field_nodes footprint_field_nodes(tri_v T)
{
    field_nodes Q;
    Q.M = spherical_midpoints(T.NA, T.NB, T.NC);
#if defined(FIELD_ENLARGED) || defined(FIELD_HYBRID)
    Q.EM = spherical_midpoints(T.ENA, T.ENB, T.ENC);
#endif
    return Q;
}

/* The normal field at barycentrics c of the footprint's plane, T's nodes Q given (a
 * normal_s: the lighting scales its dot products, normals.h). */
CLR_INLINE_HOT
inline normal_s footprint_field_at_s(tri_v T, vec3 c, field_nodes Q)
{
#if defined(FIELD_ENLARGED)
    return normal_field_at_s(bary_enlarged(c), T.ENA, T.ENB, T.ENC, Q.EM);
#elif defined(FIELD_HYBRID)
    normal_s e = normal_field_at_s(bary_enlarged(c), T.ENA, T.ENB, T.ENC, Q.EM);
    normal_s o = normal_field_at_s(c, T.NA, T.NB, T.NC, Q.M);
    mask_v inside = inside_signed(c);
    e.n = v3_select(e.n, o.n, inside);
    e.inv = SEL(e.inv, o.inv, inside);
    return e;
#else /* FIELD_EXTEND: the original field continued past the edges */
    return normal_field_at_s(c, T.NA, T.NB, T.NC, Q.M);
#endif
}

CLR_INLINE_HOT
inline vec3 footprint_field_at(tri_v T, vec3 c, field_nodes Q)
{
    return normal_unit(footprint_field_at_s(T, c, Q));
}

/* The normal field at barycentrics c of the footprint's plane. */
CLR_INLINE_HOT
inline vec3 footprint_field(tri_v T, vec3 c)
{
    return footprint_field_at(T, c, footprint_field_nodes(T));
}

/* The normal field at footprint point P, and whether P counts (T faces the observer). */
CLR_INLINE_HOT /* called per sample: inlined, the sample loop hoists the per-triangle work */
inline normal_s footprint_normal_at(tri_v T, footprint_v F, field_nodes Q, vec3 P, mask_v *accepted)
{
    vec3 c = bary_eval(F.bary, P);
    *accepted = footprint_accepts(T, P, c);
    return footprint_field_at_s(T, c, Q);
}

CLR_INLINE_HOT
inline vec3 footprint_normal(tri_v T, footprint_v F, vec3 P, mask_v *accepted)
{
    return normal_unit(footprint_normal_at(T, F, footprint_field_nodes(T), P, accepted));
}

/* One footprint sample at plane point P: its colour, and whether it counts. */
CLR_INLINE_HOT
inline vec3 footprint_sample(tri_v T, footprint_v F, vec3 P, global const real *cam, global const real *lights,
                             int n_lights, real ambient, mask_v *accepted)
{
    vec3 N = footprint_normal(T, F, P, accepted);
    return shade_point(P, N, view_vector(cam, P), SAMPLE_MATERIAL(T, bary_eval(F.bary, P)), lights, n_lights,
                       ambient);
}

/* The plane point of pixel offset (ox, oy) in [0, 1]^2, clamped where `clamp`;
 * `hit` is false where its ray misses the plane.  `checked` false: the pixel's
 * rays are known to hit (pixel_rays_hit), and neither test runs. */
CLR_INLINE_HOT
inline vec3 footprint_point(footprint_v F, tri_v T, global const real *cam, real_v px, real_v py,
                            real ox, real oy, mask_v *hit, const bool clamp, const bool checked)
{
#ifdef FOOTPRINT_ELLIPSE
    real dx, dy;
    concentric_disk(ox, oy, &dx, &dy);
    vec3 P = v3_madd(v3_madd(F.Pc, (real_v)(dx), F.Jx), (real_v)(dy), F.Jy);
    *hit = F.centre_ok;
#else
    real_v x = px + ox, y = py + oy;
    real_v t;
    vec3 P;
    if (checked)
        P = ray_plane(ray_origin(cam, x, y), ray_direction(cam, x, y), T.A, T.Ng, hit, &t);
    else
        P = ray_plane_hit(ray_origin(cam, x, y), ray_direction(cam, x, y), T.A, T.Ng);
#endif
    return clamp ? apply_clamp(F.clamp, P, F.Pc) : P;
}

/* Eq. (1)'s light sums over the footprint's accepted samples (their count in .count). */
CLR_INLINE_HOT
inline light_sums footprint_sum(tri_v T, footprint_v F, global const real *cam, real_v px, real_v py,
                                global const float *offsets, int n_samples, global const real *lights,
                                int n_lights, const bool clamp, const bool checked)
{
    light_sums sums = light_sums_zero();
    field_nodes Q = footprint_field_nodes(T); /* once per pixel, whatever the compiler inlines */
    for (int s = 0; s < n_samples; ++s) {
        mask_v hit, accepted;
        vec3 P = footprint_point(F, T, cam, px, py, offsets[2 * s], offsets[2 * s + 1], &hit, clamp, checked);
        normal_s N = footprint_normal_at(T, F, Q, P, &accepted);
        if (checked)
            accepted = accepted && hit;
#ifdef FOOTPRINT_ELLIPSE
        /* the disk's points are not on the sample rays, but for its centre (offset (0.5, 0.5),
         * P = Pc), which is on the pixel's centre ray, as in the one-sample modes */
        vec3 V;
        if (offsets[2 * s] == R(0.5) && offsets[2 * s + 1] == R(0.5))
            V = view_along_ray(cam, ray_direction(cam, px + R(0.5), py + R(0.5)));
        else
            V = view_vector(cam, P);
#else
        /* where the clamp leaves it (k = 0), P is on its sample's ray; in the loop without the
         * clamp, every covered lane's is (a lane whose ray misses is not accepted) */
        vec3 V = view_along_ray(cam, ray_direction(cam, px + offsets[2 * s], py + offsets[2 * s + 1]));
        if (clamp)
            V = v3_select(view_vector(cam, P), V, F.clamp.k == (real_v)(R(0.0)));
#endif
        light_sums_point_scaled(&sums, P, N, V, SAMPLE_MATERIAL(T, bary_eval(F.bary, P)), lights, n_lights,
                                accepted);
    }
    return sums;
}

/* The projective loop (kernels/projective.h) where footprint_average's fast path holds: the
 * signed eq. (3) test
 * (the side-length forms need the plane point) and one field per build (FIELD_HYBRID picks
 * one of two per sample); the pixel square's footprint (the ellipse is affine already).
 * CLR_DIRECT_LOOP keeps the direct loop, for tests/test_shading.py to compare. */
#if !defined(FIELD_HYBRID) && !defined(FOOTPRINT_ELLIPSE) && !defined(BARY_SIDES) && \
    !defined(BARY_KAHAN) && !defined(CLR_DIRECT_LOOP) && !defined(CLR_GENERAL_LOOP)
#define CLR_PROJECTIVE_LOOP
#endif
/* Whether a sample's plane point P is read: by a positional light, and by VTK's view vector in
 * parallel views; a build whose lights are all directional (their types fixed) never forms it. */
#if !defined(CLR_FIXED_LIGHTS) || N_LIGHTS > 8 || defined(PARALLEL)
#define CLR_SAMPLE_POINT
#elif (defined(LIGHT0_TYPE) && LIGHT0_TYPE == LIGHT_POINT) || (defined(LIGHT1_TYPE) && LIGHT1_TYPE == LIGHT_POINT) || \
    (defined(LIGHT2_TYPE) && LIGHT2_TYPE == LIGHT_POINT) || (defined(LIGHT3_TYPE) && LIGHT3_TYPE == LIGHT_POINT) || \
    (defined(LIGHT4_TYPE) && LIGHT4_TYPE == LIGHT_POINT) || (defined(LIGHT5_TYPE) && LIGHT5_TYPE == LIGHT_POINT) || \
    (defined(LIGHT6_TYPE) && LIGHT6_TYPE == LIGHT_POINT) || (defined(LIGHT7_TYPE) && LIGHT7_TYPE == LIGHT_POINT)
#define CLR_SAMPLE_POINT
#endif

#ifdef CLR_PROJECTIVE_LOOP
/* The margin by which the pixel square must lie inside eq. (3)'s triangle for its samples to
 * skip the test: far above the numerators' rounding, so no sample's verdict changes. */
#define PROJECTIVE_INSIDE_MARGIN R(1e-4)

/* What a footprint's samples share in the projective loop: the barycentric numerators (eq. (3)'s
 * and the field's), the field as a polynomial, the centre ray, the camera's ray step. */
typedef struct {
    bary_projective acc, fq;
#ifdef COLOR_DATA
    bary_projective q; /* the original triangle's numerators: a sample's colour from the data */
#endif
    field_poly K;
    vec3 N1, N2, N3, Dc, Dx, Dy, O;
    real_v tc;
    bool test;
    mask_v covered;
} projective_pixel;

CLR_INLINE_HOT /* once per pixel, but a 2 kB record: a call returns it through a copy */
inline projective_pixel projective_pixel_of(tri_v T, footprint_v F, field_nodes Q, global const real *cam,
                                            real_v px, real_v py, mask_v covered)
{
    projective_pixel pp;
    pp.Dc = ray_direction(cam, px + R(0.5), py + R(0.5));
    pp.Dx = cam_vec(cam, CAM_DX);
    pp.Dy = cam_vec(cam, CAM_DY);
    pp.O = ray_origin(cam, px + R(0.5), py + R(0.5));
    bary_projective q = bary_projective_of(F.bary, F.Jx, F.Jy, pp.Dc, T.Ng, cam);
    bary_projective e = bary_projective_enlarged(q);
#if defined(FIELD_ENLARGED)
    pp.fq = e;
    pp.K = field_poly_of(e, T.ENA, T.ENB, T.ENC, Q.EM);
    pp.N1 = T.ENA; pp.N2 = T.ENB; pp.N3 = T.ENC;
#else
    pp.fq = q;
    pp.K = field_poly_of(q, T.NA, T.NB, T.NC, Q.M);
    pp.N1 = T.NA; pp.N2 = T.NB; pp.N3 = T.NC;
#endif
#ifdef EDGES_CLIP
    pp.acc = q;
#else
    pp.acc = e;
#endif
#ifdef COLOR_DATA
    pp.q = q;
#endif
    pp.covered = covered;
    /* lanes off the mesh show the background: their sums are never read */
    pp.test = !ALL(bary_projective_inside(pp.acc, PROJECTIVE_INSIDE_MARGIN) || !covered);
    pp.tc = v3_dot(T.Ng, v3_sub(T.A, pp.O)) / v3_dot(T.Ng, pp.Dc);
    return pp;
}

/* One sample's normal, view vector, plane point and eq. (3) verdict, at offset s; under
 * COLOR_DATA its signed barycentrics c = u / rho, for its colour (the direct loop's
 * bary_eval at P). */
typedef struct {
    normal_s N;
    vec3 V, P;
#ifdef COLOR_DATA
    vec3 c;
#endif
    mask_v accepted;
} projective_sample;

CLR_INLINE_HOT
inline projective_sample projective_sample_at(projective_pixel *pp, footprint_v F, global const real *cam,
                                              real sx, real sy)
{
    projective_sample r;
    vec3 n = field_poly_at(pp->K, sx, sy);
    r.N.n = n;
    real_v len = v3_len(n);
    mask_v ok = len > (real_v)(R(1e-20)); /* normals.h scale_or_dominant, at rho^2 of the scale */
    r.N.inv = R(1.0) / SEL((real_v)(R(1.0)), len, ok);
    if (!ALL(ok || !pp->covered)) { /* the blend cancels: the dominant vertex normal (rho > 0) */
        r.N.n = v3_select(dominant_normal(bary_projective_at_s(pp->fq, sx, sy), pp->N1, pp->N2, pp->N3), n, ok);
        r.N.inv = SEL((real_v)(R(1.0)), r.N.inv, ok);
    }
    r.accepted = MASK_TRUE;
    if (pp->test)
        r.accepted = inside_signed(bary_projective_at_s(pp->acc, sx, sy));
#ifdef COLOR_DATA
#ifdef PARALLEL
    r.c = bary_projective_at_s(pp->q, sx, sy); /* rho = 1 */
#else
    r.c = v3_scale(bary_projective_at_s(pp->q, sx, sy), R(1.0) / (R(1.0) + sx * pp->q.rx + sy * pp->q.ry));
#endif
#endif
#ifdef PARALLEL
    vec3 D = pp->Dc;
#else
    vec3 D = v3_madd(v3_madd(pp->Dc, (real_v)(sx), pp->Dx), (real_v)(sy), pp->Dy);
#endif
    r.V = view_along_ray(cam, D);
#ifdef CLR_SAMPLE_POINT
#ifdef PARALLEL
    r.P = v3_madd(v3_madd(F.Pc, (real_v)(sx), F.Jx), (real_v)(sy), F.Jy);
#else /* t = tc / rho */
    r.P = v3_madd(pp->O, pp->tc / (R(1.0) + sx * pp->fq.rx + sy * pp->fq.ry), D);
#endif
#else
    r.P = F.Pc; /* not read: every light is directional */
#endif
    return r;
}

/* Eq. (1)'s light sums over the footprint's samples, every ray of every covered lane known to
 * hit T's plane in front and the clamp known to leave it (footprint_average); T's nodes Q.
 * Software-pipelined: sample s + 1's normal and view vector (two square roots and divisions
 * deep) are formed before sample s is lit (N.L, the specular power's chain), so the two
 * dependent chains overlap instead of following each other. */
CLR_INLINE_HOT
inline light_sums footprint_sum_projective(tri_v T, footprint_v F, field_nodes Q, global const real *cam,
                                           real_v px, real_v py, global const float *offsets, int n_samples,
                                           global const real *lights, int n_lights, mask_v covered)
{
    projective_pixel pp = projective_pixel_of(T, F, Q, cam, px, py, covered);
    light_sums sums = light_sums_zero();
    /* two samples a round, a and b, each formed a round ahead of its lighting (the last
     * forms of an odd count or at the end are repeats, never lit) */
    projective_sample a = projective_sample_at(&pp, F, cam, (real)offsets[0] - R(0.5), (real)offsets[1] - R(0.5));
    for (int s = 0; s < n_samples; s += 2) {
        const int k1 = min(s + 1, n_samples - 1), k2 = min(s + 2, n_samples - 1);
        projective_sample b = projective_sample_at(&pp, F, cam, (real)offsets[2 * k1] - R(0.5),
                                                   (real)offsets[2 * k1 + 1] - R(0.5));
        light_sums_point_scaled(&sums, a.P, a.N, a.V, SAMPLE_MATERIAL(T, a.c), lights, n_lights, a.accepted);
        a = projective_sample_at(&pp, F, cam, (real)offsets[2 * k2] - R(0.5), (real)offsets[2 * k2 + 1] - R(0.5));
        if (s + 1 < n_samples)
            light_sums_point_scaled(&sums, b.P, b.N, b.V, SAMPLE_MATERIAL(T, b.c), lights, n_lights, b.accepted);
    }
#ifdef CLR_PROJECTIVE_ZERO /* tests/test_shading.py: which pixels this loop shades */
    sums = light_sums_zero();
#endif
    return sums;
}
#endif

/* Step 4: the average of eq. (1) over the footprint's accepted samples; the
 * centre's shading where none is accepted. */
inline vec3 footprint_average(tri_v T, footprint_v F, global const real *cam, real_v px, real_v py,
                              global const float *offsets, int n_samples,
                              global const real *lights, int n_lights, real ambient, mask_v covered)
{
    light_sums sums;
    /* Most footprints are neither clamped (k = 0 leaves every point as it is)
     * nor near a grazing plane: where that holds for every covered lane, the
     * sample loop is the copy without apply_clamp and the ray tests (the same
     * values); lanes not covered show the background whatever they compute. */
#ifdef FOOTPRINT_ELLIPSE
    mask_v rays_hit = F.centre_ok; /* the ellipse's points are the centre's plane point's neighbours */
#else
    mask_v rays_hit = pixel_rays_hit(cam, px, py, T.A, T.Ng);
#endif
    mask_v general = covered && ((F.clamp.k != (real_v)(R(0.0))) || !rays_hit);
#ifdef CLR_GENERAL_LOOP /* tests/test_shading.py: both loops give the same image */
    general = covered;
#endif
#ifdef CLR_PROJECTIVE_LOOP
    /* the projective loop's rounding differs from the direct loop's: its lanes are exactly those
     * not `general`, so that a pixel's value never depends on the pixels packed beside it
     * (adaptive's and the neighbours' lists pack them in the order of an atomic counter) */
    mask_v fast = covered && !general;
    if (ANY(general))
        sums = footprint_sum(T, F, cam, px, py, offsets, n_samples, lights, n_lights, true, true);
    if (ANY(fast)) {
        light_sums p = footprint_sum_projective(T, F, footprint_field_nodes(T), cam, px, py, offsets, n_samples,
                                                lights, n_lights, fast);
        sums = ANY(general) ? light_sums_select(sums, p, fast) : p;
    } else if (!ANY(general)) {
        sums = light_sums_zero(); /* no lane covered: the background throughout */
    }
#else
    if (ANY(general))
        sums = footprint_sum(T, F, cam, px, py, offsets, n_samples, lights, n_lights, true, true);
    else
        sums = footprint_sum(T, F, cam, px, py, offsets, n_samples, lights, n_lights, false, false);
#endif
    real_v count = sums.count;
    vec3 rgb = v3_scale(light_sums_colour(sums, T.m, lights, n_lights, ambient),
                        R(1.0) / fmax(count, (real_v)(R(1.0))));
    mask_v none = covered && (count == (real_v)(R(0.0))); /* lanes off the mesh show the background */
    if (ANY(none)) { /* no sample accepted: the centre sample's shading */
        mask_v unused;
        vec3 Ic = footprint_sample(T, F, F.Pc, cam, lights, n_lights, ambient, &unused);
        rgb = v3_select(rgb, Ic, none);
    }
    return rgb;
}

/* Adaptive sampling's pilot (clrender/adaptive.py): eq. (1) at 3 points 120
 * degrees apart on a circle about the footprint's centre, whose mean is exact
 * for shading quadratic over the footprint at any rotation of the three (x^2's
 * mean is h^2/3 over the pixel square of half side h, so the radius is
 * sqrt(2/3) h; r^2/4 over the ellipse's disk of radius r, so r/sqrt(2)).  One
 * point lies on the footprint's minor axis: the rule is then mirror-symmetric
 * about it and exact for every term odd along the major axis, the direction
 * in which the plane point, and with it the shading, moves fastest.  Whether
 * eq. (3) accepts the whole footprint is bounded instead of sampled
 * (pilot_contains_footprint). */

/* The unit major axis of the footprint in pixel offsets (footprint_major_offsets),
 * signed to point up (y > 0, or x > 0 where y = 0): the 3 points are not
 * symmetric under a half turn. */
inline void footprint_major_axis(footprint_v F, real_v *ux, real_v *uy)
{
    vec3 Jx = F.Jx, Jy = F.Jy;
    footprint_unit_columns(&Jx, &Jy);
    real_v vx, vy;
    footprint_major_offsets(Jx, Jy, &vx, &vy);
    real_v inv = R(1.0) / sqrt(fmax(vx * vx + vy * vy, (real_v)(REAL_TINY)));
    vx *= inv;
    vy *= inv;
    mask_v down = (vy < (real_v)(R(0.0))) || ((vy == (real_v)(R(0.0))) && (vx < (real_v)(R(0.0))));
    *ux = SEL(vx, -vx, down);
    *uy = SEL(vy, -vy, down);
}

/* The pilot's footprint geometry, no ray per point.  A quad footprint's point
 * at offset (dx, dy) from the pixel's centre is exactly
 *   P = Pc + s (dx Jx + dy Jy),  1 / s = w / w_c = 1 + dx ax + dy ay
 * (w = Ng.D is affine in the offset; ax = ay = 0 in parallel views, where D is
 * constant, and for the ellipse, whose points are Pc + J disk).  The clamp is
 * linear in P - Pc, so it clamps J's columns; the signed barycentrics follow as
 * c = c0 + s (dx cx + dy cy), cx = G.Jx, cy = G.Jy (bary_affine's G). */
typedef struct { vec3 Jx, Jy, cx, cy; real_v ax, ay; } pilot_frame;

inline pilot_frame pilot_frame_at(footprint_v F, tri_v T, global const real *cam, real_v px, real_v py,
                                  const bool clamp)
{
    pilot_frame f;
    f.Jx = clamp ? clamp_vector(F.clamp, F.Jx) : F.Jx;
    f.Jy = clamp ? clamp_vector(F.clamp, F.Jy) : F.Jy;
    f.cx = v3(v3_dot(F.bary.G1, f.Jx), v3_dot(F.bary.G2, f.Jx), v3_dot(F.bary.G3, f.Jx));
    f.cy = v3(v3_dot(F.bary.G1, f.Jy), v3_dot(F.bary.G2, f.Jy), v3_dot(F.bary.G3, f.Jy));
#ifdef FOOTPRINT_ELLIPSE
    f.ax = f.ay = (real_v)(R(0.0));
#else
    real_v wc = v3_dot(T.Ng, ray_direction(cam, px + R(0.5), py + R(0.5)));
    real_v inv = R(1.0) / SEL(wc, (real_v)(R(1.0)), wc == (real_v)(R(0.0))); /* centre_ok is false there */
    f.ax = v3_dot(T.Ng, cam_vec(cam, CAM_DX)) * inv;
    f.ay = v3_dot(T.Ng, cam_vec(cam, CAM_DY)) * inv;
#endif
    return f;
}

/* Whether eq. (3) accepts the whole footprint, by a bound instead of tests at
 * its corners: over offsets within +-h, 1 / s >= 1 - q with q = h (|ax| + |ay|),
 * and the triangle's signed coordinates are e = e0 + s (dx ex + dy ey) >=
 * e0 - h s_max (|ex| + |ey|) (the ellipse's disk bounded by its square).  False
 * also where a ray may miss the plane or meet it nearly along it (1 - q <= 1e-3). */
inline mask_v footprint_within(footprint_v F, pilot_frame f, real h, const bool enlarged)
{
    vec3 e0 = F.bary.c0, ex = f.cx, ey = f.cy;
    if (enlarged) { /* the enlarged triangle's coordinates: eq. (4)'s linear map */
        e0 = bary_enlarged(e0);
        ex = bary_enlarged(ex);
        ey = bary_enlarged(ey);
    }
    real_v low = R(1.0) - h * (fabs(f.ax) + fabs(f.ay));
    mask_v ok = F.centre_ok && (low > (real_v)(R(1e-3)));
    real_v reach = h / SEL((real_v)(R(1.0)), low, ok);
    return ok && (e0.x >= reach * (fabs(ex.x) + fabs(ey.x))) && (e0.y >= reach * (fabs(ex.y) + fabs(ey.y)))
              && (e0.z >= reach * (fabs(ex.z) + fabs(ey.z)));
}

inline mask_v pilot_contains_footprint(footprint_v F, pilot_frame f, real h)
{
#ifdef EDGES_CLIP
    return footprint_within(F, f, h, false);
#else
    return footprint_within(F, f, h, true);
#endif
}

/* The footprint point at per-lane offset (dx, dy) from the pixel's centre and
 * its signed barycentrics (offsets inside a footprint pilot_contains_footprint
 * accepts; elsewhere finite and unused). */
CLR_INLINE_HOT
inline vec3 pilot_point(footprint_v F, pilot_frame f, real_v dx, real_v dy, vec3 *c)
{
    real_v w = R(1.0) + dx * f.ax + dy * f.ay;
    real_v s = R(1.0) / SEL((real_v)(R(1.0)), w, w > (real_v)(R(1e-3)));
    real_v sx = s * dx, sy = s * dy;
    *c = v3_madd(v3_madd(F.bary.c0, sx, f.cx), sy, f.cy);
    return v3_madd(v3_madd(F.Pc, sx, f.Jx), sy, f.Jy);
}

/* The pilot's colour; `variation` = the spread (largest minus smallest) of its
 * points' colours in the largest channel, infinite where the footprint may
 * leave the triangle eq. (3) tests or a ray may miss the plane: there the full
 * count must decide which samples count. */
CLR_INLINE_HOT
inline vec3 footprint_pilot_points(tri_v T, footprint_v F, global const real *cam, real_v px, real_v py,
                                   global const real *lights, int n_lights, real ambient, real_v *variation,
                                   const bool clamp)
{
#ifdef FOOTPRINT_ELLIPSE
    const real h = R(0.56418958354775628695), rho = h * R(0.70710678118654752440); /* r = 1/sqrt(pi) */
#else
    const real h = R(0.5), rho = h * R(0.81649658092772603273); /* sqrt(2/3) h */
#endif
    pilot_frame f = pilot_frame_at(F, T, cam, px, py, clamp);
    mask_v ok = pilot_contains_footprint(F, f, h);
    real_v ux, uy;
    footprint_major_axis(F, &ux, &uy);
    const real half_sqrt3 = R(0.86602540378443864676);
    vec3 sum = v3_splat(R(0.0), R(0.0), R(0.0)), lo = sum, hi = sum;
    for (int k = 0; k < 3; ++k) {
        /* k = 0 on the minor axis (-uy, ux); k = 1, 2 at 120 degrees either side of it */
        real a = k == 0 ? R(1.0) : R(-0.5), b = k == 0 ? R(0.0) : (k == 1 ? half_sqrt3 : -half_sqrt3);
        vec3 c;
        vec3 P = pilot_point(F, f, rho * (b * ux - a * uy), rho * (a * ux + b * uy), &c);
        vec3 I = shade_point(P, footprint_field(T, c), view_vector(cam, P), SAMPLE_MATERIAL(T, c), lights,
                             n_lights, ambient);
        sum = v3_add(sum, I);
        lo = k ? v3_min(lo, I) : I;
        hi = k ? v3_max(hi, I) : I;
    }
    vec3 d = v3_sub(hi, lo);
    *variation = SEL((real_v)(INFINITY), fmax(fmax(d.x, d.y), d.z), ok);
    return v3_scale(sum, (real_v)(R(1.0) / R(3.0)));
}

/* The pilot, through the copy without the clamp where no covered lane is clamped. */
inline vec3 footprint_pilot(tri_v T, footprint_v F, global const real *cam, real_v px, real_v py,
                            global const real *lights, int n_lights, real ambient, mask_v covered,
                            real_v *variation)
{
    mask_v clamped = covered && (F.clamp.k != (real_v)(R(0.0)));
#ifdef CLR_GENERAL_LOOP
    clamped = covered;
#endif
    if (ANY(clamped))
        return footprint_pilot_points(T, F, cam, px, py, lights, n_lights, ambient, variation, true);
    return footprint_pilot_points(T, F, cam, px, py, lights, n_lights, ambient, variation, false);
}
#else
/* One sample of the triangle seen through it, the classic modes' normals (inlined: the
 * triangle's lane struct stays in registers); M: T's eq. (2) midpoints, taken where T was
 * gathered; V: the view vector at P, c: P's signed barycentrics. */
CLR_INLINE_HOT
inline vec3 visible_sample(tri_v T, edge_midpoints M, vec3 P, vec3 V, vec3 c, global const real *cam,
                           global const real *lights, int n_lights, real ambient)
{
#ifdef MODE_GOURAUD
    /* genuine Gouraud: light each vertex at its own position, interpolate colours */
    const real_v o = (real_v)(R(1.0)), z = (real_v)(R(0.0)); /* each vertex's own colour */
    vec3 I1 = shade_point(T.A, face_viewer(T.NA, T.Ng, V), view_vector(cam, T.A), SAMPLE_MATERIAL(T, v3(o, z, z)),
                          lights, n_lights, ambient);
    vec3 I2 = shade_point(T.B, face_viewer(T.NB, T.Ng, V), view_vector(cam, T.B), SAMPLE_MATERIAL(T, v3(z, o, z)),
                          lights, n_lights, ambient);
    vec3 I3 = shade_point(T.C, face_viewer(T.NC, T.Ng, V), view_vector(cam, T.C), SAMPLE_MATERIAL(T, v3(z, z, o)),
                          lights, n_lights, ambient);
    return v3_madd(v3_madd(v3_scale(I1, c.x), c.y, I2), c.z, I3);
#else
#ifdef MODE_FLAT
    normal_s N = normal_s_of(T.Ng);
#else
    normal_s N = normal_field_at_s(c, T.NA, T.NB, T.NC, M);
#endif
    N.n = face_viewer(N.n, T.Ng, V);
    return shade_point_scaled(P, N, V, SAMPLE_MATERIAL(T, c), lights, n_lights, ambient);
#endif
}

#ifdef MODE_TOKSVIG
/* Toksvig's specular antialiasing (Toksvig 2005), the single-sample competitor.
 * Na, the normal field averaged over the footprint (the mean of the field at its
 * four corners P +- Jx/2 +- Jy/2 on the triangle's plane, clamped as in the
 * footprint mode), is shorter than one where the normals spread.  With
 * ft = |Na| / (|Na| + n (1 - |Na|)) the exponent becomes n ft and the specular
 * is scaled by (1 + n ft) / (1 + n), the widened lobe's energy. */
inline vec3 toksvig_sample(tri_v T, vec3 P, vec3 D, real_v t, global const real *cam,
                           global const real *lights, int n_lights, real ambient, real max_aniso)
{
    vec3 Jx, Jy;
    footprint_jacobian(cam, D, t, T.Ng, &Jx, &Jy);
    aniso_clamp clamp = footprint_clamp_lanes(Jx, Jy, max_aniso);
    vec3 Na = v3_splat(R(0.0), R(0.0), R(0.0));
    for (int k = 0; k < 4; ++k) {
        real_v sx = (real_v)((k & 1) ? R(0.5) : R(-0.5)), sy = (real_v)((k & 2) ? R(0.5) : R(-0.5));
        vec3 Pk = apply_clamp(clamp, v3_madd(v3_madd(P, sx, Jx), sy, Jy), P);
        Na = v3_add(Na, normal_field(bary_signed(Pk, T.A, T.B, T.C, T.Ng), T.NA, T.NB, T.NC));
    }
    real_v len = fmin(R(0.25) * v3_len(Na), (real_v)(R(1.0)));
    real_v ft = len / fmax(len + T.m.n * (R(1.0) - len), (real_v)(REAL_TINY));
    material_v m = SAMPLE_MATERIAL(T, bary_signed(P, T.A, T.B, T.C, T.Ng));
    m.ks = T.m.ks * (R(1.0) + T.m.n * ft) / (R(1.0) + T.m.n);
    m.n = T.m.n * ft;
    vec3 N = normal_field(bary_signed(P, T.A, T.B, T.C, T.Ng), T.NA, T.NB, T.NC);
    vec3 V = view_vector(cam, P);
    return shade_point(P, face_viewer(N, T.Ng, V), V, m, lights, n_lights, ambient);
}
#endif
#endif

inline int_v lane_columns(int first)
{
#if VW == 1
    return first;
#elif VW == 16 /* a constant vector: the loop below went through private memory (perf annotate) */
    return (int_v)(first) + (int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
#elif VW == 8
    return (int_v)(first) + (int8)(0, 1, 2, 3, 4, 5, 6, 7);
#elif VW == 4
    return (int_v)(first) + (int4)(0, 1, 2, 3);
#else
    int tmp[VW];
    for (int l = 0; l < VW; ++l) tmp[l] = first + l;
    return CLR_CAT(CLR_BI(vload), VW)(0, tmp);
#endif
}

/* Interleaved RGB output (the host's (h, w, 3) image as it is read back, no
 * reordering pass), masked at the row's end. */
inline void store_rgb(global real *out, vec3 rgb, int row, int col0, int W, int H)
{
    global real *p = out + 3 * (row * W + col0);
#if VW == 1
    p[0] = rgb.x;
    p[1] = rgb.y;
    p[2] = rgb.z;
#else
    real r[VW], g[VW], b[VW];
    VSTORE(rgb.x, r); VSTORE(rgb.y, g); VSTORE(rgb.z, b);
    int n = min(VW, W - col0);
    for (int l = 0; l < n; ++l) {
        p[3 * l] = r[l];
        p[3 * l + 1] = g[l];
        p[3 * l + 2] = b[l];
    }
#endif
}

#ifndef MODE_FOOTPRINT
/* The per-sample loop's state: the lanes' triangle as last gathered (its id, eq. (2)'s
 * midpoints and supersample's affine barycentrics, set up with it) and the pixels' sums. */
typedef struct {
    int_v last;
    tri_v T;
    edge_midpoints M; /* the linear field does not read them */
#ifdef MODE_SUPERSAMPLE
    bary_affine B;
#ifndef PARALLEL
    vec3 cO;             /* B at the eye, every ray's origin: bary_along_ray */
    real_v num, NgNg;    /* ray_plane_t's Ng.(A - O) and Ng.Ng */
#endif
#endif
    vec3 sum;
} sample_state;

/* The lanes' triangles for id, gathered again only where some lane's id differs from S->last. */
CLR_INLINE_HOT
inline void gather_sample_triangle(sample_state *S, int_v id, global const real *tris, global const int *tri_mat,
                                   global const real *mats, global const real *attr, global const real *table,
                                   global const real *cam)
{
    if (ALL(id == S->last))
        return;
    S->T = gather_triangle(tris, tri_mat, mats, max(id, (int_v)(0)));
    S->T = WITH_COLOUR_DATA(S->T, attr, table, tri_mat, mats, id);
    S->M = spherical_midpoints(S->T.NA, S->T.NB, S->T.NC);
#ifdef MODE_SUPERSAMPLE
    S->B = bary_affine_vertex(S->T.A, S->T.B, S->T.C, S->T.Ng);
#ifndef PARALLEL
    vec3 O = ray_origin(cam, (real_v)(R(0.0)), (real_v)(R(0.0))); /* the eye */
    S->cO = bary_eval(S->B, O);
    S->num = v3_dot(S->T.Ng, v3_sub(S->T.A, O));
    S->NgNg = v3_dot(S->T.Ng, S->T.Ng);
#endif
#endif
    S->last = id;
}

/* The colour of one sample per lane at window point (x, y) on S's triangles (gathered for id);
 * background lanes are the caller's. */
CLR_INLINE_HOT
inline vec3 sample_colour(const sample_state *S, int_v id, real_v x, real_v y, global const real *mats,
                          global const int *tri_mat, global const real *lights, int n_lights, real ambient,
                          global const real *cam, real max_aniso)
{
    tri_v T = S->T;
    mask_v hit; real_v t;
    vec3 D = ray_direction(cam, x, y);
#if defined(MODE_SUPERSAMPLE) && !defined(PARALLEL)
    /* in perspective every ray leaves the eye: t and c from the triangle's terms taken with it */
    t = ray_plane_t(S->num, D, T.Ng, S->NgNg, &hit);
    vec3 P = v3_madd(ray_origin(cam, x, y), t, D); /* for positional lights only */
#else
    vec3 P = ray_plane(ray_origin(cam, x, y), D, T.A, T.Ng, &hit, &t);
#endif
    vec3 V = view_along_ray(cam, D);
    T = FACING_MATERIAL(T, mats, tri_mat, id, v3_dot(T.Ng, V) < (real_v)(R(0.0)));
#ifdef MODE_TOKSVIG
    return toksvig_sample(T, P, D, t, cam, lights, n_lights, ambient, MAX_ANISOTROPY);
#else
#if defined(MODE_SUPERSAMPLE) && !defined(PARALLEL)
    vec3 c = bary_along_ray(S->B, S->cO, t, D); /* per change of triangle: bary_affine_vertex, cO */
#elif defined(MODE_SUPERSAMPLE)
    vec3 c = bary_eval(S->B, P); /* per change of triangle, not per sample: bary_affine_vertex */
#else
    vec3 c = bary_signed(P, T.A, T.B, T.C, T.Ng);
#endif
    return visible_sample(T, S->M, P, V, c, cam, lights, n_lights, ambient);
#endif
}

/* One sample per lane at window point (x, y) on triangle id (-1: background), added to S->sum
 * (inlined: the state stays in registers). */
CLR_INLINE_HOT
inline void add_visible_sample(sample_state *S, int_v id, real_v x, real_v y, global const real *tris,
                               global const int *tri_mat, global const real *mats, global const real *attr,
                               global const real *table, global const real *lights, int n_lights, real ambient,
                               global const real *cam, vec3 background, real max_aniso)
{
    mask_v covered = TO_MASK_V(id >= (int_v)(0));
    if (!ANY(covered)) { /* background in every lane: the sum below, without shading */
        S->sum = v3_add(S->sum, background);
        return;
    }
    gather_sample_triangle(S, id, tris, tri_mat, mats, attr, table, cam);
    vec3 I = sample_colour(S, id, x, y, mats, tri_mat, lights, n_lights, ambient, cam, max_aniso);
    S->sum = v3_add(S->sum, v3_select(background, I, covered));
}

#endif

#ifdef EDGES_NEIGHBOURS
/* The pilot's half extent of the footprint: the pixel square's, or the disk's radius. */
#ifdef FOOTPRINT_ELLIPSE
#define FOOTPRINT_HALF R(0.56418958354775628695)
#else
#define FOOTPRINT_HALF R(0.5)
#endif

/* Whether every in-image pixel of the 3 x 3 neighbourhood of halo pixels (vrow, vcol)
 * sees triangle id (background counts as another id).  vcol0: the first lane's column; lanes
 * (at most W - col0 of them real, the rest repeating the last) are consecutive columns. */
inline mask_v neighbourhood_uniform(global const int *vis, int_v id, int vrow, int_v vcol, int vcol0, int n_real,
                                    int hW, int hH)
{
    int_v differ = (int_v)(0);
#if VW > 1
    /* every lane real and its three columns inside the halo: each row's ids are three
     * overlapping row loads (the gathers below went through private memory, 9 VW loads) */
    if (n_real >= VW && vcol0 >= 1 && vcol0 + VW < hW) {
        for (int dr = -1; dr <= 1; ++dr) {
            int r = vrow + dr;
            if (r < 0 || r >= hH) continue;
            global const int *p = vis + r * hW + vcol0;
            differ = differ | (VLOAD(p - 1) != id) | (VLOAD(p) != id) | (VLOAD(p + 1) != id);
        }
        return TO_MASK_V(differ == (int_v)(0));
    }
#endif
    for (int dr = -1; dr <= 1; ++dr) {
        int r = vrow + dr;
        if (r < 0 || r >= hH) continue;
        for (int dc = -1; dc <= 1; ++dc) {
            int_v c = vcol + (int_v)(dc);
            int_v nid = gather_int(vis, (int_v)(r * hW) + clamp(c, (int_v)(0), (int_v)(hW - 1)), 1, 0);
            differ = differ | ((c >= (int_v)(0)) & (c < (int_v)(hW)) & (nid != id));
        }
    }
    return TO_MASK_V(differ == (int_v)(0));
}

/* Append the pixels of the lanes in `m` (columns before W) to list (count[0] of them). */
inline void list_lanes(mask_v m, int_v pix, int col0, int W, global int *list, volatile global int *count)
{
    int r[VW], p[VW];
#if VW == 1
    r[0] = m != 0;
    p[0] = pix;
#else
    CLR_CAT(CLR_BI(vstore), VW)(CLR_CAT(CLR_BI(convert_int), VW)(m), 0, r);
    CLR_CAT(CLR_BI(vstore), VW)(pix, 0, p);
#endif
    int n = lane_count(m && TO_MASK_V(lane_columns(col0) < (int_v)(W))); /* the lanes in the image */
    if (n) {
        int at = atomic_add(&count[0], n);
        for (int l = 0; l < VW && col0 + l < W; ++l)
            if (r[l]) list[at++] = p[l];
    }
}

/* nb_alone for the lanes of `m` (false elsewhere): the centre triangles id, halo rows vrow,
 * columns vcol, pixels (px, py). */
inline mask_v lanes_alone(mask_v m, int_v id, global const int *vis, global const int *adj,
                          global const real *proj, int vrow, int_v vcol, int hW, int hH, real_v px, real py)
{
    int mm[VW], ids[VW], vc[VW], out[VW];
    real pxs[VW];
#if VW == 1
    mm[0] = m != 0; ids[0] = id; vc[0] = vcol;
#else
    CLR_CAT(CLR_BI(vstore), VW)(CLR_CAT(CLR_BI(convert_int), VW)(m), 0, mm);
    CLR_CAT(CLR_BI(vstore), VW)(id, 0, ids);
    CLR_CAT(CLR_BI(vstore), VW)(vcol, 0, vc);
#endif
    VSTORE(px, pxs);
    for (int l = 0; l < VW; ++l)
        out[l] = mm[l] && nb_alone(vis, adj, proj, ids[l], vrow, vc[l], hW, hH, pxs[l] + R(0.5), py + R(0.5),
                                   FOOTPRINT_HALF);
#if VW == 1
    return out[0];
#else
    return TO_MASK_V(CLR_CAT(CLR_BI(vload), VW)(0, out) != (int_v)(0));
#endif
}

/* The background lanes of `m` whose footprint may meet a candidate (pass 2 resolves them). */
inline mask_v nb_reached(mask_v m, int_v id, global const int *vis, global const int *adj,
                         global const real *proj, int vrow, int_v vcol, int hW, int hH, real_v px, real py)
{
    return m && !lanes_alone(m, id, vis, adj, proj, vrow, vcol, hW, hH, px, py);
}

/* The lanes pass 2 shades: all but those whose footprint provably stays inside their
 * triangle (inside) with nothing around to occlude it (one id around, or nb_alone), and
 * background lanes no candidate may reach. */
inline mask_v nb_listed(mask_v uniform, mask_v inside, mask_v covered, int_v id, global const int *vis,
                        global const int *adj, global const real *proj, int vrow, int_v vcol, int hW, int hH,
                        real_v px, real py)
{
    mask_v alone = uniform || lanes_alone(!uniform && ((covered && inside) || !covered), id, vis, adj, proj, vrow,
                                          vcol, hW, hH, px, py);
    return SEL(!alone, !(inside && alone), covered);
}
#endif

__kernel void shade(global const int *vis,          /* triangle id per pixel (footprint) or per sample */
                    global const real *tris, global const int *tri_mat, global const real *mats,
                    global const real *attr, global const real *table,
                    global const real *lights, int n_lights, real ambient,
                    global const real *cam, global const float *offsets, int n_samples,
                    real bg_r, real bg_g, real bg_b, real max_aniso,
                    int W, int H, int col_base, int row_base, int H_full, global real *out
#ifdef EDGES_NEIGHBOURS /* vis has a one-pixel halo (clrender/neighbours.py); the list of pixels for shade_neighbours */
                    , int hW, int hH, int h_col, int h_row, global int *nb_list, volatile global int *nb_count,
                    global const int *adj, global const real *proj
#endif
                    )
{
    /* the region W x H starts at image column col_base, row row_base of an image
     * H_full rows high: a tile computes exactly what the whole image would */
    int col0 = get_global_id(0) * VW;
    int row = get_global_id(1);
    if (col0 >= W || row >= H) return;
    int_v col = min(lane_columns(col0), (int_v)(W - 1));
    real_v px = TO_REAL_V(col + (int_v)(col_base));
    real py = (real)(H_full - 1 - (row + row_base)); /* window y grows upwards, image rows downwards */
    vec3 background = v3_splat(bg_r, bg_g, bg_b);
    int_v pix = (int_v)(row * W) + col;
    vec3 sum = v3_splat(R(0.0), R(0.0), R(0.0));

#ifdef MODE_FOOTPRINT
#ifdef EDGES_NEIGHBOURS
    int_v id = load_row_ints(vis, (row + h_row) * hW + col0 + h_col, W - col0); /* = vis[pix] */
#ifdef TRI_PREFETCH
    prefetch_triangles(tris, vis, (row + h_row) * hW + col0 + h_col + VW, min(VW, W - col0 - VW));
#endif
#ifdef NB_CENTRE_ONLY
    /* one sample, at the pixel's centre (clrender/neighbours.py): its ray is the one-sample
     * visibility's, whose nearest triangle is id by definition, so today's loop is the rule */
#define NB_LISTING 0
#else
#define NB_LISTING 1
    mask_v uniform = neighbourhood_uniform(vis, id, row + h_row, col + (int_v)(h_col), col0 + h_col, W - col0, hW, hH);
#endif
#else
    int_v id = load_row_ints(vis, row * W + col0, W - col0); /* = vis[pix] */
#ifdef TRI_PREFETCH
    prefetch_triangles(tris, vis, row * W + col0 + VW, min(VW, W - col0 - VW));
#endif
#endif
    mask_v covered = TO_MASK_V(id >= (int_v)(0));
    if (!ANY(covered)) { /* background only: no footprint to shade */
#if defined(EDGES_NEIGHBOURS) && NB_LISTING /* background whose footprint may meet a triangle around */
        list_lanes(nb_reached(!uniform, id, vis, adj, proj, row + h_row, col + (int_v)(h_col), hW, hH, px, py),
                   pix, col0, W, nb_list, nb_count);
#endif
        store_rgb(out, background, row, col0, W, H);
        return;
    }
    tri_v T = footprint_triangle(tris, tri_mat, mats, attr, table, id, cam);
    real_v pyv = (real_v)(py);
    footprint_v F = pixel_footprint(T, cam, px, pyv, MAX_ANISOTROPY);
#if defined(EDGES_NEIGHBOURS) && NB_LISTING
    /* the fast path: one id around the pixel and the footprint provably inside its
     * triangle, where the rule shades every sample as today's loop does */
    mask_v inside = footprint_within(F, pilot_frame_at(F, T, cam, px, pyv, true), FOOTPRINT_HALF, false);
    mask_v listed = nb_listed(uniform, inside, covered, id, vis, adj, proj, row + h_row, col + (int_v)(h_col), hW,
                              hH, px, py);
    list_lanes(listed, pix, col0, W, nb_list, nb_count);
    if (ALL(listed)) return; /* shade_neighbours shades every lane */
#endif
    vec3 rgb = footprint_average(T, F, cam, px, pyv, offsets, n_samples, lights, n_lights, ambient, covered);
    rgb = v3_select(background, rgb, covered);
#else
    /* Samples grouped by triangle: the lanes' triangles are gathered again only where some lane's id
     * differs from the previous sample's (inside a triangle, once for all the pixel's samples).  The
     * records are the same bytes, so every sample is computed exactly as with a gather of its own. */
    sample_state S;
    S.last = (int_v)(-2); /* no id: the first sample gathers */
    S.sum = v3_splat(R(0.0), R(0.0), R(0.0));
#ifdef TRI_PREFETCH /* one sample a pixel (supersample's sorted samples measured no gain from it) */
    if (n_samples == 1)
        prefetch_triangles(tris, vis, row * W + col0 + VW, min(VW, W - col0 - VW));
#endif
#ifdef SAMPLE_SORT
    /* each lane's samples in blocks of 16, in the order of their triangles (kernels/samples.h) */
    const bool id_blocks = (n_samples % 8 == 0) && (col0 + VW <= W);
    for (int s0 = 0; s0 < n_samples; s0 += SORT_BLOCK) {
        int n = min(SORT_BLOCK, n_samples - s0);
        int_v key[SORT_BLOCK];
        float ox_t[SORT_BLOCK], oy_t[SORT_BLOCK];
        sample_keys(vis, pix, row * W + col0, n_samples, s0, n, id_blocks, key);
        sort_keys(key, n);
#ifndef CLR_EXP_NOBG
        if (ALL(SORT_ID(key[n - 1]) < (int_v)(0))) { /* background in every lane and sample (the last key is the largest) */
            for (int k = 0; k < n; ++k)
                S.sum = v3_add(S.sum, background);
            continue;
        }
#endif
        pick_table ox, oy;
#if defined(CLR_PICK_FULL) && !defined(CLR_EXP_NOFULL)
        if (n == SORT_BLOCK) {
            ox = pick_table_full(offsets + 2 * s0, 0);
            oy = pick_table_full(offsets + 2 * s0, 1);
        } else
#endif
        {
            for (int j = 0; j < SORT_BLOCK; ++j) {
                ox_t[j] = j < n ? offsets[2 * (s0 + j)] : 0.0f;
                oy_t[j] = j < n ? offsets[2 * (s0 + j) + 1] : 0.0f;
            }
            ox = pick_table_of(ox_t);
            oy = pick_table_of(oy_t);
        }
        for (int k = 0; k < n; ++k) {
            int_v s = SORT_SAMPLE(key[k]);
            add_visible_sample(&S, SORT_ID(key[k]), px + lane_pick(ox, s), (real_v)(py) + lane_pick(oy, s),
                               tris, tri_mat, mats, attr, table, lights, n_lights, ambient, cam, background,
                               max_aniso);
        }
    }
#else
#if defined(MODE_SUPERSAMPLE) && defined(TRI_TRANSPOSE) && VW == 8
    /* The lanes' ids 8 samples at a time: 8 vector loads of 8 consecutive ids (one lane's
     * pixel's samples) and the 8 x 8 transpose of triangles.h, where the per-sample strided
     * gather was 8 scalar loads and inserts per sample (perf: about 40 of the loop's
     * instructions at x16).  The same ids; all 8 lanes in the image and n_samples a multiple
     * of 8, else the gather (and at other widths: 16 lanes did not build, 8 ids into 16). */
    const bool id_blocks = (n_samples % 8 == 0) && (col0 + VW <= W);
    int_v id_block[8];
#endif
    for (int s = 0; s < n_samples; ++s) {
        real ox = offsets[2 * s], oy = offsets[2 * s + 1];
#if defined(MODE_SUPERSAMPLE) && defined(TRI_TRANSPOSE) && VW == 8
        int_v id;
        if (id_blocks) {
            if ((s & 7) == 0) {
                global const int *first = vis + (row * W + col0) * n_samples + s;
                int_v rows[8];
                for (int l = 0; l < 8; ++l)
                    rows[l] = CLR_CAT(CLR_BI(vload), 8)(0, first + l * n_samples);
                CLR_TRANSPOSE(rows, id_block);
            }
            id = id_block[s & 7];
        } else {
            id = gather_int(vis, pix * n_samples + s, 1, 0);
        }
#else
        /* one sample a pixel (phong, flat, ...): the lanes' ids are one row load (vis[pix]) */
        int_v id = n_samples == 1 ? load_row_ints(vis, row * W + col0, W - col0)
                                  : gather_int(vis, pix * n_samples + s, 1, 0);
#endif
        add_visible_sample(&S, id, px + ox, (real_v)(py + oy), tris, tri_mat, mats, attr, table, lights, n_lights,
                           ambient, cam, background, max_aniso);
    }
#endif
    sum = S.sum;
    vec3 rgb = v3_scale(sum, R(1.0) / (real)n_samples);
#endif
    store_rgb(out, rgb, row, col0, W, H);
}

#ifdef MODE_FOOTPRINT
/* Lane l of a mask as 0 / non-zero in out[l]. */
inline void mask_lanes(mask_v m, int *out)
{
#if VW == 1
    out[0] = m != 0;
#else
    CLR_CAT(CLR_BI(vstore), VW)(CLR_CAT(CLR_BI(convert_int), VW)(m), 0, out);
#endif
}

/* Adaptive pass 1: the pilot for every pixel of the row segment; pixels whose
 * variation reaches `tol` are appended to refine_list (counters[0] of them, in
 * any order: each pixel's value does not depend on it).  covered[item] counts
 * the work-item's covered pixels (the host sums them: one atomic counter that
 * every work-item adds to costs the two threads a contended cache line each). */
__kernel void shade_pilot(global const int *vis, global const real *tris, global const int *tri_mat,
                          global const real *mats, global const real *attr, global const real *table,
                          global const real *lights, int n_lights, real ambient,
                          global const real *cam, real tol, real bg_r, real bg_g, real bg_b, real max_aniso,
                          int W, int H, int col_base, int row_base, int H_full,
                          global real *out, global int *refine_list, volatile global int *counters,
                          global int *covered_count
#ifdef EDGES_NEIGHBOURS /* as shade's: the halo, and the list of the rule's pixels */
                          , int hW, int hH, int h_col, int h_row, global int *nb_list, volatile global int *nb_count,
                          global const int *adj, global const real *proj
#endif
                          )
{
    int col0 = get_global_id(0) * VW;
    int row = get_global_id(1);
    if (col0 >= W || row >= H) return;
    int_v col = min(lane_columns(col0), (int_v)(W - 1));
    real_v px = TO_REAL_V(col + (int_v)(col_base));
    real_v py = (real_v)((real)(H_full - 1 - (row + row_base)));
    int_v pix = (int_v)(row * W) + col;
#ifdef EDGES_NEIGHBOURS
    int_v id = load_row_ints(vis, (row + h_row) * hW + col0 + h_col, W - col0); /* = vis[pix] */
    mask_v uniform = neighbourhood_uniform(vis, id, row + h_row, col + (int_v)(h_col), col0 + h_col, W - col0, hW, hH);
#else
    int_v id = load_row_ints(vis, row * W + col0, W - col0); /* = vis[pix] */
#endif
    mask_v covered = TO_MASK_V(id >= (int_v)(0));
    int item = row * get_global_size(0) + get_global_id(0);
    if (!ANY(covered)) { /* background only */
#ifdef EDGES_NEIGHBOURS
        list_lanes(nb_reached(!uniform, id, vis, adj, proj, row + h_row, col + (int_v)(h_col), hW, hH, px,
                              (real)(H_full - 1 - (row + row_base))), pix, col0, W, nb_list, nb_count);
#endif
        store_rgb(out, v3_splat(bg_r, bg_g, bg_b), row, col0, W, H);
        covered_count[item] = 0;
        return;
    }
    tri_v T = footprint_triangle(tris, tri_mat, mats, attr, table, id, cam);
    footprint_v F = pixel_footprint(T, cam, px, py, MAX_ANISOTROPY);
    real_v variation;
    vec3 rgb = footprint_pilot(T, F, cam, px, py, lights, n_lights, ambient, covered, &variation);
    store_rgb(out, v3_select(v3_splat(bg_r, bg_g, bg_b), rgb, covered), row, col0, W, H);
    mask_v refine = covered && (variation >= (real_v)(tol));
#ifdef EDGES_NEIGHBOURS /* a pixel with more than one id around (or leaving its triangle) takes the rule */
    mask_v inside = footprint_within(F, pilot_frame_at(F, T, cam, px, py, true), FOOTPRINT_HALF, false);
    mask_v listed = nb_listed(uniform, inside, covered, id, vis, adj, proj, row + h_row, col + (int_v)(h_col), hW,
                              hH, px, (real)(H_full - 1 - (row + row_base)));
    list_lanes(listed, pix, col0, W, nb_list, nb_count);
    refine = refine && !listed;
#endif
    int r[VW], c[VW], p[VW];
    mask_lanes(refine, r);
    mask_lanes(covered, c);
#if VW == 1
    p[0] = pix;
#else
    CLR_CAT(CLR_BI(vstore), VW)(pix, 0, p);
#endif
    int n_ref = 0, n_cov = 0;
    for (int l = 0; l < VW && col0 + l < W; ++l) {
        n_ref += r[l] != 0;
        n_cov += c[l] != 0;
    }
    covered_count[item] = n_cov;
    if (n_ref) {
        int at = atomic_add(&counters[0], n_ref);
        for (int l = 0; l < VW && col0 + l < W; ++l)
            if (r[l]) refine_list[at++] = p[l];
    }
}

/* Adaptive pass 2: the fixed count's footprint average (the same function as
 * the shade kernel's, so tolerance 0 reproduces it exactly) for the listed
 * pixels, VW of them per work-item whatever their positions. */
__kernel void shade_refine(global const int *vis, global const real *tris, global const int *tri_mat,
                           global const real *mats, global const real *attr, global const real *table,
                           global const real *lights, int n_lights, real ambient,
                           global const real *cam, global const float *offsets, int n_samples, real max_aniso,
                           int W, int H, int col_base, int row_base, int H_full,
                           global const int *refine_list, int n_refine, global real *out)
{
    int first = get_global_id(0) * VW;
    if (first >= n_refine) return;
    int_v pix = gather_int(refine_list, min(lane_columns(first), (int_v)(n_refine - 1)), 1, 0);
    int_v row = pix / W;
    int_v col = pix - row * W;
    real_v px = TO_REAL_V(col + (int_v)(col_base));
    real_v py = TO_REAL_V((int_v)(H_full - 1 - row_base) - row);
    int_v id = gather_int(vis, pix, 1, 0);
    tri_v T = footprint_triangle(tris, tri_mat, mats, attr, table, id, cam);
    footprint_v F = pixel_footprint(T, cam, px, py, MAX_ANISOTROPY);
    vec3 rgb = footprint_average(T, F, cam, px, py, offsets, n_samples, lights, n_lights, ambient,
                                  TO_MASK_V(id >= (int_v)(0)));
#if VW == 1
    out[3 * pix] = rgb.x;
    out[3 * pix + 1] = rgb.y;
    out[3 * pix + 2] = rgb.z;
#else
    real rr[VW], gg[VW], bb[VW];
    int p[VW];
    VSTORE(rgb.x, rr); VSTORE(rgb.y, gg); VSTORE(rgb.z, bb);
    CLR_CAT(CLR_BI(vstore), VW)(pix, 0, p);
    for (int l = 0; l < VW && first + l < n_refine; ++l) {
        out[3 * p[l]] = rr[l];
        out[3 * p[l] + 1] = gg[l];
        out[3 * p[l] + 2] = bb[l];
    }
#endif
}
#endif

#if defined(EDGES_NEIGHBOURS) && VW == 1
/* The window position of pattern offset (ox, oy) of pixel (px, py): the pixel square's
 * point, or the disk's (the ellipse's offsets before J). */
inline void sample_window(real px, real py, real ox, real oy, real *x, real *y)
{
#ifdef FOOTPRINT_ELLIPSE
    real dx, dy;
    concentric_disk(ox, oy, &dx, &dy);
    *x = px + R(0.5) + dx;
    *y = py + R(0.5) + dy;
#else
    *x = px + ox;
    *y = py + oy;
#endif
}

/* The projection records (neighbours.h NBP_*) of triangles [0, n): per frame, so that the
 * footprint tests of both passes read 16 reals per candidate instead of projecting its
 * corners.  An edge line is kept only where the projected area is far above its rounding
 * (|2 area| > 10 margin (1 + mag) len_max): a wrong orientation would cull a visible sliver. */
__kernel void nb_project(global const real *tris, global const real *cam, int n, global real *proj)
{
    int id = get_global_id(0);
    if (id >= n) return;
    global real *p = proj + NBP_STRIDE * id;
    for (int k = 0; k < NBP_STRIDE; ++k) p[k] = R(0.0);
    vec3 A, B, C, Ng;
    triangle_plane(tris, id, &A, &B, &C, &Ng);
    real x[3], y[3];
    if (!window_of(cam, A, &x[0], &y[0]) || !window_of(cam, B, &x[1], &y[1]) || !window_of(cam, C, &x[2], &y[2]))
        return; /* NBP_VALID 0: may cover anything */
    p[NBP_BOX] = fmin(x[0], fmin(x[1], x[2]));
    p[NBP_BOX + 1] = fmax(x[0], fmax(x[1], x[2]));
    p[NBP_BOX + 2] = fmin(y[0], fmin(y[1], y[2]));
    p[NBP_BOX + 3] = fmax(y[0], fmax(y[1], y[2]));
    real mag = fmax(fmax(fabs(p[NBP_BOX]), fabs(p[NBP_BOX + 1])), fmax(fabs(p[NBP_BOX + 2]), fabs(p[NBP_BOX + 3])));
    p[NBP_MAG] = mag;
    p[NBP_VALID] = R(1.0);
    real area2 = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
    real len_max = R(0.0), len[3];
    for (int k = 0; k < 3; ++k) {
        int a = k == 2 ? 0 : k + 1, b = a == 2 ? 0 : a + 1; /* the edge opposite corner k */
        len[k] = sqrt((x[b] - x[a]) * (x[b] - x[a]) + (y[b] - y[a]) * (y[b] - y[a]));
        len_max = fmax(len_max, len[k]);
    }
    bool oriented = isfinite(area2) && fabs(area2) > R(10.0) * NB_MARGIN * (R(1.0) + mag) * len_max;
    real sgn = area2 > R(0.0) ? R(1.0) : R(-1.0);
    for (int k = 0; k < 3; ++k) {
        int a = k == 2 ? 0 : k + 1, b = a == 2 ? 0 : a + 1;
        real nx = R(0.0), ny = R(0.0), d = -INFINITY;
        if (oriented && len[k] > R(0.0)) { /* the inside lies left of a -> b in a counter-clockwise triangle */
            nx = -sgn * (y[b] - y[a]) / len[k];
            ny = sgn * (x[b] - x[a]) / len[k];
            d = nx * x[a] + ny * y[a];
        }
        p[NBP_EDGES + 3 * k] = nx;
        p[NBP_EDGES + 3 * k + 1] = ny;
        p[NBP_EDGES + 3 * k + 2] = d;
    }
}

#endif /* EDGES_NEIGHBOURS && VW == 1 */

#ifdef EDGES_NEIGHBOURS
/* Lanes s0 .. s0 + VW - 1's pattern points about the pixel (lanes past n repeat the last):
 * the square's offsets from its corner, or the disk's from its centre (the ellipse's offsets
 * before J). */
#if VW == 16 /* the even and odd lanes of two vectors: constant masks, one permute each */
#define PATTERN_EVEN ((uint16)(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30))
#define PATTERN_ODD ((uint16)(1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31))
#elif VW == 8
#define PATTERN_EVEN ((uint8)(0, 2, 4, 6, 8, 10, 12, 14))
#define PATTERN_ODD ((uint8)(1, 3, 5, 7, 9, 11, 13, 15))
#elif VW == 4
#define PATTERN_EVEN ((uint4)(0, 2, 4, 6))
#define PATTERN_ODD ((uint4)(1, 3, 5, 7))
#endif
inline void pattern_lanes(global const float *offsets, int s0, int n, real_v *ax, real_v *ay)
{
#if !defined(FOOTPRINT_ELLIPSE) && (VW == 4 || VW == 8 || VW == 16)
    /* a whole block: the interleaved (x, y) pairs as two vector loads and their even and odd
     * lanes (the lane loop's stores, reloaded as one vector, stalled on store forwarding: perf,
     * 2.6 % of pass 2a) */
    if (s0 + VW <= n) {
        CLR_CAT(float, VW) lo = CLR_CAT(CLR_BI(vload), VW)(0, offsets + 2 * s0);
        CLR_CAT(float, VW) hi = CLR_CAT(CLR_BI(vload), VW)(0, offsets + 2 * s0 + VW);
        *ax = TO_REAL_V(shuffle2(lo, hi, PATTERN_EVEN));
        *ay = TO_REAL_V(shuffle2(lo, hi, PATTERN_ODD));
        return;
    }
#endif
    real tx[VW], ty[VW];
    for (int l = 0; l < VW; ++l) {
        int s = min(s0 + l, n - 1);
        real ox = offsets[2 * s], oy = offsets[2 * s + 1];
#ifdef FOOTPRINT_ELLIPSE
        concentric_disk(ox, oy, &tx[l], &ty[l]);
#else
        tx[l] = ox;
        ty[l] = oy;
#endif
    }
    *ax = VLOAD(tx);
    *ay = VLOAD(ty);
}

/* footprint_point (clamped, rays checked) at the lanes' pattern points. */
inline vec3 footprint_point_lanes(footprint_v F, tri_v T, global const real *cam, real px, real py, real_v ax,
                                  real_v ay, mask_v *hit)
{
#ifdef FOOTPRINT_ELLIPSE
    vec3 P = v3_madd(v3_madd(F.Pc, ax, F.Jx), ay, F.Jy);
    *hit = F.centre_ok;
#else
    real_v x = px + ax, y = py + ay, t;
    vec3 P = ray_plane(ray_origin(cam, x, y), ray_direction(cam, x, y), T.A, T.Ng, hit, &t);
#endif
    return apply_clamp(F.clamp, P, F.Pc);
}

/* Each of the four vectors summed over its lanes in lane order (a fixed order: repeatable), the
 * four chains in one loop: one sum's adds depend on each other, the four sums' do not. */
inline void lane_sums4(real_v a, real_v b, real_v c, real_v d, real *out)
{
    real ta[VW], tb[VW], tc[VW], td[VW];
    VSTORE(a, ta); VSTORE(b, tb); VSTORE(c, tc); VSTORE(d, td);
    real sa = ta[0], sb = tb[0], sc = tc[0], sd = td[0];
    for (int l = 1; l < VW; ++l) {
        sa += ta[l];
        sb += tb[l];
        sc += tc[l];
        sd += td[l];
    }
    out[0] = sa; out[1] = sb; out[2] = sc; out[3] = sd;
}

/* Pass 2a, the listed pixels (shade's nb_list) in SIMD lanes, one pixel per work-item, its
 * samples VW at a time: the samples its triangle holds while it is alone (today's sample),
 * and those whose window point only_cover places inside one covering candidate's projection
 * (shaded at the ray's point on that triangle's plane with its own field, facing and view
 * vector: eq. (1)).  The others (near a projected edge, where projections overlap) are
 * ray-tested in the lanes (nearest_cover_lanes); what that leaves (off every candidate: the
 * walk; rays not sharing the lanes' dominant axis) is marked in hard_bits and their pixel, its partial
 * sum in acc, appended to hard_list for pass 2b (shade_neighbours_hard).  stats[NB_STATS k + j]
 * counts pixel k's samples (neighbours.h NB_STAT_*). */
__kernel void shade_neighbours(global const int *vis, global const real *tris, global const int *tri_mat,
                               global const real *mats, global const real *attr, global const real *table,
                               global const int *adj, global const real *lights,
                               int n_lights, real ambient, global const real *cam, global const float *offsets,
                               int n_samples, real bg_r, real bg_g, real bg_b, real max_aniso,
                               int W, int H, int col_base, int row_base, int H_full,
                               int hW, int hH, int h_col, int h_row,
                               global const int *nb_list, int n_list, global real *out, global int *stats,
                               global const real *proj, global real *acc, global uint *hard_bits,
                               global int *hard_list, volatile global int *hard_count, global int *hard_cover)
{
    int k = get_global_id(0);
    if (k >= n_list) return;
    int pix = nb_list[k], row = pix / W, col = pix - (pix / W) * W;
    real px = (real)(col + col_base), py = (real)(H_full - 1 - (row + row_base));
    int vrow = row + h_row, vcol = col + h_col, id0 = vis[vrow * hW + vcol];
    int cover[NB_MAX_CANDIDATES], uniform;
    int n_cover = neighbourhood_cover(vis, adj, proj, vrow, vcol, hW, hH, px, py, FOOTPRINT_HALF, cover, &uniform);
    for (int j = 0; j < NB_STATS; ++j)
        stats[NB_STATS * k + j] = 0;
    if (id0 < 0 && n_cover == 0) { /* background no candidate may reach (pass 1 lists none such) */
        out[3 * pix] = bg_r;
        out[3 * pix + 1] = bg_g;
        out[3 * pix + 2] = bg_b;
        return;
    }
    /* alone on its triangle: the samples it holds are today's, on its footprint */
    int centre = id0 >= 0 && (uniform || (n_cover == 1 && cover[0] == id0));
    tri_v T;
    footprint_v F;
    if (centre) {
        T = footprint_triangle(tris, tri_mat, mats, attr, table, (int_v)(id0), cam);
        F = pixel_footprint(T, cam, (real_v)(px), (real_v)(py), MAX_ANISOTROPY);
    }
    vec3 sum = v3_splat(R(0.0), R(0.0), R(0.0));
    real_v count = (real_v)(R(0.0));
    int tested = 0, off_centre = 0, n_hard = 0;
    /* the lanes' triangles are gathered again only where some lane's id differs from the last
     * gather's (the same bytes: every sample is computed as with a gather of its own) */
    tri_v Th;
    field_nodes Qh; /* Th's, computed with it */
    int_v last = (int_v)(-2); /* no gather yet */
    int words = (n_samples + 31) / 32;
    for (int w = 0; w < words; ++w)
        hard_bits[words * k + w] = 0u;
    for (int s0 = 0; s0 < n_samples; s0 += VW) {
        mask_v live = TO_MASK_V(lane_columns(s0) < (int_v)(n_samples));
        real_v ax, ay;
        pattern_lanes(offsets, s0, n_samples, &ax, &ay);
        mask_v contained = MASK_FALSE;
        vec3 Q = v3_splat(R(0.0), R(0.0), R(0.0)), cq = v3_splat(R(-1.0), R(0.0), R(0.0));
        if (centre) { /* today's sample point on the centre triangle's plane */
            mask_v hit;
            Q = footprint_point_lanes(F, T, cam, px, py, ax, ay, &hit);
            cq = bary_eval(F.bary, Q);
            contained = live && hit && inside_signed(cq);
        }
        mask_v rest = live && !contained, easy = contained;
        int_v ids = (int_v)(max(id0, 0)); /* each lane's triangle */
        if (ANY(easy) && !ALL(ids == last)) { /* contained lanes: T's values */
            Th = T;
            Qh = footprint_field_nodes(Th);
            last = ids;
        }
        if (ANY(rest)) {
            tested += lane_count(rest);
            /* the sample's own window ray, as supersampling traces it (see neighbours_sample) */
#ifdef FOOTPRINT_ELLIPSE
            real_v x = px + R(0.5) + ax, y = py + R(0.5) + ay;
#else
            real_v x = px + ax, y = py + ay;
#endif
            vec3 O = ray_origin(cam, x, y), D = ray_direction(cam, x, y);
            int_v one = only_cover_lanes(proj, cover, n_cover, x, y);
            mask_v has_one = rest && TO_MASK_V(one >= (int_v)(0));
            mask_v other = has_one && TO_MASK_V(one != (int_v)(id0));
            /* the others' rays against the covering candidates near them, as pass 2b's first test */
            mask_v undecided = rest && !has_one;
            real_v t_ray = (real_v)(R(0.0));
            int_v rid = (int_v)(-1);
            if (ANY(undecided))
                rid = nearest_cover_lanes(tris, proj, cover, n_cover, x, y, O, D, undecided, &t_ray);
            mask_v ray_hit = undecided && TO_MASK_V(rid >= (int_v)(0));
            ids = sel_int(sel_int(ids, one, has_one), rid, ray_hit);
            if (ANY(has_one || ray_hit) && !ALL(ids == last)) { /* the lanes' triangles (id0's: T's values again) */
                Th = footprint_triangle(tris, tri_mat, mats, attr, table, ids, cam);
                Qh = footprint_field_nodes(Th);
                last = ids;
            }
            if (ANY(has_one)) {
                mask_v ok;
                real_v t;
                vec3 Ph = ray_plane(O, D, Th.A, Th.Ng, &ok, &t);
                mask_v on = has_one && ok;
                Q = v3_select(Q, Ph, on);
                cq = v3_select(cq, bary_signed(Ph, Th.A, Th.B, Th.C, Th.Ng), on);
                easy = easy || on;
                off_centre += lane_count(on && other);
            }
            if (ANY(ray_hit)) { /* the hit point on the nearest candidate, as pass 2b's */
                vec3 Pr = v3_madd(O, t_ray, D);
                Q = v3_select(Q, Pr, ray_hit);
                cq = v3_select(cq, bary_signed(Pr, Th.A, Th.B, Th.C, Th.Ng), ray_hit);
                easy = easy || ray_hit;
                off_centre += lane_count(ray_hit && TO_MASK_V(rid != (int_v)(id0)));
            }
            mask_v hard = rest && !easy;
            if (ANY(hard)) {
                int hb[VW];
                mask_lanes(hard, hb);
                for (int l = 0; l < VW && s0 + l < n_samples; ++l)
                    if (hb[l]) hard_bits[words * k + (s0 + l) / 32] |= 1u << ((s0 + l) % 32);
                ++n_hard;
            }
        }
        if (ANY(easy)) {
            vec3 I = shade_point(Q, footprint_field_at(Th, cq, Qh), view_vector(cam, Q), SAMPLE_MATERIAL(Th, cq),
                                 lights, n_lights, ambient);
            sum = v3_add(sum, v3_select(v3_splat(R(0.0), R(0.0), R(0.0)), I, easy));
            count += SEL((real_v)(R(0.0)), (real_v)(R(1.0)), easy);
        }
    }
    real sums[4];
    lane_sums4(sum.x, sum.y, sum.z, count, sums);
    real sr = sums[0], sg = sums[1], sb = sums[2], n = sums[3];
    stats[NB_STATS * k + NB_STAT_TESTED] = tested;
    stats[NB_STATS * k + NB_STAT_OFF_CENTRE] = off_centre;
    if (n_hard) { /* pass 2b adds the hard samples */
        acc[4 * k] = sr;
        acc[4 * k + 1] = sg;
        acc[4 * k + 2] = sb;
        acc[4 * k + 3] = n;
        int at = atomic_add(&hard_count[0], 1);
        hard_list[at] = k;
        /* the covering candidates, which pass 2b would otherwise gather again */
        global int *kept = hard_cover + (NB_MAX_CANDIDATES + 1) * at;
        kept[0] = n_cover;
        for (int i = 0; i < n_cover; ++i)
            kept[1 + i] = cover[i];
        return;
    }
    real inv = R(1.0) / n; /* every sample counted: n = n_samples */
    out[3 * pix] = sr * inv;
    out[3 * pix + 1] = sg * inv;
    out[3 * pix + 2] = sb * inv;
}
#endif /* EDGES_NEIGHBOURS */

#if defined(EDGES_NEIGHBOURS) && VW == 1
/* The centre triangle (id0 >= 0; else triangle 0, for a finite centre sample) facing the
 * observer and its footprint, computed on first use (*have): only the fallback and a pixel
 * with no sample counted need them. */
inline void centre_footprint(int id0, global const real *tris, global const int *tri_mat, global const real *mats,
                             global const real *attr, global const real *table, global const real *cam, real px, real py, real max_aniso, tri_v *T, footprint_v *F,
                             int *have)
{
    if (*have) return;
    *T = footprint_triangle(tris, tri_mat, mats, attr, table, max(id0, 0), cam);
    *F = pixel_footprint(*T, cam, px, py, MAX_ANISOTROPY);
    *have = 1;
}

/* One hard sample (ox, oy) of pixel q at (px, py), which pass 2a could not resolve: the
 * nearest watertight hit among the covering candidates, else the walk, else background where
 * the neighbourhood holds background, else today's rule.  Adds its colour to *sum and one to
 * *count where it counts; st: the pixel's counters. */
inline void neighbours_sample(nb_pixel *q, real px, real py, real ox, real oy, global const int *vis,
                              global const real *proj,
                              global const real *tris, global const int *tri_mat, global const real *mats,
                              global const real *attr, global const real *table, global const int *adj, global const real *lights, int n_lights, real ambient,
                              global const real *cam, vec3 background, int max_walk, real max_aniso, tri_v *T,
                              footprint_v *F, int *have_T, vec3 *sum, int *count, int *st)
{
    /* the sample's own window ray, as supersampling traces it: not the ray through
     * the plane point, which the anisotropy clamp pulls towards the centre (at a
     * silhouette onto the surface, where the sample's ray sees the background) */
    real x, y;
    sample_window(px, py, ox, oy, &x, &y);
    vec3 O = ray_origin(cam, x, y), D = ray_direction(cam, x, y);
    int hit_id, walked = 0;
    vec3 Ph;
    int r = resolve_sample(tris, vis, adj, proj, q, x, y, O, D, max_walk, &hit_id, &Ph, &walked);
    if (r == NB_HIT) { /* shaded with the hit triangle's own field, facing and view vector (eq. (1)) */
        tri_v Th = footprint_triangle(tris, tri_mat, mats, attr, table, hit_id, cam);
        vec3 ch = bary_signed(Ph, Th.A, Th.B, Th.C, Th.Ng);
        *sum = v3_add(*sum, shade_point(Ph, footprint_field(Th, ch), view_vector(cam, Ph), SAMPLE_MATERIAL(Th, ch),
                                        lights, n_lights, ambient));
        ++*count;
        st[NB_STAT_OFF_CENTRE] += hit_id != q->id0;
        st[NB_STAT_WALKED] += walked;
    } else if (r == NB_BACKGROUND || q->bg_near) { /* a silhouette: the sample sees the background */
        *sum = v3_add(*sum, background);
        ++*count;
        ++st[NB_STAT_BACKGROUND];
    } else { /* today's rule: the centre triangle's field, eq. (3) against the enlarged triangle */
        ++st[NB_STAT_FALLBACK];
        if (q->id0 >= 0) { /* today's sample point on the centre triangle's plane */
            centre_footprint(q->id0, tris, tri_mat, mats, attr, table, cam, px, py, max_aniso, T, F, have_T);
            mask_v hit;
            vec3 P = footprint_point(*F, *T, cam, px, py, ox, oy, &hit, true, true);
            vec3 c = bary_eval(F->bary, P);
            if (hit && footprint_accepts(*T, P, c)) {
                *sum = v3_add(*sum, shade_point(P, footprint_field(*T, c), view_vector(cam, P), SAMPLE_MATERIAL(*T, c),
                                                lights, n_lights, ambient));
                ++*count;
            }
        }
    }
}

/* Pass 2b, one pixel of pass 2a's hard_list per work-item (scalar: the ray tests and walks
 * diverge sample by sample): its hard samples (hard_bits) added to 2a's partial sum (acc),
 * and the pixel's colour; no sample counted: the centre sample's shading, as today. */
__kernel void shade_neighbours_hard(global const int *vis, global const real *tris, global const int *tri_mat,
                                    global const real *mats, global const real *attr, global const real *table,
                                    global const int *adj, global const real *lights,
                                    int n_lights, real ambient, global const real *cam, global const float *offsets,
                                    int n_samples, real bg_r, real bg_g, real bg_b, real max_aniso, int max_walk,
                                    int W, int H, int col_base, int row_base, int H_full,
                                    int hW, int hH, int h_col, int h_row,
                                    global const int *nb_list, global real *out, global int *stats,
                                    global const real *proj, global const real *acc,
                                    global const uint *hard_bits, global const int *hard_list, int n_hard,
                                    global const int *hard_cover)
{
    int j = get_global_id(0);
    if (j >= n_hard) return;
    int k = hard_list[j];
    int pix = nb_list[k], row = pix / W, col = pix - (pix / W) * W;
    real px = (real)(col + col_base), py = (real)(H_full - 1 - (row + row_base));
    nb_pixel q;
    q.vrow = row + h_row;
    q.vcol = col + h_col;
    q.hW = hW;
    q.hH = hH;
    q.id0 = vis[q.vrow * hW + q.vcol];
    q.n_cand = -1;
    q.bg_near = 0;
    global const int *kept = hard_cover + (NB_MAX_CANDIDATES + 1) * j; /* pass 2a's neighbourhood_cover */
    q.n_cover = kept[0];
    for (int i = 0; i < q.n_cover; ++i)
        q.cover[i] = kept[1 + i];
    tri_v T;
    footprint_v F;
    int have_T = 0;
    vec3 sum = v3(acc[4 * k], acc[4 * k + 1], acc[4 * k + 2]);
    int count = (int)acc[4 * k + 3];
    int st[NB_STATS] = {0, 0, 0, 0, 0};
    int words = (n_samples + 31) / 32;
    for (int s = 0; s < n_samples; ++s)
        if (hard_bits[words * k + s / 32] & (1u << (s % 32)))
            neighbours_sample(&q, px, py, offsets[2 * s], offsets[2 * s + 1], vis, proj, tris, tri_mat, mats, attr,
                              table,
                              adj, lights,
                              n_lights, ambient, cam, v3_splat(bg_r, bg_g, bg_b), max_walk, max_aniso, &T, &F,
                              &have_T, &sum, &count, st);
    vec3 rgb;
    if (count > 0) {
        rgb = v3_scale(sum, R(1.0) / (real)count);
    } else { /* no sample counted: the centre sample's shading, as today */
        centre_footprint(q.id0, tris, tri_mat, mats, attr, table, cam, px, py, max_aniso, &T, &F, &have_T);
        mask_v unused;
        rgb = footprint_sample(T, F, F.Pc, cam, lights, n_lights, ambient, &unused);
    }
    out[3 * pix] = rgb.x;
    out[3 * pix + 1] = rgb.y;
    out[3 * pix + 2] = rgb.z;
    for (int i = 1; i < NB_STATS; ++i)
        stats[NB_STATS * k + i] += st[i];
}
#endif
