/* neighbours.h: the `edges = "neighbours"` policy (clrender/neighbours.py).  A footprint
 * sample the pixel's triangle does not contain is shaded on the triangle its ray lands on:
 * the nearest watertight hit among the candidates (the distinct ids of the pixel's 3 x 3
 * neighbourhood in the one-sample visibility buffer and their edge neighbours), else the
 * triangle a walk across the edge adjacency reaches (from the candidate nearest to holding
 * the ray, never straight back across the edge it came over), else background where the
 * neighbourhood holds background, else today's rule (the centre triangle's field, eq. (3)
 * against the enlarged triangle).  The projection tests (*_lanes) run in SIMD lanes over a
 * pixel's samples (its candidate set is the lanes' common one), and so do the ray tests of the
 * samples they do not decide (nearest_cover_lanes); the walk and the ray tests it needs are
 * scalar code (VW == 1), for the few samples no covering candidate holds.  clrender/reference.py's render_neighbours is its float64
 * twin. */
#ifndef CLR_NEIGHBOURS_H
#define CLR_NEIGHBOURS_H
#include "common.h"
#include "footprint.h"

#define NB_MAX_CANDIDATES 36 /* 9 ids and 3 edge neighbours each */
#define NB_BOUNDARY (-1)     /* clrender/adjacency.py: an edge of one triangle */

/* What resolving one sample found. */
#define NB_NOTHING 0
#define NB_HIT 1
#define NB_BACKGROUND 2

/* counters per listed pixel (clrender/neighbours.py STAT_NAMES) */
#define NB_STAT_TESTED 0    /* samples resolved by rays: not contained, or another id around */
#define NB_STAT_OFF_CENTRE 1 /* of those, shaded on another triangle */
#define NB_STAT_WALKED 2    /* resolved by the walk */
#define NB_STAT_BACKGROUND 3 /* background samples */
#define NB_STAT_FALLBACK 4  /* today's rule */
#define NB_STATS 5

/* The projection record of a triangle (clrender/layout.py PROJECTION), nb_project's output:
 * its window-space bounding box, its three edge lines (unit normals pointing inside,
 * e(x, y) = nx x + ny y - d, the distance in pixels from the line; zero with d = -INFINITY
 * where the projection is too thin for f32 to know its orientation), the largest window
 * coordinate magnitude of its corners, and whether all corners lie in front of the eye. */
#define NBP_STRIDE 16
#define NBP_BOX 0
#define NBP_EDGES 4
#define NBP_MAG 13
#define NBP_VALID 14
#define NB_MARGIN R(1e-5) /* of the coordinates' magnitude: the projection's rounding */

/* Whether triangle `id`'s projection may meet the window box (xc, yc) +- reach: false only
 * where it is valid and its bounding box, or one of its edge lines, lies apart from the box
 * by more than the margin (then no ray of the box hits it).  Scalar, any VW.  m0: the
 * box's part of the margin, 1 + |xc| + |yc|. */
inline bool proj_may_cover_at(global const real *proj, int id, real xc, real yc, real reach, real m0)
{
    global const real *p = proj + NBP_STRIDE * id;
    if (p[NBP_VALID] == R(0.0)) return true;
    real m = NB_MARGIN * (m0 + p[NBP_MAG]);
    real r = reach + m;
    if (p[NBP_BOX + 1] < xc - r || p[NBP_BOX] > xc + r || p[NBP_BOX + 3] < yc - r || p[NBP_BOX + 2] > yc + r)
        return false;
    for (int k = 0; k < 3; ++k) {
        real nx = p[NBP_EDGES + 3 * k], ny = p[NBP_EDGES + 3 * k + 1], d = p[NBP_EDGES + 3 * k + 2];
        if (nx * xc + ny * yc - d + reach * (fabs(nx) + fabs(ny)) < -m) return false;
    }
    return true;
}

