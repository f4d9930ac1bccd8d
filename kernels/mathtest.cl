/* mathtest.cl: thin entry points over the shared device-math headers, one
 * work-item per array element, so tests/test_kernel_math.py can compare each
 * function with clrender/oracle/'s float64 formulas.  No math here: every
 * kernel loads its arguments, calls the header function the renderer uses and
 * stores the result.  Built with VW=1 (scalar lanes) in float or double
 * (REAL_DOUBLE); BARY_SIDES / BARY_KAHAN / PARALLEL / SPECULAR_PHONG /
 * SPEC_EXPONENT_INT select the same variants as in kernels/shade.cl.
 * Host side: clrender/mathtest.py.
 */
#include "common.h"
#include "barycentric.h"
#include "normals.h"
#include "lighting.h"
#include "footprint.h"
#include "texture.h"

#if VW != 1
#error "mathtest.cl is built with VW=1"
#endif

inline vec3 ld3(global const real *p, int i) { return v3(p[3 * i], p[3 * i + 1], p[3 * i + 2]); }

inline void st3(global real *p, int i, vec3 a)
{
    p[3 * i] = a.x;
    p[3 * i + 1] = a.y;
    p[3 * i + 2] = a.z;
}

/* bary_signed(P, A, B, C, Ng) */
__kernel void t_bary_signed(global const real *P, global const real *A, global const real *B,
                            global const real *C, global const real *Ng, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    st3(out, i, bary_signed(ld3(P, i), ld3(A, i), ld3(B, i), ld3(C, i), ld3(Ng, i)));
}

/* bary_eval(bary_affine_at(P0, A, B, C, Ng), P): the footprint's per-sample barycentrics */
__kernel void t_bary_affine(global const real *P0, global const real *P, global const real *A,
                            global const real *B, global const real *C, global const real *Ng, int n,
                            global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    bary_affine b = bary_affine_at(ld3(P0, i), ld3(A, i), ld3(B, i), ld3(C, i), ld3(Ng, i));
    st3(out, i, bary_eval(b, ld3(P, i)));
}

/* bary_eval(bary_affine_vertex(A, B, C, Ng), P): the supersample loop's barycentrics */
__kernel void t_bary_affine_vertex(global const real *P, global const real *A, global const real *B,
                                   global const real *C, global const real *Ng, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    st3(out, i, bary_eval(bary_affine_vertex(ld3(A, i), ld3(B, i), ld3(C, i), ld3(Ng, i)), ld3(P, i)));
}

/* Supersample's sample in perspective (shade.cl sample_colour): the ray O + t D's t from
 * ray_plane_t and its barycentrics from bary_along_ray, both from the per-triangle terms the
 * loop takes at a change of triangle; out: c1, c2, c3, t */
__kernel void t_bary_along_ray(global const real *O, global const real *D, global const real *A,
                               global const real *B, global const real *C, global const real *Ng, int n,
                               global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    vec3 o = ld3(O, i), d = ld3(D, i), a = ld3(A, i), g = ld3(Ng, i);
    bary_affine b = bary_affine_vertex(a, ld3(B, i), ld3(C, i), g);
    mask_v hit;
    real_v t = ray_plane_t(v3_dot(g, v3_sub(a, o)), d, g, v3_dot(g, g), &hit);
    vec3 c = bary_along_ray(b, bary_eval(b, o), t, d);
    out[4 * i] = c.x;
    out[4 * i + 1] = c.y;
    out[4 * i + 2] = c.z;
    out[4 * i + 3] = t;
}

/* bary_enlarged(c): eq. (4)'s enlarged triangle's coordinates from the original's */
__kernel void t_bary_enlarged(global const real *c, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    st3(out, i, bary_enlarged(ld3(c, i)));
}

/* bary_sides(P, A, B, C): naive Heron, or Kahan's with BARY_KAHAN */
__kernel void t_bary_sides(global const real *P, global const real *A, global const real *B,
                           global const real *C, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    st3(out, i, bary_sides(ld3(P, i), ld3(A, i), ld3(B, i), ld3(C, i)));
}

/* inside_triangle: signed coordinates >= 0, or eq. (3) with BARY_SIDES / BARY_KAHAN */
__kernel void t_inside_triangle(global const real *P, global const real *A, global const real *B,
                                global const real *C, global const real *Ng, int n, global int *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    vec3 p = ld3(P, i), a = ld3(A, i), b = ld3(B, i), c = ld3(C, i), g = ld3(Ng, i);
    out[i] = inside_triangle(p, a, b, c, g, bary_signed(p, a, b, c, g)) ? 1 : 0;
}

__kernel void t_spherical_midpoint(global const real *Ni, global const real *Nj, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    st3(out, i, spherical_midpoint(ld3(Ni, i), ld3(Nj, i)));
}

__kernel void t_normal_linear(global const real *c, global const real *N1, global const real *N2,
                              global const real *N3, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    st3(out, i, normal_linear(ld3(c, i), ld3(N1, i), ld3(N2, i), ld3(N3, i)));
}

/* eq. (2) */
__kernel void t_normal_quadratic(global const real *c, global const real *N1, global const real *N2,
                                 global const real *N3, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    st3(out, i, normal_quadratic(ld3(c, i), ld3(N1, i), ld3(N2, i), ld3(N3, i)));
}

/* eq. (5): extrapolate_normal(NA, NB) = N_B' */
__kernel void t_extrapolate_normal(global const real *NA, global const real *NB, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    st3(out, i, extrapolate_normal(ld3(NA, i), ld3(NB, i)));
}

/* eq. (1); mat holds a MAT_STRIDE record per point (colour, ka, kd, ks, n read; no separate
 * ambient or specular colour, lit) */
