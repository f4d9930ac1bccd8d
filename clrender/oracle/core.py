"""Independent float64 numpy reference of every formula and every render mode.

This module is the oracle the OpenCL kernels are tested against.  It is written
from the specification (``docs/method.md`` for the formulas, ``docs/design.md`` for the
shading function, the camera and the numerics), not from the kernels, and it
favours clarity over speed while staying vectorised: a 64 x 64 image of a
~500-triangle mesh at 16 samples per pixel renders in a few seconds.

Conventions
-----------
* float64 throughout; vectors live in the last axis and every formula
  broadcasts over the leading axes.
* Barycentric coordinates ``c = (c1, c2, c3)`` are the weights of the
  triangle's vertices ``(A, B, C)`` = ``(P1, P2, P3)`` in that order.
* Equation numbers ``(1)``..``(5)`` refer to ``docs/method.md``.
* Window coordinates: ``x`` to the right, ``y`` *upward*; image row 0 is the
  top row, so pixel ``(col i, row j)`` spans ``x in [i, i+1)`` and
  ``y in [H-1-j, H-j)``.

Public API
----------
Formulas: :func:`signed_barycentrics`, :func:`side_length_barycentrics`,
:func:`spherical_midpoint`, :func:`linear_normal`, :func:`quadratic_normal`,
:func:`enlarge_triangle`, :func:`extrapolate_normals`, :func:`shade`.
Camera: :func:`camera_frame`, :func:`clipping_range`, :func:`window_rays`,
:func:`sample_rays`, :func:`view_vectors`.  Patterns: :func:`sample_offsets`,
:func:`concentric_disk`.  Geometry: :func:`flatten_scene`,
:func:`nearest_hits`.  Rendering: :func:`render_reference` and one small
function per mode (``render_flat`` ... ``render_footprint``), plus
:func:`footprint_samples` (the footprint's sample points, for tests).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from clrender.errors import OptionError
from clrender.oracle.texture import sample_texture
from clrender.scene import Camera, Light, Scene, ShadingOptions, world_lights

__all__ = [
    "PLASTIC",
    "signed_barycentrics",
    "containing_faces",
    "surface_data",
    "side_length_barycentrics",
    "spherical_midpoint",
    "linear_normal",
    "quadratic_normal",
    "enlarge_triangle",
    "extrapolate_normals",
    "shade",
    "camera_frame",
    "clipping_range",
    "window_rays",
    "sample_rays",
    "view_vectors",
    "sample_offsets",
    "concentric_disk",
    "footprint_pilot",
    "PILOT_RADII",
    "FlatGeometry",
    "flatten_scene",
    "nearest_hits",
    "footprint_jacobian",
    "footprint_samples",
    "render_flat",
    "render_gouraud",
    "render_phong",
    "render_quadratic",
    "render_supersample",
    "render_footprint",
    "render_reference",
]

#: The plastic number g (real root of x^3 = x + 1), the R2 sequence's base.
PLASTIC = 1.32471795724474602596

#: Guard below which a vector is treated as zero (unit-vector inputs).
_TINY = 1e-12

#: Tolerance of the side-length "outside" test: sum > 1 + _SIDES_TOL, eq. (3).
_SIDES_TOL = 1e-6

#: Ray/plane "nearly parallel" threshold, relative: |n.d| < _PARALLEL |n||d|.
_PARALLEL = 1e-12


# --------------------------------------------------------------------------
# small vector helpers
# --------------------------------------------------------------------------
def _f64(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = np.broadcast_arrays(a, b)
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def _scaled(a: np.ndarray) -> np.ndarray:
    """a / max|a_i| (a itself where 0): the direction, whatever the length's magnitude."""
    m = float(np.max(np.abs(a)))
    return a / m if m > 0 and np.isfinite(m) else a


def _normalize(a: np.ndarray, fallback: Optional[np.ndarray] = None) -> np.ndarray:
    """a/|a|; where |a| < _TINY the (broadcast) ``fallback`` or 0."""
    n = _norm(a)
    small = n < _TINY
    with np.errstate(invalid="ignore", divide="ignore"):
        out = a / np.where(small, 1.0, n)[..., None]
    if np.any(small):
        fb = np.zeros_like(out) if fallback is None else np.broadcast_to(fallback, out.shape)
        out = np.where(small[..., None], fb, out)
    return out


# --------------------------------------------------------------------------
# formulas
# --------------------------------------------------------------------------
def signed_barycentrics(P, A, B, C) -> np.ndarray:
    """Signed barycentric coordinates of ``P`` with respect to triangle ``ABC``.

    Each coordinate is a signed sub-triangle area over the whole area, the
    areas being cross products projected on the triangle's normal
    ``n = (B - A) x (C - A)``::

        c1 = ((B - P) x (C - P)).n / n.n      (weight of A)
        c2 = ((C - P) x (A - P)).n / n.n      (weight of B)
        c3 = ((A - P) x (B - P)).n / n.n      (weight of C)

    ``P`` is (implicitly) projected onto the triangle's plane.  The three are
    computed independently (no ``1 - c2 - c3``), so each keeps full relative
    precision; their sum is 1 up to rounding.  Outside the triangle at least
    one is negative.

    Parameters
    ----------
    P, A, B, C : array_like (..., 3)
        The point and the triangle's vertices (broadcast together).

    Returns
    -------
    ndarray (..., 3)
        ``(c1, c2, c3)``; NaN/inf for a degenerate (zero-area) triangle.
    """
    P, A, B, C = (_f64(x) for x in (P, A, B, C))
    n = _cross(B - A, C - A)
    nn = _dot(n, n)
    a, b, c = A - P, B - P, C - P
    with np.errstate(invalid="ignore", divide="ignore"):
        c1 = _dot(_cross(b, c), n) / nn
        c2 = _dot(_cross(c, a), n) / nn
        c3 = _dot(_cross(a, b), n) / nn
    return np.stack([c1, c2, c3], axis=-1)


def _area_from_sides(a, b, c, kahan: bool) -> np.ndarray:
    """Triangle area from side lengths.

    Naive (the paper's form): ``4 Area = sqrt(4 a^2 b^2 - (a^2 + b^2 - c^2)^2)``
    where ``a, b`` are the sides adjacent to one corner and ``c`` the side
    opposite it.  Kahan: sides sorted ``x >= y >= z`` and
    ``Area = 1/4 sqrt((x + (y + z)) (z - (x - y)) (z + (x - y)) (x + (y - z)))``.
    A negative radicand (rounding, or lengths that violate the triangle
    inequality) is clamped to 0.
    """
    if not kahan:
        a2, b2, c2 = a * a, b * b, c * c
        q = 4.0 * a2 * b2 - (a2 + b2 - c2) ** 2
    else:
        s = -np.sort(-np.stack(np.broadcast_arrays(a, b, c), axis=-1), axis=-1)  # descending
        x, y, z = s[..., 0], s[..., 1], s[..., 2]
        q = (x + (y + z)) * (z - (x - y)) * (z + (x - y)) * (x + (y - z))
    return 0.25 * np.sqrt(np.maximum(q, 0.0))


def side_length_barycentrics(P, A, B, C, kahan: bool = False) -> np.ndarray:
    """The paper's barycentrics from side lengths: unsigned area ratios.

    ``c1 = Area(P, B, C) / Area(A, B, C)`` and cyclically
    (``c2 = Area(P, C, A)/.., c3 = Area(P, A, B)/..``), each area from side
    lengths only (see ``_area_from_sides``).  For a sub-triangle ``(P, Pj, Pk)``
    the naive form takes ``a = |P - Pj|``, ``b = |P - Pk|`` (the sides at the
    point, "index 0 = the point" in docs/method.md) and ``c = |Pj - Pk|``; for the
    whole triangle ``a = |A - B|``, ``b = |A - C|``, ``c = |B - C|``.

    The coordinates are unsigned, so inside the triangle they sum to 1 and
    outside their sum exceeds 1: equation (3).  The callers in this module
    treat ``sum > 1 + 1e-6`` as "outside".

    Parameters
    ----------
    P, A, B, C : array_like (..., 3)
    kahan : bool
        Use Kahan's numerically stable Heron formula (sorted sides) instead
        of the naive form.  Neither recovers precision already lost when the
        side lengths themselves were rounded (needle triangles).

    Returns
    -------
    ndarray (..., 3)
        ``(c1, c2, c3)``, all >= 0; NaN/inf for a zero-area triangle.
    """
    P, A, B, C = (_f64(x) for x in (P, A, B, C))
    pa, pb, pc = _norm(P - A), _norm(P - B), _norm(P - C)
    ab, bc, ca = _norm(A - B), _norm(B - C), _norm(C - A)
    whole = _area_from_sides(ab, ca, bc, kahan)
    s1 = _area_from_sides(pb, pc, bc, kahan)
    s2 = _area_from_sides(pc, pa, ca, kahan)
    s3 = _area_from_sides(pa, pb, ab, kahan)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.stack([s1, s2, s3], axis=-1) / whole[..., None]


