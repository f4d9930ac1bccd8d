/* lighting.h: the shading function, docs/method.md eq. (1) with colours (docs/design.md):
 *
 *   I = Ia ka C + sum_l Il Lc ( kd C max(0, N.L) + [N.L > 0] ks max(0, N.H)^n )
 *
 * H = normalize(L + V) (Blinn, the paper's) or R.V with R = 2(N.L)N - L
 * (SPECULAR_PHONG, VTK's).  Lights come from a buffer of LIGHT_STRIDE reals
 * (clrender/lights.py packs them): type, direction-or-position, colour x
 * intensity, attenuation.
 */
#ifndef CLR_LIGHTING_H
#define CLR_LIGHTING_H
#include "common.h"
#include "normals.h" /* normal_s */

/* A material record (clrender/layout.py MATERIAL; clrender/prepare.py pack_materials): colour C,
 * ka, kd, ks, n, unlit, ambient colour Ca, specular colour Cs, the colour data's kind and table
 * (kernels/colors.h), the back-face material's record, the culling code (kernels/raster.cl). */
#define MAT_STRIDE 22
#define MAT_COLOR 0
#define MAT_KA 3
#define MAT_KD 4
#define MAT_KS 5
#define MAT_N 6
#define MAT_UNLIT 7
#define MAT_CA 8
#define MAT_CS 11
#define MAT_COLOR_KIND 14 /* 0 the material colour, 1 RGB per vertex, 2 a colour table, 3 a texture */
#define MAT_TABLE_FIRST 15
#define MAT_TABLE_WIDTH 16
#define MAT_TABLE_ROWS 17
#define MAT_BACK 18
#define MAT_CULL 19
#define MAT_TEX_REPEAT 20 /* a texture's wrap: 1 repeat, 0 clamp to edge (kernels/texture.h) */
#define MAT_TEX_INTERP 21 /* its filter: 1 bilinear, 0 nearest */
#define LIGHT_STRIDE 12 /* the row layout: clrender/layout.py LIGHT */
#define LIGHT_TYPE 0
#define LIGHT_VEC 1
#define LIGHT_COLOR 4
#define LIGHT_ATTEN 7
#define LIGHT_COS_CONE 10
#define LIGHT_SPOT_EXP 11
#define LIGHT_DIRECTIONAL 0
#define LIGHT_POINT 1

/* color: the diffuse colour C; ca, cs: the ambient and specular colours
 * (clrender/prepare.py packs them per lighting model); unlit: 1 for a material
 * packed as ambient only, which takes ambient intensity 1 (VTK's lighting off). */
typedef struct {
    vec3 color, ca, cs;
    real_v ka, kd, ks, n, unlit;
} material_v;

/* x^n for x >= 0.  With the exponent fixed at build time (SPEC_EXPONENT_INT)
 * it is repeated squaring, which docs/design.md measured 4x faster than pow(); else
 * exp2(n log2 x), which also avoids PoCL's wrong pow() on double vectors with
 * zero lanes.
 * The squaring runs on the distances from one (y = 1 - b, z = 1 - r):
 * (1-y)^2 = 1 - y(2-y) and (1-z)(1-y) = 1 - (z + y(1-z)).  Plain b *= b doubles
 * b's relative error at every step (x^256 off by 4.8e-6 in float32); on y and
 * z the relative error does not grow, so x^n stays within 1.5 ulp of the exact
 * value for every n <= 256 (tests/test_effects.py checks it against pow()). */
