"""Property tests of the float64 reference (clrender.oracle) on its own.

The reference is the oracle of the OpenCL kernels, so it is checked here
against the mathematics of docs/method.md (equations (1)-(5)), hand-computed values
and its own internal consistency, never against the kernels.  Test meshes are
built by hand so this file depends only on clrender.mesh / clrender.scene.
"""
from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest

from clrender.errors import OptionError
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from clrender import oracle as R
from clrender.mesh import Mesh
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions

SETTINGS = settings(max_examples=100, deadline=None)


# --------------------------------------------------------------------------
# hand-built meshes and scenes
# --------------------------------------------------------------------------
def uv_sphere(radius=1.0, segments=16, rings=8, center=(0.0, 0.0, 0.0)) -> Mesh:
    """A UV sphere (poles on z) with exact unit normals, faces counter-clockwise outside."""
    th = np.linspace(0.0, np.pi, rings + 1)
    ph = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    unit = [[0.0, 0.0, 1.0]]
    for k in range(1, rings):
        for p in ph:
            unit.append([np.sin(th[k]) * np.cos(p), np.sin(th[k]) * np.sin(p), np.cos(th[k])])
    unit.append([0.0, 0.0, -1.0])
    unit = np.array(unit)
    nv = len(unit)

    def idx(k, s):
        return 1 + (k - 1) * segments + (s % segments)

    faces = [[0, idx(1, s), idx(1, s + 1)] for s in range(segments)]
    for k in range(1, rings - 1):
        for s in range(segments):
            a, b, c, d = idx(k, s), idx(k + 1, s), idx(k + 1, s + 1), idx(k, s + 1)
            faces += [[a, b, c], [a, c, d]]
    faces += [[nv - 1, idx(rings - 1, s + 1), idx(rings - 1, s)] for s in range(segments)]
    return Mesh(radius * unit + np.asarray(center), np.array(faces, dtype=np.int32), unit, name="uv_sphere")


def quad_mesh(half=1.0, z=0.0, flip=False) -> Mesh:
    """Square [-half, half]^2 in the plane z, two triangles [0,1,2], [0,2,3]."""
    v = np.array([[-half, -half, z], [half, -half, z], [half, half, z], [-half, half, z]], dtype=np.float64)
    f = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
    nrm = np.tile([0.0, 0.0, 1.0], (4, 1))
    if flip:
        f = f[:, ::-1].copy()
        nrm = -nrm
    return Mesh(v, f, nrm, name="quad")


def sphere_scene(w=32, h=32, segments=16, rings=8, n=40.0, projection="perspective") -> Scene:
    cam = Camera(position=(0.3, 0.4, 4.0), focal_point=(0.0, 0.0, 0.0), view_angle=30.0,
                 projection=projection, parallel_scale=1.1)
    lights = [Light(type="directional", direction=(-1.0, -1.0, -1.0)),
              Light(type="point", position=(3.0, 2.0, 4.0), intensity=0.5, attenuation=(1.0, 0.05, 0.01)),
              Light(type="headlight", intensity=0.3, color=(1.0, 0.9, 0.8))]
    return Scene(objects=[SceneObject(uv_sphere(1.0, segments, rings), Material(color=(1.0, 0.6, 0.2), n=n))],
                 lights=lights, camera=cam, render=RenderSettings(w, h, (0.1, 0.2, 0.3)))


# --------------------------------------------------------------------------
# strategies
# --------------------------------------------------------------------------
coord = st.floats(-3.0, 3.0, allow_nan=False)
vec3 = st.tuples(coord, coord, coord).map(np.array)


def unit_near(base, max_deg):
    """Unit vectors within max_deg of ``base``."""
    base = np.asarray(base, dtype=np.float64)

    def build(t):
        theta, phi = t
        a = np.radians(max_deg) * theta
        e = np.cross(base, [1.0, 0.0, 0.0] if abs(base[0]) < 0.9 else [0.0, 1.0, 0.0])
        e /= np.linalg.norm(e)
        g = np.cross(base, e)
        return np.cos(a) * base + np.sin(a) * (np.cos(phi) * e + np.sin(phi) * g)

    return st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 2.0 * np.pi)).map(build)


unit_vec = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda v: 0.1 < np.linalg.norm(v)).map(lambda v: np.array(v) / np.linalg.norm(v))


@st.composite
def normal_triples(draw, spread=40.0):
    base = draw(unit_vec)
    return tuple(draw(unit_near(base, spread)) for _ in range(3))


def _min_angle_deg(A, B, C):
    angs = []
    for p, q, r in ((A, B, C), (B, C, A), (C, A, B)):
        u, v = q - p, r - p
        angs.append(np.degrees(np.arccos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1, 1))))
    return min(angs)


@st.composite
def well_shaped_triangles(draw):
    A, B, C = draw(vec3), draw(vec3), draw(vec3)
    assume(np.linalg.norm(np.cross(B - A, C - A)) > 1e-2)
    assume(_min_angle_deg(A, B, C) > 15.0)
    return A, B, C


weights = st.tuples(st.floats(0.01, 1.0), st.floats(0.01, 1.0), st.floats(0.01, 1.0)).map(
    lambda w: np.array(w) / sum(w))


