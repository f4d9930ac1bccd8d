/* builtins.h: inline versions of the hot OpenCL builtins, for devices whose
 * builtins are calls (CLR_INLINE_BUILTINS, set per device by clrender/programs.py).
 *
 * The pip wheel's PoCL 3.0 links its kernel library compiled for another CPU
 * target than the kernel's, so LLVM will not inline it: every sqrt, fma,
 * fmax, select, vload8 ... of a float8 is a function call through memory
 * (objdump of its cached kernels: _Z8_cl_sqrtDv8_f, _Z10_cl_vload8...), and a
 * private array passed to vload8 stays in memory.  Here each is what the
 * builtin computes, written with clang's own builtins (llvm.sqrt, llvm.fma,
 * llvm.floor: the same single instructions, correctly rounded, that Debian's
 * PoCL 3.1 inlines) lane by lane, which LLVM's SLP vectoriser turns back into
 * vector instructions, or with plain comparisons (fmax, select, any).
 * Results are those of the builtins (tests/test_kernel_math.py compares the
 * two builds of the math kernels with each other and the float64 oracle);
 * fmax and fmin keep the non-NaN operand as the builtins do.  Function-like
 * macros with the builtins' names (PoCL's headers define some as macros:
 * #undef first) route every later call here.
 */
#ifndef CLR_BUILTINS_H
#define CLR_BUILTINS_H
/* CLR_MASK_REDUCE: clang's vector reductions exist (clang 14 on; PoCL 3.1's LLVM 15 has them),
 * so a lane mask's any / all is one reduction whose sign is the builtins' any() / all(): LLVM
 * turns a reduction of compare masks into the mask register's own test (one kortest on AVX-512)
 * where an OR / AND tree of .lo / .hi halves stays about ten shuffles, ANDs and moves
 * (kernels/common.h ANY, kernels/raster.cl lanes_any; docs/profile.md "Tenth step").  Other
 * compilers need not know __has_builtin: hence two tests. */
#if defined(__has_builtin)
#if __has_builtin(__builtin_reduce_or) && __has_builtin(__builtin_reduce_and)
#define CLR_MASK_REDUCE 1
#define CLR_REDUCED_ANY(m) (__builtin_reduce_or(m) < 0)
#define CLR_REDUCED_ALL(m) (__builtin_reduce_and(m) < 0)
#endif
#if __has_builtin(__builtin_reduce_add) /* a 0 / -1 lane mask's count: minus its sum */
#define CLR_REDUCED_COUNT(m) (-__builtin_reduce_add(m))
#endif
#endif
/* CLR_CAT(CLR_BI(vload), VW): the name of vload<VW>, this header's where it is on.  A name
 * made by token pasting is not routed by the macros below (PoCL's clang, unlike cpp, leaves
 * it the builtin), so the kernels paste the clr_ name itself. */
#ifdef CLR_INLINE_BUILTINS
#define CLR_BI(name) clr_##name
#else
#define CLR_BI(name) name
#endif
#ifdef CLR_INLINE_BUILTINS

#define CLR_OVL __attribute__((overloadable, always_inline)) inline
/* the 512-bit forms' "changes the ABI" warning on AVX2 targets: every one is inlined */
#pragma clang diagnostic ignored "-Wpsabi"

#define CLR_L2(F, x) F((x).s0), F((x).s1)
#define CLR_L4(F, x) CLR_L2(F, x), F((x).s2), F((x).s3)
#define CLR_L8(F, x) CLR_L4(F, x), F((x).s4), F((x).s5), F((x).s6), F((x).s7)
#define CLR_L16(F, x) CLR_L8(F, x), F((x).s8), F((x).s9), F((x).sa), F((x).sb), F((x).sc), F((x).sd), \
    F((x).se), F((x).sf)
#define CLR_F3(F, a, b, c, s) F((a).s, (b).s, (c).s)
#define CLR_T2(F, a, b, c) CLR_F3(F, a, b, c, s0), CLR_F3(F, a, b, c, s1)
#define CLR_T4(F, a, b, c) CLR_T2(F, a, b, c), CLR_F3(F, a, b, c, s2), CLR_F3(F, a, b, c, s3)
#define CLR_T8(F, a, b, c) CLR_T4(F, a, b, c), CLR_F3(F, a, b, c, s4), CLR_F3(F, a, b, c, s5), \
    CLR_F3(F, a, b, c, s6), CLR_F3(F, a, b, c, s7)
