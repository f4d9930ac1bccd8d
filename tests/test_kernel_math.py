"""The shared device-math headers (kernels/*.h) against clrender/oracle/.

Every function the shading kernel uses is run through kernels/mathtest.cl
(clrender/mathtest.py) on fixed hard cases and on random triangles, normals,
rays and footprints (hypothesis, few examples of many rows each), in float32
and float64, on every OpenCL device, and compared with the float64 reference.
Inputs are rounded to the kernel's precision first, so the comparison measures
the kernel's arithmetic, not the rounding of its inputs.  Tolerances: float32
within 1e-5 (relative to the quantity's scale); the exceptions are stated
where they are measured properties of a formula (side-length barycentrics,
x^n at large n).
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from clrender import oracle as ref
from clrender.camera import ray_camera
from clrender.lights import pack_lights
from clrender.mathtest import MathKernels
from clrender.mesh import Mesh
from clrender.scene import Camera, Light, Scene, SceneObject
from conftest import assert_finite

SETTINGS = settings(max_examples=12, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
ROWS = 48
EPS32 = 2.0 ** -24

def rounded(mk, *xs):
    """The inputs as the kernel sees them (rounded to its precision), in float64."""
    out = tuple(np.asarray(x, np.float64).astype(mk.dtype).astype(np.float64) for x in xs)
    return out if len(out) > 1 else out[0]


def tol(mk, f32=1e-5):
    return f32 if mk.precision == "float32" else 1e-12


def unit(x):
    x = np.asarray(x, float)
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


coords = st.floats(-10.0, 10.0, allow_nan=False, width=32)
weights = st.floats(-0.5, 1.0, allow_nan=False, width=32)
tri_arrays = arrays(np.float64, (ROWS, 3, 3), elements=coords)
weight_arrays = arrays(np.float64, (ROWS, 2), elements=weights)
normal_arrays = arrays(np.float64, (ROWS, 3, 3), elements=st.floats(-1.0, 1.0, allow_nan=False, width=32))


def fat_triangles(tris, w, min_shape=0.05):
    """Triangles with area / longest_edge^2 >= min_shape and longest edge >= 1e-2 (no float32
    underflow of squared lengths), points P = c1 A + c2 B + c3 C."""
    A, B, C = tris[:, 0], tris[:, 1], tris[:, 2]
    longest = np.max([np.linalg.norm(B - A, axis=1), np.linalg.norm(C - B, axis=1),
                      np.linalg.norm(A - C, axis=1)], axis=0)
    area = 0.5 * np.linalg.norm(np.cross(B - A, C - A), axis=1)
    keep = (area >= min_shape * longest ** 2) & (longest >= 1e-2)
    c = np.stack([1.0 - w[:, 0] - w[:, 1], w[:, 0], w[:, 1]], axis=1)
    P = c[:, 0:1] * A + c[:, 1:2] * B + c[:, 2:3] * C
    return A[keep], B[keep], C[keep], P[keep], c[keep]


def spread_normals(raw, max_angle_deg):
    """Three unit normals per row (each (k, 3)), each within max_angle/2 of +z, so any two are
    at most max_angle apart; raw (k, 3, 3) in [-1, 1] gives their tangent offsets."""
    tangent = raw[..., :2] / np.maximum(1.0, np.linalg.norm(raw[..., :2], axis=-1, keepdims=True))
    t = np.tan(np.radians(max_angle_deg) / 2.0)
    N = unit(np.concatenate([t * tangent, np.ones(raw.shape[:2] + (1,))], axis=-1))
    return N[:, 0], N[:, 1], N[:, 2]


# --------------------------------------------------------------------------
# barycentrics
# --------------------------------------------------------------------------
@pytest.mark.parametrize("kernel", ["bary_signed", "bary_affine_vertex"])
@SETTINGS
@given(tris=tri_arrays, w=weight_arrays)
def test_bary_signed_random(mk, kernel, tris, w):
    """The signed barycentrics at P (bary_signed), and supersample's affine form about vertex A
    (bary_affine_vertex, c(A) = (1, 0, 0) exactly), against the float64 ones, one tolerance."""
    A, B, C, P, _ = fat_triangles(*rounded(mk, tris, w))
    P = rounded(mk, P)
    got = getattr(mk, kernel)(P, A, B, C)
    assert_finite(got)
    np.testing.assert_allclose(got, ref.signed_barycentrics(P, A, B, C), rtol=0, atol=tol(mk))


@SETTINGS
@given(tris=tri_arrays, w=weight_arrays, eyes=tri_arrays)
def test_bary_along_ray_random(mk, tris, w, eyes):
    """Supersample's sample in perspective: t (ray_plane_t) and the barycentrics along the ray
    from the eye (bary_along_ray: c(O) + t (G.D), its terms per triangle) against the float64
    plane point's signed barycentrics, rays at least 3 degrees off the plane.  The bound is the
    problem's conditioning: a few float32 roundings of the eye-to-point distance over the
    triangle's smallest height (as a plane point O + t D computed in float32 carries)."""
    A, B, C, P, _ = fat_triangles(*rounded(mk, tris, w))
    n = len(A)
    O = 3.0 * eyes[:n, 0]
    D = (P - O) * (0.5 + np.abs(eyes[:n, 1, :1]) / 10.0)  # any length, as the camera's
    O, D = rounded(mk, O, D)
    Ng = unit(np.cross(B - A, C - A))
    keep = np.abs(np.sum(Ng * D, axis=1)) > 0.05 * np.linalg.norm(D, axis=1)
    keep &= np.linalg.norm(P - O, axis=1) > 1e-2
    A, B, C, O, D, Ng = A[keep], B[keep], C[keep], O[keep], D[keep], rounded(mk, Ng[keep])
    got = mk.bary_along_ray(O, D, A, B, C, Ng)
    assert_finite(got)
    t = np.sum(Ng * (A - O), axis=1) / np.sum(Ng * D, axis=1)
    want = ref.signed_barycentrics(O + t[:, None] * D, A, B, C)
    longest = np.max([np.linalg.norm(B - A, axis=1), np.linalg.norm(C - B, axis=1),
                      np.linalg.norm(A - C, axis=1)], axis=0)
    height = np.linalg.norm(np.cross(B - A, C - A), axis=1) / longest
    reach = np.linalg.norm(O - A, axis=1) + np.abs(t) * np.linalg.norm(D, axis=1)
    eps = EPS32 if mk.precision == "float32" else 2.0 ** -53
    bound = 16 * eps * reach / height  # measured: at most 4.7 (float32) and 7.4 (float64) eps reach / height
    assert np.all(np.abs(got[:, :3] - want) <= bound[:, None]), np.max(np.abs(got[:, :3] - want) / bound[:, None])
    cos = np.abs(np.sum(Ng * D, axis=1)) / np.linalg.norm(D, axis=1)  # t's conditioning: the ray's angle
    assert np.all(np.abs(got[:, 3] - t) * np.linalg.norm(D, axis=1) * cos <= 8 * eps * reach)