# --------------------------------------------------------------------------
# normal fields: eq. (2), linear, midpoints
# --------------------------------------------------------------------------
@SETTINGS
@given(normal_triples(spread=70.0))
def test_quadratic_reproduces_vertices_and_spherical_midpoints(ns):
    N1, N2, N3 = ns
    for c, want in [((1, 0, 0), N1), ((0, 1, 0), N2), ((0, 0, 1), N3),
                    ((0.5, 0.5, 0), R.spherical_midpoint(N1, N2)),
                    ((0, 0.5, 0.5), R.spherical_midpoint(N2, N3)),
                    ((0.5, 0, 0.5), R.spherical_midpoint(N3, N1))]:
        got = R.quadratic_normal(np.array(c, dtype=float), N1, N2, N3)
        np.testing.assert_allclose(got, want, atol=1e-12)
    # the midpoint is the normalised sum, unit and equidistant
    M = R.spherical_midpoint(N1, N2)
    np.testing.assert_allclose(np.linalg.norm(M), 1.0, atol=1e-14)
    np.testing.assert_allclose(M @ N1, M @ N2, atol=1e-12)


@SETTINGS
@given(normal_triples(spread=80.0), weights)
def test_linear_and_quadratic_agree_at_vertices_and_are_unit(ns, c):
    N1, N2, N3 = ns
    for e in np.eye(3):
        np.testing.assert_allclose(R.linear_normal(e, N1, N2, N3), R.quadratic_normal(e, N1, N2, N3), atol=1e-12)
    for fn in (R.linear_normal, R.quadratic_normal):
        np.testing.assert_allclose(np.linalg.norm(fn(c, N1, N2, N3)), 1.0, atol=1e-13)


def test_normal_fields_broadcast_and_guards():
    rng = np.random.default_rng(1)
    N = rng.normal(size=(5, 7, 3, 3))
    N /= np.linalg.norm(N, axis=-1, keepdims=True)
    c = rng.dirichlet([1, 1, 1], size=(5, 7))
    for fn in (R.linear_normal, R.quadratic_normal):
        out = fn(c, N[..., 0, :], N[..., 1, :], N[..., 2, :])
        assert out.shape == (5, 7, 3)
        one = fn(c[2, 3], N[2, 3, 0], N[2, 3, 1], N[2, 3, 2])
        np.testing.assert_allclose(out[2, 3], one, atol=1e-15)
    z = np.array([0.0, 0.0, 1.0])
    # the pole: opposite normals, the midpoint falls back to normalize(Ni)
    np.testing.assert_array_equal(R.spherical_midpoint(z, -z), z)
    # a zero linear blend falls back to the largest weight's vertex normal
    x = np.array([1.0, 0.0, 0.0])
    np.testing.assert_array_equal(R.linear_normal(np.array([0.5, 0.5, 0.0]), z, -z, x), z)
    np.testing.assert_array_equal(R.linear_normal(np.array([0.25, 0.25, 0.5]), z, z, -z), -z)


# --------------------------------------------------------------------------
# enlarged triangle (4) and extrapolated normals (5)
# --------------------------------------------------------------------------
@SETTINGS
@given(vec3, vec3, vec3)
def test_enlarged_triangle_contains_original_and_has_7x_area(A, B, C):
    area = np.linalg.norm(np.cross(B - A, C - A)) / 2
    assume(area > 1e-3)
    Ap, Bp, Cp = R.enlarge_triangle(A, B, C)
    np.testing.assert_allclose(Bp, 2 * B - A)
    np.testing.assert_allclose(Cp, 2 * C - B)
    np.testing.assert_allclose(Ap, 2 * A - C)
    area_p = np.linalg.norm(np.cross(Bp - Ap, Cp - Ap)) / 2
    np.testing.assert_allclose(area_p, 7 * area, rtol=1e-9)
    # same orientation, and A, B, C inside (all enlarged barycentrics >= 0)
    assert np.cross(Bp - Ap, Cp - Ap) @ np.cross(B - A, C - A) > 0
    c = R.signed_barycentrics(np.stack([A, B, C]), Ap, Bp, Cp)
    assert np.all(c >= -1e-12)
    # exact values: 7A = 4A' + B' + 2C' (= 4(2A-C) + (2B-A) + 2(2C-B)), cyclically
    np.testing.assert_allclose(c, [[4 / 7, 1 / 7, 2 / 7], [2 / 7, 4 / 7, 1 / 7], [1 / 7, 2 / 7, 4 / 7]], atol=1e-9)
    # so every point of ABC is inside A'B'C'
    P = (np.array([0.2, 0.3, 0.5]) @ np.stack([A, B, C]))
    assert np.all(R.signed_barycentrics(P, Ap, Bp, Cp) > 0)


