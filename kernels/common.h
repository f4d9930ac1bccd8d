/* common.h: precision, SIMD lanes and the small vector algebra every kernel uses.
 *
 * The shading kernels are written once over "lanes": real_v is a scalar when
 * VW == 1 (GPUs, one pixel per work-item) and an OpenCL vector of VW lanes on
 * CPUs (several pixels per work-item, explicit SIMD, because PoCL's loop
 * vectoriser gives up on float3, dot() and inner loops; docs/design.md).  Masks are
 * the results of comparisons, combined with && || ! and consumed by select(),
 * which behave alike for scalars and vectors.
 */
#ifndef CLR_COMMON_H
#define CLR_COMMON_H
#include "builtins.h" /* CLR_INLINE_BUILTINS: the wheel's PoCL gets inline builtins */

#ifdef REAL_DOUBLE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
#define REAL_NAME double
#define R(x) x
#define REAL_EPS 2.220446049250313e-16
#define REAL_TINY 1e-300
#else
typedef float real;
#define REAL_NAME float
#define R(x) x##f
#define REAL_EPS 1.1920929e-07f
#define REAL_TINY 1e-30f
#endif

#ifndef VW
#define VW 1
#endif

#define CLR_CAT_(a, b) a##b
#define CLR_CAT(a, b) CLR_CAT_(a, b)

/* Forced inlining of a hot function called in a loop, so the optimiser hoists what does
 * not change from one call to the next (PoCL keeps large functions out of line).  Not at
 * -cl-opt-disable (__OPTIMIZE__ unset): there the forced inliner's noalias scopes are
 * what Oclgrind 21.10 cannot run (tests/test_oclgrind.py). */
#ifdef __OPTIMIZE__
#define CLR_INLINE_HOT __attribute__((always_inline))
#else
#define CLR_INLINE_HOT
#endif

#if VW == 1
typedef real real_v;
typedef int int_v;
typedef int mask_v;
#define VLOAD(p) (*(p))
#define VSTORE(v, p) (*(p) = (v))
#define TO_REAL_V(x) ((real_v)(x))
#define TO_MASK_V(x) ((mask_v)(x))
/* select() on scalars needs a mask of the operand's width; a ternary is portable. */
#define SEL(a, b, m) ((m) ? (b) : (a))
/* any() tests the sign bit, which a scalar comparison's 1 does not set */
#define ANY(m) (m)
#define ALL(m) (m)
#else
#define SEL(a, b, m) select((a), (b), (m))
#ifdef CLR_BUILTIN_ANY
/* off PoCL (Oclgrind): the builtins, since Oclgrind's uninitialised-value tracking flags the
 * tree's .lo/.hi shuffles below as it flags the transposed gather's (clrender/programs.py) */
#define ANY(m) any(m)
#define ALL(m) all(m)
#elif defined(CLR_MASK_REDUCE) /* kernels/builtins.h: one mask test, several per light and footprint sample */
#define ANY(m) CLR_REDUCED_ANY(m)
#define ALL(m) CLR_REDUCED_ALL(m)
#else
#define ANY(m) mask_any(m)
#define ALL(m) mask_all(m)
#endif
typedef CLR_CAT(REAL_NAME, VW) real_v;
typedef CLR_CAT(int, VW) int_v;
#ifdef REAL_DOUBLE
typedef CLR_CAT(long, VW) mask_v;
#define TO_MASK_V(x) CLR_CAT(CLR_BI(convert_long), VW)(x)
#else
typedef CLR_CAT(int, VW) mask_v;
#define TO_MASK_V(x) (x)
#endif
/* any() / all() of a lane mask (the most significant bit of some / every lane, the builtins'
 * definition) as an OR / AND tree and one sign test: PoCL 3.1's any() and all() of an int8
 * test the lanes one by one, four extracts and four branches (perf annotate: the normal's
 * ALL(ok) per footprint sample; kernels/raster.cl lanes_any for the tile loop). */
