/* projective.h: a footprint's samples as polynomials in the sample's offset within the pixel
 * (docs/method.md, "The whole method", steps 3 and 4; docs/design.md "The footprint loop").
 *
 * Where every ray of a pixel meets the triangle's plane in front and the anisotropy clamp
 * leaves the footprint as it is (shade.cl footprint_average), the plane point of the sample at
 * pixel offset (ox, oy) is projective in s = (ox - 1/2, oy - 1/2): with D(s) = Dc + sx Dx + sy Dy
 * and w(s) = Ng.D(s), rho(s) = w(s) / w(centre) = 1 + sx rx + sy ry is affine, and so is
 *
 *   u(s) = rho(s) c(s) = c0 + sx (c0 rx + G.Jx) + sy (c0 ry + G.Jy)
 *
 * (c: the signed barycentrics, c0 at the centre Pc, G their gradients, J the footprint's
 * Jacobian, so that (P - Pc) rho = sx Jx + sy Jy).  Eq. (2)'s field is homogeneous of degree
 * two once its -c_i is written -c_i (c1 + c2 + c3):
 *
 *   n(c) = sum_i N_i c_i (2 c_i - 1) + 4 sum_ij M_ij c_i c_j,   n(u / rho) = n_h(u) / rho^2,
 *
 * n_h(u) = sum_i N_i u_i (2 u_i - rho) + 4 sum_ij M_ij u_i u_j, and rho > 0 (the rays hit), so
 * the sample's unit normal is n_h / |n_h|: a quadratic polynomial in s whose six vector
 * coefficients are set up once per pixel.  A sample then costs 15 multiply-adds for its
 * normal instead of the ray-plane intersection, three barycentric dot products and the
 * blend (about 60 operations).  Eq. (3)'s test is the sign of the affine u (rho > 0), and
 * where the whole pixel square lies at a margin inside the triangle it tests no sample.
 * Phong's linear field is degree one: n_h = sum_i N_i u_i.  Parallel views: rho = 1.
 */
#ifndef CLR_PROJECTIVE_H
#define CLR_PROJECTIVE_H
#include "common.h"
#include "barycentric.h"
#include "normals.h"
#include "footprint.h"

/* The barycentrics' affine numerators u = c0 + sx cx + sy cy (one vector per coefficient,
 * a component per vertex) and rho = 1 + sx rx + sy ry. */
typedef struct { vec3 c0, cx, cy; real_v rx, ry; } bary_projective;

inline vec3 bary_projective_at_s(bary_projective q, real sx, real sy)
{
    return v3_madd(v3_madd(q.c0, (real_v)(sx), q.cx), (real_v)(sy), q.cy);
}

/* The numerators of barycentrics b (affine about the footprint's centre Pc, bary_affine_at),
 * given the centre ray Dc, the Jacobian J and the camera (rx = Ng.Dx / Ng.Dc). */
inline bary_projective bary_projective_of(bary_affine b, vec3 Jx, vec3 Jy, vec3 Dc, vec3 Ng,
                                          global const real *cam)
{
    bary_projective q;
#ifdef PARALLEL
    q.rx = (real_v)(R(0.0));
    q.ry = (real_v)(R(0.0));
#else
    real_v inv = R(1.0) / v3_dot(Ng, Dc); /* |Ng.Dc| > 1e-6 |Dc| |Ng| (pixel_rays_hit) */
    q.rx = v3_dot(Ng, cam_vec(cam, CAM_DX)) * inv;
    q.ry = v3_dot(Ng, cam_vec(cam, CAM_DY)) * inv;
#endif
    q.c0 = b.c0;
    q.cx = v3_madd(v3(v3_dot(b.G1, Jx), v3_dot(b.G2, Jx), v3_dot(b.G3, Jx)), q.rx, b.c0);
    q.cy = v3_madd(v3(v3_dot(b.G1, Jy), v3_dot(b.G2, Jy), v3_dot(b.G3, Jy)), q.ry, b.c0);
    return q;
}

/* The same numerators for eq. (4)'s enlarged triangle: bary_enlarged is linear, and its
 * rows sum to one, so it maps each coefficient and keeps rho. */
inline bary_projective bary_projective_enlarged(bary_projective q)
{
    q.c0 = bary_enlarged(q.c0);
    q.cx = bary_enlarged(q.cx);
    q.cy = bary_enlarged(q.cy);
    return q;
}

/* Whether u >= margin holds on the whole pixel square (|sx|, |sy| <= 1/2) in every component:
 * the minimum of an affine function on a square is at a corner. */
inline mask_v bary_projective_inside(bary_projective q, real margin)
{
    vec3 lo = v3_sub(q.c0, v3_scale(v3_add(v3(fabs(q.cx.x), fabs(q.cx.y), fabs(q.cx.z)),
                                            v3(fabs(q.cy.x), fabs(q.cy.y), fabs(q.cy.z))), (real_v)(R(0.5))));
    return (lo.x >= (real_v)(margin)) && (lo.y >= (real_v)(margin)) && (lo.z >= (real_v)(margin));
}

