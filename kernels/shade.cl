/* shade.cl: the shading pass.  One work-item shades VW consecutive pixels of a
 * row (lanes), looping over the pixel's samples.  Build-time switches select
 * the mode and METHOD.md's open choices (clrender/shade.py sets them):
 *
 *   MODE_FOOTPRINT   the paper's method: samples of the pixel's footprint on
 *                    the plane of the triangle seen at its centre, rejected by
 *                    eq. (3) against the enlarged (or original) triangle
 *   otherwise        per-sample visibility: every sample shades the triangle
 *                    the raster pass found for it (flat, gouraud, phong,
 *                    quadratic at one sample; supersample at many)
 *   NORMALS_QUADRATIC, FIELD_{EXTEND,ENLARGED,HYBRID}, EDGES_CLIP,
 *   BARY_{SIDES,KAHAN}, FOOTPRINT_ELLIPSE, SPECULAR_PHONG, PARALLEL,
 *   SPEC_EXPONENT_INT, N_LIGHTS, VW, REAL_DOUBLE
 */
#include "common.h"
#include "barycentric.h"
#include "normals.h"
#include "lighting.h"
#include "footprint.h"
#include "triangles.h"

#ifndef MAX_ANISOTROPY
#define MAX_ANISOTROPY max_aniso
#endif

/* Make `N` face the observer: two-sided lighting flips back faces. */
inline vec3 face_viewer(vec3 N, vec3 Ng, vec3 V)
{
    mask_v back = v3_dot(Ng, V) < (real_v)(R(0.0));
    return v3_select(N, v3_neg(N), back);
}

#ifdef MODE_FOOTPRINT
/* One footprint sample at plane point P: its colour, and whether it counts. */
inline vec3 footprint_sample(tri_v T, vec3 P, global const real *cam, global const real *lights,
                             int n_lights, real ambient, mask_v *accepted)
{
    vec3 c = bary_signed(P, T.A, T.B, T.C, T.Ng);
#ifdef NEED_ENLARGED
    vec3 ce = bary_signed(P, T.EA, T.EB, T.EC, T.Ng);
#endif
#ifdef EDGES_CLIP
    *accepted = inside_triangle(P, T.A, T.B, T.C, T.Ng, c);
#else
    *accepted = inside_triangle(P, T.EA, T.EB, T.EC, T.Ng, ce); /* eq. (3) on the enlarged triangle */
#endif
#if defined(FIELD_ENLARGED)
    vec3 N = normal_field(ce, T.ENA, T.ENB, T.ENC);
#elif defined(FIELD_HYBRID)
    mask_v inside = (c.x >= (real_v)(R(0.0))) && (c.y >= (real_v)(R(0.0))) && (c.z >= (real_v)(R(0.0)));
    vec3 N = v3_select(normal_field(ce, T.ENA, T.ENB, T.ENC), normal_field(c, T.NA, T.NB, T.NC), inside);
#else /* FIELD_EXTEND: the original field continued past the edges */
    vec3 N = normal_field(c, T.NA, T.NB, T.NC);
#endif
    vec3 V = view_vector(cam, P);
    return shade_point(P, face_viewer(N, T.Ng, V), V, T.m, lights, n_lights, ambient);
}
#else
/* One sample of the triangle seen through it, the classic modes' normals. */
inline vec3 visible_sample(tri_v T, vec3 P, global const real *cam, global const real *lights,
                           int n_lights, real ambient)
{
    vec3 V = view_vector(cam, P);
#ifdef MODE_GOURAUD
    /* genuine Gouraud: light each vertex at its own position, interpolate colours */
    vec3 c = bary_signed(P, T.A, T.B, T.C, T.Ng);
    vec3 I1 = shade_point(T.A, face_viewer(T.NA, T.Ng, V), view_vector(cam, T.A), T.m, lights, n_lights, ambient);
    vec3 I2 = shade_point(T.B, face_viewer(T.NB, T.Ng, V), view_vector(cam, T.B), T.m, lights, n_lights, ambient);
    vec3 I3 = shade_point(T.C, face_viewer(T.NC, T.Ng, V), view_vector(cam, T.C), T.m, lights, n_lights, ambient);
    return v3_madd(v3_madd(v3_scale(I1, c.x), c.y, I2), c.z, I3);
#else
#ifdef MODE_FLAT
    vec3 N = T.Ng;
#else
    vec3 c = bary_signed(P, T.A, T.B, T.C, T.Ng);
    vec3 N = normal_field(c, T.NA, T.NB, T.NC);
#endif
    return shade_point(P, face_viewer(N, T.Ng, V), V, T.m, lights, n_lights, ambient);
#endif
}
#endif

inline int_v lane_columns(int first)
{
#if VW == 1
    return first;
#else
    int tmp[VW];
    for (int l = 0; l < VW; ++l) tmp[l] = first + l;
    return CLR_CAT(vload, VW)(0, tmp);
#endif
}