inline real_v spec_pow(real_v x, real_v n)
{
#ifdef SPEC_EXPONENT_INT
    real_v y = R(1.0) - max_k(x, R(0.0)); /* exact for x in [0.5, 2] (Sterbenz) */
    real_v z = (real_v)(R(0.0));
    /* bit k of the exponent, k counted up: a loop of constant trip count, so it unrolls
     * and every branch folds (a `for (e = n; e; e >>= 1)` loop did not: LLVM cannot
     * count its trips, and it ran per light and sample, a quarter of the footprint loop's
     * time in perf annotate); the same operations in the same order */
#if SPEC_EXPONENT_INT >= (1 << 16) || SPEC_EXPONENT_INT < 0
#error "SPEC_EXPONENT_INT: 0 to 65535 (clrender/effects.py MAX_INT_EXPONENT)"
#endif
    _Pragma("unroll")
    for (int k = 0; k < 16; ++k) {
        const int e = SPEC_EXPONENT_INT >> k;
        if (e & 1) z = z + y * (R(1.0) - z);
        if ((e >> 1) != 0) y = y * (R(2.0) - y);
    }
    return R(1.0) - z;
#else
    real_v r = exp2(n * log2(fmax(x, (real_v)(REAL_TINY))));
    r = SEL(r, (real_v)(R(0.0)), x <= (real_v)(R(0.0)));
    return SEL(r, (real_v)(R(1.0)), n == (real_v)(R(0.0)));
#endif
}

/* R.V for unit N, L, V, R = 2 (N.L) N - L, given ndl = N.L and ndv = N.V:
 * R.V = 2 (N.L)(N.V) - L.V, one dot product per light where R and its dot
 * product are six multiply-adds and three products (N.V is the point's, shared
 * by every light). */
inline real_v reflect_dot_view(vec3 L, vec3 V, real_v ndl, real_v ndv)
{
    return R(2.0) * ndl * ndv - v3_dot(L, V);
}

/* Specular factor for unit N, L, V, given ndl = N.L and ndv = N.V (the point's,
 * shared by its lights).  Blinn: N.H = (N.L + N.V) / |L + V| for H = (L + V) /
 * |L + V|, so H itself is never scaled, and 1 / |L + V|, which does not depend on
 * N, is taken while N is (the sample's longest chain of dependent operations runs
 * through N: a product, not a division, after it); where L + V cancels
 * (|L + V| <= 1e-20) H falls back to N, so N.H = 1. */
inline real_v specular_term(vec3 L, vec3 V, real_v n, real_v ndl, real_v ndv)
{
#ifdef SPECULAR_PHONG
    real_v s = reflect_dot_view(L, V, ndl, ndv);
#else
    real_v len = v3_len(v3_add(L, V));
    mask_v ok = len > (real_v)(R(1e-20));
    real_v inv = R(1.0) / SEL((real_v)(R(1.0)), len, ok);
    real_v s = SEL((real_v)(R(1.0)), (ndl + ndv) * inv, ok);
#endif
    return spec_pow(max_k(s, R(0.0)), n);
}

/* Scene specialisation (clrender/effects.py derives these from the scene):
 * N_LIGHTS fixes the light count and LIGHT<k>_TYPE (k < 8) light k's type, so
 * the loop unrolls and the type branch folds away; NO_AMBIENT, NO_DIFFUSE and
 * NO_SPECULAR drop a term that every material of the scene has at zero.  The
 * values (directions, positions, colours) always come from the buffer, so a
 * camera move (a headlight's direction) never rebuilds.  Without them, the
 * generic program, every path is present and reads the buffers. */
#ifdef N_LIGHTS
#define CLR_FIXED_LIGHTS
/* an array's length: OpenCL C has no zero-length arrays (PoCL's clang takes them, Intel's CPU
 * runtime does not), and an unlit scene builds with N_LIGHTS=0 */
#define CLR_LIGHT_SLOTS (N_LIGHTS > 0 ? N_LIGHTS : 1)
#define CLR_LIGHT_LOOP _Pragma("unroll") for (int l = 0; l < N_LIGHTS; ++l)
#else
#define N_LIGHTS n_lights
#define CLR_LIGHT_LOOP for (int l = 0; l < N_LIGHTS; ++l)
#endif