#define CLR_T16(F, a, b, c) CLR_T8(F, a, b, c), CLR_F3(F, a, b, c, s8), CLR_F3(F, a, b, c, s9), \
    CLR_F3(F, a, b, c, sa), CLR_F3(F, a, b, c, sb), CLR_F3(F, a, b, c, sc), CLR_F3(F, a, b, c, sd), \
    CLR_F3(F, a, b, c, se), CLR_F3(F, a, b, c, sf)

/* sqrt, floor, fabs (lane-wise scalar builtins), fma: float and double, scalars and vectors */
#define CLR_UNARY_VEC(name, T, N, F) CLR_OVL T##N name(T##N x) { return (T##N)(CLR_L##N(F, x)); }
#define CLR_UNARY(name, T, F) CLR_OVL T name(T x) { return F(x); } \
    CLR_UNARY_VEC(name, T, 2, F) CLR_UNARY_VEC(name, T, 4, F) CLR_UNARY_VEC(name, T, 8, F) \
    CLR_UNARY_VEC(name, T, 16, F)
#define CLR_FMA_VEC(T, N, F) CLR_OVL T##N clr_fma(T##N a, T##N b, T##N c) { return (T##N)(CLR_T##N(F, a, b, c)); }
#define CLR_FMA(T, F) CLR_OVL T clr_fma(T a, T b, T c) { return F(a, b, c); } \
    CLR_FMA_VEC(T, 2, F) CLR_FMA_VEC(T, 4, F) CLR_FMA_VEC(T, 8, F) CLR_FMA_VEC(T, 16, F)

/* fmax / fmin: the larger (smaller) operand, the other where one is NaN (b != b);
 * the (vector, scalar) forms splat the scalar.  min / max / clamp: integers and reals. */
#define CLR_MINMAX_N(T, S) \
    CLR_OVL T clr_fmax(T a, T b) { return (a > b || b != b) ? a : b; } \
    CLR_OVL T clr_fmin(T a, T b) { return (a < b || b != b) ? a : b; }
#define CLR_MINMAX_S(T, N) \
    CLR_OVL T##N clr_fmax(T##N a, T b) { return clr_fmax(a, (T##N)(b)); } \
    CLR_OVL T##N clr_fmin(T##N a, T b) { return clr_fmin(a, (T##N)(b)); }