def test_bary_along_ray_misses(mk):
    """A ray parallel to the plane and one leaving it behind the eye: t = 0 and c the eye's own
    barycentrics (finite), as ray_plane gives; a ray from the triangle's centroid's far side
    hits it at (1/3, 1/3, 1/3)."""
    A, B, C = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    O = np.array([[0.2, 0.3, 2.0], [0.2, 0.3, 2.0], [1.0 / 3, 1.0 / 3, 5.0]])
    D = np.array([[1.0, 0.5, 0.0], [0.0, 0.1, 1.0], [0.0, 0.0, -2.5]])
    got = mk.bary_along_ray(O, D, A, B, C)
    assert_finite(got)
    assert np.all(got[:2, 3] == 0.0)
    np.testing.assert_allclose(got[:2, :3], ref.signed_barycentrics(O[:2], A, B, C), atol=tol(mk))
    np.testing.assert_allclose(got[2], [1.0 / 3, 1.0 / 3, 1.0 / 3, 2.0], atol=tol(mk))


def test_bary_signed_fixed(mk):
    A, B, C = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    P = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 0.5, 0], [0.25, 0.25, 0], [-1, -1, 0], [2, 3, 0],
                  [0.25, 0.25, 7.0]])  # last: off the plane (projected)
    got = mk.bary_signed(P, A, B, C)
    want = ref.signed_barycentrics(P, A, B, C)
    np.testing.assert_allclose(got, want, atol=tol(mk))
    assert np.all(got[:3] == np.eye(3)), "vertices must give exact unit coordinates"
    # far from the origin: a unit triangle translated by 1e3 (float32 keeps 6e-5 of the position)
    off = np.array([1000.0, -2000.0, 500.0])
    Pq, Aq, Bq, Cq = rounded(mk, P[:6] + off, A + off, B + off, C + off)
    np.testing.assert_allclose(mk.bary_signed(Pq, Aq, Bq, Cq), ref.signed_barycentrics(Pq, Aq, Bq, Cq),
                               atol=tol(mk))


@SETTINGS
@given(tris=tri_arrays, w=weight_arrays, w0=weight_arrays)
def test_bary_affine_random(mk, tris, w, w0):
    """The footprint's affine barycentrics (set up at one plane point, evaluated at another)
    against the float64 signed barycentrics computed directly at the second point."""
    A, B, C, P, _ = fat_triangles(*rounded(mk, tris, w))
    c0 = np.stack([1.0 - w0[:, 0] - w0[:, 1], w0[:, 0], w0[:, 1]], axis=1)[:len(A)]
    P0, P = rounded(mk, c0[:, 0:1] * A + c0[:, 1:2] * B + c0[:, 2:3] * C, P)
    got = mk.bary_affine(P0, P, A, B, C)
    assert_finite(got)
    np.testing.assert_allclose(got, ref.signed_barycentrics(P, A, B, C), rtol=0, atol=2 * tol(mk))


