/* texture.h: a texture image sampled as VTK's OpenGL textures are (vtkOpenGLTexture,
 * docs/design.md "Matching VTK"): wrap GL_REPEAT or GL_CLAMP_TO_EDGE (MAT_TEX_REPEAT),
 * filter GL_LINEAR or GL_NEAREST for magnification and minification alike
 * (MAT_TEX_INTERP; VTK builds no mipmaps unless asked).  The image is `rows` x `w`
 * RGB texels of the colour table buffer from texel `first` on, row 0 at v = 0 (VTK's
 * image order); texel (i, j) is centred on ((i + 0.5) / w, (j + 0.5) / rows).  The
 * footprint mode samples it at each of its samples, so its average filters the texture
 * over the pixel's footprint (what mipmaps approximate).  Host side: the float64
 * oracle is clrender/oracle/texture.py. */
#ifndef CLR_TEXTURE_H
#define CLR_TEXTURE_H
#include "common.h"

#ifndef TO_INT_V
#if VW == 1
#define TO_INT_V(x) ((int)(x))
#else
#define TO_INT_V(x) CLR_CAT(CLR_BI(convert_int), VW)(x)
#endif
#endif

/* Texel index i (an integer) on an axis of n texels: wrapped into [0, n) for repeat
 * (i lies in [-1, n] there, see tex_axis), else clamped to the edge texels. */
inline real_v tex_index(real_v i, real_v n, mask_v repeat)
{
    const real_v zero = (real_v)(R(0.0));
    real_v r = SEL(i, i + n, i < zero);
    r = SEL(r, r - n, r >= n);
    return SEL(fmin(fmax(i, zero), n - R(1.0)), r, repeat);
}

/* One axis: the first texel index *i0 and the weight of the next one.  Repeat takes u's
 * fraction first (exact in floating point, so a huge u keeps its position within the
 * texel; the GL spec wraps the texel index, the same for exact u); clamp clamps u to
 * [0, 1], so no u, however large, overflows u n.  Bilinear: s = u n - 1/2 between the
 * texel centres; nearest: floor(u n) with weight 0. */
inline real_v tex_axis(real_v u, real_v n, mask_v repeat, mask_v interp, real_v *i0)
{
    const real_v zero = (real_v)(R(0.0)), one = (real_v)(R(1.0));
    u = SEL(fmin(fmax(u, zero), one), u - floor(u), repeat);
    real_v s = u * n - SEL(zero, (real_v)(R(0.5)), interp);
    real_v i = floor(s);
    *i0 = i;
    return SEL(zero, s - i, interp);
}

inline vec3 tex_texel(global const real *table, int_v first, int_v w, real_v i, real_v j)
{
    return gather_vec3(table, first + TO_INT_V(j) * w + TO_INT_V(i), 3, 0);
}

inline vec3 v3_mul(vec3 a, vec3 b) { return v3(a.x * b.x, a.y * b.y, a.z * b.z); }

inline vec3 v3_lerp(vec3 a, vec3 b, real_v t)
{
    return v3_madd(a, t, v3_sub(b, a));
}

/* The texture's colour at (u, v): the four texels around it weighted bilinearly (their
 * weights are 1, 0, 0, 0 for nearest).  Indices are summed as ints: exact for any image
 * the host accepts (clrender/prepare.py limits the texels to 2^24, float32's integers). */
inline vec3 texture_sample(global const real *table, real_v first, real_v w, real_v rows, real_v u, real_v v,
                           mask_v repeat, mask_v interp)
{
    real_v i0, j0;
    real_v a = tex_axis(u, w, repeat, interp, &i0);
    real_v b = tex_axis(v, rows, repeat, interp, &j0);
    real_v ia = tex_index(i0, w, repeat), ib = tex_index(i0 + R(1.0), w, repeat);
    real_v ja = tex_index(j0, rows, repeat), jb = tex_index(j0 + R(1.0), rows, repeat);
    int_v f = TO_INT_V(first), iw = TO_INT_V(w);
    vec3 lo = v3_lerp(tex_texel(table, f, iw, ia, ja), tex_texel(table, f, iw, ib, ja), a);
    vec3 hi = v3_lerp(tex_texel(table, f, iw, ia, jb), tex_texel(table, f, iw, ib, jb), a);
    return v3_lerp(lo, hi, b);
}

#endif /* CLR_TEXTURE_H */