@SETTINGS
@given(normal_triples(spread=44.0))
def test_extrapolated_normals_unit_and_midpoint_rule(ns):
    NA, NB, NC = ns
    NAp, NBp, NCp = R.extrapolate_normals(NA, NB, NC)
    for n in (NAp, NBp, NCp):
        np.testing.assert_allclose(np.linalg.norm(n), 1.0, atol=1e-13)
    # B is the midpoint of A and B': the spherical midpoint of NA and NB' is NB (angle < 90)
    np.testing.assert_allclose(R.spherical_midpoint(NA, NBp), NB, atol=1e-12)
    np.testing.assert_allclose(R.spherical_midpoint(NB, NCp), NC, atol=1e-12)
    np.testing.assert_allclose(R.spherical_midpoint(NC, NAp), NA, atol=1e-12)
    # and the angle doubles: psi(NA, NB') = 2 psi(NA, NB)
    psi = np.arccos(np.clip(NA @ NB, -1, 1))
    np.testing.assert_allclose(np.arccos(np.clip(NA @ NBp, -1, 1)), 2 * psi, atol=1e-6)


def test_extrapolated_normals_of_equal_normals_are_equal():
    z = np.array([0.0, 0.6, 0.8])
    for n in R.extrapolate_normals(z, z, z):
        np.testing.assert_allclose(n, z, atol=1e-15)


# --------------------------------------------------------------------------
# barycentrics: signed vs side lengths, eq. (3), the needle
# --------------------------------------------------------------------------
@SETTINGS
@given(well_shaped_triangles(), weights)
def test_signed_and_side_length_barycentrics_agree_inside(tri, w):
    A, B, C = tri
    P = w @ np.stack([A, B, C])
    s = R.signed_barycentrics(P, A, B, C)
    np.testing.assert_allclose(s, w, atol=1e-12)
    np.testing.assert_allclose(s.sum(), 1.0, atol=1e-13)
    for kahan in (False, True):
        c = R.side_length_barycentrics(P, A, B, C, kahan=kahan)
        np.testing.assert_allclose(c, s, atol=1e-6)
        assert c.sum() <= 1 + 1e-6


@SETTINGS
@given(well_shaped_triangles(), st.tuples(st.floats(-2.0, 3.0), st.floats(-2.0, 3.0)))
def test_side_length_sum_exceeds_one_outside(tri, ab):
    A, B, C = tri
    w = np.array([1.0 - ab[0] - ab[1], ab[0], ab[1]])
    assume(w.min() < -0.05)
    P = w @ np.stack([A, B, C])
    s = R.signed_barycentrics(P, A, B, C)
    np.testing.assert_allclose(s, w, atol=1e-10)
    assert s.min() < 0
    for kahan in (False, True):
        c = R.side_length_barycentrics(P, A, B, C, kahan=kahan)
        assert np.all(c >= 0)
        assert c.sum() > 1 + 1e-6  # eq. (3)
        np.testing.assert_allclose(c, np.abs(w), atol=1e-6)  # unsigned areas


def test_barycentrics_off_plane_point_projects():
    A, B, C = np.eye(3)[0] * 0, np.array([1.0, 0, 0]), np.array([0.0, 1, 0])
    s = R.signed_barycentrics(np.array([0.25, 0.25, 5.0]), A, B, C)
    np.testing.assert_allclose(s, [0.5, 0.25, 0.25], atol=1e-15)


def test_needle_triangle_side_lengths_lose_precision_signed_keep_it():
    # base 1, height 1e-7: exact barycentrics known (rational in the inputs)
    A, B, C = np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0.5, 1e-7, 0])
    P = np.array([[0.5, 0.5e-7, 0], [0.3, 0.2e-7, 0], [0.7, 0.3e-7, 0]])
    c3 = P[:, 1] / 1e-7
    c2 = P[:, 0] - 0.5 * c3
    exact = np.stack([1 - c2 - c3, c2, c3], axis=-1)
    err_signed = np.abs(R.signed_barycentrics(P, A, B, C) - exact).max()
    err_sides = np.abs(R.side_length_barycentrics(P, A, B, C) - exact).max()
    err_kahan = np.abs(R.side_length_barycentrics(P, A, B, C, kahan=True) - exact).max()
    assert err_signed < 1e-12
    assert err_sides > 1e-5  # cancellation in 4a²b² - (a²+b²-c²)²: ~1e-3 here
    assert err_kahan > 1e-5  # the side lengths themselves lost the height already
    assert err_sides > 1e6 * err_signed


# --------------------------------------------------------------------------
# shading function (1)
# --------------------------------------------------------------------------
def test_shade_directional_hand_computed():
    N = np.array([0.0, 0.0, 1.0])
    V = np.array([0.0, 0.0, 1.0])
    C = np.array([1.0, 0.5, 0.25])
    light = Light(type="directional", direction=(0.0, -1.0, -1.0), color=(1.0, 1.0, 0.5), intensity=0.8)
    ka, kd, ks, n, Ia = 0.2, 0.7, 0.5, 10.0, 0.3
    # L = (0, 1, 1)/sqrt2, N.L = 0.70710678; H = normalize(L + V) at 22.5 deg from N
    ndl = 0.7071067811865476
    ndh = 0.9238795325112867  # cos(pi/8)
    want = Ia * ka * C + 0.8 * np.array([1.0, 1.0, 0.5]) * (kd * C * ndl + ks * ndh**n)
    got = R.shade(np.zeros(3), N, V, C, ka, kd, ks, n, [light], Ia)
    np.testing.assert_allclose(got, want, rtol=1e-14)
    np.testing.assert_allclose(got, [0.06 + 0.8 * (0.4949747468305833 + 0.5 * 0.4530576408488159),
                                     0.03 + 0.8 * (0.24748737341529164 + 0.5 * 0.4530576408488159),
                                     0.015 + 0.4 * (0.12374368670764582 + 0.5 * 0.4530576408488159)], rtol=1e-12)
    # Phong's R.V: R = (0, -1, 1)/sqrt2, R.V = 0.7071
    got = R.shade(np.zeros(3), N, V, C, ka, kd, ks, n, [light], Ia, specular="phong")
    want = Ia * ka * C + 0.8 * np.array([1.0, 1.0, 0.5]) * (kd * C * ndl + ks * ndl**n)
    np.testing.assert_allclose(got, want, rtol=1e-14)