def test_bary_affine_hard_cases(mk):
    """A needle (width 1e-4 of its length), a triangle 1e3 from the origin, a degenerate one
    (every coordinate stays (1, 0, 0), as bary_signed gives there), points off the plane."""
    A, B, C = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.5, 1e-4, 0])
    P0 = np.array([0.5, 0.5e-4, 0.0])
    P = np.array([[0.5, 0.25e-4, 0.0], [0.1, 0.1e-4, 0.0], [0.9, -1e-5, 0.0], [0.5, 0.5e-4, 3.0]])
    Aq, Bq, Cq, P0q, Pq = rounded(mk, A, B, C, P0, P)
    want = ref.signed_barycentrics(Pq, Aq, Bq, Cq)
    np.testing.assert_allclose(mk.bary_affine(P0q, Pq, Aq, Bq, Cq), want, atol=tol(mk, 1e-3 if mk.precision ==
                                                                                     "float32" else 1e-12))
    off = np.array([1000.0, -2000.0, 500.0])
    Aq, Bq, Cq = rounded(mk, A * 1e3 + off, B * 1e3 + off, np.array([0.0, 1e3, 0]) + off)
    P0q, Pq = rounded(mk, np.array([300.0, 300, 0]) + off, np.array([[310.0, 290, 0], [-5, 2, 0]]) + off)
    np.testing.assert_allclose(mk.bary_affine(P0q, Pq, Aq, Bq, Cq), ref.signed_barycentrics(Pq, Aq, Bq, Cq),
                               atol=tol(mk))
    got = mk.bary_affine(P0, P, A, A, A, Ng=[0.0, 0, 1])
    assert np.all(got == [1.0, 0.0, 0.0])


def test_bary_affine_vertex_hard_cases(mk):
    """A triangle 1e3 from the origin, a degenerate one ((1, 0, 0) everywhere, as bary_signed),
    and a needle (width 1e-4 of its length), whose coordinates the affine form gets within 1e-3
    in float32, as the footprint's (test_bary_affine_hard_cases)."""
    off = np.array([1000.0, -2000.0, 500.0])
    Aq, Bq, Cq = rounded(mk, np.array([0.0, 0, 0]) + off, np.array([1e3, 0, 0]) + off, np.array([0.0, 1e3, 0]) + off)
    Pq = rounded(mk, np.array([[310.0, 290, 0], [-5, 2, 0], [0.0, 0, 0]]) + off)
    got = mk.bary_affine_vertex(Pq, Aq, Bq, Cq)
    np.testing.assert_allclose(got, ref.signed_barycentrics(Pq, Aq, Bq, Cq), atol=tol(mk))
    assert np.all(got[2] == [1.0, 0.0, 0.0])
    A, B, C = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.5, 1e-4, 0])
    P = np.array([[0.5, 0.25e-4, 0.0], [0.1, 0.1e-4, 0.0], [0.9, -1e-5, 0.0], [0.5, 0.5e-4, 3.0]])
    Aq, Bq, Cq, Pq = rounded(mk, A, B, C, P)
    np.testing.assert_allclose(mk.bary_affine_vertex(Pq, Aq, Bq, Cq), ref.signed_barycentrics(Pq, Aq, Bq, Cq),
                               atol=tol(mk, 1e-3 if mk.precision == "float32" else 1e-12))
    assert np.all(mk.bary_affine_vertex(P, A, A, A, Ng=[0.0, 0, 1]) == [1.0, 0.0, 0.0])


@SETTINGS
@given(tris=tri_arrays, w=weight_arrays)
def test_bary_enlarged_random(mk, tris, w):
    """Eq. (4)'s enlarged triangle's signed barycentrics from the original's against the
    float64 barycentrics computed on the enlarged vertices themselves."""
    A, B, C, P, c = fat_triangles(*rounded(mk, tris, w))
    got = mk.bary_enlarged(ref.signed_barycentrics(P, A, B, C))
    assert_finite(got)
    EA, EB, EC = ref.enlarge_triangle(A, B, C)
    np.testing.assert_allclose(got, ref.signed_barycentrics(P, EA, EB, EC), rtol=0, atol=tol(mk))


@SETTINGS
@given(tris=tri_arrays, w=weight_arrays, kahan=st.booleans())
def test_bary_sides_random(mk, tris, w, kahan):
    """The paper's unsigned side-length form.  Its float32 error is the formula's own: the
    sub-triangles' side lengths are rounded by sqrt before any area is formed, so even fat
    triangles and interior points (all c >= 0.15) lose about 2e-5 (measured; Kahan's
    rearrangement cannot recover rounded sides).  float32 bound: 1e-4; float64: 1e-9."""
    A, B, C, P, c = fat_triangles(*rounded(mk, tris, w), min_shape=0.1)
    interior = np.all(c >= 0.15, axis=1)
    A, B, C, P = A[interior], B[interior], C[interior], rounded(mk, P[interior])
    if not len(A):
        return
    got = mk.bary_sides(P, A, B, C, kahan=kahan)
    assert_finite(got)
    want = ref.side_length_barycentrics(P, A, B, C, kahan=kahan)
    np.testing.assert_allclose(got, want, atol=1e-4 if mk.precision == "float32" else 1e-9)
    np.testing.assert_allclose(want, np.abs(ref.signed_barycentrics(P, A, B, C)), atol=1e-9)