/* n_h(s) = K0 + sx Kx + sy Ky + sx^2 Kxx + sx sy Kxy + sy^2 Kyy. */
typedef struct { vec3 K0, Kx, Ky, Kxx, Kxy, Kyy; } field_poly;

/* The coefficients of u_i (2 u_i - rho) (vertex term) and 4 u_i u_j (edge term), for one
 * vertex's numerator u_i = a + sx b + sy d, and a second's a2 + sx b2 + sy d2. */
typedef struct { real_v k0, kx, ky, kxx, kxy, kyy; } poly2;

inline poly2 vertex_term(real_v a, real_v b, real_v d, real_v rx, real_v ry)
{
    real_v a2 = R(2.0) * a - R(1.0), b2 = R(2.0) * b - rx, d2 = R(2.0) * d - ry;
    poly2 p;
    p.k0 = a * a2;
    p.kx = a * b2 + b * a2;
    p.ky = a * d2 + d * a2;
    p.kxx = b * b2;
    p.kxy = b * d2 + d * b2;
    p.kyy = d * d2;
    return p;
}

inline poly2 edge_term(real_v a, real_v b, real_v d, real_v e, real_v f, real_v g)
{
    poly2 p;
    p.k0 = R(4.0) * a * e;
    p.kx = R(4.0) * (a * f + b * e);
    p.ky = R(4.0) * (a * g + d * e);
    p.kxx = R(4.0) * b * f;
    p.kxy = R(4.0) * (b * g + d * f);
    p.kyy = R(4.0) * d * g;
    return p;
}

inline void field_poly_add(field_poly *F, poly2 p, vec3 N)
{
    F->K0 = v3_madd(F->K0, p.k0, N);
    F->Kx = v3_madd(F->Kx, p.kx, N);
    F->Ky = v3_madd(F->Ky, p.ky, N);
    F->Kxx = v3_madd(F->Kxx, p.kxx, N);
    F->Kxy = v3_madd(F->Kxy, p.kxy, N);
    F->Kyy = v3_madd(F->Kyy, p.kyy, N);
}

/* The build's field (NORMALS_QUADRATIC: eq. (2) through N1..N3 and the midpoints M; else
 * Phong's linear blend) at the numerators q, as a polynomial in s. */
inline field_poly field_poly_of(bary_projective q, vec3 N1, vec3 N2, vec3 N3, edge_midpoints M)
{
    field_poly F;
    vec3 zero = v3_splat(R(0.0), R(0.0), R(0.0));
    F.K0 = zero; F.Kx = zero; F.Ky = zero; F.Kxx = zero; F.Kxy = zero; F.Kyy = zero;
#ifdef NORMALS_QUADRATIC
    field_poly_add(&F, vertex_term(q.c0.x, q.cx.x, q.cy.x, q.rx, q.ry), N1);
    field_poly_add(&F, vertex_term(q.c0.y, q.cx.y, q.cy.y, q.rx, q.ry), N2);
    field_poly_add(&F, vertex_term(q.c0.z, q.cx.z, q.cy.z, q.rx, q.ry), N3);
    field_poly_add(&F, edge_term(q.c0.x, q.cx.x, q.cy.x, q.c0.y, q.cx.y, q.cy.y), M.M12);
    field_poly_add(&F, edge_term(q.c0.y, q.cx.y, q.cy.y, q.c0.z, q.cx.z, q.cy.z), M.M23);
    field_poly_add(&F, edge_term(q.c0.z, q.cx.z, q.cy.z, q.c0.x, q.cx.x, q.cy.x), M.M31);
    /* the constant term summed as normals.h normal_quadratic_at_s sums the blend: the pixel
     * centre's sample (s = 0) is then the one-sample mode's normal bit for bit */
    F.K0 = normal_quadratic_blend(q.c0, N1, N2, N3, M);
#else
    F.K0 = v3_madd(v3_madd(v3_scale(N1, q.c0.x), q.c0.y, N2), q.c0.z, N3);
    F.Kx = v3_madd(v3_madd(v3_scale(N1, q.cx.x), q.cx.y, N2), q.cx.z, N3);
    F.Ky = v3_madd(v3_madd(v3_scale(N1, q.cy.x), q.cy.y, N2), q.cy.z, N3);
#endif
    return F;
}

/* n_h at sample offset s (sx, sy: the pixel offset less 1/2), not normalised. */
CLR_INLINE_HOT
inline vec3 field_poly_at(field_poly F, real sx, real sy)
{
    vec3 n = v3_madd(v3_madd(F.K0, (real_v)(sx), F.Kx), (real_v)(sy), F.Ky);
#ifdef NORMALS_QUADRATIC
    n = v3_madd(v3_madd(v3_madd(n, (real_v)(sx * sx), F.Kxx), (real_v)(sx * sy), F.Kxy), (real_v)(sy * sy), F.Kyy);
#endif
    return n;
}

#endif /* CLR_PROJECTIVE_H */