def test_shade_light_kinds_and_back_light():
    P = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    N = np.array([0.0, 0.0, 1.0])
    V = np.array([0.0, 0.0, 1.0])
    C = np.array([1.0, 1.0, 1.0])
    # a light from behind the surface: only the ambient term remains
    back = Light(type="directional", direction=(0.0, 0.0, 1.0))
    np.testing.assert_allclose(R.shade(P, N, V, C, 0.2, 0.7, 0.5, 40, [back], 0.5), 0.1 * np.ones((2, 3)))
    # point light straight above the origin, d = 2, attenuation 1/(1 + 0.5*2 + 0.25*4) = 1/3
    pt = Light(type="point", position=(0.0, 0.0, 2.0), attenuation=(1.0, 0.5, 0.25), intensity=1.5)
    got = R.shade(P[0], N, V, C, 0.0, 0.7, 0.5, 40, [pt], 0.0)
    np.testing.assert_allclose(got, 1.5 / 3 * (0.7 + 0.5) * np.ones(3), rtol=1e-14)
    # headlight: L = -f, here f = -z so L = +z: full diffuse and specular
    hl = Light(type="headlight", intensity=0.5)
    got = R.shade(P, N, V, C, 0.0, 0.7, 0.5, 40, [hl], 0.0, view_dir=np.array([0.0, 0.0, -3.0]))
    np.testing.assert_allclose(got, 0.5 * 1.2 * np.ones((2, 3)), rtol=1e-14)
    # light just below the horizon: N.L < 0 but N.H > 0, the [N.L > 0] gate removes the specular
    graze = Light(type="directional", direction=(0.0, -np.cos(0.1), np.sin(0.1)))
    for spec in ("blinn", "phong"):
        got = R.shade(P, N, np.array([0.0, 0.6, 0.8]), C, 0.2, 0.7, 0.5, 2, [graze], 1.0, specular=spec)
        np.testing.assert_allclose(got, 0.2 * np.ones((2, 3)), rtol=1e-14)
    # per-point material arrays broadcast
    got = R.shade(P, N, V, np.array([[1.0, 0, 0], [0, 1.0, 0]]), np.array([0.1, 0.2]), 0.0, 0.0, 1.0, [], 1.0)
    np.testing.assert_allclose(got, [[0.1, 0, 0], [0, 0.2, 0]])


# --------------------------------------------------------------------------
# camera, patterns
# --------------------------------------------------------------------------
def test_sample_offsets_patterns():
    s = R.sample_offsets("stratified", 4)
    np.testing.assert_array_equal(s, [[0.25, 0.25], [0.75, 0.25], [0.25, 0.75], [0.75, 0.75]])
    np.testing.assert_array_equal(R.sample_offsets("stratified", 1), [[0.5, 0.5]])
    r2 = R.sample_offsets("r2", 3)
    g = 1.32471795724474602596
    np.testing.assert_allclose(r2, [[0.5, 0.5], [(0.5 + 1 / g) % 1, (0.5 + 1 / g**2) % 1],
                                    [(0.5 + 2 / g) % 1, (0.5 + 2 / g**2) % 1]], atol=1e-15)
    assert np.all((R.sample_offsets("r2", 256) >= 0) & (R.sample_offsets("r2", 256) < 1))
    with pytest.raises(OptionError, match="stratified pattern needs a square count, got 8"):
        R.sample_offsets("stratified", 8)


def test_concentric_disk_maps_square_to_disk_area_preserving():
    off = R.sample_offsets("stratified", 64 * 64)
    d = R.concentric_disk(off)
    r = np.linalg.norm(d, axis=-1)
    assert r.max() <= 1.0 + 1e-12
    np.testing.assert_allclose(np.mean(r**2), 0.5, atol=1e-3)  # uniform on the disk
    np.testing.assert_allclose(R.concentric_disk(np.array([0.5, 0.5])), [0.0, 0.0])
    np.testing.assert_allclose(R.concentric_disk(np.array([1.0, 0.5])), [1.0, 0.0], atol=1e-15)