def spherical_midpoint(Ni, Nj) -> np.ndarray:
    """Spherical midpoint ``M_ij = (Ni + Nj) / |Ni + Nj|`` of two unit normals (eq. (2)).

    ``|Ni + Nj|`` is computed directly (not as ``sqrt(2(1 + Ni.Nj))``, which
    loses precision near the pole, docs/design.md "Numerics").

    Parameters
    ----------
    Ni, Nj : array_like (..., 3)

    Returns
    -------
    ndarray (..., 3)
        Unit vectors.  At the pole (``|Ni + Nj| < 1e-12``, opposite normals,
        where the midpoint is undefined) the fallback is ``Ni / |Ni|``.
    """
    Ni, Nj = np.broadcast_arrays(_f64(Ni), _f64(Nj))
    return _normalize(Ni + Nj, fallback=_normalize(Ni))


def _largest_weight_normal(c, N1, N2, N3) -> np.ndarray:
    """Unit normal of the vertex with the largest barycentric weight."""
    k = np.argmax(c, axis=-1)[..., None]
    N1, N2, N3 = np.broadcast_arrays(N1, N2, N3)
    pick = np.where(k == 0, N1, np.where(k == 1, N2, N3))
    return _normalize(pick)


def linear_normal(c, N1, N2, N3) -> np.ndarray:
    """Phong's interpolated normal ``normalize(c1 N1 + c2 N2 + c3 N3)``.

    Parameters
    ----------
    c : array_like (..., 3)
        Barycentric coordinates (may lie outside [0, 1]: extrapolation).
    N1, N2, N3 : array_like (..., 3)
        Vertex normals.

    Returns
    -------
    ndarray (..., 3)
        Unit normal.  Where the blend's length is below 1e-12 it falls back
        to the normal of the vertex with the largest weight.
    """
    c, N1, N2, N3 = (_f64(x) for x in (c, N1, N2, N3))
    blend = c[..., 0:1] * N1 + c[..., 1:2] * N2 + c[..., 2:3] * N3
    return _normalize(blend, fallback=_largest_weight_normal(c, N1, N2, N3))


def quadratic_normal(c, N1, N2, N3) -> np.ndarray:
    """The paper's quadratic (6-node) normal field, equation (2), normalised.

    ``N(c) = sum_i Ni ci (2ci - 1) + 4 M12 c1 c2 + 4 M23 c2 c3 + 4 M31 c3 c1``
    with ``Mij`` the spherical midpoints.  It reproduces ``Ni`` at the
    vertices and ``Mij`` at the edge midpoints.

    Parameters
    ----------
    c : array_like (..., 3)
    N1, N2, N3 : array_like (..., 3)

    Returns
    -------
    ndarray (..., 3)
        Unit normal; where the blend (whose weights go negative) is shorter
        than 1e-12 the fallback is the largest-weight vertex's normal.
    """
    c, N1, N2, N3 = (_f64(x) for x in (c, N1, N2, N3))
    c1, c2, c3 = c[..., 0:1], c[..., 1:2], c[..., 2:3]
    M12 = spherical_midpoint(N1, N2)
    M23 = spherical_midpoint(N2, N3)
    M31 = spherical_midpoint(N3, N1)
    blend = (
        N1 * (c1 * (2.0 * c1 - 1.0))
        + N2 * (c2 * (2.0 * c2 - 1.0))
        + N3 * (c3 * (2.0 * c3 - 1.0))
        + M12 * (4.0 * c1 * c2)
        + M23 * (4.0 * c2 * c3)
        + M31 * (4.0 * c3 * c1)
    )  # eq. (2)
    return _normalize(blend, fallback=_largest_weight_normal(c, N1, N2, N3))


def enlarge_triangle(A, B, C):
    """The enlarged triangle of equation (4): each side doubled, going A->B->C.

    ``B' = 2B - A``, ``C' = 2C - B``, ``A' = 2A - C``.  ``A'B'C'`` contains
    ``ABC`` and has 7 times its area.

    Returns
    -------
    (A', B', C') : tuple of ndarray (..., 3)
    """
    A, B, C = (_f64(x) for x in (A, B, C))
    return 2.0 * A - C, 2.0 * B - A, 2.0 * C - B


def extrapolate_normals(NA, NB, NC):
    """Vertex normals of the enlarged triangle, equation (5) (reflection form).

    ``NB' = 2(NA.NB) NB - NA``, ``NC' = 2(NB.NC) NC - NB``,
    ``NA' = 2(NC.NA) NA - NC``: the reflection of the previous vertex's normal
    about this one's, so unit when the inputs are unit (not renormalised).

    Returns
    -------
    (NA', NB', NC') : tuple of ndarray (..., 3)
    """
    NA, NB, NC = (_f64(x) for x in (NA, NB, NC))
    NBp = 2.0 * _dot(NA, NB)[..., None] * NB - NA
    NCp = 2.0 * _dot(NB, NC)[..., None] * NC - NB
    NAp = 2.0 * _dot(NC, NA)[..., None] * NA - NC
    return NAp, NBp, NCp


def shade(
    P,
    N,
    V,
    color,
    ka,
    kd,
    ks,
    n,
    lights: Sequence[Light],
    ambient: float,
    specular: str = "blinn",
    view_dir=None,
    ambient_color=None,
    specular_color=None,
) -> np.ndarray:
    """The shading function, equation (1) with colours (docs/design.md "Scene file").

    ``I = Ia ka C + sum_l Il Lc (kd C max(0, N.L) + [N.L > 0] ks max(0, N.H)^n)``,
    ``H = normalize(L + V)``; with ``specular="phong"`` the specular factor is
    ``max(0, R.V)^n``, ``R = 2(N.L)N - L`` (VTK's form).

    Lights: ``directional`` ``L = -normalize(direction)``; ``point``
    ``L = normalize(position - P)`` and intensity times
    ``1/(a0 + a1 d + a2 d^2)``, ``d = |position - P|``; ``headlight`` a
    directional light travelling along the camera's view direction ``f``
    (``L = -f``).  ``Lc`` is the light's colour and ``Il`` its intensity.

    Parameters
    ----------
    P, N, V : array_like (..., 3)
        Surface points, unit normals, unit vectors towards the eye.
    color : array_like (..., 3) or (3,)
        Material colour C.
    ka, kd, ks, n : float or array_like (...)
        Material coefficients and specular exponent (per point allowed).
    lights : sequence of clrender.scene.Light
    ambient : float
        Ia.
    specular : {"blinn", "phong"}
    view_dir : array_like (3,), optional
        The camera's view direction ``f``; required by headlights.
    ambient_color, specular_color : array_like (..., 3) or (3,), optional
        The ambient term's colour (default C) and the specular term's (default white):
        ``I = Ia ka Ca + sum_l Il Lc (kd C max(0, N.L) + [N.L > 0] ks Cs max(0, N.H)^n)``.

    Returns
    -------
    ndarray (..., 3)
        Linear RGB, unclamped.  Where ``L + V = 0`` (Blinn) the half vector is
        taken as 0 (no specular); a point light at the shaded point itself
        contributes nothing.
    """
    if specular not in ("blinn", "phong"):
        raise OptionError(f"specular: expected 'blinn' or 'phong', got {specular!r}")
    P, N, V = (_f64(x) for x in (P, N, V))
    shape = np.broadcast_shapes(P.shape, N.shape, V.shape)
    C = np.broadcast_to(_f64(color), shape)
    ka, kd, ks, n = (_f64(x)[..., None] for x in (ka, kd, ks, n))
    Ca = C if ambient_color is None else np.broadcast_to(_f64(ambient_color), shape)
    Cs = 1.0 if specular_color is None else np.broadcast_to(_f64(specular_color), shape)
    out = np.broadcast_to(float(ambient) * ka * Ca, shape).copy()
    for light in lights:
        Lc = _f64(light.color)
        Il = float(light.intensity)
        if light.type == "directional":
            L = np.broadcast_to(-_normalize(_f64(light.direction)), shape)
            att = 1.0
        elif light.type == "point":
            if getattr(light, "cone_angle", 180.0) < 90.0:
                raise OptionError("shade: the reference implements no spot cones (cone_angle < 90)")
            D = _f64(light.position) - P
            d = _norm(D)
            L = np.broadcast_to(_normalize(D), shape)
            a0, a1, a2 = (float(a) for a in light.attenuation)
            with np.errstate(divide="ignore"):
                att = (1.0 / (a0 + a1 * d + a2 * d * d))[..., None]
        elif light.type == "headlight":
            if view_dir is None:
                raise OptionError("shade: a headlight needs the camera's view_dir")
            L = np.broadcast_to(-_normalize(_f64(view_dir)), shape)
            att = 1.0
        else:
            raise OptionError(f"light type: unknown {light.type!r}")
        ndl = _dot(N, L)[..., None]
        if specular == "blinn":
            H = _normalize(L + V)
            base = np.maximum(0.0, _dot(N, H))[..., None]
        else:
            R = 2.0 * ndl * N - L
            base = np.maximum(0.0, _dot(R, V))[..., None]
        spec = np.where(ndl > 0.0, ks * base**n, 0.0) * Cs
        diff = kd * C * np.maximum(0.0, ndl)
        out += Il * att * Lc * (diff + spec)
    return out