/* Light l's type: the build's constant where specialised, else the buffer's. */
inline int light_type(int l, global const real *lp)
{
#ifdef LIGHT0_TYPE
    if (l == 0) return LIGHT0_TYPE;
#endif
#ifdef LIGHT1_TYPE
    if (l == 1) return LIGHT1_TYPE;
#endif
#ifdef LIGHT2_TYPE
    if (l == 2) return LIGHT2_TYPE;
#endif
#ifdef LIGHT3_TYPE
    if (l == 3) return LIGHT3_TYPE;
#endif
#ifdef LIGHT4_TYPE
    if (l == 4) return LIGHT4_TYPE;
#endif
#ifdef LIGHT5_TYPE
    if (l == 5) return LIGHT5_TYPE;
#endif
#ifdef LIGHT6_TYPE
    if (l == 6) return LIGHT6_TYPE;
#endif
#ifdef LIGHT7_TYPE
    if (l == 7) return LIGHT7_TYPE;
#endif
    return (int)lp[LIGHT_TYPE];
}

/* Eq. (1) is linear in each light's two factors at a point,
 *   I = Ia ka C + sum_l Lc_l (kd C df_l + ks sf_l)           (clrender)
 *   I = C (Ia ka + sum_l Lc_l (kd df_l + ks sf_l))           (VTK_LIGHTING)
 * (df: the diffuse factor, sf: the specular one, attenuation included), so a
 * footprint's average sums the factors over its samples and applies colours
 * and material once per pixel (light_sums_colour).  Where the light count is fixed
 * at build time (N_LIGHTS) each light keeps its two sums, two scalars a lane;
 * the generic program sums the coloured terms. */
/* COLOR_DATA (colour from data, kernels/colors.h): C, Ca and Cs vary from point
 * to point (a texture multiplies all three), so the sums carry them: D sums
 * C Lc df, S sums Cs Lc sf, A sums Ca. */
#if defined(CLR_FIXED_LIGHTS) && !defined(COLOR_DATA)
#define CLR_PER_LIGHT_SUMS
#endif
typedef struct {
    real_v count; /* points summed */
#ifdef CLR_PER_LIGHT_SUMS
    real_v df[CLR_LIGHT_SLOTS], sf[CLR_LIGHT_SLOTS];
#else
    vec3 D, S; /* sum_l Lc_l df_l, sum_l Lc_l sf_l */
#endif
#ifdef COLOR_DATA
    vec3 A; /* sum of the points' ambient colours */
#endif
} light_sums;

inline light_sums light_sums_zero(void)
{
    light_sums a;
    a.count = (real_v)(R(0.0));
#ifdef COLOR_DATA
    a.A = v3_splat(R(0.0), R(0.0), R(0.0));
#endif
#ifdef CLR_PER_LIGHT_SUMS
    for (int l = 0; l < N_LIGHTS; ++l) {
        a.df[l] = (real_v)(R(0.0));
        a.sf[l] = (real_v)(R(0.0));
    }
#else
    a.D = v3_splat(R(0.0), R(0.0), R(0.0));
    a.S = a.D;
#endif
    return a;
}

/* b's sums where m holds, a's elsewhere (SEL's order), field by field. */
inline light_sums light_sums_select(light_sums a, light_sums b, mask_v m)
{
    a.count = SEL(a.count, b.count, m);
#ifdef COLOR_DATA
    a.A = v3_select(a.A, b.A, m);
#endif
#ifdef CLR_PER_LIGHT_SUMS
    for (int l = 0; l < N_LIGHTS; ++l) {
        a.df[l] = SEL(a.df[l], b.df[l], m);
        a.sf[l] = SEL(a.sf[l], b.sf[l], m);
    }
#else
    a.D = v3_select(a.D, b.D, m);
    a.S = v3_select(a.S, b.S, m);
#endif
    return a;
}

inline vec3 light_rgb(global const real *lp) { return v3_splat(lp[LIGHT_COLOR], lp[LIGHT_COLOR + 1], lp[LIGHT_COLOR + 2]); }