def test_camera_frame_and_rays():
    sc = sphere_scene(w=6, h=4)
    pos, f, r, u = R.camera_frame(sc.camera)
    np.testing.assert_allclose([f @ f, r @ r, u @ u, f @ r, f @ u, r @ u], [1, 1, 1, 0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(np.cross(r, u), -f, atol=1e-15)  # right-handed, looking down -z_view
    o, d = R.sample_rays(sc, [[0.0, 1.0]])  # top-left corner of pixel (0, 0): window (0, H)
    t = np.tan(np.radians(sc.camera.view_angle) / 2)
    want = f - t * 1.5 * r + t * u
    np.testing.assert_allclose(d[0, 0, 0], want / np.linalg.norm(want), atol=1e-15)
    np.testing.assert_allclose(o[0, 0, 0], pos)
    assert d.shape == (4, 6, 1, 3)
    # row 0 is the top: its rays point more along u than the bottom row's
    assert d[0, 0, 0] @ u > d[-1, 0, 0] @ u
    # parallel: origins on the image plane, directions all f
    sp = sphere_scene(w=6, h=4, projection="parallel")
    o, d = R.sample_rays(sp, [[1.0, 0.0]])  # bottom-right corner of pixel (W-1, H-1)
    np.testing.assert_allclose(o[-1, -1, 0], pos + 1.1 * 1.5 * r - 1.1 * u, atol=1e-15)
    np.testing.assert_allclose(d[-1, -1, 0], f, atol=1e-15)


@pytest.mark.parametrize("scale", [1.0, 1e-13, 1e13])
def test_clipping_range_from_bounds_and_explicit(scale):
    """Hand-computed: the eye on the z axis 4 from the unit sphere sees depths 3..5, so
    near = 0.99 * 3 and far = 1.01 * 5 + 1e-9 * 5 (the margin relative to the scene), at any scale."""
    from clrender.camera import clipping_range as host_clipping_range

    sc = Scene(objects=[SceneObject(uv_sphere(scale, 16, 8))],
               camera=Camera(position=(0.0, 0.0, 4.0 * scale), focal_point=(0.0, 0.0, 0.0)))
    for got in (R.clipping_range(sc), host_clipping_range(sc)):
        np.testing.assert_allclose(got, (2.97 * scale, 5.050000005 * scale), rtol=1e-12)
    sc2 = replace(sc, camera=replace(sc.camera, clipping_range=(0.5, 9.0)))
    assert R.clipping_range(sc2) == (0.5, 9.0)
    assert host_clipping_range(sc2) == (0.5, 9.0)


# --------------------------------------------------------------------------
# nearest hits
# --------------------------------------------------------------------------
def _quad_scene(**cam):
    return Scene(objects=[SceneObject(quad_mesh())], camera=Camera(**cam), render=RenderSettings(8, 8))


def test_nearest_hits_two_triangle_quad():
    sc = _quad_scene(position=(0.0, 0.0, 3.0))
    down = np.array([0.0, 0.0, -1.0])
    o = np.array([[0.5, -0.5, 2.0],  # below the diagonal y = x: face 0
                  [-0.5, 0.5, 2.0],  # above it: face 1
                  [0.25, 0.25, 2.0],  # on the shared diagonal: tie -> lowest id
                  [2.0, 0.0, 2.0],  # outside
                  [1.0, 1.0, 2.0]])  # shared corner, edges inclusive
    face, t, c = R.nearest_hits(sc, o, down)
    np.testing.assert_array_equal(face, [0, 1, 0, -1, 0])
    np.testing.assert_allclose(t[[0, 1, 2, 4]], 2.0)
    assert np.isinf(t[3]) and np.all(np.isnan(c[3]))
    V = quad_mesh().vertices
    F = quad_mesh().faces
    for k in (0, 1, 2, 4):
        P = c[k] @ V[F[face[k]]]
        np.testing.assert_allclose(P, o[k] + t[k] * down, atol=1e-15)
    np.testing.assert_allclose(c[0], [0.25, 0.5, 0.25], atol=1e-15)
    # two-sided: a ray from below hits too; a ray pointing away or parallel does not
    face, t, _ = R.nearest_hits(sc, np.array([[0.5, -0.5, -2.0], [0.5, -0.5, 2.0], [0.0, 0.0, 0.0]]),
                                np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]))
    np.testing.assert_array_equal(face, [0, -1, -1])
    np.testing.assert_allclose(t[0], 2.0)
    # near plane: a hit closer than near does not count
    sc2 = replace(sc, camera=replace(sc.camera, clipping_range=(3.5, 10.0)))
    face, _, _ = R.nearest_hits(sc2, np.array([0.5, -0.5, 3.0]), down)
    assert face == -1
    # the nearest of two stacked quads wins, face ids concatenate over objects
    sc3 = replace(sc, objects=[SceneObject(quad_mesh(z=0.0)), SceneObject(quad_mesh(z=1.0))])
    face, t, _ = R.nearest_hits(sc3, np.array([[0.5, -0.5, 2.0], [0.5, -0.5, -2.0]]),
                                np.array([[0.0, 0, -1], [0.0, 0, 1]]))
    np.testing.assert_array_equal(face, [2, 0])
    np.testing.assert_allclose(t, [1.0, 2.0])


