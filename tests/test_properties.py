"""Property tests (hypothesis) of the footprint and the rejection test, and the
precision the paper's side-length barycentrics lose (issue 8).

tests/test_kernel_math.py compares each header function with its float64
reference at unit scale; this file uses the same harness
(clrender.mathtest.MathKernels, kernels/mathtest.cl) for what it does not
cover:

* footprint back-projection (docs/method.md step 3), checked without the
  reference's formulas: the centre point lies on the plane and projects back
  to its window point through the raster pass's homogeneous matrix, the
  Jacobian matches central differences of float64 ray/plane intersections,
  and all of it (the anisotropy clamp included) is invariant under scaling the
  scene from 1e-6 to 1e6 (float32 used to overflow at 1e6, hard case
  scale_large);
* the clamped footprint's anisotropy is at most max_anisotropy;
* the rejection test (3): the enlarged triangle (4) accepts every point of the
  original; near an edge the default signed test decides every point right in
  float32, while the side-length forms misjudge points a few percent of the
  triangle's height inside it;
* barycentric precision against the aspect ratio of needles and slivers: the
  signed form loses only what rounding the coordinate differences must lose
  (eps / aspect), the side-length forms lose everything by aspect 1e-3.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clrender import oracle as ref
from clrender.camera import ray_camera
from clrender.mesh import Mesh
from clrender.prepare import enlarge_triangles
from clrender.scene import Camera, Scene, SceneObject
from conftest import assert_finite, math_kernels

SETTINGS = settings(max_examples=15, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
EPS32 = 2.0 ** -24
ROWS = 32
W, H = 48, 32

def rounded(mk, x):
    return np.asarray(x, np.float64).astype(mk.dtype).astype(np.float64)


def unit(x):
    x = np.asarray(x, float)
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


# --------------------------------------------------------------------------
# footprint back-projection
# --------------------------------------------------------------------------

def view(rng, scale: float, projection: str):
    """A random camera looking at the origin from about 4 * scale, and ROWS planes it sees
    at 11 to 84 degrees (through points near the origin), all scaled by ``scale``."""
    eye = unit(rng.normal(size=3)) * rng.uniform(3.0, 5.0)
    up = unit(np.cross(eye, rng.normal(size=3)))
    mesh = Mesh(np.eye(3), np.array([[0, 1, 2]], np.int32), np.tile([0.0, 0, 1], (3, 1)))
    camera = Camera(position=tuple(scale * eye), focal_point=(0.0, 0.0, 0.0), view_up=tuple(up),
                    view_angle=float(rng.uniform(20, 60)), projection=projection,
                    parallel_scale=1.5 * scale, clipping_range=(1e-3 * scale, 100.0 * scale))
    scene = Scene(objects=[SceneObject(mesh)], camera=camera).with_size(W, H)
    A = scale * rng.uniform(-0.5, 0.5, (ROWS, 3))
    toward = unit(eye)
    Ng = unit(toward + rng.uniform(0.1, 5.0, (ROWS, 1)) * unit(np.cross(toward, rng.normal(size=(ROWS, 3)))))
    xy = rng.uniform([2, 2], [W - 2, H - 2], (ROWS, 2))
    return scene, A, Ng, xy


def plane_point_f64(scene, x, y, A, Ng):
    o, d = ref._raw_rays(scene, x, y)
    return o + (np.sum((A - o) * Ng, axis=-1) / np.sum(d * Ng, axis=-1))[..., None] * d


def seen(scene, xy, A, Ng):
    """Rows whose ray meets its plane in front of the eye at more than 6 degrees."""
    o, d = ref._raw_rays(scene, xy[:, 0], xy[:, 1])
    t = np.sum((A - o) * Ng, axis=-1) / np.sum(d * Ng, axis=-1)
    return (t > 0) & (np.abs(np.sum(unit(d) * Ng, axis=-1)) > 0.1)


@SETTINGS
@given(seed=st.integers(0, 2 ** 32 - 1), log_scale=st.sampled_from([-6.0, -3.0, 0.0, 3.0, 6.0]),
       projection=st.sampled_from(["perspective", "parallel"]))
def test_footprint_back_projects_the_pixel(mk, seed, log_scale, projection):
    """Pc on the plane and back at xy through the homogeneous matrix; J = d P / d(x, y) by
    central differences of float64 intersections; at every scale from 1e-6 to 1e6."""
    s = 10.0 ** log_scale
    rng = np.random.default_rng(seed)
    scene, A, Ng, xy = view(rng, s, projection)
    A, Ng, xy = rounded(mk, A), rounded(mk, Ng), rounded(mk, xy)
    raycam = ray_camera(scene)
    got = mk.footprint(raycam, xy, A, Ng, A)
    for v in got.values():
        assert_finite(v)
    ok = seen(scene, xy, A, Ng)
    assert ok.sum() >= ROWS // 4
    A, Ng, xy = A[ok], Ng[ok], xy[ok]
    got = {k: v[ok] for k, v in got.items()}
    tol = 30 * EPS32 if mk.precision == "float32" else 1e-11
    # on the plane (relative to the scene's size)
    assert np.all(np.abs(np.sum((got["Pc"] - A) * Ng, axis=1)) <= tol * 10 * s)
    # back at its window point
    M = raycam.homogeneous_matrix()
    h = np.concatenate([got["Pc"], np.ones((len(xy), 1))], axis=1) @ M.T
    back = h[:, :2] / h[:, 2:3]
    np.testing.assert_allclose(back, xy, atol=tol * 1e3)
    # the Jacobian by central differences (0.01 px, float64, independent of the analytic formula)
    d = 0.01
    for col, name in ((0, "Jx"), (1, "Jy")):
        step = np.zeros(2)
        step[col] = d
        fd = (plane_point_f64(scene, *(xy + step).T, A, Ng) - plane_point_f64(scene, *(xy - step).T, A, Ng)) / (2 * d)
        size = np.linalg.norm(fd, axis=1, keepdims=True)
        np.testing.assert_array_less(np.linalg.norm(got[name] - fd, axis=1, keepdims=True), 1e-3 * size + 1e-300)


@SETTINGS
@given(seed=st.integers(0, 2 ** 32 - 1), projection=st.sampled_from(["perspective", "parallel"]))
def test_footprint_and_clamp_are_scale_invariant(mk, seed, projection):
    """Scaling the scene by 1e-6 .. 1e6 scales Pc, J by the same factor and leaves the clamp
    (k, u1) alone (float32's eigenvector overflowed at 1e6, so u1 was 0 and the clamp lost)."""
    base = None
    for s in (1.0, 1e-6, 1e-3, 1e3, 1e6):
        scene, A, Ng, xy = view(np.random.default_rng(seed), s, projection)
        ok = seen(scene, xy, A, Ng)
        got = mk.footprint(ray_camera(scene), xy, A, Ng, A, 4.0)
        got = {k: (v / s if k in ("Pc", "Jx", "Jy", "P_clamped") else v)[ok] for k, v in got.items()}
        for v in got.values():
            assert_finite(v)
        if base is None:
            base = got
            assert np.any(base["k"] > 0), "no footprint was clamped: the test would not see the clamp"
            continue
        tol = 1e-4 if mk.precision == "float32" else 1e-9
        for key in ("Pc", "Jx", "Jy"):
            scale = np.linalg.norm(base[key], axis=1, keepdims=True)
            assert np.all(np.linalg.norm(got[key] - base[key], axis=1, keepdims=True) <= tol * scale), (s, key)
        np.testing.assert_allclose(got["k"], base["k"], atol=tol, err_msg=f"scale {s}")
        clamped = base["k"] > 0
        same_axis = np.abs(np.sum(got["u1"] * base["u1"], axis=1))
        assert np.all(same_axis[clamped] >= 1 - tol), f"scale {s}: u1 changed"


@SETTINGS
@given(seed=st.integers(0, 2 ** 32 - 1), amax=st.sampled_from([1.0, 2.0, 8.0, 16.0]))
def test_clamped_footprint_anisotropy_is_bounded(mk, seed, amax):
    """The clamp maps the footprint's parallelogram Pc + a Jx + b Jy to one whose singular
    values differ by at most max_anisotropy (and leaves it alone when they already do)."""
    scene, A, Ng, xy = view(np.random.default_rng(seed), 1.0, "perspective")
    ok = seen(scene, xy, A, Ng)
    A, Ng, xy = A[ok], Ng[ok], xy[ok]
    raycam = ray_camera(scene)
    first = mk.footprint(raycam, xy, A, Ng, A, amax)
    Jx, Jy, Pc = first["Jx"], first["Jy"], first["Pc"]
    sides = []
    for a, b in ((1.0, 0.0), (0.0, 1.0)):
        P = Pc + a * Jx + b * Jy
        sides.append(mk.footprint(raycam, xy, A, Ng, P, amax)["P_clamped"] - Pc)
    J2 = np.stack(sides, axis=-1)
    sv = np.linalg.svd(J2, compute_uv=False)
    tol = 1e-3 if mk.precision == "float32" else 1e-9
    assert np.all(sv[:, 0] <= amax * sv[:, 1] * (1 + tol)), (sv[:, 0] / sv[:, 1]).max()
    s0 = np.linalg.svd(np.stack([Jx, Jy], axis=-1), compute_uv=False)
    free = s0[:, 0] <= amax * s0[:, 1] * (1 - tol)
    np.testing.assert_allclose(J2[free], np.stack([Jx, Jy], axis=-1)[free], atol=tol * s0[:, :1].max())


# --------------------------------------------------------------------------
# the rejection test, eq. (3), on the enlarged triangle, eq. (4)
# --------------------------------------------------------------------------

def fat_triangles(rng, k, min_shape=0.2):
    tri = rng.uniform(-1, 1, (4 * k, 3, 3))
    A, B, C = tri[:, 0], tri[:, 1], tri[:, 2]
    longest = np.max([np.linalg.norm(B - A, axis=1), np.linalg.norm(C - B, axis=1),
                      np.linalg.norm(A - C, axis=1)], axis=0)
    keep = np.linalg.norm(np.cross(B - A, C - A), axis=1) / longest ** 2 >= min_shape
    return A[keep][:k], B[keep][:k], C[keep][:k]


@SETTINGS
@given(seed=st.integers(0, 2 ** 32 - 1), kind=st.sampled_from(["signed", "sides", "kahan"]))
def test_enlarged_triangle_accepts_every_point_of_the_original(mk, seed, kind):
    """Eq. (4)'s triangle contains ABC: every point of ABC (vertices and edges included) passes
    the rejection test against A'B'C', in every form and precision."""
    rng = np.random.default_rng(seed)
    A, B, C = (rounded(mk, x) for x in fat_triangles(rng, ROWS))
    w = rng.dirichlet([0.5, 0.5, 0.5], len(A))
    w[:3] = np.eye(3)  # the vertices themselves
    w[3:6] = [[0.5, 0.5, 0.0], [0.0, 0.5, 0.5], [0.5, 0.0, 0.5]]  # edge midpoints
    P = rounded(mk, w[:, :1] * A + w[:, 1:2] * B + w[:, 2:3] * C)
    EA, EB, EC = enlarge_triangles(A, B, C)
    assert mk.inside_triangle(P, EA, EB, EC, kind).all()
    # and 7 times the area (docs/method.md): the enlarged triangle is not just "big"
    area = lambda a, b, c: np.linalg.norm(np.cross(b - a, c - a), axis=1)  # noqa: E731
    np.testing.assert_allclose(area(EA, EB, EC), 7 * area(A, B, C), rtol=1e-12)


def points_off_an_edge(rng, k, delta, inside: bool):
    """Fat triangles and points off the middle part of edge BC by delta x the height over it,
    outside (away from A) or inside."""
    A, B, C = fat_triangles(rng, k)
    t = rng.uniform(0.2, 0.8, (len(A), 1))
    E = B + t * (C - B)
    n = np.cross(B - A, C - A)
    out = unit(np.cross(C - B, n))  # in the plane, perpendicular to BC, away from A
    out *= np.sign(np.sum((E - A) * out, axis=1, keepdims=True))
    height = np.linalg.norm(n, axis=1, keepdims=True) / np.linalg.norm(C - B, axis=1, keepdims=True)
    return A, B, C, E + (1.0 if not inside else -1.0) * delta * height * out


def wrong_decisions(mk, A, B, C, P, kind):
    A, B, C, P = (rounded(mk, x) for x in (A, B, C, P))
    truth = ref.signed_barycentrics(P, A, B, C).min(axis=1) >= 0.0  # float64, the inputs as rounded
    return float(np.mean(mk.inside_triangle(P, A, B, C, kind) != truth))


@SETTINGS
@given(seed=st.integers(0, 2 ** 32 - 1), log_delta=st.floats(-6.7, -1.0))
def test_signed_rejection_test_is_right_at_any_distance_from_an_edge(mk, seed, log_delta):
    """The default form: every point 2e-7 .. 1e-1 of the height off an edge (unit-sized
    triangles: from about 3 float32 ulps on) is decided as float64 decides it, in float32 too."""
    for inside in (True, False):
        A, B, C, P = points_off_an_edge(np.random.default_rng(seed), 64, 10.0 ** log_delta, inside)
        assert wrong_decisions(mk, A, B, C, P, "signed") == 0.0


def test_signed_rejection_test_below_3_ulps_misjudges_only_a_few_points(mk32):
    """At 1e-7 of the height (under 2 float32 ulps) float32's own rounding decides some points
    (measured: 7 of 25,600 over seeds 0..399); the share stays below 1e-3, and none at 2e-7."""
    wrong = {d: np.mean([wrong_decisions(mk32, *points_off_an_edge(np.random.default_rng(s), 64, d, True), "signed")
                         for s in range(100)]) for d in (1e-7, 2e-7)}
    assert wrong[1e-7] < 1e-3 and wrong[2e-7] == 0.0, wrong


@pytest.mark.parametrize("kind", ["sides", "kahan"])
def test_side_length_rejection_test_misjudges_points_near_edges_in_float32(device_index, kind):
    """Eq. (3) with side lengths (the paper's form, naive and Kahan's): float64 decides right from
    1e-4 of the height on (inside, and outside past its 1e-5 tolerance); float32 rejects a third of
    the points 0.1% of the height inside an edge, and still some at 2% (measured: 27-35% and 1-3%)."""
    mk64, mk32_ = math_kernels(device_index, "float64"), math_kernels(device_index, "float32")
    rng = np.random.default_rng(11)
    for delta in (1e-4, 1e-3, 1e-2, 1e-1):
        for inside in (True, False):
            A, B, C, P = points_off_an_edge(rng, 400, delta, inside)
            assert wrong_decisions(mk64, A, B, C, P, kind) == 0.0, (delta, inside)
            if not inside:  # outside, float32 is right: the sum grows by about 2 delta
                assert wrong_decisions(mk32_, A, B, C, P, kind) == 0.0, (delta, inside)
    A, B, C, P = points_off_an_edge(rng, 400, 1e-3, True)
    assert wrong_decisions(mk32_, A, B, C, P, kind) > 0.15
    A, B, C, P = points_off_an_edge(rng, 400, 2e-2, True)
    assert wrong_decisions(mk32_, A, B, C, P, kind) > 0.002
    A, B, C, P = points_off_an_edge(rng, 400, 1e-3, True)
    assert wrong_decisions(mk32_, A, B, C, P, "signed") == 0.0


# --------------------------------------------------------------------------
# barycentric precision against the aspect ratio
# --------------------------------------------------------------------------

def thin_triangles(rng, k, aspect, shape):
    """Needles (C just off B) or slivers (C just off the middle of AB) of height aspect x base 1."""
    d = unit(rng.normal(size=(k, 3)))
    p = unit(np.cross(d, rng.normal(size=(k, 3))))
    A = rng.uniform(-1, 1, (k, 3))
    B = A + d
    C = (B if shape == "needle" else A + 0.5 * d) + aspect * p
    return A, B, C


@SETTINGS
@given(seed=st.integers(0, 2 ** 32 - 1), log_aspect=st.floats(-6.0, 0.0),
       shape=st.sampled_from(["needle", "sliver"]))
def test_signed_barycentrics_lose_only_what_rounding_must(mk32, seed, log_aspect, shape):
    """On float32 inputs the signed form's error stays within 4 eps / aspect: rounding a
    coordinate difference by eps moves a point by eps / aspect of the thin side."""
    aspect = 10.0 ** log_aspect
    rng = np.random.default_rng(seed)
    A, B, C = (rounded(mk32, x) for x in thin_triangles(rng, ROWS, aspect, shape))
    w = rng.dirichlet([1, 1, 1], ROWS)
    P = rounded(mk32, w[:, :1] * A + w[:, 1:2] * B + w[:, 2:3] * C)
    want = ref.signed_barycentrics(P, A, B, C)
    got = mk32.bary_signed(P, A, B, C)
    assert_finite(got)
    assert np.abs(got - want).max() <= 4 * EPS32 / aspect


@pytest.mark.parametrize("shape", ["needle", "sliver"])
def test_side_length_barycentrics_lose_precision_where_signed_do_not(device_index, shape):
    """The paper's side-length form against the default, float32, aspect 1 .. 1e-6: for fat
    triangles within 1e-3 (signed: 1e-6); from aspect 1e-2 on 100x worse, and by 1e-3
    they have lost the coordinates (error > 0.05) where the signed form is still within 1e-4.
    The float64 reference of the same form is fine: the loss is float32's."""
    mk32_ = math_kernels(device_index, "float32")
    rng = np.random.default_rng(5)
    for aspect in (1.0, 1e-2, 1e-3, 1e-4, 1e-6):
        A, B, C = (rounded(mk32_, x) for x in thin_triangles(rng, 200, aspect, shape))
        w = rng.dirichlet([1, 1, 1], 200)
        P = rounded(mk32_, w[:, :1] * A + w[:, 1:2] * B + w[:, 2:3] * C)
        want = ref.signed_barycentrics(P, A, B, C)
        signed = np.abs(mk32_.bary_signed(P, A, B, C) - want).max()
        for kahan in (False, True):
            sides = mk32_.bary_sides(P, A, B, C, kahan=kahan)
            assert_finite(sides)
            err = np.abs(sides - np.abs(want)).max()
            if aspect == 1.0:
                assert err < 1e-3 and signed < 1e-6
            elif aspect >= 1e-2:
                assert err > 100 * signed, (aspect, kahan, err, signed)
            else:
                assert err > 0.05 and err > 100 * signed, (aspect, kahan, err, signed)
        if aspect >= 1e-3:
            assert signed < 1e-4
            f64 = ref.side_length_barycentrics(P, A, B, C, kahan=True)
            assert np.abs(f64 - np.abs(want)).max() < 1e-5