# --------------------------------------------------------------------------
# camera (VTK conventions)
# --------------------------------------------------------------------------
def camera_frame(camera: Camera):
    """The camera's orthonormal frame.

    ``f = normalize(focal_point - position)``, ``r = normalize(f x view_up)``,
    ``u = r x f``.

    Returns
    -------
    (position, f, r, u) : tuple of ndarray (3,)
    """
    pos = _f64(camera.position)
    f = _normalize(_scaled(_f64(camera.focal_point) - pos))  # scaled first: any scene size
    r = _normalize(_scaled(_cross(f, _scaled(_f64(camera.view_up)))))
    u = _cross(r, f)
    return pos, f, r, u


def _render_meshes(scene: Scene, meshes) -> list:
    if meshes is None:
        return [o.mesh for o in scene.objects]
    meshes = list(meshes)
    if len(meshes) != len(scene.objects):
        raise OptionError("meshes: must have one mesh per scene object")
    return [o.mesh if m is None else m for o, m in zip(scene.objects, meshes)]


def clipping_range(scene: Scene, meshes=None) -> tuple[float, float]:
    """The (near, far) clipping range.

    ``camera.clipping_range`` when given; otherwise from the depths
    ``(P - position).f`` of the 8 corners of the bounding box of the geometry
    being rendered (``meshes`` when given, else the scene's meshes):
    ``far = 1.01 dmax + 1e-9 L``, ``near = max(0.99 dmin, 1e-3 far)``, L the larger of the
    corners' farthest coordinate from the eye and the box's largest side (a margin relative to
    the scene, so that any uniform scale of it is clipped alike).
    Only ``near`` is used: a hit counts when its depth exceeds it.
    """
    cam = scene.camera
    if cam.clipping_range is not None:
        near, far = cam.clipping_range
        return float(near), float(far)
    ms = _render_meshes(scene, meshes)
    lo = np.min([m.vertices.min(axis=0) for m in ms], axis=0)
    hi = np.max([m.vertices.max(axis=0) for m in ms], axis=0)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    pos, f, _, _ = camera_frame(cam)
    depth = (corners - pos) @ f
    extent = max(float(np.max(np.abs(corners - pos))), float(np.max(hi - lo)))
    far = 1.01 * float(depth.max()) + 1e-9 * extent
    near = max(0.99 * float(depth.min()), 1e-3 * far)
    return near, far


def _ndc(scene: Scene, x, y):
    W, H = scene.render.width, scene.render.height
    return 2.0 * _f64(x) / W - 1.0, 2.0 * _f64(y) / H - 1.0


def _raw_rays(scene: Scene, x, y):
    """Ray origins and *unnormalised* directions through window coordinates."""
    cam = scene.camera
    pos, f, r, u = camera_frame(cam)
    W, H = scene.render.width, scene.render.height
    aspect = W / H
    nx, ny = _ndc(scene, x, y)
    nx, ny = np.broadcast_arrays(nx, ny)
    nx, ny = nx[..., None], ny[..., None]
    if cam.projection == "perspective":
        t = np.tan(np.radians(cam.view_angle) / 2.0)
        d = f + nx * (t * aspect) * r + ny * t * u
        o = np.broadcast_to(pos, d.shape)
    elif cam.projection == "parallel":
        s = float(cam.parallel_scale)
        o = pos + nx * (s * aspect) * r + ny * s * u
        d = np.broadcast_to(f, o.shape)
    else:
        raise OptionError(f"camera.projection: unknown {cam.projection!r}")
    return o, d


def window_rays(scene: Scene, x, y):
    """Primary rays through window coordinates ``(x, y)`` (y upward).

    ``ndc = (2x/W - 1, 2y/H - 1)``.  Perspective (``t = tan(view_angle/2)``,
    ``a = W/H``): origin = position, ``dir = normalize(f + ndc_x t a r +
    ndc_y t u)``.  Parallel (``s = parallel_scale``): origin = ``position +
    ndc_x s a r + ndc_y s u``, ``dir = f``.

    Returns
    -------
    (origins, dirs) : ndarray (..., 3) each, dirs unit.
    """
    o, d = _raw_rays(scene, x, y)
    return np.array(o), _normalize(d)


def _window_coords(scene: Scene, offsets):
    W, H = scene.render.width, scene.render.height
    offsets = _f64(offsets).reshape(-1, 2)
    i = np.arange(W, dtype=np.float64)
    j = np.arange(H, dtype=np.float64)
    x = i[None, :, None] + offsets[None, None, :, 0]
    y = (H - 1 - j)[:, None, None] + offsets[None, None, :, 1]
    return np.broadcast_arrays(x, y)  # (H, W, S) each


def sample_rays(scene: Scene, offsets):
    """Rays through every pixel's sample offsets.

    Pixel (col i, row j) with offset ``(ox, oy)`` in ``[0,1)^2`` (``oy``
    upward) has window coordinates ``x = i + ox``, ``y = (H - 1 - j) + oy``.

    Parameters
    ----------
    scene : Scene
    offsets : array_like (S, 2)

    Returns
    -------
    (origins, dirs) : ndarray (H, W, S, 3) each.
    """
    x, y = _window_coords(scene, offsets)
    return window_rays(scene, x, y)


def view_vectors(scene: Scene, P) -> np.ndarray:
    """V, the unit vector towards the eye from points ``P`` (..., 3).

    ``normalize(position - P)`` in perspective, ``-f`` in parallel.
    """
    P = _f64(P)
    pos, f, _, _ = camera_frame(scene.camera)
    if scene.camera.projection == "parallel":
        return np.broadcast_to(-f, P.shape).copy()
    return _normalize(pos - P)


# --------------------------------------------------------------------------
# sample patterns
# --------------------------------------------------------------------------
def sample_offsets(pattern: str, S: int) -> np.ndarray:
    """Sub-pixel sample offsets in ``[0, 1)^2`` (y upward).

    ``"stratified"``: a k x k grid (``k*k = S``), offsets ``((i+0.5)/k,
    (j+0.5)/k)`` with the vertical index ``j`` the outer loop.
    ``"r2"``: ``(frac(0.5 + m/g), frac(0.5 + m/g^2))``, ``m = 0..S-1``, g the
    plastic number.  Both give ``(0.5, 0.5)`` for ``S = 1``.

    Returns
    -------
    ndarray (S, 2)
    """
    S = int(S)
    if S < 1:
        raise OptionError(f"samples: must be >= 1, got {S}")
    if pattern == "stratified":
        k = int(round(np.sqrt(S)))
        if k * k != S:
            raise OptionError(f"samples: the stratified pattern needs a square count, got {S}")
        j, i = np.meshgrid(np.arange(k), np.arange(k), indexing="ij")  # j outer, i inner
        return np.stack([(i.ravel() + 0.5) / k, (j.ravel() + 0.5) / k], axis=-1)
    if pattern == "r2":
        m = np.arange(S, dtype=np.float64)
        ox = np.mod(0.5 + m / PLASTIC, 1.0)
        oy = np.mod(0.5 + m / (PLASTIC * PLASTIC), 1.0)
        return np.stack([ox, oy], axis=-1)
    raise OptionError(f"pattern: expected 'stratified' or 'r2', got {pattern!r}")