inline bool proj_may_cover(global const real *proj, int id, real xc, real yc, real reach)
{
    return proj_may_cover_at(proj, id, xc, yc, reach, R(1.0) + fabs(xc) + fabs(yc));
}

/* Whether window point (x, y) lies inside triangle id's projection by more than the margin m:
 * a valid record whose three edge lines are all kept. */
inline bool proj_inside(global const real *proj, int id, real x, real y, real m)
{
    global const real *p = proj + NBP_STRIDE * id;
    if (p[NBP_VALID] == R(0.0)) return false;
    for (int k = 0; k < 3; ++k) {
        real nx = p[NBP_EDGES + 3 * k], ny = p[NBP_EDGES + 3 * k + 1], d = p[NBP_EDGES + 3 * k + 2];
        if (d == -INFINITY || !(nx * x + ny * y - d > m)) return false;
    }
    return true;
}

/* Whether window point (x, y) lies outside triangle id's projection by more than the margin m
 * (proj_may_cover's test for a box of no extent). */
inline bool proj_outside(global const real *proj, int id, real x, real y, real m)
{
    global const real *p = proj + NBP_STRIDE * id;
    if (p[NBP_VALID] == R(0.0)) return false;
    if (p[NBP_BOX + 1] < x - m || p[NBP_BOX] > x + m || p[NBP_BOX + 3] < y - m || p[NBP_BOX + 2] > y + m)
        return true;
    for (int k = 0; k < 3; ++k) {
        real nx = p[NBP_EDGES + 3 * k], ny = p[NBP_EDGES + 3 * k + 1], d = p[NBP_EDGES + 3 * k + 2];
        if (nx * x + ny * y - d < -m) return true;
    }
    return false;
}

/* The one covering candidate the ray through window point (x, y) provably meets (-1 none
 * known): inside its projection and outside every other's, by margins of NB_MARGIN (1 + |x|
 * + |y| + mag) (each record's mag).  Then the nearest watertight hit among them is its, and
 * the hit point is the ray's point on its plane: no ray tests needed. */
inline int only_cover(global const real *proj, const int *cover, int n, real x, real y)
{
    real m0 = NB_MARGIN * (R(1.0) + fabs(x) + fabs(y));
    int found = -1;
    for (int i = 0; i < n; ++i) {
        real m = m0 + NB_MARGIN * proj[NBP_STRIDE * cover[i] + NBP_MAG];
        if (found < 0 && proj_inside(proj, cover[i], x, y, m))
            found = cover[i];
        else if (!proj_outside(proj, cover[i], x, y, m))
            return -1;
    }
    return found;
}

inline int add_candidate(int *cand, int n, int id)
{
    for (int i = 0; i < n; ++i)
        if (cand[i] == id) return n;
    cand[n] = id;
    return n + 1;
}

/* The candidate set of halo pixel (vrow, vcol): the distinct ids of its 3 x 3
 * neighbourhood inside the image (in row-major order), then their edge neighbours
 * (in the same order, edges 0 1 2).  *bg_near where the neighbourhood holds background
 * or leaves the image (unknown there: a silhouette may lie beyond the image's edge);
 * *uniform where every pixel of it inside the image sees one triangle. */
inline int neighbourhood_candidates(global const int *vis, global const int *adj, int vrow, int vcol,
                                    int hW, int hH, int *cand, int *bg_near, int *uniform)
{
    int n = 0, bg = 0;
    *bg_near = 0;
    for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
            int r = vrow + dr, c = vcol + dc;
            if (r < 0 || r >= hH || c < 0 || c >= hW) { *bg_near = 1; continue; } /* outside the image */
            int id = vis[r * hW + c];
            if (id < 0) bg = 1;
            else n = add_candidate(cand, n, id);
        }
    *bg_near |= bg;
    *uniform = n == 1 && !bg;
    int n9 = n;
    for (int i = 0; i < n9; ++i)
        for (int e = 0; e < 3; ++e) {
            int nb = adj[3 * cand[i] + e];
            if (nb >= 0) n = add_candidate(cand, n, nb);
        }
    return n;
}