def test_tiny_scene_scale_invariance():
    # the reference has no absolute length thresholds in geometry: a sphere 1e-7 in size renders the same
    big = sphere_scene(w=16, h=16, segments=10, rings=5)
    small = replace(big, objects=[SceneObject(Mesh(o.mesh.vertices * 1e-7, o.mesh.faces, o.mesh.normals),
                                              o.material) for o in big.objects],
                    camera=replace(big.camera, position=tuple(1e-7 * np.array(big.camera.position))),
                    lights=[big.lights[0], big.lights[2]])
    big = replace(big, lights=[big.lights[0], big.lights[2]])
    for mode in ("flat", "phong", "footprint"):
        a = R.render_reference(big, ShadingOptions(mode=mode, samples=4))
        b = R.render_reference(small, ShadingOptions(mode=mode, samples=4))
        np.testing.assert_array_equal(a["face"], b["face"])
        np.testing.assert_allclose(a["rgb"], b["rgb"], atol=1e-9)


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
def test_nearest_hits_culling_matches_brute_force(projection):
    sc = sphere_scene(w=24, h=20, projection=projection)
    o, d = R.sample_rays(sc, R.sample_offsets("r2", 5))
    fa, ta, ca = R.nearest_hits(sc, o, d)
    fb, tb, cb = R.nearest_hits(sc, o, d, accelerate=False)
    np.testing.assert_array_equal(fa, fb)
    np.testing.assert_array_equal(ta, tb)
    np.testing.assert_array_equal(ca, cb)
    assert 0.2 < np.mean(fa >= 0) < 0.9


# --------------------------------------------------------------------------
# footprints
# --------------------------------------------------------------------------
def test_parallel_footprint_is_the_pixel_square():
    W, H, s = 8, 6, 1.0
    sc = Scene(objects=[SceneObject(quad_mesh(half=5.0))],
               camera=Camera(position=(0.0, 0.0, 4.0), projection="parallel", parallel_scale=s),
               render=RenderSettings(W, H))
    k = 3
    opts = ShadingOptions(mode="footprint", samples=k * k, pattern="stratified", footprint="quad")
    fp = R.footprint_samples(sc, opts)
    assert np.all(fp["face"] >= 0) and np.all(fp["valid"])
    h = 2 * s / H  # the pixel's side on the plane
    off = R.sample_offsets("stratified", k * k)
    for j in range(H):
        for i in range(W):
            x0 = (2 * i / W - 1) * s * W / H
            y0 = (2 * (H - 1 - j) / H - 1) * s
            want = np.stack([x0 + off[:, 0] * h, y0 + off[:, 1] * h, np.zeros(k * k)], axis=-1)
            np.testing.assert_allclose(fp["P"][j, i], want, atol=1e-14)
    P = fp["P"][2, 3]
    np.testing.assert_allclose(P[1] - P[0], [h / k, 0, 0], atol=1e-14)  # spacing 2s/(H k)
    np.testing.assert_allclose(P[k] - P[0], [0, h / k, 0], atol=1e-14)
    np.testing.assert_allclose(fp["J"][2, 3], [[h, 0], [0, h], [0, 0]], atol=1e-15)
    # the ellipse footprint is then the disk of the pixel's area around the centre
    fe = R.footprint_samples(sc, opts.with_(footprint="ellipse", samples=64))
    rad = np.linalg.norm(fe["P"][2, 3] - fe["Pc"][2, 3], axis=-1)
    assert rad.max() <= h / np.sqrt(np.pi) * (1 + 1e-12)
    np.testing.assert_allclose(fe["Pc"][2, 3], [(2 * 3.5 / W - 1) * s * W / H, (2 * 3.5 / H - 1) * s, 0], atol=1e-14)


def test_footprint_rejects_samples_behind_the_origin():
    # a huge floor y = -1 and a camera pitched down so the horizon crosses pixel row 2 at
    # window y = 2.7: its centre ray (y = 2.5) hits the floor, its upper samples (y = 2.75) point away
    H = 5
    t = np.tan(np.radians(30.0) / 2)
    floor = Mesh(np.array([[-1e4, -1.0, -1e4], [1e4, -1.0, -1e4], [1e4, -1.0, 2.0], [-1e4, -1.0, 2.0]]),
                 np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32), np.tile([0.0, 1, 0], (4, 1)))
    sc = Scene(objects=[SceneObject(floor)],
               camera=Camera(position=(0.0, 0.0, 0.0), focal_point=(0.0, -0.08 * t, -1.0), view_angle=30.0,
                             clipping_range=(0.01, 1e5)),
               render=RenderSettings(4, H))
    fp = R.footprint_samples(sc, ShadingOptions(mode="footprint", samples=4, max_anisotropy=np.inf))
    assert np.all(fp["face"][2] >= 0) and np.all(fp["face"][:2] < 0)
    np.testing.assert_array_equal(fp["valid"][2], np.tile([True, True, False, False], (4, 1)))
    assert np.all(fp["valid"][3:])
    out = R.render_reference(sc, ShadingOptions(mode="footprint", samples=4, edges="clip"))
    assert np.all(np.isfinite(out["rgb"]))