__kernel void t_shade_point(global const real *P, global const real *N, global const real *V,
                            global const real *mat, global const real *lights, int n_lights,
                            real ambient, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    material_v m;
    global const real *mi = mat + MAT_STRIDE * i;
    m.color = v3(mi[MAT_COLOR], mi[MAT_COLOR + 1], mi[MAT_COLOR + 2]);
    m.ka = mi[MAT_KA];
    m.kd = mi[MAT_KD];
    m.ks = mi[MAT_KS];
    m.n = mi[MAT_N];
    m.unlit = R(0.0);
    m.ca = m.color; /* clrender/prepare.py's packing without separate colours */
#ifdef VTK_LIGHTING
    m.cs = m.color;
#else
    m.cs = v3(R(1.0), R(1.0), R(1.0));
#endif
    st3(out, i, shade_point(ld3(P, i), ld3(N, i), ld3(V, i), m, lights, n_lights, ambient));
}

/* ray_plane(O, D, A, Ng): the point, ok and t */
__kernel void t_ray_plane(global const real *O, global const real *D, global const real *A,
                          global const real *Ng, int n, global real *P_out, global int *ok_out,
                          global real *t_out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    mask_v ok;
    real_v t;
    st3(P_out, i, ray_plane(ld3(O, i), ld3(D, i), ld3(A, i), ld3(Ng, i), &ok, &t));
    ok_out[i] = ok ? 1 : 0;
    t_out[i] = t;
}

/* The footprint set-up of kernels/shade.cl at window point xy: the ray through
 * it meets the plane (A, Ng) at Pc; footprint_jacobian there; footprint_clamp;
 * apply_clamp to the given point P.  Outputs Pc, Jx, Jy, u1, k, clamped P. */
__kernel void t_footprint(global const real *cam, global const real *xy, global const real *A,
                          global const real *Ng, global const real *P, real max_aniso, int n,
                          global real *Pc_out, global real *Jx_out, global real *Jy_out,
                          global real *u1_out, global real *k_out, global real *Pcl_out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    real x = xy[2 * i], y = xy[2 * i + 1];
    vec3 g = ld3(Ng, i);
    vec3 D = ray_direction(cam, x, y);
    mask_v ok;
    real_v t;
    vec3 Pc = ray_plane(ray_origin(cam, x, y), D, ld3(A, i), g, &ok, &t);
    vec3 Jx, Jy;
    footprint_jacobian(cam, D, t, g, &Jx, &Jy);
    aniso_clamp cl = footprint_clamp(Jx, Jy, max_aniso);
    st3(Pc_out, i, Pc);
    st3(Jx_out, i, Jx);
    st3(Jy_out, i, Jy);
    st3(u1_out, i, cl.u1);
    k_out[i] = cl.k;
    st3(Pcl_out, i, apply_clamp(cl, ld3(P, i), Pc));
}

/* concentric_disk(ox, oy): the disk of one pixel's area (radius 1/sqrt(pi)) */
/* texture_sample(table, first, w, rows, u, v, repeat, interp): prm holds per row
 * (first, w, rows, repeat, interp); uv holds (u, v) */
__kernel void t_texture(global const real *table, global const real *prm, global const real *uv, int n,
                        global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    global const real *p = prm + 5 * i;
    st3(out, i, texture_sample(table, p[0], p[1], p[2], uv[2 * i], uv[2 * i + 1], p[3] != R(0.0), p[4] != R(0.0)));
}

__kernel void t_concentric_disk(global const real *o, int n, global real *out)
{
    int i = get_global_id(0);
    if (i >= n) return;
    real dx, dy;
    concentric_disk(o[2 * i], o[2 * i + 1], &dx, &dy);
    out[2 * i] = dx;
    out[2 * i + 1] = dy;
}

/* The hot builtins on lanes of real8 (real4 in float64: the shading kernel's VW), the
 * device's own or kernels/builtins.h's (CLR_INLINE_BUILTINS); 8 real results and 3 int
 * results per lane (isfinite, any, all of a row), rows of 8 values of a, b, c. */
#ifdef REAL_DOUBLE
#define BW 4
typedef double4 realb;
typedef long4 maskb;
#define LOADB vload4
#define STOREB vstore4
#define TO_INTB convert_int4
#define TO_REALB convert_double4
#define ISFINITE4(x) convert_int4(isfinite(x))
#else
#define BW 8
typedef float8 realb;
typedef int8 maskb;
#define LOADB vload8
#define STOREB vstore8
#define TO_INTB convert_int8
#define TO_REALB convert_float8
#define ISFINITE4(x) isfinite(x).lo
#endif
__kernel void t_builtins(global const real *a, global const real *b, global const real *c, int n,
                         global real *out, global int *iout)
{
    int i = get_global_id(0);
    if (i * BW >= n) return;
    realb x = LOADB(i, a), y = LOADB(i, b), z = LOADB(i, c);
    maskb lt = x < y;
    global real *o = out + (size_t)i * 8 * BW;
    STOREB(sqrt(fabs(x)), 0, o);
    STOREB(fma(x, y, z), 1, o);
    STOREB(fmax(x, y), 2, o);
    STOREB(fmin(x, y), 3, o);
    STOREB(floor(x), 4, o);
    STOREB(clamp(x, (real)(-1.0), (real)(1.0)), 5, o);
    STOREB(select(x, y, lt), 6, o);
    STOREB(TO_REALB(TO_INTB(clamp(x, (real)(-1e6), (real)(1e6)))), 7, o);
    global int *io = iout + (size_t)i * (BW + 2);
    vstore4(ISFINITE4(x), 0, io); /* lanes 0..3 of isfinite */
    io[BW] = any(lt);
    io[BW + 1] = all(lt);
}
