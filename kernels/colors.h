/* colors.h: colour from data (COLOR_DATA; clrender/plotter/colormap.py builds it,
 * clrender/prepare.py packs it).  Per triangle ATTR_STRIDE reals: the three
 * corners' attributes XA, XB, XC; the material says what they are
 * (MAT_COLOR_KIND): RGB colours, interpolated, or texture coordinates (u, v)
 * into a colour table of `crows` x `cw` RGB texels (VTK's colour texture for
 * interpolate-before-map: nearest texel, clamped at the edges).  The colour
 * replaces the ambient and diffuse colour of eq. (1) at every shading sample
 * (footprint samples included); the specular keeps its own colour.
 * COLOR_TEXTURE (kind 3, a texture image, kernels/texture.h): the texel at (u, v)
 * multiplies the material's ambient, diffuse and specular colours at the sample, so
 * the whole lit colour, as VTK's fragment shader multiplies gl_FragData[0] by the
 * texture colour after lighting (docs/design.md "Matching VTK"). */
#ifndef CLR_COLORS_H
#define CLR_COLORS_H
#include "common.h"
#include "triangles.h"

#define ATTR_STRIDE 9 /* clrender/layout.py ATTRIBUTES */
#define ATTR_XA 0
#define ATTR_XB 3
#define ATTR_XC 6

#include "texture.h" /* TO_INT_V */

#ifdef COLOR_DATA
/* T with its colour data gathered (`attr`: per triangle, `table`: the texels). */
inline tri_v with_colour_data(tri_v T, global const real *attr, global const real *table,
                              global const int *tri_mat, global const real *mats, int_v id)
{
    id = max(id, (int_v)(0));
    T.XA = gather_vec3(attr, id, ATTR_STRIDE, ATTR_XA);
    T.XB = gather_vec3(attr, id, ATTR_STRIDE, ATTR_XB);
    T.XC = gather_vec3(attr, id, ATTR_STRIDE, ATTR_XC);
    int_v mid = gather_int(tri_mat, id, 1, 0);
    T.ckind = gather_real(mats, mid, MAT_STRIDE, MAT_COLOR_KIND);
    T.cfirst = gather_real(mats, mid, MAT_STRIDE, MAT_TABLE_FIRST);
    T.cw = gather_real(mats, mid, MAT_STRIDE, MAT_TABLE_WIDTH);
    T.crows = gather_real(mats, mid, MAT_STRIDE, MAT_TABLE_ROWS);
#ifdef COLOR_TEXTURE
    T.crepeat = gather_real(mats, mid, MAT_STRIDE, MAT_TEX_REPEAT);
    T.cinterp = gather_real(mats, mid, MAT_STRIDE, MAT_TEX_INTERP);
#endif
    T.table = table;
    return T;
}

inline vec3 v3_clamp01(vec3 a)
{
    const real_v zero = (real_v)(R(0.0)), one = (real_v)(R(1.0));
    return v3(fmin(fmax(a.x, zero), one), fmin(fmax(a.y, zero), one), fmin(fmax(a.z, zero), one));
}

/* The nearest texel of (u, v) in [0, 1]^2 (GL_NEAREST, clamp to edge). */
inline vec3 table_texel(tri_v T, real_v u, real_v v)
{
    real_v col = fmin(fmax(floor(u * T.cw), (real_v)(R(0.0))), T.cw - R(1.0));
    real_v row = fmin(fmax(floor(v * T.crows), (real_v)(R(0.0))), T.crows - R(1.0));
    real_v at = SEL((real_v)(R(0.0)), T.cfirst + row * T.cw + col, T.ckind == (real_v)(R(2.0)));
    return gather_vec3(T.table, TO_INT_V(at), 3, 0);
}

/* T's material at barycentrics c, its colour from the data.  Inlined: it runs per footprint
 * sample, and a call returns the material record through memory (perf: a third of a colour-
 * mapped footprint frame's shading in the call, docs/profile.md "Eighth step"). */
CLR_INLINE_HOT
inline material_v sample_material(tri_v T, vec3 c)
{
    material_v m = T.m;
    vec3 X = v3_madd(v3_madd(v3_scale(T.XA, c.x), c.y, T.XB), c.z, T.XC);
    vec3 C = v3_select(v3_clamp01(X), table_texel(T, X.x, X.y), T.ckind == (real_v)(R(2.0)));
    mask_v data = T.ckind != (real_v)(R(0.0));
#ifdef COLOR_TEXTURE
    mask_v textured = T.ckind == (real_v)(R(3.0));
    data = data & (T.ckind != (real_v)(R(3.0))); /* a texture keeps the material's colours */
#endif
    m.color = v3_select(m.color, C, data);
    m.ca = v3_select(m.ca, C, data);
#ifdef COLOR_TEXTURE
    if (ANY(textured)) {
        vec3 t = texture_sample(T.table, T.cfirst, T.cw, T.crows, X.x, X.y, T.crepeat != (real_v)(R(0.0)),
                                T.cinterp != (real_v)(R(0.0)));
        t = v3_select(v3_splat(R(1.0), R(1.0), R(1.0)), t, textured);
        m.color = v3_mul(m.color, t);
        m.ca = v3_mul(m.ca, t);
        m.cs = v3_mul(m.cs, t);
    }
#endif
    return m;
}
#define WITH_COLOUR_DATA(T, attr, table, tri_mat, mats, id) with_colour_data(T, attr, table, tri_mat, mats, id)
#define SAMPLE_MATERIAL(T, c) sample_material(T, c)
#else
#define WITH_COLOUR_DATA(T, attr, table, tri_mat, mats, id) (T)
#define SAMPLE_MATERIAL(T, c) ((T).m)
#endif

#ifdef BACK_MATERIAL
/* VTK's backface property: where the back of T is seen (`back`, Ng.V < 0, gl_FrontFacing
 * false) its colours, coefficients and exponent are the back material's, the record
 * MAT_BACK of T's material names (clrender/prepare.py pack_materials; gathered by
 * triangles.h's gather_material). */
inline tri_v facing_material(tri_v T, global const real *mats, global const int *tri_mat, int_v id, mask_v back)
{
    if (!ANY(back)) return T;
    int_v mid = gather_int(tri_mat, max(id, (int_v)(0)), 1, 0);
    int_v bid = TO_INT_V(gather_real(mats, mid, MAT_STRIDE, MAT_BACK));
    material_v b = gather_material(mats, bid);
    T.m.color = v3_select(T.m.color, b.color, back);
    T.m.ca = v3_select(T.m.ca, b.ca, back);
    T.m.cs = v3_select(T.m.cs, b.cs, back);
    T.m.ka = SEL(T.m.ka, b.ka, back);
    T.m.kd = SEL(T.m.kd, b.kd, back);
    T.m.ks = SEL(T.m.ks, b.ks, back);
    T.m.n = SEL(T.m.n, b.n, back);
    T.m.unlit = SEL(T.m.unlit, b.unlit, back);
    return T;
}
#define FACING_MATERIAL(T, mats, tri_mat, id, back) facing_material(T, mats, tri_mat, id, back)
#else
#define FACING_MATERIAL(T, mats, tri_mat, id, back) (T)
#endif

#endif /* CLR_COLORS_H */