def test_footprint_falls_back_to_the_centre_when_no_sample_is_accepted():
    # a triangle a tenth of a pixel wide around a pixel centre: no stratified sample lands in it
    W = H = 4
    h = 2.0 / H  # pixel side on the plane z = 0 (parallel_scale 1)
    cx, cy = (2 * 1.5 / W - 1), (2 * 2.5 / H - 1)  # centre of pixel (col 1, row 1)
    e = 0.05 * h
    nrm = np.array([[0.3, 0.0, 1.0], [0.0, 0.3, 1.0], [-0.3, -0.3, 1.0]])
    tri = Mesh(np.array([[cx - e, cy - e, 0.0], [cx + e, cy - e, 0.0], [cx, cy + e, 0.0]]),
               np.array([[0, 1, 2]], dtype=np.int32), nrm / np.linalg.norm(nrm, axis=1, keepdims=True))
    sc = Scene(objects=[SceneObject(tri)], camera=Camera(position=(0.0, 0.0, 4.0), projection="parallel"),
               render=RenderSettings(W, H, (0.5, 0.5, 0.5)))
    phong = R.render_reference(sc, ShadingOptions(mode="quadratic"))
    assert (phong["face"] >= 0).sum() == 1 and phong["face"][1, 1] == 0
    for edges in ("clip", "enlarged"):
        out = R.render_reference(sc, ShadingOptions(mode="footprint", samples=16, edges=edges))
        np.testing.assert_allclose(out["rgb"], phong["rgb"], atol=1e-12)
    # supersampling sees the triangle in none of its samples: background
    ss = R.render_reference(sc, ShadingOptions(mode="supersample", samples=16))
    np.testing.assert_allclose(ss["rgb"], 0.5)


def test_anisotropy_clamp_limits_the_elongation():
    # a plane seen at a grazing angle under perspective
    mesh = Mesh(np.array([[-3.0, -1, -20], [3.0, -1, -20], [3.0, -1, 2], [-3.0, -1, 2]]),
                np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32), np.tile([0.0, 1, 0], (4, 1)))
    sc = Scene(objects=[SceneObject(mesh)], camera=Camera(position=(0.0, -0.9, 3.0), focal_point=(0.0, -0.9, 0.0)),
               render=RenderSettings(16, 16))
    base = ShadingOptions(mode="footprint", samples=64, footprint="ellipse")
    free = R.footprint_samples(sc, base.with_(max_anisotropy=np.inf))
    for amax in (2.0, 4.0):
        fp = R.footprint_samples(sc, base.with_(max_anisotropy=amax))
        disk = R.concentric_disk(fp["offsets"]) / np.sqrt(np.pi)
        checked = 0
        for j, i in zip(*np.nonzero(fp["face"] >= 0)):
            sv = np.linalg.svd(fp["J"][j, i], compute_uv=False)
            # the clamped footprint is Pc + J' disk; recover J' by least squares
            Jp, *_ = np.linalg.lstsq(disk, fp["P"][j, i] - fp["Pc"][j, i], rcond=None)
            svp = np.linalg.svd(Jp.T, compute_uv=False)
            if sv[0] > amax * sv[1]:
                np.testing.assert_allclose(svp, [amax * sv[1], sv[1]], rtol=1e-9)
                checked += 1
            else:
                np.testing.assert_allclose(fp["P"][j, i], free["P"][j, i], atol=1e-12)
        assert checked > 10
    # the points stay in the plane y = -1
    np.testing.assert_allclose(fp["P"][fp["face"] >= 0][..., 1], -1.0, atol=1e-12)


@pytest.mark.parametrize("footprint", ["quad", "ellipse"])
@pytest.mark.parametrize("field,edges", [("extend", "enlarged"), ("hybrid", "enlarged"), ("extend", "clip"),
                                         ("hybrid", "clip")])
def test_one_centre_sample_footprint_equals_phong_and_quadratic(footprint, field, edges):
    sc = sphere_scene(w=32, h=32, segments=12, rings=6)
    opts = ShadingOptions(mode="footprint", samples=1, footprint=footprint, field=field, edges=edges)
    phong = R.render_reference(sc, ShadingOptions(mode="phong"))
    quad = R.render_reference(sc, ShadingOptions(mode="quadratic"))
    fl = R.render_reference(sc, opts.with_(normals="linear"))
    fq = R.render_reference(sc, opts.with_(normals="quadratic"))
    np.testing.assert_array_equal(fl["face"], phong["face"])
    assert np.mean(phong["face"] >= 0) > 0.3
    np.testing.assert_allclose(fl["rgb"], phong["rgb"], atol=1e-11)
    np.testing.assert_allclose(fq["rgb"], quad["rgb"], atol=1e-11)
    assert np.abs(phong["rgb"] - quad["rgb"]).max() > 1e-4  # the two fields do differ


def test_planar_uniform_scene_every_mode_agrees():
    # parallel view of a plane with constant normals and a directional light: constant colour
    sc = Scene(objects=[SceneObject(quad_mesh(half=5.0))],
               camera=Camera(position=(0.0, 0.0, 4.0), projection="parallel"),
               lights=[Light(direction=(-1.0, -0.5, -2.0))], render=RenderSettings(10, 8))
    want = R.shade(np.zeros(3), np.array([0, 0, 1.0]), np.array([0, 0, 1.0]), (1, 1, 1), 0.2, 0.7, 0.5, 40,
                   sc.lights, sc.ambient)
    for opts in [ShadingOptions(mode=m) for m in ("flat", "gouraud", "phong", "quadratic")] + [
        ShadingOptions(mode="supersample", samples=4), ShadingOptions(mode="footprint", samples=9),
        ShadingOptions(mode="footprint", samples=8, pattern="r2", field="enlarged", barycentric="kahan"),
        ShadingOptions(mode="footprint", samples=4, footprint="ellipse", field="hybrid", barycentric="sides")]:
        out = R.render_reference(sc, opts)
        np.testing.assert_allclose(out["rgb"], np.broadcast_to(want, (8, 10, 3)), atol=1e-13, err_msg=opts.mode)