#define CLR_MASK_TREE(name, OP, E) \
__attribute__((overloadable)) inline int name(CLR_CAT(E, VW) m) \
{ \
    CLR_MASK_HALVE16(OP, E) CLR_MASK_HALVE8(OP, E) CLR_MASK_HALVE4(OP, E) \
    return (m2.x OP m2.y) < 0; \
}
#if VW == 16
#define CLR_MASK_HALVE16(OP, E) CLR_CAT(E, 8) m8 = m.lo OP m.hi;
#elif VW == 8
#define CLR_MASK_HALVE16(OP, E) CLR_CAT(E, 8) m8 = m;
#else
#define CLR_MASK_HALVE16(OP, E)
#endif
#if VW >= 8
#define CLR_MASK_HALVE8(OP, E) CLR_CAT(E, 4) m4 = m8.lo OP m8.hi;
#elif VW == 4
#define CLR_MASK_HALVE8(OP, E) CLR_CAT(E, 4) m4 = m;
#else
#define CLR_MASK_HALVE8(OP, E)
#endif
#if VW >= 4
#define CLR_MASK_HALVE4(OP, E) CLR_CAT(E, 2) m2 = m4.lo OP m4.hi;
#else
#define CLR_MASK_HALVE4(OP, E) CLR_CAT(E, 2) m2 = m;
#endif
/* masks of reals' comparisons (int or long lanes) and of ints' (int lanes) */
CLR_MASK_TREE(mask_any, |, int)
CLR_MASK_TREE(mask_all, &, int)
#ifdef REAL_DOUBLE
CLR_MASK_TREE(mask_any, |, long)
CLR_MASK_TREE(mask_all, &, long)
#endif
#define VLOAD(p) CLR_CAT(CLR_BI(vload), VW)(0, (p))
#define VSTORE(v, p) CLR_CAT(CLR_BI(vstore), VW)((v), 0, (p))
#define TO_REAL_V(x) CLR_CAT(CLR_CAT(CLR_BI(convert_), REAL_NAME), VW)(x)
#endif

/* Every lane set, whatever the mask's width. */
#define MASK_TRUE ((real_v)(R(0.0)) == (real_v)(R(0.0)))

/* A lane-wide 3-vector: struct of arrays, so every operation is VW-wide. */
typedef struct { real_v x, y, z; } vec3;

/* max(x, k) for a constant k that is not NaN: fmax's value for every x (k where x is NaN) but
 * for the sign of a zero, which no caller tells apart; one vmaxps where fmax is three (PoCL
 * keeps fmax's NaN rule: a max, an ordered compare and a mask, per light and footprint sample). */
inline real_v max_k(real_v x, real k) { return SEL((real_v)(k), x, x > (real_v)(k)); }