def test_needle_triangle_sides_lose_precision(mk32):
    """docs/design.md, Numerics: a float32 needle (base 1, height 1e-4) keeps its signed barycentrics
    to 1e-5 while both side-length forms lose the area entirely (rounded side lengths)."""
    A, B, C = np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]), np.array([[0.5, 1e-4, 0]])
    c_true = np.array([[0.2, 0.3, 0.5], [0.6, 0.1, 0.3], [0.1, 0.1, 0.8]])
    P = rounded(mk32, c_true[:, 0:1] * A + c_true[:, 1:2] * B + c_true[:, 2:3] * C)
    A, B, C = rounded(mk32, A, B, C)
    want = ref.signed_barycentrics(P, A, B, C)
    signed = mk32.bary_signed(P, A, B, C)
    err_signed = np.abs(signed - want).max()
    assert err_signed < 1e-5, err_signed
    for kahan in (False, True):
        sides = mk32.bary_sides(P, A, B, C, kahan=kahan)
        assert_finite(sides)
        err_sides = np.abs(sides - want).max()
        assert err_sides > 1e-2 and err_sides > 1000 * err_signed, (kahan, err_sides)
        # the float64 reference of the same form is fine: the loss is float32's
        np.testing.assert_allclose(ref.side_length_barycentrics(P, A, B, C, kahan=kahan), want, atol=1e-6)


@SETTINGS
@given(tris=tri_arrays, w=weight_arrays, kind=st.sampled_from(["signed", "sides", "kahan"]))
def test_inside_triangle_random(mk, tris, w, kind):
    """Rejection test (3) (or signed coordinates >= 0) agrees with the reference's decision away
    from the edges (side-length float32: outside a 1e-2 band, its sqrt(eps)-wide uncertainty)."""
    A, B, C, P, _ = fat_triangles(*rounded(mk, tris, w), min_shape=0.1)
    P = rounded(mk, P)
    if not len(A):
        return
    c = ref.signed_barycentrics(P, A, B, C)
    margin = 1e-2 if (kind != "signed" and mk.precision == "float32") else 1e-4
    clear = np.abs(c).min(axis=1) > margin
    got = mk.inside_triangle(P, A, B, C, kind)
    want = np.all(c >= 0, axis=1)
    assert np.array_equal(got[clear], want[clear])
    if kind != "signed":
        s = ref.side_length_barycentrics(P, A, B, C, kahan=(kind == "kahan")).sum(axis=1)
        assert np.array_equal(want[clear], (s <= 1.0 + 1e-6)[clear]), "eq. (3): outside iff sum > 1"


def test_inside_triangle_vertices_and_edges(mk):
    A, B, C = np.array([0.0, 0, 0]), np.array([2.0, 0, 0]), np.array([0.0, 2, 0])
    P = np.array([[0.0, 0, 0], [2, 0, 0], [0, 2, 0], [1, 0, 0], [0.5, 0.5, 0], [3, 3, 0], [-0.1, 0.5, 0]])
    assert mk.inside_triangle(P, A, B, C, "signed").tolist() == [True] * 5 + [False] * 2
    # 1e-2 either side of each edge: eq. (3) (sum > 1 outside) decides as the signed test does
    d = 1e-2
    near = np.array([[1.0, d, 0], [1, -d, 0], [d, 1, 0], [-d, 1, 0], [1 - d, 1 - 2 * d, 0], [1 + d, 1 + d, 0]])
    want = [True, False, True, False, True, False]
    for kind in ("signed", "sides", "kahan"):
        assert mk.inside_triangle(near, A, B, C, kind).tolist() == want, kind


# --------------------------------------------------------------------------
# normals: eq. (2), (5), spherical midpoints
# --------------------------------------------------------------------------
@SETTINGS
@given(raw=normal_arrays)
def test_spherical_midpoint_random(mk, raw):
    Ni, Nj, _ = rounded(mk, *spread_normals(raw, 170.0))
    got = mk.spherical_midpoint(Ni, Nj)
    assert_finite(got)
    np.testing.assert_allclose(got, ref.spherical_midpoint(Ni, Nj), atol=tol(mk))


def test_spherical_midpoint_near_and_at_the_pole(mk):
    ang = np.radians([90.0, 179.0, 179.94, 179.999])
    Ni = rounded(mk, np.tile([1.0, 0.0, 0.0], (len(ang), 1)))
    Nj = rounded(mk, np.stack([np.cos(ang), np.sin(ang), 0 * ang], axis=1))
    np.testing.assert_allclose(mk.spherical_midpoint(Ni, Nj), ref.spherical_midpoint(Ni, Nj), atol=tol(mk))
    # antipodal: the midpoint is undefined; the kernel returns Ni (finite, unit), as the reference
    N = unit([[1.0, 0, 0], [0, 0, 1], [0.6, 0.8, 0]])
    got = mk.spherical_midpoint(N, -N)
    assert_finite(got)
    np.testing.assert_allclose(got, ref.spherical_midpoint(N, -N), atol=tol(mk))
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=tol(mk))