/* Light l's factors added where `take` holds (m: the point's material, its colours). */
inline void light_sums_add(light_sums *a, int l, global const real *lp, real_v df, real_v sf, mask_v take,
                           material_v m)
{
    df = SEL((real_v)(R(0.0)), df, take);
    sf = SEL((real_v)(R(0.0)), sf, take);
#ifdef CLR_PER_LIGHT_SUMS
    a->df[l] += df;
    a->sf[l] += sf;
#else
    vec3 Lc = light_rgb(lp);
#ifdef COLOR_DATA
    a->D = v3_add(a->D, v3(df * Lc.x * m.color.x, df * Lc.y * m.color.y, df * Lc.z * m.color.z));
    a->S = v3_add(a->S, v3(sf * Lc.x * m.cs.x, sf * Lc.y * m.cs.y, sf * Lc.z * m.cs.z));
#else
    a->D = v3_madd(a->D, df, Lc);
    a->S = v3_madd(a->S, sf, Lc);
#endif
#endif
}

/* The point counted: its ambient colour summed under COLOR_DATA. */
inline void light_sums_count(light_sums *a, material_v m, mask_v take)
{
    a->count += SEL((real_v)(R(0.0)), (real_v)(R(1.0)), take);
#ifdef COLOR_DATA
    a->A = v3_add(a->A, v3_select(v3_splat(R(0.0), R(0.0), R(0.0)), m.ca, take));
#endif
}

#ifdef VTK_LIGHTING
/* VTK_LIGHTING: VTK's own lighting, for scenes taken from a PyVista plotter
 * (clrender/plotter/convert.py; docs/design.md "Matching VTK"), as the fragment
 * shader of vtkOpenGLPolyDataMapper computes it:
 *   I = Ia ka C + C (kd sum_l df_l Lc_l + ks sum_l sf_l Lc_l)
 * (vtkProperty::SetColor gives ambient, diffuse and specular the one colour C),
 *   df = max(0, att N.L),  sf = sign(df) att pow(max(1e-5, R.V), n),
 *   R = 2 (N.L) N - L,  att = 1 / (a0 + a1 d + a2 d^2) for positional lights,
 * times (cos to the spot axis)^e inside a spot cone and 0 outside; and VTK's
 * shader for a lone headlight: df = max(1e-6, N.z_view), sf = pow(df, n).
 * V is normalize(eye - P) in parallel views too, as VTK's normalize(-vertexVC).
 * Row kinds and the spot layout (indices 10, 11, the axis row, the eye row
 * last): clrender/lights.py. */
#define LIGHT_VTK_HEADLIGHT 2
#define LIGHT_SPOT_AXIS 3
#define LIGHT_VTK_EYE 4

inline int is_light_row(int type) { return type != LIGHT_SPOT_AXIS && type != LIGHT_VTK_EYE; }

/* Every light's factors at P, added to `a` where `take` holds; Ns: the unit normal
 * N = Ns.n Ns.inv (normals.h normal_s). */
