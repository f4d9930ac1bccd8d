/* lighting.h: the shading function, METHOD.md eq. (1) with colours (DESIGN.md):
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

#define LIGHT_STRIDE 12
#define LIGHT_DIRECTIONAL 0
#define LIGHT_POINT 1

typedef struct {
    vec3 color;
    real_v ka, kd, ks, n;
} material_v;

/* x^n for x >= 0.  With the exponent fixed at build time (SPEC_EXPONENT_INT)
 * it is repeated squaring, which DESIGN.md measured 4x faster than pow(); else
 * exp2(n log2 x), which also avoids PoCL's wrong pow() on double vectors with
 * zero lanes. */
inline real_v spec_pow(real_v x, real_v n)
{
#ifdef SPEC_EXPONENT_INT
    real_v r = (real_v)(R(1.0)), b = fmax(x, (real_v)(R(0.0)));
    for (int e = SPEC_EXPONENT_INT; e != 0; e >>= 1) {
        if (e & 1) r *= b;
        b *= b;
    }
    return r;
#else
    real_v r = exp2(n * log2(fmax(x, (real_v)(REAL_TINY))));
    r = SEL(r, (real_v)(R(0.0)), x <= (real_v)(R(0.0)));
    return SEL(r, (real_v)(R(1.0)), n == (real_v)(R(0.0)));
#endif
}

/* Specular factor for unit N, L, V. */
inline real_v specular_term(vec3 N, vec3 L, vec3 V, real_v n)
{
#ifdef SPECULAR_PHONG
    vec3 Rv = v3_sub(v3_scale(N, R(2.0) * v3_dot(N, L)), L);
    real_v s = v3_dot(Rv, V);
#else
    vec3 H = v3_normalize_or(v3_add(L, V), N);
    real_v s = v3_dot(N, H);
#endif
    return spec_pow(fmax(s, (real_v)(R(0.0))), n);
}

#ifndef N_LIGHTS
#define N_LIGHTS n_lights
#endif

/* Eq. (1) at surface point P with unit normal N and unit view vector V. */
inline vec3 shade_point(vec3 P, vec3 N, vec3 V, material_v m, global const real *lights,
                        int n_lights, real ambient)
{
    vec3 I = v3_scale(m.color, ambient * m.ka);
    for (int l = 0; l < N_LIGHTS; ++l) {
        global const real *lp = lights + l * LIGHT_STRIDE;
        vec3 L, Lc = v3_splat(lp[4], lp[5], lp[6]);
        if ((int)lp[0] == LIGHT_POINT) {
            vec3 d = v3_sub(v3_splat(lp[1], lp[2], lp[3]), P);
            real_v dist = v3_len(d);
            L = v3_normalize_or(d, N);
            real_v att = lp[7] + dist * (lp[8] + dist * lp[9]);
            Lc = v3_scale(Lc, R(1.0) / fmax(att, (real_v)(REAL_TINY)));
        } else {
            L = v3_splat(-lp[1], -lp[2], -lp[3]); /* towards the light */
        }
        real_v ndl = v3_dot(N, L);
        real_v diffuse = m.kd * fmax(ndl, (real_v)(R(0.0)));
        real_v spec = SEL((real_v)(R(0.0)), m.ks * specular_term(N, L, V, m.n),
                          ndl > (real_v)(R(0.0)));
        I.x += Lc.x * (diffuse * m.color.x + spec);
        I.y += Lc.y * (diffuse * m.color.y + spec);
        I.z += Lc.z * (diffuse * m.color.z + spec);
    }
    return I;
}

#endif /* CLR_LIGHTING_H */