#define CLR_MINMAX(T) CLR_MINMAX_N(T, T) CLR_MINMAX_N(T##2, T) CLR_MINMAX_N(T##4, T) CLR_MINMAX_N(T##8, T) \
    CLR_MINMAX_N(T##16, T) CLR_MINMAX_S(T, 2) CLR_MINMAX_S(T, 4) CLR_MINMAX_S(T, 8) CLR_MINMAX_S(T, 16)
#define CLR_IMINMAX_N(T) \
    CLR_OVL T clr_max(T a, T b) { return a > b ? a : b; } \
    CLR_OVL T clr_min(T a, T b) { return a < b ? a : b; } \
    CLR_OVL T clr_clamp(T x, T lo, T hi) { return clr_min(clr_max(x, lo), hi); }
#define CLR_IMINMAX_S(T, N) \
    CLR_OVL T##N clr_max(T##N a, T b) { return clr_max(a, (T##N)(b)); } \
    CLR_OVL T##N clr_min(T##N a, T b) { return clr_min(a, (T##N)(b)); } \
    CLR_OVL T##N clr_clamp(T##N x, T lo, T hi) { return clr_clamp(x, (T##N)(lo), (T##N)(hi)); }
#define CLR_IMINMAX(T) CLR_IMINMAX_N(T) CLR_IMINMAX_N(T##2) CLR_IMINMAX_N(T##4) CLR_IMINMAX_N(T##8) \
    CLR_IMINMAX_N(T##16) CLR_IMINMAX_S(T, 2) CLR_IMINMAX_S(T, 4) CLR_IMINMAX_S(T, 8) CLR_IMINMAX_S(T, 16)
/* clamp of reals: fmin(fmax(x, lo), hi), the builtin's definition */
#define CLR_FCLAMP_N(T) CLR_OVL T clr_clamp(T x, T lo, T hi) { return clr_fmin(clr_fmax(x, lo), hi); }
#define CLR_FCLAMP_S(T, N) \
    CLR_OVL T##N clr_clamp(T##N x, T lo, T hi) { return clr_clamp(x, (T##N)(lo), (T##N)(hi)); }
#define CLR_FCLAMP(T) CLR_FCLAMP_N(T) CLR_FCLAMP_N(T##2) CLR_FCLAMP_N(T##4) CLR_FCLAMP_N(T##8) \
    CLR_FCLAMP_N(T##16) CLR_FCLAMP_S(T, 2) CLR_FCLAMP_S(T, 4) CLR_FCLAMP_S(T, 8) CLR_FCLAMP_S(T, 16)

/* isfinite: |x| < inf (false for NaN); scalars 1 / 0, vectors -1 / 0, as the builtin */
#define CLR_ISFINITE(T, I) CLR_OVL int clr_isfinite(T x) { return clr_fabs(x) < (T)INFINITY; } \
    CLR_OVL I##2 clr_isfinite(T##2 x) { return clr_fabs(x) < (T##2)INFINITY; } \
    CLR_OVL I##4 clr_isfinite(T##4 x) { return clr_fabs(x) < (T##4)INFINITY; } \
    CLR_OVL I##8 clr_isfinite(T##8 x) { return clr_fabs(x) < (T##8)INFINITY; } \
    CLR_OVL I##16 clr_isfinite(T##16 x) { return clr_fabs(x) < (T##16)INFINITY; }

/* select(a, b, m): b where m's most significant bit is set (OpenCL's vector ?: is that select) */
#define CLR_SELECT_N(T, M) CLR_OVL T clr_select(T a, T b, M m) { return m ? b : a; }
#define CLR_SELECT(T, M) CLR_SELECT_N(T##2, M##2) CLR_SELECT_N(T##4, M##4) CLR_SELECT_N(T##8, M##8) \
    CLR_SELECT_N(T##16, M##16)
CLR_OVL float clr_select(float a, float b, int m) { return m ? b : a; }
CLR_OVL int clr_select(int a, int b, int m) { return m ? b : a; }

/* any / all: the most significant bit of some / every lane */
#define CLR_ANY_N(M, N) CLR_OVL int clr_any(M##N m) { return clr_any(m.lo | m.hi); } \
    CLR_OVL int clr_all(M##N m) { return clr_all(m.lo & m.hi); }
#define CLR_ANY(M) CLR_OVL int clr_any(M m) { return m < 0; } CLR_OVL int clr_all(M m) { return m < 0; } \
    CLR_OVL int clr_any(M##2 m) { return (m.x | m.y) < 0; } CLR_OVL int clr_all(M##2 m) { return (m.x & m.y) < 0; } \
    CLR_ANY_N(M, 4) CLR_ANY_N(M, 8) CLR_ANY_N(M, 16)

#define clr_sqrtf(x) __builtin_sqrtf(x)
#define clr_floorf(x) __builtin_floorf(x)
#define clr_fabsf(x) __builtin_fabsf(x)
CLR_UNARY(clr_sqrt, float, clr_sqrtf)
CLR_UNARY(clr_floor, float, clr_floorf)
CLR_UNARY(clr_fabs, float, clr_fabsf)
CLR_FMA(float, __builtin_fmaf)
CLR_MINMAX(float)
CLR_FCLAMP(float)
CLR_ISFINITE(float, int)
CLR_SELECT(float, int)
CLR_SELECT(int, int)
CLR_IMINMAX(int)
CLR_ANY(int)
#if defined(cl_khr_fp64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
CLR_UNARY(clr_sqrt, double, __builtin_sqrt)
CLR_UNARY(clr_floor, double, __builtin_floor)
CLR_UNARY(clr_fabs, double, __builtin_fabs)
CLR_FMA(double, __builtin_fma)
CLR_MINMAX(double)
CLR_FCLAMP(double)
CLR_ISFINITE(double, long)
CLR_SELECT(double, long)
CLR_SELECT(long, long)
CLR_ANY(long)
#endif

/* vloadN / vstoreN element by element (LLVM merges them into one vector access), for
 * every address space; convert_<type>N by __builtin_convertvector (round to nearest into
 * reals, towards zero into integers, as convert_ without _rte / _sat); the kernels name them
 * through CLR_BI when they paste the width on. */
#define CLR_E2(p) (p)[0], (p)[1]
#define CLR_E4(p) CLR_E2(p), (p)[2], (p)[3]
#define CLR_E8(p) CLR_E4(p), (p)[4], (p)[5], (p)[6], (p)[7]
#define CLR_E16(p) CLR_E8(p), (p)[8], (p)[9], (p)[10], (p)[11], (p)[12], (p)[13], (p)[14], (p)[15]
#define CLR_S2(v, p) (p)[0] = (v).s0; (p)[1] = (v).s1;
#define CLR_S4(v, p) CLR_S2(v, p) (p)[2] = (v).s2; (p)[3] = (v).s3;
#define CLR_S8(v, p) CLR_S4(v, p) (p)[4] = (v).s4; (p)[5] = (v).s5; (p)[6] = (v).s6; (p)[7] = (v).s7;
#define CLR_S16(v, p) CLR_S8(v, p) (p)[8] = (v).s8; (p)[9] = (v).s9; (p)[10] = (v).sa; (p)[11] = (v).sb; \
    (p)[12] = (v).sc; (p)[13] = (v).sd; (p)[14] = (v).se; (p)[15] = (v).sf;
#define CLR_VLOAD_AS(T, N, AS) CLR_OVL T##N clr_vload##N(size_t o, const AS T *p) { p += o * N; \
    return (T##N)(CLR_E##N(p)); }
#define CLR_VSTORE_AS(T, N, AS) CLR_OVL void clr_vstore##N(T##N v, size_t o, AS T *p) { p += o * N; CLR_S##N(v, p) }
#define CLR_VLS_N(T, N) CLR_VLOAD_AS(T, N, global) CLR_VLOAD_AS(T, N, private) CLR_VLOAD_AS(T, N, local) \
    CLR_VLOAD_AS(T, N, constant) CLR_VSTORE_AS(T, N, global) CLR_VSTORE_AS(T, N, private) CLR_VSTORE_AS(T, N, local)
#define CLR_VLS(T) CLR_VLS_N(T, 4) CLR_VLS_N(T, 8) CLR_VLS_N(T, 16)
#define CLR_CONV_N(T, S, N) CLR_OVL T##N clr_convert_##T##N(S##N x) { return __builtin_convertvector(x, T##N); }
#define CLR_CONV(T, S) CLR_CONV_N(T, S, 4) CLR_CONV_N(T, S, 8) CLR_CONV_N(T, S, 16)
CLR_VLS(float)
CLR_VLS(int)
CLR_CONV(float, int)
CLR_CONV(int, int)
CLR_CONV(int, float)
#if defined(cl_khr_fp64)
CLR_VLS(double)
CLR_VLS(long)
CLR_CONV(double, int)
CLR_CONV(double, float)
CLR_CONV(float, double)
CLR_CONV(int, double)
CLR_CONV(int, long)
CLR_CONV(long, int)
CLR_CONV(long, long)
#endif

#undef sqrt
#define sqrt(x) clr_sqrt(x)
#undef floor
#define floor(x) clr_floor(x)
#undef fabs
#define fabs(x) clr_fabs(x)
#undef fma
#define fma(a, b, c) clr_fma(a, b, c)
#undef fmax
#define fmax(a, b) clr_fmax(a, b)
#undef fmin
#define fmin(a, b) clr_fmin(a, b)
#undef min
#define min(a, b) clr_min(a, b)
#undef max
#define max(a, b) clr_max(a, b)
#undef clamp
#define clamp(x, lo, hi) clr_clamp(x, lo, hi)
#undef isfinite
#define isfinite(x) clr_isfinite(x)
#undef select
#define select(a, b, m) clr_select(a, b, m)
#undef any
#define any(m) clr_any(m)
#undef all
#define all(m) clr_all(m)
#undef vload4
#define vload4 clr_vload4
#undef vload8
#define vload8 clr_vload8
#undef vload16
#define vload16 clr_vload16
#undef vstore4
#define vstore4 clr_vstore4
#undef vstore8
#define vstore8 clr_vstore8
#undef vstore16
#define vstore16 clr_vstore16
#undef convert_float4
#define convert_float4 clr_convert_float4
#undef convert_float8
#define convert_float8 clr_convert_float8
#undef convert_float16
#define convert_float16 clr_convert_float16
#undef convert_double4
#define convert_double4 clr_convert_double4
#undef convert_double8
#define convert_double8 clr_convert_double8
#undef convert_int4
#define convert_int4 clr_convert_int4
#undef convert_int8
#define convert_int8 clr_convert_int8
#undef convert_int16
#define convert_int16 clr_convert_int16
#undef convert_long4
#define convert_long4 clr_convert_long4
#undef convert_long8
#define convert_long8 clr_convert_long8

#endif /* CLR_INLINE_BUILTINS */
#endif /* CLR_BUILTINS_H */