@pytest.mark.parametrize("mode", ["flat", "gouraud", "phong", "quadratic", "footprint", "supersample"])
def test_back_faces_are_shaded_as_front_faces(mode):
    # a tilted quad seen from its back equals the reversed quad (normals flipped) seen from the same side
    tilt = np.array([[1.0, 0, 0], [0, np.cos(0.4), -np.sin(0.4)], [0, np.sin(0.4), np.cos(0.4)]])

    def scene(flip):
        m = quad_mesh(half=1.0, flip=flip)
        nrm = m.normals @ tilt.T + np.array([[0.1, 0, 0], [0, 0.1, 0], [-0.1, 0, 0], [0, -0.1, 0]]) * (-1 if flip else 1)
        m = Mesh(m.vertices @ tilt.T, m.faces, nrm / np.linalg.norm(nrm, axis=1, keepdims=True))
        return Scene(objects=[SceneObject(m)], camera=Camera(position=(0.2, 0.1, -4.0)),
                     lights=[Light(direction=(0.3, -0.5, 1.0))], render=RenderSettings(12, 12))

    opts = ShadingOptions(mode=mode, samples=4)
    a = R.render_reference(scene(False), opts)
    b = R.render_reference(scene(True), opts)
    assert np.mean(a["face"] >= 0) > 0.2
    np.testing.assert_allclose(a["rgb"], b["rgb"], atol=1e-12)
    assert a["rgb"][a["face"] >= 0].max() > 0.3  # lit: the normals were flipped towards the light side


def test_gouraud_interpolates_vertex_colours():
    sc = sphere_scene(w=24, h=24, segments=10, rings=5)
    out = R.render_reference(sc, ShadingOptions(mode="gouraud"))
    geo = R.flatten_scene(sc)
    face, t, c = R.nearest_hits(sc, *[x[:, :, 0] for x in R.sample_rays(sc, [[0.5, 0.5]])])
    j, i = np.argwhere(face >= 0)[len(np.argwhere(face >= 0)) // 2]
    F = face[j, i]
    _, f, _, _ = R.camera_frame(sc.camera)
    cols = [R.shade(P, N, R.view_vectors(sc, P), (1.0, 0.6, 0.2), 0.2, 0.7, 0.5, 40.0, sc.lights, sc.ambient,
                    view_dir=f) for P, N in ((geo.A[F], geo.NA[F]), (geo.B[F], geo.NB[F]), (geo.C[F], geo.NC[F]))]
    np.testing.assert_allclose(out["rgb"][j, i], c[j, i] @ np.stack(cols), atol=1e-14)
    np.testing.assert_array_equal(out["rgb"][face < 0], np.broadcast_to((0.1, 0.2, 0.3), ((face < 0).sum(), 3)))


def test_footprint_converges_towards_supersampling_in_the_interior():
    # docs/method.md's measurement in miniature: extend field, enlarged edges beat 1-sample Phong
    sc = sphere_scene(w=32, h=32, segments=12, rings=6, n=200.0)
    gt = R.render_reference(sc, ShadingOptions(mode="supersample", samples=144, normals="linear"))
    inner = gt["face"] >= 0
    for _ in range(2):
        p = np.pad(inner, 1)
        inner = p[1:-1, 1:-1] & p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]

    def rmse(o):
        return np.sqrt(np.mean((o["rgb"] - gt["rgb"])[inner] ** 2))

    phong = rmse(R.render_reference(sc, ShadingOptions(mode="phong")))
    fp = rmse(R.render_reference(sc, ShadingOptions(mode="footprint", samples=16, normals="linear")))
    assert fp < 0.5 * phong


def test_render_speed_64px_500_triangles_16spp():
    sc = sphere_scene(w=64, h=64, segments=24, rings=12)  # 528 triangles
    assert sum(o.mesh.n_faces for o in sc.objects) == 528
    for opts in (ShadingOptions(mode="supersample", samples=16), ShadingOptions(mode="footprint", samples=16)):
        t0 = time.perf_counter()
        out = R.render_reference(sc, opts)
        assert time.perf_counter() - t0 < 10.0
        assert np.all(np.isfinite(out["rgb"]))


def test_unknown_options_raise():
    sc = sphere_scene(w=4, h=4)
    for bad, named in ((dict(mode="toksvig"), "mode"), (dict(mode="footprint", field="nope"), "field"),
                       (dict(mode="footprint", edges="x"), "edges"),
                       (dict(mode="footprint", barycentric="x"), "barycentric"),
                       (dict(mode="footprint", footprint="x"), "footprint"),
                       (dict(mode="phong", specular="x"), "specular"),
                       (dict(mode="supersample", samples=3), "samples")):
        with pytest.raises(OptionError, match=f"^{named}: "):  # the option named, not any exception
            R.render_reference(sc, ShadingOptions(**bad))