/* Planar RGB output, masked at the row's end. */
inline void store_rgb(global real *out, vec3 rgb, int row, int col0, int W, int H)
{
    int base = row * W + col0;
    int plane = W * H;
    if (col0 + VW <= W) {
        VSTORE(rgb.x, out + base);
        VSTORE(rgb.y, out + plane + base);
        VSTORE(rgb.z, out + 2 * plane + base);
        return;
    }
#if VW > 1
    real r[VW], g[VW], b[VW];
    VSTORE(rgb.x, r); VSTORE(rgb.y, g); VSTORE(rgb.z, b);
    for (int l = 0; col0 + l < W; ++l) {
        out[base + l] = r[l];
        out[plane + base + l] = g[l];
        out[2 * plane + base + l] = b[l];
    }
#endif
}

__kernel void shade(global const int *vis,          /* triangle id per pixel (footprint) or per sample */
                    global const real *tris, global const int *tri_mat, global const real *mats,
                    global const real *lights, int n_lights, real ambient,
                    global const real *cam, global const float *offsets, int n_samples,
                    real bg_r, real bg_g, real bg_b, real max_aniso,
                    int W, int H, int col_base, int row_base, int H_full, global real *out)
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
    int_v id = gather_int(vis, pix, 1, 0);
    mask_v covered = TO_MASK_V(id >= (int_v)(0));
    tri_v T = gather_triangle(tris, tri_mat, mats, max(id, (int_v)(0)));
    /* the footprint: centre point, its Jacobian, the anisotropy clamp */
    real_v xc = px + R(0.5), yc = (real_v)(py + R(0.5));
    vec3 Dc = ray_direction(cam, xc, yc);
    mask_v centre_ok; real_v tc;
    vec3 Pc = ray_plane(ray_origin(cam, xc, yc), Dc, T.A, T.Ng, &centre_ok, &tc);
    vec3 Jx, Jy;
    footprint_jacobian(cam, Dc, tc, T.Ng, &Jx, &Jy);
    aniso_clamp clamp = footprint_clamp(Jx, Jy, MAX_ANISOTROPY);
    real_v count = (real_v)(R(0.0));
    for (int s = 0; s < n_samples; ++s) {
        real ox = offsets[2 * s], oy = offsets[2 * s + 1];
#ifdef FOOTPRINT_ELLIPSE
        real dx, dy;
        concentric_disk(ox, oy, &dx, &dy);
        vec3 P = v3_madd(v3_madd(Pc, (real_v)(dx), Jx), (real_v)(dy), Jy);
        mask_v hit = centre_ok;
#else
        real_v x = px + ox, y = (real_v)(py + oy);
        mask_v hit; real_v t;
        vec3 P = ray_plane(ray_origin(cam, x, y), ray_direction(cam, x, y), T.A, T.Ng, &hit, &t);
#endif
        P = apply_clamp(clamp, P, Pc);
        mask_v accepted;
        vec3 I = footprint_sample(T, P, cam, lights, n_lights, ambient, &accepted);
        accepted = accepted && hit;
        sum = v3_add(sum, v3_select(v3_splat(R(0.0), R(0.0), R(0.0)), I, accepted));
        count += SEL((real_v)(R(0.0)), (real_v)(R(1.0)), accepted);
    }
    vec3 rgb = v3_scale(sum, R(1.0) / fmax(count, (real_v)(R(1.0))));
    mask_v none = count == (real_v)(R(0.0));
    if (ANY(none)) { /* no sample accepted: the centre sample's shading */
        mask_v unused;
        vec3 Ic = footprint_sample(T, Pc, cam, lights, n_lights, ambient, &unused);
        rgb = v3_select(rgb, Ic, none);
    }
    rgb = v3_select(background, rgb, covered);
#else
    for (int s = 0; s < n_samples; ++s) {
        real ox = offsets[2 * s], oy = offsets[2 * s + 1];
        int_v id = gather_int(vis, pix * n_samples + s, 1, 0);
        mask_v covered = TO_MASK_V(id >= (int_v)(0));
        tri_v T = gather_triangle(tris, tri_mat, mats, max(id, (int_v)(0)));
        real_v x = px + ox, y = (real_v)(py + oy);
        mask_v hit; real_v t;
        vec3 P = ray_plane(ray_origin(cam, x, y), ray_direction(cam, x, y), T.A, T.Ng, &hit, &t);
        vec3 I = visible_sample(T, P, cam, lights, n_lights, ambient);
        sum = v3_add(sum, v3_select(background, I, covered));
    }
    vec3 rgb = v3_scale(sum, R(1.0) / (real)n_samples);
#endif
    store_rgb(out, rgb, row, col0, W, H);
}