@SETTINGS
@given(raw=normal_arrays, w=weight_arrays, spread=st.sampled_from([30.0, 90.0, 150.0]))
def test_normal_fields_random(mk, raw, w, spread):
    """Phong's linear and eq. (2)'s quadratic field, inside and outside the triangle
    (c in [-0.5, 2]), wherever the blend is not near cancellation (|blend| > 0.05)."""
    N1, N2, N3 = rounded(mk, *spread_normals(raw, spread))
    c = rounded(mk, np.stack([1.0 - w[:, 0] - w[:, 1], w[:, 0], w[:, 1]], axis=1))
    c1, c2, c3 = c[:, 0:1], c[:, 1:2], c[:, 2:3]
    lin_blend = c1 * N1 + c2 * N2 + c3 * N3
    M12, M23, M31 = (ref.spherical_midpoint(a, b) for a, b in ((N1, N2), (N2, N3), (N3, N1)))
    quad_blend = (N1 * c1 * (2 * c1 - 1) + N2 * c2 * (2 * c2 - 1) + N3 * c3 * (2 * c3 - 1)
                  + 4 * (M12 * c1 * c2 + M23 * c2 * c3 + M31 * c3 * c1))
    for got, want, blend in ((mk.normal_linear(c, N1, N2, N3), ref.linear_normal(c, N1, N2, N3), lin_blend),
                             (mk.normal_quadratic(c, N1, N2, N3), ref.quadratic_normal(c, N1, N2, N3),
                              quad_blend)):
        assert_finite(got)
        np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=tol(mk))
        ok = np.linalg.norm(blend, axis=1) > 0.05
        np.testing.assert_allclose(got[ok], want[ok], atol=tol(mk) * 20 if mk.precision == "float32" else 1e-11)


def test_quadratic_reproduces_vertices_and_midpoints(mk):
    """Eq. (2) through the kernel: N(e_i) = Ni and N at an edge's middle = M_ij."""
    N1, N2, N3 = (rounded(mk, unit(v)) for v in ([[0.0, 0.3, 1]], [[0.8, 0, 0.6]], [[-0.2, -0.9, 0.4]]))
    c = np.array([[1.0, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, 0.5, 0], [0, 0.5, 0.5], [0.5, 0, 0.5]])
    got = mk.normal_quadratic(c, N1, N2, N3)
    want = np.concatenate([N1, N2, N3, ref.spherical_midpoint(N1, N2), ref.spherical_midpoint(N2, N3),
                           ref.spherical_midpoint(N3, N1)])
    np.testing.assert_allclose(got, want, atol=tol(mk))


def test_antipodal_normals_stay_finite(mk):
    """Opposite vertex normals: every blend that can cancel falls back to a finite unit normal."""
    N1 = unit([[0.0, 0.0, 1.0]])
    N2, N3 = -N1, unit([[1.0, 0.0, 0.0]])
    c = np.array([[0.5, 0.5, 0.0], [1 / 3, 1 / 3, 1 / 3], [0.25, 0.25, 0.5], [0.5, 0.5, 0.0], [2.0, -1.0, 0.0]])
    for fn in (mk.normal_linear, mk.normal_quadratic):
        got = fn(c, N1, N2, N3)
        assert_finite(got)
        np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=tol(mk))
    np.testing.assert_allclose(mk.normal_linear(c[:1], N1, N2, N3), ref.linear_normal(c[:1], N1, N2, N3),
                               atol=tol(mk))
    ext = mk.extrapolate_normal(np.concatenate([N1, N1]), np.concatenate([N2, -N2]))
    assert_finite(ext)
    np.testing.assert_allclose(ext, [[0, 0, 1.0], [0, 0, 1.0]], atol=tol(mk))


@SETTINGS
@given(raw=normal_arrays, spread=st.sampled_from([20.0, 90.0, 179.0]))
def test_extrapolate_normal_random(mk, raw, spread):
    """Eq. (5), reflection form: N_B' = 2(N_A.N_B)N_B - N_A, unit."""
    NA, NB, NC = rounded(mk, *spread_normals(raw, spread))
    got = mk.extrapolate_normal(NA, NB)
    assert_finite(got)
    np.testing.assert_allclose(got, ref.extrapolate_normals(NA, NB, NC)[1], atol=tol(mk))
    np.testing.assert_allclose(np.linalg.norm(got, axis=1), 1.0, atol=3 * tol(mk))


# --------------------------------------------------------------------------
# shading function, eq. (1)
# --------------------------------------------------------------------------
LIGHTS = [Light("directional", direction=(-1.0, -0.5, -2.0), color=(1.0, 0.9, 0.8), intensity=0.8),
          Light("point", position=(2.0, 3.0, 4.0), color=(0.5, 0.6, 1.0), intensity=2.0,
                attenuation=(1.0, 0.1, 0.05)),
          Light("headlight", intensity=0.5)]
VIEW_DIR = np.array([0.0, 0.0, -1.0])