def concentric_disk(offsets) -> np.ndarray:
    """Shirley-Chiu concentric map of offsets in ``[0,1)^2`` to the unit disk.

    ``(a, b) = (2ox - 1, 2oy - 1)``; if ``|a| > |b|``: ``r = a``,
    ``phi = pi/4 * b/a``, else ``r = b``, ``phi = pi/2 - pi/4 * a/b``
    (the origin maps to the origin); result ``r (cos phi, sin phi)``.

    Returns
    -------
    ndarray (..., 2)
    """
    off = _f64(offsets)
    a = 2.0 * off[..., 0] - 1.0
    b = 2.0 * off[..., 1] - 1.0
    first = np.abs(a) > np.abs(b)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(first, a, b)
        phi = np.where(first, (np.pi / 4.0) * (b / a), np.pi / 2.0 - (np.pi / 4.0) * (a / b))
    zero = (a == 0.0) & (b == 0.0)
    r = np.where(zero, 0.0, r)
    phi = np.where(zero, 0.0, phi)
    return np.stack([r * np.cos(phi), r * np.sin(phi)], axis=-1)


# --------------------------------------------------------------------------
# geometry
# --------------------------------------------------------------------------
@dataclass
class FlatGeometry:
    """Every object's triangles concatenated (face ids are indices here).

    Attributes
    ----------
    A, B, C : (F, 3) triangle corners
    NA, NB, NC : (F, 3) their vertex normals
    Ng : (F, 3) unit geometric normal ``normalize((B-A) x (C-A))`` (0 if degenerate)
    material : (F,) int, index into the per-material arrays
    color : (M, 3); ka, kd, ks, n : (M,)
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    NA: np.ndarray
    NB: np.ndarray
    NC: np.ndarray
    Ng: np.ndarray
    material: np.ndarray
    color: np.ndarray
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    n: np.ndarray
    ambient_color: Optional[np.ndarray] = None   # (M, 3)
    specular_color: Optional[np.ndarray] = None  # (M, 3)
    lit: Optional[np.ndarray] = None             # (M,) bool: False = unlit, ka Ca + kd C
    XA: Optional[np.ndarray] = None              # (F, 3) corner colour data (scene.ColorData values)
    XB: Optional[np.ndarray] = None
    XC: Optional[np.ndarray] = None
    colors: Optional[list] = None                # (M,) each material's ColorData or None
    back: Optional[np.ndarray] = None            # (M,) the material seen from the back (backface)

    @property
    def n_faces(self) -> int:
        return int(self.A.shape[0])

    def material_of(self, face):
        """Per-point material (color (...,3), ka, kd, ks, n (...)) of faces ``face`` (>= 0)."""
        m = self.material[face]
        return self.color[m], self.ka[m], self.kd[m], self.ks[m], self.n[m]


def flatten_scene(scene: Scene, meshes=None) -> FlatGeometry:
    """Concatenate every object's vertices, faces and normals.

    Parameters
    ----------
    scene : Scene
    meshes : list of Mesh (or None entries), optional
        Replaces each object's mesh (aligned with ``scene.objects``), e.g.
        a subdivided mesh.

    Returns
    -------
    FlatGeometry
    """
    ms = _render_meshes(scene, meshes)
    As, Bs, Cs, NAs, NBs, NCs, mats = [], [], [], [], [], [], []
    for k, m in enumerate(ms):
        v = _f64(m.vertices)
        nrm = _f64(m.normals)
        fc = np.asarray(m.faces, dtype=np.int64).reshape(-1, 3)
        As.append(v[fc[:, 0]])
        Bs.append(v[fc[:, 1]])
        Cs.append(v[fc[:, 2]])
        NAs.append(nrm[fc[:, 0]])
        NBs.append(nrm[fc[:, 1]])
        NCs.append(nrm[fc[:, 2]])
        mats.append(np.full(fc.shape[0], k, dtype=np.int64))
    if not As:
        e3 = np.zeros((0, 3))
        As = Bs = Cs = NAs = NBs = NCs = [e3]
        mats = [np.zeros(0, dtype=np.int64)]
    A, B, C = np.concatenate(As), np.concatenate(Bs), np.concatenate(Cs)
    cr = _cross(B - A, C - A)
    ln = _norm(cr)[:, None]
    Ng = np.where(ln > 0.0, cr / np.where(ln > 0.0, ln, 1.0), 0.0)  # no absolute guard: tiny faces keep Ng
    mt = [o.material for o in scene.objects]
    backs = [k for k, m in enumerate(mt) if getattr(m, "backface", None) is not None]
    back = np.arange(len(mt))
    for j, k in enumerate(backs):  # the back-face materials follow the objects'
        back[k] = len(mt) + j
    back = np.concatenate([back, len(mt) + np.arange(len(backs))]) if backs else None
    mt = mt + [mt[k].backface for k in backs]
    return FlatGeometry(
        A=A,
        B=B,
        C=C,
        NA=np.concatenate(NAs),
        NB=np.concatenate(NBs),
        NC=np.concatenate(NCs),
        Ng=Ng,
        material=np.concatenate(mats),
        color=_f64([m.color for m in mt]).reshape(-1, 3),
        ka=_f64([m.ka for m in mt]),
        kd=_f64([m.kd for m in mt]),
        ks=_f64([m.ks for m in mt]),
        n=_f64([m.n for m in mt]),
        ambient_color=_f64([m.color if m.ambient_color is None else m.ambient_color for m in mt]).reshape(-1, 3),
        specular_color=_f64([(1.0, 1.0, 1.0) if m.specular_color is None else m.specular_color
                             for m in mt]).reshape(-1, 3),
        lit=np.array([bool(m.lighting) for m in mt], dtype=bool),
        back=back,
        **_corner_data(scene, ms),
    )


def _corner_data(scene: Scene, ms) -> dict:
    """XA, XB, XC (F, 3) per face corner and each object's ColorData (empty dict: no data).

    An object whose mesh is replaced (``meshes``, e.g. subdivided) carries its data as a
    function on the original surface: each replacing face's corners get the data of the
    original face the face lies on, interpolated there with their signed barycentrics
    (:func:`surface_data`)."""
    colors = [getattr(o, "colors", None) for o in scene.objects]
    if all(c is None for c in colors):
        return {}
    corners = []
    for obj, m, c in zip(scene.objects, ms, colors):
        fc = np.asarray(m.faces, dtype=np.int64).reshape(-1, 3)
        if c is None:
            corners.append(np.zeros(fc.shape + (3,)))
        elif m is obj.mesh:
            corners.append(_f64(c.values)[fc])
        else:
            corners.append(surface_data(obj.mesh, _f64(c.values), _f64(m.vertices)[fc]))
    X = np.concatenate(corners)
    return {"XA": X[:, 0], "XB": X[:, 1], "XC": X[:, 2], "colors": colors}


def containing_faces(mesh, points) -> np.ndarray:
    """Per point (k, 3), the face of ``mesh`` it lies on: the nearest face plane (distance below
    1e-9 of the mesh's size) among the faces whose signed barycentrics are all >= -1e-9, ties to
    the lowest id.  OptionError where a point lies on none (the replacing mesh is no
    subdivision of this surface)."""
    P = _f64(points).reshape(-1, 3)
    fc = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    V = _f64(mesh.vertices)
    A, B, C = V[fc[:, 0]], V[fc[:, 1]], V[fc[:, 2]]
    n = _normalize(_cross(B - A, C - A))
    size = float(np.abs(V).max()) if V.size else 1.0
    out = np.empty(P.shape[0], dtype=np.int64)
    chunk = max(1, (1 << 20) // max(1, fc.shape[0]))  # points per pass: about 1 M point-face pairs
    for lo in range(0, P.shape[0], chunk):
        p = P[lo:lo + chunk, None, :]
        dist = np.abs(_dot(p - A[None], n[None]))                       # (k, F)
        c = signed_barycentrics(p, A[None], B[None], C[None])
        on = (c.min(axis=-1) >= -1e-9) & (dist <= 1e-9 * size)
        if not np.all(on.any(axis=1)):
            raise OptionError("meshes: a replacing mesh's point lies on no face of the object's own mesh, "
                              "so its colour data cannot be carried")
        out[lo:lo + chunk] = np.argmin(np.where(on, dist, np.inf), axis=1)
    return out


def surface_data(mesh, values, corners) -> np.ndarray:
    """Per-vertex ``values`` (n, d) of ``mesh`` at the ``corners`` (k, 3, 3) of faces lying on its
    surface: each face's containing face found from its centroid (a corner on an edge would be
    ambiguous where the data jumps there, cell data), then the containing face's corner values
    weighted by each corner's signed barycentrics in it.  Returns (k, 3, d)."""
    P = _f64(corners).reshape(-1, 3, 3)
    f = containing_faces(mesh, P.mean(axis=1))
    fc = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)[f]
    V = _f64(mesh.vertices)
    c = signed_barycentrics(P, *(V[fc[:, j]][:, None, :] for j in range(3)))   # (k, 3 corners, 3)
    return np.einsum("kij,kjd->kid", c, values[fc])