/* The candidates whose projection may meet the pixel's footprint box (proj_may_cover),
 * into cover (their order kept); returns how many.  Exact: every other candidate's rays
 * all miss, so the nearest hit among them is the nearest among all (the walk's start
 * still weighs every candidate). */
inline int covering(global const real *proj, const int *cand, int n, real px, real py, real reach, int *cover)
{
    int nk = 0;
    for (int i = 0; i < n; ++i)
        if (proj_may_cover(proj, cand[i], px + R(0.5), py + R(0.5), reach))
            cover[nk++] = cand[i];
    return nk;
}


/* The ids a candidate walk has seen (at most NB_MAX_CANDIDATES = 36, slots past the count -2,
 * no triangle's id) in three int16 registers: "seen before?" is three compares and one test,
 * where a scan of an id array exits at a point the branch predictor cannot learn, and stores into
 * a private array reloaded as a vector would stall on store forwarding (perf:
 * neighbourhood_cover 13 % of a neighbours x16 frame at 1024 x 1024, its scans' branches). */
typedef struct { int16 a, b, c; } id_set;
#define ID_SET_LANES ((int16)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))

inline id_set id_set_empty(void)
{
    id_set s = {(int16)(-2), (int16)(-2), (int16)(-2)};
    return s;
}

inline bool id_set_holds(id_set s, int id)
{
    int16 hit = (s.a == (int16)(id)) | (s.b == (int16)(id)) | (s.c == (int16)(id));
#if defined(CLR_MASK_REDUCE) && !defined(CLR_BUILTIN_ANY)
    return CLR_REDUCED_ANY(hit);
#else
    return any(hit);
#endif
}

/* s with slot `at` (< 48) set to id. */
inline id_set id_set_put(id_set s, int at, int id)
{
    s.a = select(s.a, (int16)(id), ID_SET_LANES == (int16)(at));
    s.b = select(s.b, (int16)(id), ID_SET_LANES + 16 == (int16)(at));
    s.c = select(s.c, (int16)(id), ID_SET_LANES + 32 == (int16)(at));
    return s;
}

/* covering(neighbourhood_candidates(...)) without the whole candidate set, which pass 2a does
 * not need: the same ids in the same order.  Each distinct id is tested once (seen): a
 * neighbour that does not cover is dropped at its first appearance, and the test would drop
 * it again at every later one.  *uniform as neighbourhood_candidates. */
inline int neighbourhood_cover(global const int *vis, global const int *adj, global const real *proj, int vrow,
                               int vcol, int hW, int hH, real px, real py, real reach, int *cover, int *uniform)
{
    int ids[9], n9 = 0, bg = 0; /* the distinct ids in row-major order */
    id_set seen = id_set_empty();
    for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
            int r = vrow + dr, c = vcol + dc;
            if (r < 0 || r >= hH || c < 0 || c >= hW) continue;
            int id = vis[r * hW + c];
            if (id < 0) bg = 1;
            else if (!id_set_holds(seen, id)) {
                seen = id_set_put(seen, n9, id);
                ids[n9++] = id;
            }
        }
    *uniform = n9 == 1 && !bg;
    real xc = px + R(0.5), yc = py + R(0.5), m0 = R(1.0) + fabs(xc) + fabs(yc);
    int nk = 0, ns = n9;
    for (int i = 0; i < n9; ++i)
        if (proj_may_cover_at(proj, ids[i], xc, yc, reach, m0)) cover[nk++] = ids[i];
    for (int i = 0; i < n9; ++i)
        for (int e = 0; e < 3; ++e) {
            int nb = adj[3 * ids[i] + e];
            if (nb < 0 || id_set_holds(seen, nb)) continue;
            seen = id_set_put(seen, ns++, nb);
            if (proj_may_cover_at(proj, nb, xc, yc, reach, m0)) cover[nk++] = nb;
        }
    return nk;
}