def _light_rows(mk):
    mesh = Mesh(np.eye(3), np.array([[0, 1, 2]], np.int32), np.tile([0.0, 0, 1], (3, 1)))
    return rounded(mk, pack_lights(Scene(objects=[SceneObject(mesh)], lights=LIGHTS), VIEW_DIR))


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), specular=st.sampled_from(["blinn", "phong"]))
def test_shade_point_random(mk, seed, specular):
    """Eq. (1) with directional, attenuated point and head lights.  x^n's relative error grows
    like n times that of x (float32: n * 2^-24), so the bound is 1e-5 + 4 n 2^-24, relative."""
    rng = np.random.default_rng(seed)
    k = ROWS
    P, N, V = rounded(mk, rng.uniform(-2, 2, (k, 3)), unit(rng.normal(size=(k, 3))), unit(rng.normal(size=(k, 3))))
    mats = np.zeros((k, 8))
    mats[:, :3] = rng.uniform(0, 1, (k, 3))
    mats[:, 3:6] = rng.uniform(0, 1, (k, 3))
    mats[:, 6] = rng.choice([0.0, 1.0, 7.5, 40.0, 200.0], k)
    mats = rounded(mk, mats)
    got = mk.shade_point(P, N, V, mats, _light_rows(mk), 0.2,
                         defines={"SPECULAR_PHONG": True} if specular == "phong" else None)
    assert_finite(got)
    want = ref.shade(P, N, V, mats[:, :3], mats[:, 3], mats[:, 4], mats[:, 5], mats[:, 6], LIGHTS, 0.2,
                     specular=specular, view_dir=VIEW_DIR)
    eps = EPS32 if mk.precision == "float32" else 2.0 ** -53
    bound = (tol(mk) + 4 * mats[:, 6:7] * eps) * (1 + np.abs(want))
    assert np.all(np.abs(got - want) <= bound), np.max(np.abs(got - want) / bound)


def test_shade_point_integer_exponent(mk):
    """SPEC_EXPONENT_INT (repeated squaring) against the reference at n = 100."""
    rng = np.random.default_rng(7)
    k = 256
    P, N, V = rounded(mk, rng.uniform(-2, 2, (k, 3)), unit(rng.normal(size=(k, 3))), unit(rng.normal(size=(k, 3))))
    V[: k // 2] = rounded(mk, unit(N[: k // 2] + 0.05 * rng.normal(size=(k // 2, 3))))  # near the highlight
    mats = np.tile([0.9, 0.5, 0.2, 0.1, 0.6, 0.8, 100.0, 0.0], (k, 1))
    got = mk.shade_point(P, N, V, mats, _light_rows(mk), 0.2, defines={"SPEC_EXPONENT_INT": 100})
    want = ref.shade(P, N, V, mats[0, :3], 0.1, 0.6, 0.8, 100.0, LIGHTS, 0.2, view_dir=VIEW_DIR)
    eps = EPS32 if mk.precision == "float32" else 2.0 ** -53
    assert np.all(np.abs(got - want) <= (tol(mk) + 400 * eps) * (1 + np.abs(want)))


# --------------------------------------------------------------------------
# rays, footprints, patterns
# --------------------------------------------------------------------------
@SETTINGS
@given(seed=st.integers(0, 2**32 - 1))
def test_ray_plane_random(mk, seed):
    rng = np.random.default_rng(seed)
    k = ROWS
    O, D, A = rounded(mk, rng.uniform(-3, 3, (k, 3)), rng.normal(size=(k, 3)), rng.uniform(-3, 3, (k, 3)))
    Ng = rounded(mk, unit(rng.normal(size=(k, 3))))
    P, ok, t = mk.ray_plane(O, D, A, Ng)
    assert_finite(P), assert_finite(t)
    want_P, want_ok = ref._plane_points(O, D, A, Ng)
    cos = np.abs(np.sum(unit(D) * Ng, axis=1))
    clear = cos > 0.1
    assert np.array_equal(ok[clear], want_ok[clear])
    good = clear & ok
    scale = 1 + np.linalg.norm(O[good], axis=1) + np.linalg.norm(A[good], axis=1)
    assert np.all(np.linalg.norm(P[good] - want_P[good], axis=1) <= 10 * tol(mk) * scale / cos[good])


def test_ray_plane_grazing_and_behind(mk):
    """Rays parallel to the plane, or meeting it behind the origin, are not hits and stay finite."""
    O = np.array([[0.0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, 1]])
    D = np.array([[1.0, 0, 0], [1, 1e-30, 0], [0, 0, 1], [0, 0, -1]])
    A, Ng = np.zeros((4, 3)), np.tile([0.0, 0, 1], (4, 1))
    P, ok, t = mk.ray_plane(O, D, A, Ng)
    assert_finite(P), assert_finite(t)
    assert ok.tolist() == [False, False, False, True]
    np.testing.assert_allclose(P[3], [0, 0, 0], atol=tol(mk))


class _Planes:
    """The two FlatGeometry fields reference.footprint_jacobian reads."""

    def __init__(self, A, Ng):
        self.A, self.Ng = A, Ng


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), projection=st.sampled_from(["perspective", "parallel"]))
def test_footprint_random(mk, seed, projection):
    """Centre point, Jacobian (ray differentials) and the anisotropy clamp.  The clamp is checked
    with numpy's SVD (reference.footprint_samples' formula: k = 1 - A s2/s1 along u1)."""
    rng = np.random.default_rng(seed)
    W, H, k, amax = 64, 48, ROWS, 16.0
    mesh = Mesh(np.eye(3), np.array([[0, 1, 2]], np.int32), np.tile([0.0, 0, 1], (3, 1)))
    scene = Scene(objects=[SceneObject(mesh)], camera=Camera(position=(0.3, -0.5, 4.0), projection=projection,
                                                             parallel_scale=1.5)).with_size(W, H)
    rc = ray_camera(scene)
    xy = rounded(mk, rng.uniform(0, 1, (k, 2)) * [W, H])
    Ng = rng.normal(size=(k, 3))
    Ng[:, 2] = np.abs(Ng[:, 2]) + 0.02  # many grazing planes: the clamp acts
    Ng, A, Pt = rounded(mk, unit(Ng), rng.uniform(-1, 1, (k, 3)), rng.uniform(-1, 1, (k, 3)))
    got = mk.footprint(rc, xy, A, Ng, Pt, amax)
    for v in got.values():
        assert_finite(v)
    o, d = ref._raw_rays(scene, xy[:, 0], xy[:, 1])
    Pc, front = ref._plane_points(o, d, A, Ng)
    J = ref.footprint_jacobian(scene, np.arange(k), _Planes(A, Ng), xy[:, 0], xy[:, 1])
    front &= np.abs(np.sum(unit(d) * Ng, axis=1)) > 0.02
    size = np.linalg.norm(J, axis=(1, 2))
    t = tol(mk) * (1 + np.linalg.norm(Pc, axis=1))
    assert np.all((np.linalg.norm(got["Pc"] - Pc, axis=1) <= t)[front])
    for col, name in ((0, "Jx"), (1, "Jy")):
        assert np.all((np.linalg.norm(got[name] - J[:, :, col], axis=1) <= 5 * tol(mk) * size)[front]), name
    U, s, _ = np.linalg.svd(J[front])
    k_want = np.where(s[:, 0] > amax * s[:, 1], 1 - amax * s[:, 1] / s[:, 0], 0.0)
    np.testing.assert_allclose(got["k"][front], k_want, atol=tol(mk))
    u1 = U[:, :, 0]
    rel = Pt[front] - Pc[front]
    P_want = Pt[front] - (k_want * np.sum(rel * u1, axis=1))[:, None] * u1
    err = np.linalg.norm(got["P_clamped"][front] - P_want, axis=1)
    assert np.all(err <= 10 * tol(mk) * (1 + np.linalg.norm(rel, axis=1)))