inline vec3 v3(real_v x, real_v y, real_v z) { vec3 r; r.x = x; r.y = y; r.z = z; return r; }
inline vec3 v3_splat(real x, real y, real z) { return v3((real_v)(x), (real_v)(y), (real_v)(z)); }
inline vec3 v3_add(vec3 a, vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
inline vec3 v3_sub(vec3 a, vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
inline vec3 v3_scale(vec3 a, real_v s) { return v3(a.x * s, a.y * s, a.z * s); }
inline vec3 v3_neg(vec3 a) { return v3(-a.x, -a.y, -a.z); }
inline vec3 v3_min(vec3 a, vec3 b) { return v3(fmin(a.x, b.x), fmin(a.y, b.y), fmin(a.z, b.z)); }
inline vec3 v3_max(vec3 a, vec3 b) { return v3(fmax(a.x, b.x), fmax(a.y, b.y), fmax(a.z, b.z)); }
/* a + s*b */
inline vec3 v3_madd(vec3 a, real_v s, vec3 b) { return v3(a.x + s * b.x, a.y + s * b.y, a.z + s * b.z); }
inline real_v v3_dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline real_v v3_len(vec3 a) { return sqrt(v3_dot(a, a)); }
inline vec3 v3_cross(vec3 a, vec3 b)
{
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}
inline vec3 v3_select(vec3 a, vec3 b, mask_v m)
{
    return v3(SEL(a.x, b.x, m), SEL(a.y, b.y, m), SEL(a.z, b.z, m));
}
/* Normalise, returning `fallback` where the length is (near) zero: the blends of
 * eq. (2) can cancel (docs/design.md, Numerics), and a NaN must never reach the output. */
inline vec3 v3_normalize_or(vec3 a, vec3 fallback)
{
    real_v len = v3_len(a);
    mask_v ok = len > (real_v)(R(1e-20));
    real_v inv = R(1.0) / SEL((real_v)(R(1.0)), len, ok);
    return v3_select(fallback, v3_scale(a, inv), ok);
}
/* v3_normalize_or's unit vector and where it holds (*ok); the caller picks a
 * fallback only if some lane needs one, so a costly fallback is not computed
 * per sample. */
inline vec3 v3_normalize_ok(vec3 a, mask_v *ok)
{
    real_v len = v3_len(a);
    *ok = len > (real_v)(R(1e-20));
    return v3_scale(a, R(1.0) / SEL((real_v)(R(1.0)), len, *ok));
}
inline vec3 v3_normalize(vec3 a) { return v3_normalize_or(a, v3_splat(R(0.0), R(0.0), R(1.0))); }

/* Kahan's difference of products a*b - c*d with an FMA error term (pbrt's
 * DifferenceOfProducts): the default barycentrics' building block. */
inline real_v diff_of_products(real_v a, real_v b, real_v c, real_v d)
{
    real_v cd = c * d;
    real_v err = fma(-c, d, cd);
    real_v dop = fma(a, b, -cd);
    return dop + err;
}

inline vec3 v3_cross_fma(vec3 a, vec3 b)
{
    return v3(diff_of_products(a.y, b.z, a.z, b.y),
              diff_of_products(a.z, b.x, a.x, b.z),
              diff_of_products(a.x, b.y, a.y, b.x));
}

/* ---- gathers: lane l reads buf[idx_l * stride + k] ---- */
/* CLR_REGISTER_GATHER: gather_real lane by lane in registers (component inserts), where the copy
 * through private arrays is stores, scalar loads and a reload per call: on PoCL 3.1 a colour-
 * mapped footprint x16 frame shades in 27.6 ms against 42.5 (docs/profile.md, "Eighth step").
 * The wheel's PoCL 3.0 (the builds with CLR_INLINE_BUILTINS) measured slower with it (57.3
 * against 51.7 ms). */
#if (VW == 8 || VW == 16) && !defined(CLR_INLINE_BUILTINS)
#define CLR_REGISTER_GATHER
#endif
#if VW == 1
inline real_v gather_real(global const real *buf, int_v idx, int stride, int k)
{
    return buf[idx * stride + k];
}
inline int_v gather_int(global const int *buf, int_v idx, int stride, int k)
{
    return buf[idx * stride + k];
}
inline int lane_of(int_v v, int l) { return v; }
#else
#ifdef CLR_REGISTER_GATHER
inline real_v gather_real(global const real *buf, int_v idx, int stride, int k)
{
    int_v at = idx * stride + k;
    real_v r;
    r.s0 = buf[at.s0]; r.s1 = buf[at.s1]; r.s2 = buf[at.s2]; r.s3 = buf[at.s3];
    r.s4 = buf[at.s4]; r.s5 = buf[at.s5]; r.s6 = buf[at.s6]; r.s7 = buf[at.s7];
#if VW == 16
    r.s8 = buf[at.s8]; r.s9 = buf[at.s9]; r.sa = buf[at.sa]; r.sb = buf[at.sb];
    r.sc = buf[at.sc]; r.sd = buf[at.sd]; r.se = buf[at.se]; r.sf = buf[at.sf];
#endif
    return r;
}
#else
inline real_v gather_real(global const real *buf, int_v idx, int stride, int k)
{
    int ids[VW];
    real tmp[VW];
    CLR_CAT(CLR_BI(vstore), VW)(idx, 0, ids);
    for (int l = 0; l < VW; ++l)
        tmp[l] = buf[ids[l] * stride + k];
    return CLR_CAT(CLR_BI(vload), VW)(0, tmp);
}
#endif
inline int_v gather_int(global const int *buf, int_v idx, int stride, int k)
{
    int ids[VW];
    int tmp[VW];
    CLR_CAT(CLR_BI(vstore), VW)(idx, 0, ids);
    for (int l = 0; l < VW; ++l)
        tmp[l] = buf[ids[l] * stride + k];
    return CLR_CAT(CLR_BI(vload), VW)(0, tmp);
}
#endif

/* buf[first + l] for the VW lanes, lane l >= n_valid repeating the last valid
 * one (a row's end): consecutive pixels are one vector load, not a gather. */
inline int_v load_row_ints(global const int *buf, int first, int n_valid)
{
#if VW == 1
    return buf[first];
#else
    if (n_valid >= VW)
        return CLR_CAT(CLR_BI(vload), VW)(0, buf + first);
    int tmp[VW];
    for (int l = 0; l < VW; ++l)
        tmp[l] = buf[first + min(l, n_valid - 1)];
    return CLR_CAT(CLR_BI(vload), VW)(0, tmp);
#endif
}

inline vec3 gather_vec3(global const real *buf, int_v idx, int stride, int k)
{
    return v3(gather_real(buf, idx, stride, k), gather_real(buf, idx, stride, k + 1),
              gather_real(buf, idx, stride, k + 2));
}

#endif /* CLR_COMMON_H */