/* Whether the pixel at halo (vrow, vcol) with centre triangle id0 (-1: background) is alone:
 * id0 (where >= 0) may cover its footprint's box and no other candidate (the 3 x 3 ids and
 * their edge neighbours) may.  Each distinct id is tested once.  Pass 1's listing test, pass
 * 2's contained-sample rule. */
inline bool nb_alone(global const int *vis, global const int *adj, global const real *proj, int id0, int vrow,
                     int vcol, int hW, int hH, real xc, real yc, real reach)
{
    real m0 = R(1.0) + fabs(xc) + fabs(yc);
    if (id0 >= 0 && !proj_may_cover_at(proj, id0, xc, yc, reach, m0)) return false;
    int ids[9], n9 = 0;
    id_set seen = id_set_empty();
    for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
            int r = vrow + dr, c = vcol + dc;
            if (r < 0 || r >= hH || c < 0 || c >= hW) continue;
            int id = vis[r * hW + c];
            if (id >= 0 && !id_set_holds(seen, id)) {
                seen = id_set_put(seen, n9, id);
                ids[n9++] = id;
            }
        }
    for (int i = 0; i < n9; ++i)
        if (ids[i] != id0 && proj_may_cover_at(proj, ids[i], xc, yc, reach, m0)) return false;
    int ns = n9;
    for (int i = 0; i < n9; ++i)
        for (int e = 0; e < 3; ++e) {
            int nb = adj[3 * ids[i] + e];
            if (nb < 0 || nb == id0 || id_set_holds(seen, nb)) continue;
            seen = id_set_put(seen, ns++, nb);
            if (proj_may_cover_at(proj, nb, xc, yc, reach, m0)) return false;
        }
    return true;
}

/* The mask as ints (0 / -1), whatever the mask's width. */
#if VW == 1
#define MASK_INT(m) ((int)((m) != 0))
#else
#define MASK_INT(m) CLR_CAT(CLR_BI(convert_int), VW)(m)
#endif
#define MASK_FALSE ((real_v)(R(0.0)) != (real_v)(R(0.0)))

/* How many lanes of m are set: one reduction in registers where clang has it (perf: the
 * lanes' round trip through memory, a store and 16 dependent loads and adds, was 6 % of pass
 * 2a at 1024 x 1024), else lane by lane. */
inline int lane_count(mask_v m)
{
#if VW == 1
    return m != 0;
#elif defined(CLR_REDUCED_COUNT) && !defined(CLR_BUILTIN_ANY)
    return CLR_REDUCED_COUNT(MASK_INT(m));
#else
    int r[VW];
    CLR_CAT(CLR_BI(vstore), VW)(MASK_INT(m), 0, r);
    int n = 0;
    for (int l = 0; l < VW; ++l) n += r[l] != 0;
    return n;
#endif
}

/* b where m, else a: int lanes under a real mask. */
inline int_v sel_int(int_v a, int_v b, mask_v m)
{
#if VW == 1
    return m ? b : a;
#else
    return select(a, b, MASK_INT(m));
#endif
}

/* proj_inside (*in) and proj_outside (*out) of one record for the window points (x, y) of
 * the lanes at once: each edge line's distance is evaluated once for both. */
inline void proj_side_lanes(global const real *proj, int id, real_v x, real_v y, real_v m, mask_v *in, mask_v *out)
{
    global const real *p = proj + NBP_STRIDE * id;
    if (p[NBP_VALID] == R(0.0)) {
        *in = *out = MASK_FALSE;
        return;
    }
    mask_v inside = MASK_TRUE;
    mask_v outside = (p[NBP_BOX + 1] < x - m) || (p[NBP_BOX] > x + m) || (p[NBP_BOX + 3] < y - m) || (p[NBP_BOX + 2] > y + m);
    bool oriented = true;
    for (int k = 0; k < 3; ++k) {
        real nx = p[NBP_EDGES + 3 * k], ny = p[NBP_EDGES + 3 * k + 1], d = p[NBP_EDGES + 3 * k + 2];
        real_v e = nx * x + ny * y - d;
        oriented = oriented && d != -INFINITY;
        inside = inside && (e > m);
        outside = outside || (e < -m);
    }
    *in = oriented ? inside : MASK_FALSE;
    *out = outside;
}