def test_footprint_clamp_grazing(mk):
    """Planes tilted so the footprint's elongation is exactly 1/cos(tilt) (parallel view): the clamp
    factor is k = 1 - A cos(tilt).  The minor axis must come from the area |Jx x Jy| / s1, not from
    sqrt(trace/2 - disc), whose cancellation cost float32 1e-3 of k at elongation 1000."""
    mesh = Mesh(np.eye(3), np.array([[0, 1, 2]], np.int32), np.tile([0.0, 0, 1], (3, 1)))
    scene = Scene(objects=[SceneObject(mesh)], camera=Camera(position=(0, 0, 5.0), projection="parallel",
                                                             parallel_scale=1.0)).with_size(32, 32)
    ratio = np.array([1.5, 20.0, 50.0, 100.0, 300.0, 1000.0, 3000.0])
    psi = np.radians([0.0, 10.0, 33.0, 57.0, 90.0, 121.0, 163.0])  # the tilt's direction in the image
    phi = np.arccos(1.0 / ratio)
    Ng = np.stack([np.sin(phi) * np.sin(psi), np.sin(phi) * np.cos(psi), np.cos(phi)], axis=1)
    Ng = rounded(mk, Ng)
    amax = 16.0
    xy = np.tile([[16.5, 16.5]], (len(ratio), 1))
    P = rounded(mk, np.tile([[0.01, 0.02, 0.0]], (len(ratio), 1)))
    got = mk.footprint(ray_camera(scene), xy, np.zeros_like(Ng), Ng, P, amax)
    for v in got.values():
        assert_finite(v)
    k_want = np.maximum(0.0, 1.0 - amax * Ng[:, 2])  # cos(tilt) = Ng.z for the rounded normal
    np.testing.assert_allclose(got["k"], k_want, atol=tol(mk))
    J = np.stack([got["Jx"], got["Jy"]], axis=-1).astype(np.float64)
    sv = np.linalg.svd(J, compute_uv=False)
    np.testing.assert_allclose(sv[:, 0] / sv[:, 1], 1.0 / Ng[:, 2], rtol=10 * tol(mk))


def test_footprint_parallel_facing_is_the_pixel_square(mk):
    """Parallel projection onto a plane facing the camera: J = the pixel's sides, no clamp."""
    mesh = Mesh(np.eye(3), np.array([[0, 1, 2]], np.int32), np.tile([0.0, 0, 1], (3, 1)))
    W, H, s = 40, 20, 1.5
    scene = Scene(objects=[SceneObject(mesh)], camera=Camera(position=(0, 0, 5.0), projection="parallel",
                                                             parallel_scale=s)).with_size(W, H)
    xy = np.array([[0.5, 0.5], [10.5, 7.5], [39.5, 19.5]])
    got = mk.footprint(ray_camera(scene), xy, np.zeros((3, 3)), np.tile([0.0, 0, 1], (3, 1)), np.zeros((3, 3)))
    px = 2 * s / H  # square pixels
    np.testing.assert_allclose(got["Jx"], np.tile([px, 0, 0], (3, 1)), atol=tol(mk))
    np.testing.assert_allclose(got["Jy"], np.tile([0, px, 0], (3, 1)), atol=tol(mk))
    assert np.all(got["k"] == 0)
    np.testing.assert_allclose(got["Pc"][:, :2], (xy - [W / 2, H / 2]) * px, atol=tol(mk) * 10)