CLR_INLINE_HOT /* per footprint sample: inlined, so each light's sums stay in registers */
inline void light_sums_point_scaled(light_sums *a, vec3 P, normal_s Ns, vec3 V, material_v m,
                                    global const real *lights, int n_lights, mask_v take)
{
    const real_v zero = (real_v)(R(0.0));
#ifdef PARALLEL
    global const real *eye = lights + (N_LIGHTS - 1) * LIGHT_STRIDE;
    V = v3_normalize_or(v3_sub(v3_splat(eye[LIGHT_VEC], eye[LIGHT_VEC + 1], eye[LIGHT_VEC + 2]), P), V);
#endif
    const real_v ndv = v3_dot(Ns.n, V) * Ns.inv; /* every light's R.V (reflect_dot_view) */
    CLR_LIGHT_LOOP {
        global const real *lp = lights + l * LIGHT_STRIDE;
        int type = light_type(l, lp);
        if (!is_light_row(type)) continue; /* not lights */
        vec3 L = v3_splat(-lp[LIGHT_VEC], -lp[LIGHT_VEC + 1], -lp[LIGHT_VEC + 2]); /* towards the light */
        real_v df, sf;
        if (type == LIGHT_VTK_HEADLIGHT) {
            df = max_k(v3_dot(Ns.n, L) * Ns.inv, R(1e-6));
#ifdef NO_SPECULAR
            sf = zero; /* ks = 0: sf (at most 1) is multiplied by 0 in light_sums_colour */
#else
            sf = spec_pow(df, m.n);
#endif
        } else {
            real_v att = (real_v)(R(1.0));
            if (type == LIGHT_POINT) {
                vec3 d = v3_sub(P, v3_splat(lp[LIGHT_VEC], lp[LIGHT_VEC + 1], lp[LIGHT_VEC + 2])); /* light -> point, VTK's sense */
                real_v dist = v3_len(d);
                vec3 Ld = v3_normalize_or(d, v3_neg(normal_unit(Ns)));
                att = R(1.0) / fmax(lp[LIGHT_ATTEN] + dist * (lp[LIGHT_ATTEN + 1] + dist * lp[LIGHT_ATTEN + 2]), (real_v)(REAL_TINY));
                if (l + 1 < N_LIGHTS && light_type(l + 1, lp + LIGHT_STRIDE) == LIGHT_SPOT_AXIS) {
                    global const real *ax = lp + LIGHT_STRIDE;
                    real_v cone_dot = v3_dot(Ld, v3_splat(ax[LIGHT_VEC], ax[LIGHT_VEC + 1], ax[LIGHT_VEC + 2]));
                    real_v falloff = exp2(lp[LIGHT_SPOT_EXP] * log2(fmax(cone_dot, (real_v)(REAL_TINY))));
                    att = SEL(zero, att * falloff, cone_dot >= (real_v)(lp[LIGHT_COS_CONE]));
                }
                L = v3_neg(Ld);
            }
            real_v ndl = v3_dot(Ns.n, L) * Ns.inv;
            df = max_k(att * ndl, R(0.0));
            sf = zero;
#ifndef NO_SPECULAR /* ks = 0: without SPEC_EXPONENT_INT spec_pow would be the general pow */
            if (ANY(df > zero && take)) /* spec_pow's chain only where some lane is lit */
                sf = SEL(zero, att * spec_pow(max_k(reflect_dot_view(L, V, ndl, ndv), R(1e-5)), m.n), df > zero);
#endif
        }
        light_sums_add(a, l, lp, df, sf, take, m);
    }
    light_sums_count(a, m, take);
}
#else
inline int is_light_row(int type) { return 1; }

/* Every light's factors at P (eq. (1)), added to `a` where `take` holds; Ns: the unit
 * normal N = Ns.n Ns.inv (normals.h normal_s). */
CLR_INLINE_HOT /* per footprint sample: inlined, so each light's sums stay in registers */
inline void light_sums_point_scaled(light_sums *a, vec3 P, normal_s Ns, vec3 V, material_v m,
                                    global const real *lights, int n_lights, mask_v take)
{
    const real_v zero = (real_v)(R(0.0));
    const real_v ndv = v3_dot(Ns.n, V) * Ns.inv; /* every light's specular term */
    CLR_LIGHT_LOOP {
        global const real *lp = lights + l * LIGHT_STRIDE;
        vec3 L;
        real_v att = (real_v)(R(1.0));
        if (light_type(l, lp) == LIGHT_POINT) {
            vec3 d = v3_sub(v3_splat(lp[LIGHT_VEC], lp[LIGHT_VEC + 1], lp[LIGHT_VEC + 2]), P);
            real_v dist = v3_len(d);
            L = v3_normalize_or(d, normal_unit(Ns));
            att = R(1.0) / fmax(lp[LIGHT_ATTEN] + dist * (lp[LIGHT_ATTEN + 1] + dist * lp[LIGHT_ATTEN + 2]), (real_v)(REAL_TINY));
        } else {
            L = v3_splat(-lp[LIGHT_VEC], -lp[LIGHT_VEC + 1], -lp[LIGHT_VEC + 2]); /* towards the light */
        }
        real_v ndl = v3_dot(Ns.n, L) * Ns.inv;
        real_v df = zero, sf = zero;
#ifndef NO_DIFFUSE
        df = att * max_k(ndl, R(0.0));
#endif
#ifndef NO_SPECULAR
        /* the specular term's chain (a square root, a division, spec_pow's squarings) only where
         * some lane is lit: light kits light much of a surface from behind */
        if (ANY(ndl > zero && take))
            sf = SEL(zero, att * specular_term(L, V, m.n, ndl, ndv), ndl > zero);
#endif
        light_sums_add(a, l, lp, df, sf, take, m);
    }
    light_sums_count(a, m, take);
}
#endif /* VTK_LIGHTING */