/* only_cover for the window points (x, y) of the lanes: per lane the one covering candidate
 * its ray provably meets, -1 none known (the same tests, in the same order). */
inline int_v only_cover_lanes(global const real *proj, const int *cover, int n, real_v x, real_v y)
{
    real_v m0 = NB_MARGIN * (R(1.0) + fabs(x) + fabs(y));
    int_v found = (int_v)(-1);
    mask_v failed = MASK_FALSE;
    for (int i = 0; i < n; ++i) {
        real_v m = m0 + NB_MARGIN * proj[NBP_STRIDE * cover[i] + NBP_MAG];
        mask_v in, out;
        proj_side_lanes(proj, cover[i], x, y, m, &in, &out);
        mask_v take = TO_MASK_V(found < (int_v)(0)) && in;
        found = sel_int(found, (int_v)(cover[i]), take);
        failed = failed || (!take && !out);
    }
    return sel_int(found, (int_v)(-1), failed);
}

/* Component k (0 x, 1 y, 2 z; the same for every lane) of the lanes' vectors. */
inline real_v v3_lane_comp(vec3 v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); }

/* Corner k (TRI_A, TRI_B, TRI_C) of triangle id, the same in every lane. */
inline vec3 triangle_corner(global const real *tris, int id, int k)
{
    global const real *p = tris + TRI_STRIDE * id + k;
    return v3((real_v)(p[0]), (real_v)(p[1]), (real_v)(p[2]));
}

/* Watertight ray/triangle intersection (ray_hits_triangle, below) for the lanes' rays against one
 * triangle, for rays that share the dominant axis kz and the sign of its component (neg): the same
 * operations in each lane; *t_out is written whether or not a lane hits. */
inline mask_v ray_hits_triangle_lanes(vec3 O, vec3 D, vec3 A, vec3 B, vec3 C, int kz, bool neg, real_v *t_out)
{
    int kx = kz == 2 ? 0 : kz + 1, ky = kx == 2 ? 0 : kx + 1;
    if (neg) { int s = kx; kx = ky; ky = s; }
    real_v dz = v3_lane_comp(D, kz);
    real_v Sx = v3_lane_comp(D, kx) / dz, Sy = v3_lane_comp(D, ky) / dz, Sz = R(1.0) / dz;
    vec3 a = v3_sub(A, O), b = v3_sub(B, O), c = v3_sub(C, O);
    real_v Az = v3_lane_comp(a, kz), Bz = v3_lane_comp(b, kz), Cz = v3_lane_comp(c, kz);
    real_v Ax = v3_lane_comp(a, kx) - Sx * Az, Ay = v3_lane_comp(a, ky) - Sy * Az;
    real_v Bx = v3_lane_comp(b, kx) - Sx * Bz, By = v3_lane_comp(b, ky) - Sy * Bz;
    real_v Cx = v3_lane_comp(c, kx) - Sx * Cz, Cy = v3_lane_comp(c, ky) - Sy * Cz;
    real_v U = Cx * By - Cy * Bx, V = Ax * Cy - Ay * Cx, W = Bx * Ay - By * Ax;
    real_v zero = (real_v)(R(0.0));
    mask_v mixed = ((U < zero) || (V < zero) || (W < zero)) && ((U > zero) || (V > zero) || (W > zero));
    real_v det = U + V + W;
    real_v T = Sz * (U * Az + V * Bz + W * Cz);
    real_v t = T / det;
    *t_out = t;
    return !mixed && (det != zero) && (t > zero) && isfinite(t);
}