def data_colors(geo: FlatGeometry, face, P):
    """(has data (...), colour (..., 3)) at points P of faces ``face``: the corners' data
    interpolated with P's signed barycentrics; kind "rgb" clamped to [0, 1], kind "table"
    the nearest texel of (u, v) (its index floor(u width), floor(v rows), clamped)."""
    c = signed_barycentrics(P, geo.A[face], geo.B[face], geo.C[face])
    X = c[..., 0:1] * geo.XA[face] + c[..., 1:2] * geo.XB[face] + c[..., 2:3] * geo.XC[face]
    mat = geo.material[face]
    out = np.zeros(X.shape)
    has = np.zeros(mat.shape, dtype=bool)
    for k, cd in enumerate(geo.colors):
        sel = mat == k
        if cd is None or cd.kind == "texture" or not sel.any():
            continue
        has |= sel
        if cd.kind == "rgb":
            out[sel] = np.clip(X[sel], 0.0, 1.0)
        else:
            tab = _f64(cd.table)
            rows, width = tab.shape[:2]
            col = np.clip(np.floor(X[sel][:, 0] * width), 0, width - 1).astype(np.int64)
            row = np.clip(np.floor(X[sel][:, 1] * rows), 0, rows - 1).astype(np.int64)
            out[sel] = tab[row, col]
    return has, out


def texture_factors(geo: FlatGeometry, face, P, bary=None) -> Optional[np.ndarray]:
    """(..., 3) the texel that multiplies the lit colour at points P of faces ``face`` (ones off
    textured objects; docs/design.md "Matching VTK": VTK multiplies its fragment's whole colour
    by the texture's), or None without textures.  (u, v) are the corners' coordinates
    interpolated with P's signed barycentrics, or with ``bary`` where given (a vertex's own
    coordinates, exact: P's computed barycentrics may put a vertex on a texel edge a hair off)."""
    if geo.colors is None or not any(cd is not None and cd.kind == "texture" for cd in geo.colors):
        return None
    c = signed_barycentrics(P, geo.A[face], geo.B[face], geo.C[face]) if bary is None else \
        np.broadcast_to(bary, np.shape(P))
    X = c[..., 0:1] * geo.XA[face] + c[..., 1:2] * geo.XB[face] + c[..., 2:3] * geo.XC[face]
    mat = geo.material[face]
    out = np.ones(X.shape)
    for k, cd in enumerate(geo.colors):
        sel = mat == k
        if cd is not None and cd.kind == "texture" and sel.any():
            out[sel] = sample_texture(cd.table, X[sel][:, 0], X[sel][:, 1], cd.repeat, cd.interpolate)
    return out