/* light_sums_point_scaled for a unit normal N. */
CLR_INLINE_HOT
inline void light_sums_point(light_sums *a, vec3 P, vec3 N, vec3 V, material_v m, global const real *lights,
                             int n_lights, mask_v take)
{
    light_sums_point_scaled(a, P, normal_s_of(N), V, m, lights, n_lights, take);
}

/* The colour of the summed points (eq. (1) summed, see light_sums):
 *   I = Ia ka Ca + kd C D + ks Cs S
 * in both lighting models (VTK's Cs is C unless set, clrender's white; Ia is 1
 * for an unlit material). */
inline vec3 light_sums_colour(light_sums a, material_v m, global const real *lights, int n_lights,
                              real ambient)
{
#ifdef CLR_PER_LIGHT_SUMS
    vec3 D = v3_splat(R(0.0), R(0.0), R(0.0)), S = D;
    CLR_LIGHT_LOOP {
        global const real *lp = lights + l * LIGHT_STRIDE;
        if (!is_light_row(light_type(l, lp))) continue;
        vec3 Lc = light_rgb(lp);
        D = v3_madd(D, a.df[l], Lc);
        S = v3_madd(S, a.sf[l], Lc);
    }
#else
    vec3 D = a.D, S = a.S;
#endif
#ifdef COLOR_DATA
    vec3 A = a.A;
    vec3 Cd = v3_splat(R(1.0), R(1.0), R(1.0)); /* D and S carry the colours */
    vec3 Cs = Cd;
#else
    vec3 A = v3_scale(m.ca, a.count);
    vec3 Cd = m.color;
    vec3 Cs = m.cs;
#endif
    real_v amb = (ambient + m.unlit * (R(1.0) - ambient)) * m.ka;
#ifdef NO_AMBIENT
    amb = (real_v)(R(0.0));
#endif
    return v3(amb * A.x + m.kd * Cd.x * D.x + m.ks * Cs.x * S.x,
              amb * A.y + m.kd * Cd.y * D.y + m.ks * Cs.y * S.y,
              amb * A.z + m.kd * Cd.z * D.z + m.ks * Cs.z * S.z);
}

/* Eq. (1) at surface point P with unit normal Ns.n Ns.inv and unit view vector V. */
inline vec3 shade_point_scaled(vec3 P, normal_s Ns, vec3 V, material_v m, global const real *lights,
                               int n_lights, real ambient)
{
    light_sums a = light_sums_zero();
    light_sums_point_scaled(&a, P, Ns, V, m, lights, n_lights, MASK_TRUE);
    return light_sums_colour(a, m, lights, n_lights, ambient);
}

/* Eq. (1) at surface point P with unit normal N and unit view vector V. */
inline vec3 shade_point(vec3 P, vec3 N, vec3 V, material_v m, global const real *lights,
                        int n_lights, real ambient)
{
    return shade_point_scaled(P, normal_s_of(N), V, m, lights, n_lights, ambient);
}

#endif /* CLR_LIGHTING_H */