@SETTINGS
@given(off=arrays(np.float64, (ROWS, 2), elements=st.floats(0.0, 1.0, exclude_max=True, width=32)))
def test_concentric_disk_random(mk, off):
    got = mk.concentric_disk(off)
    np.testing.assert_allclose(got, ref.concentric_disk(off) / np.sqrt(np.pi), atol=tol(mk))
    assert np.all(np.linalg.norm(got, axis=1) <= 1 / np.sqrt(np.pi) + tol(mk))


def test_concentric_disk_fixed(mk):
    off = np.array([[0.5, 0.5], [0.0, 0.5], [0.5, 0.0], [0.0, 0.0], [0.75, 0.5]])
    r = 1 / np.sqrt(np.pi)
    want = np.array([[0, 0], [-r, 0], [0, -r], [-r * np.sqrt(0.5), -r * np.sqrt(0.5)], [r / 2, 0]])
    np.testing.assert_allclose(mk.concentric_disk(off), want, atol=tol(mk))


# ---- kernels/builtins.h: the inline builtins (CLR_INLINE_BUILTINS, the wheel's PoCL) ----------------
HARD_VALUES = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 1e-45, -1e-45, 1e-38, 3.4e38, -3.4e38,
               np.inf, -np.inf, np.nan, 1e6 + 0.5, -7.25, 123.456, 4194304.5, 0.999999, 1e-7]


def builtin_inputs(precision: str):
    """Rows a, b, c: every pair of the hard values (NaN, inf, signed zeros, denormals, halves)
    and random values over many scales, as many as a whole number of lane groups."""
    rng = np.random.default_rng(17)
    h = np.array(HARD_VALUES)
    a, b = np.repeat(h, h.size), np.tile(h, h.size)
    n_rand = 256
    a = np.concatenate([a, rng.standard_normal(n_rand) * 10.0 ** rng.integers(-8, 9, n_rand)])
    b = np.concatenate([b, rng.standard_normal(n_rand) * 10.0 ** rng.integers(-8, 9, n_rand)])
    pad = (-a.size) % 8
    a, b = np.concatenate([a, np.zeros(pad)]), np.concatenate([b, np.ones(pad)])
    c = np.roll(a, 3)
    dt = np.float64 if precision == "float64" else np.float32
    with np.errstate(over="ignore"):
        return tuple(x.astype(dt).astype(np.float64) for x in (a, b, c))


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_inline_builtins_match_the_devices_and_numpy(device_index, precision):
    """kernels/builtins.h's sqrt, fma, fmax, fmin, floor, clamp, select, convert, isfinite, any, all
    on lane vectors give what the device's own builtins give (bit for bit, NaN for NaN) on hard
    and random values, and both what numpy gives (sqrt within OpenCL's 3 ulp, fma within one
    rounding of the exact a b + c)."""
    from clrender.devices import cl_device

    if precision == "float64" and "cl_khr_fp64" not in cl_device(device_index).extensions:
        pytest.skip("no fp64 on this device")
    a, b, c = builtin_inputs(precision)
    got = {flag: MathKernels(device_index, precision, inline_builtins=flag).builtins(a, b, c)
           for flag in (False, True)}
    for k in got[False]:
        np.testing.assert_array_equal(got[True][k], got[False][k], err_msg=k)
    r = got[True]
    dt = np.float64 if precision == "float64" else np.float32
    ulp = float(np.finfo(dt).eps)
    with np.errstate(all="ignore"):
        sq = np.sqrt(np.abs(a))
        np.testing.assert_allclose(r["sqrt"], sq, rtol=3 * ulp, atol=0)
        exact = a * b + c  # float64: exact enough for float32 inputs; below, the bound of one rounding
        fin = np.isfinite(exact) & (np.abs(a * b) < 1e300) & np.isfinite(r["fma"])
        assert np.all(np.abs(r["fma"][fin] - exact[fin]) <= ulp * (np.abs(a * b) + np.abs(c))[fin]
                      + float(np.finfo(dt).smallest_subnormal))
        np.testing.assert_array_equal(r["fmax"], np.fmax(a, b))
        np.testing.assert_array_equal(r["fmin"], np.fmin(a, b))
        np.testing.assert_array_equal(r["floor"], np.floor(a))
        np.testing.assert_array_equal(r["clamp"], np.fmin(np.fmax(a, -1.0), 1.0))
        np.testing.assert_array_equal(r["select"], np.where(a < b, b, a))
        np.testing.assert_array_equal(r["convert"], np.trunc(np.fmin(np.fmax(a, -1e6), 1e6)))
    bw = 4 if precision == "float64" else 8
    groups = a.reshape(-1, bw)
    np.testing.assert_array_equal(r["isfinite"], np.where(np.isfinite(groups[:, :4]), -1, 0))
    lt = a.reshape(-1, bw) < b.reshape(-1, bw)
    np.testing.assert_array_equal(r["any"], lt.any(axis=1).astype(np.int32))
    np.testing.assert_array_equal(r["all"], lt.all(axis=1).astype(np.int32))