/* For the lanes of m, the nearest watertight hit of each lane's ray (through window point
 * (x, y)) among the covering candidates whose projection does not lie outside the point
 * (near_candidates' set, pass 2b's first test): its id (-1: none, or not tested), *t_best.
 * Tested only where every lane of m shares the rays' dominant axis and its sign (the frame
 * ray_hits_triangle shears into); ties go to the lower id. */
inline int_v nearest_cover_lanes(global const real *tris, global const real *proj, const int *cover, int n,
                                 real_v x, real_v y, vec3 O, vec3 D, mask_v m, real_v *t_best)
{
    real_v ax = fabs(D.x), ay = fabs(D.y), az = fabs(D.z);
    mask_v k0 = (ax > ay) && (ax > az), k1 = !(ax > ay) && (ay > az);
    int kz = ALL(!m || k0) ? 0 : (ALL(!m || k1) ? 1 : (ALL(!m || (!k0 && !k1)) ? 2 : -1));
    int_v best = (int_v)(-1);
    real_v tb = (real_v)(INFINITY);
    *t_best = tb;
    if (kz < 0) return best;
    real_v dz = v3_lane_comp(D, kz);
    mask_v negative = dz < (real_v)(R(0.0));
    bool neg = ALL(!m || negative);
    if (!neg && !ALL(!m || !negative)) return best;
    real_v m0 = NB_MARGIN * (R(1.0) + fabs(x) + fabs(y));
    for (int i = 0; i < n; ++i) {
        int id = cover[i];
        mask_v in, out;
        proj_side_lanes(proj, id, x, y, m0 + NB_MARGIN * proj[NBP_STRIDE * id + NBP_MAG], &in, &out);
        mask_v near = m && !out;
        if (!ANY(near)) continue;
        real_v t;
        mask_v hit = near && ray_hits_triangle_lanes(O, D, triangle_corner(tris, id, TRI_A),
                                                     triangle_corner(tris, id, TRI_B),
                                                     triangle_corner(tris, id, TRI_C), kz, neg, &t);
        mask_v take = hit && ((t < tb) || ((t == tb) && TO_MASK_V((int_v)(id) < best)));
        tb = SEL(tb, t, take);
        best = sel_int(best, (int_v)(id), take);
    }
    *t_best = tb;
    return best;
}

#if VW == 1
inline real v3_comp(vec3 v, int k) { return k == 0 ? v.x : (k == 1 ? v.y : v.z); }

/* Watertight ray/triangle intersection (Woop, Benthin and Wald 2013): edge functions
 * in a frame sheared so the ray is the z axis, so a ray through a shared edge or
 * vertex meets at least one of the triangles there (no gap for samples to leak
 * through); two-sided; t > 0 along D. */
inline int ray_hits_triangle(vec3 O, vec3 D, vec3 A, vec3 B, vec3 C, real *t_out)
{
    real ax = fabs(D.x), ay = fabs(D.y), az = fabs(D.z);
    int kz = (ax > ay) ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2);
    /* one lane: the lanes' test is this ray's, in the frame of its own dominant axis */
    return ray_hits_triangle_lanes(O, D, A, B, C, kz, v3_comp(D, kz) < R(0.0), t_out);
}

/* The plane data of triangle `id`: corners and unit normal. */
inline void triangle_plane(global const real *tris, int id, vec3 *A, vec3 *B, vec3 *C, vec3 *Ng)
{
    *A = gather_vec3(tris, id, TRI_STRIDE, TRI_A);
    *B = gather_vec3(tris, id, TRI_STRIDE, TRI_B);
    *C = gather_vec3(tris, id, TRI_STRIDE, TRI_C);
    *Ng = gather_vec3(tris, id, TRI_STRIDE, TRI_NG);
}

/* Window coordinates (x, y) of point P, the inverse of ray_origin / ray_direction;
 * false where P is not in front of the eye (perspective), where no bound holds. */