def _moller_trumbore(o, d, geo: FlatGeometry, faces, od, df, near):
    """Nearest two-sided hit of rays (n,3) against ``faces`` (m,) (ascending ids).

    Returns (face id or -1, t, u, v) per ray.  Processed in chunks of rays.
    """
    nr = o.shape[0]
    best_f = np.full(nr, -1, dtype=np.int64)
    best_t = np.full(nr, np.inf)
    best_u = np.full(nr, np.nan)
    best_v = np.full(nr, np.nan)
    m = faces.shape[0]
    if nr == 0 or m == 0:
        return best_f, best_t, best_u, best_v
    A = geo.A[faces]
    e1 = geo.B[faces] - A
    e2 = geo.C[faces] - A
    nlen = _norm(_cross(e1, e2))
    Ax, Ay, Az = A[:, 0], A[:, 1], A[:, 2]
    e1x, e1y, e1z = e1[:, 0], e1[:, 1], e1[:, 2]
    e2x, e2y, e2z = e2[:, 0], e2[:, 1], e2[:, 2]
    dlen = _norm(d)
    chunk = max(1, (1 << 18) // m)
    for s in range(0, nr, chunk):
        sl = slice(s, s + chunk)
        dx, dy, dz = (d[sl, k : k + 1] for k in range(3))
        ox, oy, oz = (o[sl, k : k + 1] for k in range(3))
        # pvec = d x e2, det = e1 . pvec
        px = dy * e2z - dz * e2y
        py = dz * e2x - dx * e2z
        pz = dx * e2y - dy * e2x
        det = e1x * px + e1y * py + e1z * pz
        ok = np.abs(det) > _PARALLEL * nlen * dlen[sl, None]
        inv = 1.0 / np.where(ok, det, 1.0)
        tx, ty, tz = ox - Ax, oy - Ay, oz - Az
        u = (tx * px + ty * py + tz * pz) * inv
        # qvec = tvec x e1
        qx = ty * e1z - tz * e1y
        qy = tz * e1x - tx * e1z
        qz = tx * e1y - ty * e1x
        v = (dx * qx + dy * qy + dz * qz) * inv
        t = (e2x * qx + e2y * qy + e2z * qz) * inv
        depth = od[sl, None] + t * df[sl, None]
        hit = ok & (u >= 0.0) & (v >= 0.0) & (u + v <= 1.0) & (t > 0.0) & (depth > near)
        tm = np.where(hit, t, np.inf)
        k = np.argmin(tm, axis=1)  # first minimum: lowest face id among exact ties
        rows = np.arange(tm.shape[0])
        tk = tm[rows, k]
        got = np.isfinite(tk)
        best_f[sl] = np.where(got, faces[k], -1)
        best_t[sl] = tk
        best_u[sl] = np.where(got, u[rows, k], np.nan)
        best_v[sl] = np.where(got, v[rows, k], np.nan)
    return best_f, best_t, best_u, best_v


def _projected_coords(o, d, geo: FlatGeometry):
    """A projection in which a ray hit implies the ray's point lies in the face's
    projected bounding box (used only to cull candidates conservatively).

    Returns (ray_xy (n,2), face_lo (F,2), face_hi (F,2), always (F,) bool) or None.
    """
    V = np.stack([geo.A, geo.B, geo.C], axis=1)  # (F, 3, 3)
    if np.all(d == d[0]):  # one direction: orthographic along it
        a = _normalize(d[0])
        h = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e = _normalize(_cross(a, h))
        g = _cross(a, e)
        ray = np.stack([o @ e, o @ g], axis=-1)
        fv = np.stack([V @ e, V @ g], axis=-1)  # (F, 3, 2)
        always = np.zeros(V.shape[0], dtype=bool)
    elif np.all(o == o[0]):  # one origin: central projection about the mean direction
        dn = _normalize(d)
        a = _normalize(dn.sum(axis=0))
        if np.min(dn @ a) < 0.05:
            return None
        h = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e = _normalize(_cross(a, h))
        g = _cross(a, e)
        dz = dn @ a
        ray = np.stack([(dn @ e) / dz, (dn @ g) / dz], axis=-1)
        rel = V - o[0]
        z = rel @ a  # (F, 3)
        scale = max(1.0, float(np.abs(rel).max()))
        always = np.any(z <= 1e-9 * scale, axis=1)
        zz = np.where(z <= 1e-9 * scale, 1.0, z)
        fv = np.stack([(rel @ e) / zz, (rel @ g) / zz], axis=-1)
    else:
        return None
    lo, hi = fv.min(axis=1), fv.max(axis=1)
    return ray, lo, hi, always


def nearest_hits(scene: Scene, origins, dirs, meshes=None, geometry: Optional[FlatGeometry] = None,
                 accelerate: bool = True):
    """Nearest two-sided ray/triangle hits (Möller-Trumbore, float64).

    A hit counts when the barycentrics ``(u, v)`` satisfy ``u, v >= 0``,
    ``u + v <= 1`` (edges inclusive), ``t > 0``, the ray is not nearly
    parallel to the face (``|det| > 1e-12 |(B-A)x(C-A)| |d|``) and the hit's
    depth ``(P - position).f`` exceeds the near clipping distance.  The
    nearest ``t`` wins; exact ties go to the lowest face id.

    Parameters
    ----------
    scene : Scene
    origins, dirs : array_like (..., 3)
        Rays (directions need not be unit; ``t`` is in their units).
    meshes : list of Mesh, optional
        Replaces the scene's meshes (see :func:`flatten_scene`).
    geometry : FlatGeometry, optional
        A precomputed :func:`flatten_scene` result (then ``meshes`` is unused).
    accelerate : bool
        Cull candidate faces through a screen-space grid when all rays share
        an origin or a direction (conservative: same result as brute force).

    Returns
    -------
    face_id : ndarray (...) int64, -1 for no hit
    t : ndarray (...), inf for no hit
    barycentrics : ndarray (..., 3), ``(1-u-v, u, v)`` w.r.t. ``(A, B, C)``; NaN for no hit
    """
    geo = flatten_scene(scene, meshes) if geometry is None else geometry
    origins, dirs = np.broadcast_arrays(_f64(origins), _f64(dirs))
    lead = origins.shape[:-1]
    o = origins.reshape(-1, 3)
    d = dirs.reshape(-1, 3)
    near, _ = clipping_range(scene, meshes)
    pos, f, _, _ = camera_frame(scene.camera)
    od = (o - pos) @ f
    df = d @ f
    nr, F = o.shape[0], geo.n_faces
    face = np.full(nr, -1, dtype=np.int64)
    tt = np.full(nr, np.inf)
    uu = np.full(nr, np.nan)
    vv = np.full(nr, np.nan)
    proj = _projected_coords(o, d, geo) if (accelerate and nr > 0 and F > 0) else None
    if proj is None:
        face, tt, uu, vv = _moller_trumbore(o, d, geo, np.arange(F), od, df, near)
    else:
        ray, flo, fhi, always = proj
        G = int(np.clip(np.sqrt(nr / 256.0), 1, 64))
        rlo, rhi = ray.min(axis=0), ray.max(axis=0)
        span = np.where(rhi > rlo, rhi - rlo, 1.0)
        cell = np.clip(((ray - rlo) / span * G).astype(np.int64), 0, G - 1)
        cid = cell[:, 0] * G + cell[:, 1]
        order = np.argsort(cid, kind="stable")
        starts = np.searchsorted(cid[order], np.arange(G * G + 1))
        eps = 1e-9 * max(1.0, float(np.abs(ray).max()))
        for c in range(G * G):
            idx = order[starts[c] : starts[c + 1]]
            if idx.size == 0:
                continue
            clo = ray[idx].min(axis=0) - eps
            chi = ray[idx].max(axis=0) + eps
            cand = always | np.all((fhi >= clo) & (flo <= chi), axis=1)
            faces = np.nonzero(cand)[0]
            r = _moller_trumbore(o[idx], d[idx], geo, faces, od[idx], df[idx], near)
            face[idx], tt[idx], uu[idx], vv[idx] = r
    bary = np.stack([1.0 - uu - vv, uu, vv], axis=-1)
    return face.reshape(lead), tt.reshape(lead), bary.reshape(lead + (3,))


# --------------------------------------------------------------------------
# render modes
# --------------------------------------------------------------------------
def _setup(scene: Scene, options, meshes):
    opts = scene.shading if options is None else options
    geo = flatten_scene(scene, meshes)
    return opts, geo


def _centre_hits(scene: Scene, geo: FlatGeometry, meshes):
    """Centre ray of every pixel: (face (H,W), P (H,W,3), bary (H,W,3), o, d)."""
    o, d = sample_rays(scene, [[0.5, 0.5]])
    o, d = o[:, :, 0], d[:, :, 0]
    face, t, bary = nearest_hits(scene, o, d, meshes, geometry=geo)
    with np.errstate(invalid="ignore"):
        P = o + t[..., None] * d
    return face, P, bary, o, d


def _facing(geo: FlatGeometry, face, V):
    """+1 where the front of ``face`` is seen (Ng.V >= 0), -1 from the back."""
    return np.where(_dot(geo.Ng[face], V) < 0.0, -1.0, 1.0)[..., None]


def _shade_faces(scene: Scene, geo: FlatGeometry, face, P, N, V, opts, bary=None):
    m = geo.material[face]
    if geo.back is not None:  # the back-face material where the back is seen (Ng.V < 0)
        m = np.where(_dot(geo.Ng[face], V) < 0.0, geo.back[m], m)
    col, ka, kd, ks, n = geo.color[m], geo.ka[m], geo.kd[m], geo.ks[m], geo.n[m]
    Ca, Cs = geo.ambient_color[m], geo.specular_color[m]
    if geo.colors is not None:  # colour from data replaces the ambient and diffuse colour
        has, data = data_colors(geo, face, np.broadcast_to(P, face.shape + (3,)))
        col = np.where(has[..., None], data, col)
        Ca = np.where(has[..., None], data, Ca)
    _, f, _, _ = camera_frame(scene.camera)
    rgb = shade(P, N, V, col, ka, kd, ks, n, world_lights(scene), scene.ambient,
                specular=opts.specular, view_dir=f, ambient_color=Ca, specular_color=Cs)
    unlit = ~geo.lit[m]
    if unlit.any():  # lighting off: ka Ca + kd C, no light and no ambient intensity
        rgb = np.where(unlit[..., None], ka[..., None] * Ca + kd[..., None] * col, rgb)
    tex = None if geo.colors is None else texture_factors(geo, face, np.broadcast_to(P, face.shape + (3,)), bary)
    return rgb if tex is None else rgb * tex


def _interp(kind: str, c, N1, N2, N3):
    if kind == "linear":
        return linear_normal(c, N1, N2, N3)
    if kind == "quadratic":
        return quadratic_normal(c, N1, N2, N3)
    raise OptionError(f"normals: expected 'linear' or 'quadratic', got {kind!r}")


def _image(scene: Scene, face, colours):
    """Assemble (H,W,3): ``colours`` for pixels with face >= 0, background elsewhere."""
    H, W = scene.render.height, scene.render.width
    img = np.empty((H, W, 3))
    img[...] = _f64(scene.render.background)
    img[face >= 0] = colours
    return img


def _interpolated_mode(scene, options, meshes, kind):
    opts, geo = _setup(scene, options, meshes)
    face, P, bary, _, _ = _centre_hits(scene, geo, meshes)
    hit = face >= 0
    fh, Ph, ch = face[hit], P[hit], bary[hit]
    V = view_vectors(scene, Ph)
    s = _facing(geo, fh, V)
    N = _interp(kind, ch, s * geo.NA[fh], s * geo.NB[fh], s * geo.NC[fh])
    rgb = _shade_faces(scene, geo, fh, Ph, N, V, opts)
    return {"rgb": _image(scene, face, rgb), "face": face}


def render_flat(scene: Scene, options=None, meshes=None) -> dict:
    """Flat shading: ``N = Ng`` (flipped to face the viewer) at the centre ray's point."""
    opts, geo = _setup(scene, options, meshes)
    face, P, _, _, _ = _centre_hits(scene, geo, meshes)
    hit = face >= 0
    fh, Ph = face[hit], P[hit]
    V = view_vectors(scene, Ph)
    N = _facing(geo, fh, V) * geo.Ng[fh]
    rgb = _shade_faces(scene, geo, fh, Ph, N, V, opts)
    return {"rgb": _image(scene, face, rgb), "face": face}


def render_gouraud(scene: Scene, options=None, meshes=None) -> dict:
    """Gouraud: light each vertex at its own position (its normal flipped per the
    pixel's facing, V from the vertex), interpolate the colours with the centre
    ray's 3D (perspective-correct) barycentrics."""
    opts, geo = _setup(scene, options, meshes)
    face, P, bary, _, _ = _centre_hits(scene, geo, meshes)
    hit = face >= 0
    fh, Ph, ch = face[hit], P[hit], bary[hit]
    s = _facing(geo, fh, view_vectors(scene, Ph))
    rgb = np.zeros((fh.size, 3))
    for k, (Pv, Nv) in enumerate(((geo.A, geo.NA), (geo.B, geo.NB), (geo.C, geo.NC))):
        Pi = Pv[fh]
        Vi = view_vectors(scene, Pi)
        rgb += ch[:, k : k + 1] * _shade_faces(scene, geo, fh, Pi, s * Nv[fh], Vi, opts, np.eye(3)[k])
    return {"rgb": _image(scene, face, rgb), "face": face}


def render_phong(scene: Scene, options=None, meshes=None) -> dict:
    """Phong: :func:`linear_normal` at the centre ray's point."""
    return _interpolated_mode(scene, options, meshes, "linear")


def render_quadratic(scene: Scene, options=None, meshes=None) -> dict:
    """Phong with the quadratic normal field (2) at the centre ray's point."""
    return _interpolated_mode(scene, options, meshes, "quadratic")


def render_supersample(scene: Scene, options=None, meshes=None) -> dict:
    """Supersampling: each sample's own ray and nearest face (misses ->
    background), normal by ``options.normals``, box average over the samples."""
    opts, geo = _setup(scene, options, meshes)
    offsets = sample_offsets(opts.pattern, opts.samples)
    o, d = sample_rays(scene, offsets)
    face_s, t, bary = nearest_hits(scene, o, d, meshes, geometry=geo)
    hit = face_s >= 0
    col = np.empty(face_s.shape + (3,))
    col[...] = _f64(scene.render.background)
    fh = face_s[hit]
    Ph = o[hit] + t[hit][:, None] * d[hit]
    V = view_vectors(scene, Ph)
    s = _facing(geo, fh, V)
    N = _interp(opts.normals, bary[hit], s * geo.NA[fh], s * geo.NB[fh], s * geo.NC[fh])
    col[hit] = _shade_faces(scene, geo, fh, Ph, N, V, opts)
    face, _, _, _, _ = _centre_hits(scene, geo, meshes)
    return {"rgb": col.mean(axis=2), "face": face}


def footprint_jacobian(scene: Scene, face, geo: FlatGeometry, x, y) -> np.ndarray:
    """``J = [dP/dx, dP/dy]`` (..., 3, 2): the derivative of the point where the
    ray through window coordinates ``(x, y)`` meets ``face``'s plane, w.r.t. the
    window coordinates (analytic ray differentials).

    With ``P = o + lam d``, ``lam = (A - o).n / d.n``: perspective (``o``
    fixed, ``dd/dx = (2/W) t a r``, ``dd/dy = (2/H) t u``):
    ``dP = lam (dd - (n.dd / n.d) d)``; parallel (``d = f`` fixed,
    ``do/dx = (2/W) s a r``, ``do/dy = (2/H) s u``): ``dP = do - (n.do / n.d) f``.
    """
    cam = scene.camera
    pos, f, r, u = camera_frame(cam)
    W, H = scene.render.width, scene.render.height
    aspect = W / H
    o, d = _raw_rays(scene, x, y)
    n = geo.Ng[face]
    A = geo.A[face]
    dn = _dot(d, n)[..., None]
    if cam.projection == "perspective":
        t = np.tan(np.radians(cam.view_angle) / 2.0)
        lam = _dot(A - o, n)[..., None] / dn
        cols = []
        for dd in ((2.0 / W) * t * aspect * r, (2.0 / H) * t * u):
            cols.append(lam * (dd - (_dot(n, dd)[..., None] / dn) * d))
    else:
        s = float(cam.parallel_scale)
        cols = []
        for do in ((2.0 / W) * s * aspect * r, (2.0 / H) * s * u):
            cols.append(do - (_dot(n, do)[..., None] / dn) * d)
    return np.stack(cols, axis=-1)


def _plane_points(o, d, A, n):
    """Ray/plane intersections; valid unless nearly parallel or behind the origin."""
    dn = _dot(d, n)
    ok = np.abs(dn) >= _PARALLEL * _norm(d)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = _dot(A - o, n) / np.where(ok, dn, 1.0)
    ok &= t >= 0.0
    P = o + np.where(ok, t, 0.0)[..., None] * d
    return P, ok


def _barycentrics(kind: str, P, A, B, C):
    """(c, inside) for the chosen barycentric form ("signed" | "sides" | "kahan")."""
    if kind == "signed":
        c = signed_barycentrics(P, A, B, C)
        return c, np.all(c >= 0.0, axis=-1)
    if kind in ("sides", "kahan"):
        c = side_length_barycentrics(P, A, B, C, kahan=(kind == "kahan"))
        return c, ~(np.sum(c, axis=-1) > 1.0 + _SIDES_TOL)  # eq. (3)
    raise OptionError(f"barycentric: expected 'signed', 'sides' or 'kahan', got {kind!r}")


def _anisotropy_clamp(P, Pc, J, amax):
    """Points P (K,S,3) of footprints centred at Pc (K,3) with Jacobians J (K,3,2)
    after the anisotropy clamp: with singular values ``s1 >= s2`` of J and major
    axis ``u1``, if ``s1 > amax s2`` each point moves to
    ``P - (1 - amax s2/s1)((P - Pc).u1) u1``."""
    if amax is None or not np.isfinite(amax) or not len(P):
        return P
    U, sv, _ = np.linalg.svd(J)
    s1, s2 = sv[:, 0], sv[:, 1]
    u1 = U[:, :, 0]
    clamp = s1 > amax * s2
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(clamp, 1.0 - amax * s2 / np.where(clamp, s1, 1.0), 0.0)
    along = _dot(P - Pc[:, None, :], u1[:, None, :])
    return P - (k[:, None] * along)[..., None] * u1[:, None, :]


def _footprint_centres(scene: Scene, geo: FlatGeometry, meshes, face=None):
    """Every pixel's footprint centre: face (H,W), hit (H,W), and for the K covered
    pixels their faces fh, the planes' A and Ng, the centre plane points Pc,
    the centres' window coordinates xc, yc (K,) and the Jacobians J (K,3,2)."""
    hits, _, _, oc, dc = _centre_hits(scene, geo, meshes)
    face = hits if face is None else np.asarray(face, dtype=np.int64)  # a given visibility buffer
    hit = face >= 0
    fh = face[hit]
    A, n = geo.A[fh], geo.Ng[fh]
    Pc, _ = _plane_points(oc[hit], dc[hit], A, n)
    xc, yc = _window_coords(scene, [[0.5, 0.5]])
    xc, yc = xc[hit][:, 0], yc[hit][:, 0]
    return face, hit, fh, A, n, Pc, xc, yc, footprint_jacobian(scene, fh, geo, xc, yc)


def footprint_samples(scene: Scene, options=None, meshes=None, geometry=None, face=None) -> dict:
    """The footprint's sample points of every pixel (steps 3 of "The whole method").

    The face F hit by the centre ray; for each pattern offset either the sample
    ray meets F's plane (``footprint="quad"``; nearly parallel or behind-origin
    samples invalid) or ``P = Pc + J disk`` (``"ellipse"``, disk = the
    concentric map scaled to radius 1/sqrt(pi)); then the anisotropy clamp:
    with singular values ``s1 >= s2`` of J and major axis ``u1``, if
    ``s1 > A s2`` each point moves to ``P - (1 - A s2/s1)((P - Pc).u1) u1``.

    Returns
    -------
    dict
        ``face`` (H,W) centre face (-1 none); ``P`` (H,W,S,3) sample points
        (NaN where no face); ``valid`` (H,W,S) bool (ray met the plane);
        ``Pc`` (H,W,3) centre plane point; ``J`` (H,W,3,2); ``offsets`` (S,2).
    """
    opts = scene.shading if options is None else options
    geo = flatten_scene(scene, meshes) if geometry is None else geometry
    H, W = scene.render.height, scene.render.width
    offsets = sample_offsets(opts.pattern, opts.samples)
    S = offsets.shape[0]
    face, hit, fh, A, n, Pc, _, _, J = _footprint_centres(scene, geo, meshes, face)
    if opts.footprint == "quad":
        o, d = sample_rays(scene, offsets)
        P, ok = _plane_points(o[hit], d[hit], A[:, None], n[:, None])
    elif opts.footprint == "ellipse":
        disk = concentric_disk(offsets) / np.sqrt(np.pi)  # one pixel's area
        P = Pc[:, None, :] + np.einsum("kij,sj->ksi", J, disk)
        ok = np.ones(P.shape[:2], dtype=bool)
    else:
        raise OptionError(f"footprint: expected 'quad' or 'ellipse', got {opts.footprint!r}")
    P = _anisotropy_clamp(P, Pc, J, opts.max_anisotropy)
    Pall = np.full((H, W, S, 3), np.nan)
    Pall[hit] = P
    valid = np.zeros((H, W, S), dtype=bool)
    valid[hit] = ok
    Pcall = np.full((H, W, 3), np.nan)
    Pcall[hit] = Pc
    Jall = np.full((H, W, 3, 2), np.nan)
    Jall[hit] = J
    return {"face": face, "P": Pall, "valid": valid, "Pc": Pcall, "J": Jall, "offsets": offsets}


def _footprint_normals(opts, geo: FlatGeometry, fh, P, s):
    """(normal, accepted) at footprint points P (K,S,3) of faces fh (K,), flip s (K,1,1)."""
    tri = [x[fh][:, None, :] for x in (geo.A, geo.B, geo.C)]
    nrm = [s * x[fh][:, None, :] for x in (geo.NA, geo.NB, geo.NC)]
    enl = enlarge_triangle(*tri)  # eq. (4)
    enl_n = extrapolate_normals(*nrm)  # eq. (5)
    # the chosen form decides the rejection test (3); the unsigned side-length
    # coordinates cannot continue a field past an edge, so the field always
    # uses the signed ones (as kernels/barycentric.h documents)
    _, inside = _barycentrics(opts.barycentric, P, *tri)
    _, inside_e = _barycentrics(opts.barycentric, P, *enl)
    c = signed_barycentrics(P, *tri)
    ce = signed_barycentrics(P, *enl)
    if opts.edges == "clip":
        acc = inside
    elif opts.edges == "enlarged":
        acc = inside_e
    else:
        raise OptionError(f"edges: expected 'enlarged' or 'clip', got {opts.edges!r}")
    if opts.field == "extend":
        N = _interp(opts.normals, c, *nrm)
    elif opts.field == "enlarged":
        N = _interp(opts.normals, ce, *enl_n)
    elif opts.field == "hybrid":
        inside_signed = np.all(c >= 0.0, axis=-1)
        N = np.where(inside_signed[..., None], _interp(opts.normals, c, *nrm), _interp(opts.normals, ce, *enl_n))
    else:
        raise OptionError(f"field: expected 'extend', 'enlarged' or 'hybrid', got {opts.field!r}")
    return N, acc


def render_footprint(scene: Scene, options=None, meshes=None) -> dict:
    """The paper's footprint-averaged shading (docs/method.md "The whole method").

    Sample points from :func:`footprint_samples`; original barycentrics ``c``
    and enlarged ``c'`` (eq. (4)) by ``options.barycentric``; acceptance by
    ``options.edges`` ("clip": inside ABC, "enlarged": inside A'B'C'); normal by
    ``options.field`` ("extend": ABC's field at c, "enlarged": the enlarged
    field at c' from eq. (5)'s normals, "hybrid": ABC's inside it, else the
    enlarged one), interpolated by ``options.normals``.  Each accepted sample
    is shaded at its own point with V from it; the pixel is the mean over the
    accepted samples, or the centre sample's shading when none is accepted.
    """
    opts, geo = _setup(scene, options, meshes)
    fp = footprint_samples(scene, opts, meshes, geometry=geo)
    face = fp["face"]
    hit = face >= 0
    fh = face[hit]
    P, ok, Pc = fp["P"][hit], fp["valid"][hit], fp["Pc"][hit]
    S = P.shape[1]
    V = view_vectors(scene, np.where(ok[..., None], P, Pc[:, None, :]))
    s = _facing(geo, fh, view_vectors(scene, Pc))[:, None, :]  # (K,1,1): one facing per plane
    N, acc = _footprint_normals(opts, geo, fh, P, s)
    acc &= ok
    fs = np.broadcast_to(fh[:, None], (fh.size, S))
    col = _shade_faces(scene, geo, fs, P, N, V, opts)
    cnt = acc.sum(axis=1)
    with np.errstate(invalid="ignore"):
        mean = np.where(acc[..., None], col, 0.0).sum(axis=1) / np.maximum(cnt, 1)[:, None]
    # none accepted: the centre sample, computed as if accepted
    Nc, _ = _footprint_normals(opts, geo, fh, Pc[:, None, :], s)
    cc = _shade_faces(scene, geo, fh[:, None], Pc[:, None, :], Nc, view_vectors(scene, Pc)[:, None, :], opts)
    rgb = np.where((cnt > 0)[:, None], mean, cc[:, 0])
    return {"rgb": _image(scene, face, rgb), "face": face}


# The pilot's circle: where x^2's mean over the footprint (1/12 over the unit
# pixel square, r^2/4 over the disk of radius r = 1/sqrt(pi)) is rho^2/2.
PILOT_RADII = {"quad": np.sqrt(2.0 / 3.0) / 2.0, "ellipse": (1.0 / np.sqrt(np.pi)) / np.sqrt(2.0)}


def footprint_pilot(scene: Scene, options=None, meshes=None) -> dict:
    """Adaptive sampling's pilot (clrender/adaptive.py), in float64.

    Per covered pixel, J's major right singular vector ``v`` (offset space,
    signed so that ``v_y > 0``, or ``v_x > 0`` where ``v_y = 0``) and the minor
    one ``m = (-v_y, v_x)``; the 3 points at offsets ``rho (cos a m + sin a v)``,
    ``a = 0, 120, -120`` degrees from the centre (``rho = sqrt(2/3)/2`` pixels
    for the quad footprint, ``(1/sqrt(pi))/sqrt(2)`` disk units for the
    ellipse's), each shaded as a footprint sample of the centre's plane (the
    anisotropy clamp applied); the pilot is their mean.  ``contained``: every
    corner of the pixel square (of the disk's bounding square) has a valid ray
    and passes eq. (3), so the whole convex footprint does.

    Returns
    -------
    dict
        ``rgb`` (H,W,3) the pilot (background where no face), ``contained``
        (H,W) bool, ``face`` (H,W).
    """
    opts, geo = _setup(scene, options, meshes)
    H, W = scene.render.height, scene.render.width
    face, hit, fh, A, n, Pc, xc, yc, J = _footprint_centres(scene, geo, meshes)
    _, _, Vt = np.linalg.svd(J)
    v = Vt[:, 0, :]  # (K, 2): the major axis in offset space
    down = (v[:, 1] < 0.0) | ((v[:, 1] == 0.0) & (v[:, 0] < 0.0))
    v = np.where(down[:, None], -v, v)
    m = np.stack([-v[:, 1], v[:, 0]], axis=1)
    a = np.radians([0.0, 120.0, -120.0])
    dirs = np.cos(a)[None, :, None] * m[:, None, :] + np.sin(a)[None, :, None] * v[:, None, :]  # (K, 3, 2)
    if opts.footprint not in PILOT_RADII:
        raise OptionError(f"footprint: expected 'quad' or 'ellipse', got {opts.footprint!r}")
    rho, h = PILOT_RADII[opts.footprint], (0.5 if opts.footprint == "quad" else 1.0 / np.sqrt(np.pi))
    corners = np.array([[-h, -h], [h, -h], [-h, h], [h, h]])

    def points(offs):  # offs (K, S, 2) from the centre -> (P, valid) (K, S, 3), (K, S)
        if opts.footprint == "quad":
            o, d = window_rays(scene, xc[:, None] + offs[..., 0], yc[:, None] + offs[..., 1])
            P, ok = _plane_points(o, d, A[:, None], n[:, None])
        else:
            P = Pc[:, None, :] + np.einsum("kij,ksj->ksi", J, offs)
            ok = np.ones(P.shape[:2], dtype=bool)
        return _anisotropy_clamp(P, Pc, J, opts.max_anisotropy), ok

    s = _facing(geo, fh, view_vectors(scene, Pc))[:, None, :]
    Pk, okk = points(np.broadcast_to(corners, (fh.size, 4, 2)))
    _, acc = _footprint_normals(opts, geo, fh, Pk, s)
    contained = np.zeros((H, W), dtype=bool)
    contained[hit] = np.all(acc & okk, axis=1)
    P, _ = points(rho * dirs)
    N, _ = _footprint_normals(opts, geo, fh, P, s)
    col = _shade_faces(scene, geo, np.broadcast_to(fh[:, None], (fh.size, 3)), P, N, view_vectors(scene, P), opts)
    return {"rgb": _image(scene, face, col.mean(axis=1)), "contained": contained, "face": face}


_MODES = {
    "flat": render_flat,
    "gouraud": render_gouraud,
    "phong": render_phong,
    "quadratic": render_quadratic,
    "supersample": render_supersample,
    "footprint": render_footprint,
}


def render_reference(scene: Scene, options: Optional[ShadingOptions] = None, meshes=None) -> dict:
    """Render ``scene`` in float64 with the mode of ``options`` (default ``scene.shading``).

    Parameters
    ----------
    scene : Scene
    options : ShadingOptions, optional
        ``mode`` selects the render mode; ``precision``, ``subdivide_*`` and
        ``adaptive`` are ignored (the reference renders the meshes as given:
        pass ``meshes`` to render a subdivided mesh).  Only
        ``scene.lighting_model == "clrender"`` (eq. (1) as docs/design.md states it)
        and lights without spot cones are supported; others raise OptionError.
    meshes : list of Mesh, optional
        Replaces each object's mesh (aligned with ``scene.objects``).

    Returns
    -------
    dict
        ``rgb``: (H, W, 3) float64 linear RGB (row 0 at the top, unclamped);
        ``face``: (H, W) int64 face id of the centre ray (-1: background),
        indexing the faces of all objects concatenated in order.
    """
    opts = scene.shading if options is None else options
    model = getattr(scene, "lighting_model", "clrender")
    if model != "clrender":
        raise OptionError(f"lighting_model: the reference implements eq. (1) ('clrender') only, not {model!r}")
    fn = _MODES.get(opts.mode)
    if fn is None:
        raise OptionError(f"mode: the reference has no {opts.mode!r} mode (has {', '.join(_MODES)})")
    return fn(scene, opts, meshes)