inline bool window_of(global const real *cam, vec3 P, real *x, real *y)
{
    vec3 DX = cam_vec(cam, CAM_DX), DY = cam_vec(cam, CAM_DY), D0 = cam_vec(cam, CAM_D0);
#ifdef PARALLEL
    vec3 OX = cam_vec(cam, CAM_OX), OY = cam_vec(cam, CAM_OY);
    vec3 v = v3_sub(P, cam_vec(cam, CAM_O0));
    vec3 nx = v3_cross(OY, D0), ny = v3_cross(D0, OX);
    *x = v3_dot(v, nx) / v3_dot(OX, nx);
    *y = v3_dot(v, ny) / v3_dot(OY, ny);
    return isfinite(*x) && isfinite(*y);
#else
    vec3 v = v3_sub(P, cam_vec(cam, CAM_EYE)); /* v = s (D0 + x DX + y DY), s > 0 in front */
    vec3 nz = v3_cross(DX, DY);
    real w = v3_dot(v, nz), det = v3_dot(D0, nz);
    if (!(w * det > R(0.0))) return false;
    *x = v3_dot(v, v3_cross(DY, D0)) / w;
    *y = v3_dot(v, v3_cross(D0, DX)) / w;
    return isfinite(*x) && isfinite(*y);
#endif
}

/* The nearest watertight hit of ray (O, D) among the candidates: its id (-1 none),
 * t; exact ties go to the lower id. */
inline int nearest_candidate(global const real *tris, const int *cand, int n, vec3 O, vec3 D, real *t_best)
{
    int best = -1;
    real tb = INFINITY;
    for (int i = 0; i < n; ++i) {
        vec3 A, B, C, Ng;
        triangle_plane(tris, cand[i], &A, &B, &C, &Ng);
        real t;
        if (ray_hits_triangle(O, D, A, B, C, &t) && (t < tb || (t == tb && cand[i] < best))) {
            tb = t;
            best = cand[i];
        }
    }
    *t_best = tb;
    return best;
}

/* The walk's start (-1 none): the candidate nearest to holding the ray, the largest
 * smallest signed barycentric of the ray's point on its plane (the first of equal ones).
 * Not the nearest plane point: near a silhouette the planes are grazing, the nearest
 * plane point can lie beyond a fold of the surface, and a walk from there crosses the
 * fold edge back and forth. */
inline int walk_start(global const real *tris, const int *cand, int n, vec3 O, vec3 D)
{
    int best = -1;
    real sb = -INFINITY;
    for (int i = 0; i < n; ++i) {
        vec3 A, B, C, Ng;
        triangle_plane(tris, cand[i], &A, &B, &C, &Ng);
        mask_v ok;
        real t;
        vec3 P = ray_plane(O, D, A, Ng, &ok, &t);
        if (!ok) continue;
        vec3 c = bary_signed(P, A, B, C, Ng);
        real low = fmin(c.x, fmin(c.y, c.z));
        if (low > sb) {
            sb = low;
            best = cand[i];
        }
    }
    return best;
}

/* The edge the walk crosses out of a triangle whose point has signed barycentrics c:
 * the most negative one (the lowest index of equal ones) whose neighbour is not the
 * triangle it came from (-1 none: the ray passes a fold of the surface there, where
 * crossing back would only cross again). */
inline int walk_edge(vec3 c, int3 nb, int prev)
{
    real cc[3] = {c.x, c.y, c.z};
    int nn[3] = {nb.x, nb.y, nb.z};
    int k = -1;
    for (int e = 0; e < 3; ++e)
        if (cc[e] < R(0.0) && (nn[e] < 0 || nn[e] != prev) && (k < 0 || cc[e] < cc[k])) k = e;
    return k;
}

/* The walk: from triangle `id`, while the ray's point on its plane is outside it,
 * cross walk_edge's edge, at most max_walk times.  NB_HIT with *hit_id and *P where a
 * triangle holds the point, NB_BACKGROUND at a boundary edge, NB_NOTHING otherwise. */
inline int walk_adjacency(global const real *tris, global const int *adj, int id, vec3 O, vec3 D, int max_walk,
                          int *hit_id, vec3 *P)
{
    int prev = -1;
    for (int step = 0; id >= 0; ++step) {
        vec3 A, B, C, Ng;
        triangle_plane(tris, id, &A, &B, &C, &Ng);
        mask_v ok;
        real t;
        *P = ray_plane(O, D, A, Ng, &ok, &t);
        if (!ok) return NB_NOTHING;
        vec3 c = bary_signed(*P, A, B, C, Ng);
        if (inside_signed(c)) { *hit_id = id; return NB_HIT; }
        if (step == max_walk) return NB_NOTHING;
        int k = walk_edge(c, vload3(id, adj), prev);
        if (k < 0) return NB_NOTHING;
        int nb = adj[3 * id + k];
        if (nb == NB_BOUNDARY) return NB_BACKGROUND;
        prev = id;
        id = nb;
    }
    return NB_NOTHING; /* a non-manifold edge */
}

/* What pass 2b knows of a listed pixel: where it is (halo row, column), the candidates whose
 * projection may meet its footprint (cover), and, gathered only for a walk, the whole candidate
 * set (the 3 x 3 ids and their edge neighbours; n_cand < 0 until then) and bg_near. */
typedef struct {
    int vrow, vcol, hW, hH, id0, n_cand, n_cover, bg_near;
    int cand[NB_MAX_CANDIDATES], cover[NB_MAX_CANDIDATES];
} nb_pixel;

inline void nb_candidates(nb_pixel *q, global const int *vis, global const int *adj)
{
    if (q->n_cand >= 0) return;
    int uniform;
    q->n_cand = neighbourhood_candidates(vis, adj, q->vrow, q->vcol, q->hW, q->hH, q->cand, &q->bg_near, &uniform);
}

/* The covering candidates whose projection window point (x, y) does not lie outside of by
 * only_cover's margins (proj_outside), into near: the others' rays all miss (the proof
 * only_cover rests on), so the nearest hit among near is the nearest among all. */
inline int near_candidates(global const real *proj, const int *cover, int n, real x, real y, int *near)
{
    real m0 = NB_MARGIN * (R(1.0) + fabs(x) + fabs(y));
    int nk = 0;
    for (int i = 0; i < n; ++i)
        if (!proj_outside(proj, cover[i], x, y, m0 + NB_MARGIN * proj[NBP_STRIDE * cover[i] + NBP_MAG]))
            near[nk++] = cover[i];
    return nk;
}

/* One sample's ray, through window point (x, y), resolved: the nearest watertight hit among
 * the candidates that may cover it, else the walk from the whole set's best start.  NB_HIT
 * (*hit_id, the point *P on it), NB_BACKGROUND or NB_NOTHING (then q's candidates are
 * gathered); *walked where the walk found it. */
inline int resolve_sample(global const real *tris, global const int *vis, global const int *adj,
                          global const real *proj, nb_pixel *q, real x, real y, vec3 O, vec3 D, int max_walk,
                          int *hit_id, vec3 *P, int *walked)
{
    real t;
    *walked = 0;
    int near[NB_MAX_CANDIDATES];
    int best = nearest_candidate(tris, near, near_candidates(proj, q->cover, q->n_cover, x, y, near), O, D, &t);
    if (best >= 0) {
        *hit_id = best;
        *P = v3_madd(O, t, D);
        return NB_HIT;
    }
    nb_candidates(q, vis, adj);
    int start = walk_start(tris, q->cand, q->n_cand, O, D);
    if (start < 0) return NB_NOTHING;
    int r = walk_adjacency(tris, adj, start, O, D, max_walk, hit_id, P);
    *walked = r == NB_HIT;
    return r;
}
#endif /* VW == 1 */

#endif /* CLR_NEIGHBOURS_H */
