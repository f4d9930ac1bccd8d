"""Built-in mesh generators that keep their analytic surface.

Every generator returns a :class:`clrender.mesh.Mesh` whose ``surface`` gives
exact positions and unit normals at parameters ``uv`` and whose ``mesh.uv``
holds each vertex's parameters, chosen so that interpolating ``uv``
barycentrically across any triangle and calling ``surface.normal`` gives the
exact normal of the surface point the triangle stands for.  That is what the
accuracy references need: the true normal at every sample inside a triangle.

Surfaces and their parameters
-----------------------------
An analytic surface here has ``point(uv) -> (k, 3)`` and ``normal(uv) -> (k, 3)``
(float64, unit normals).  ``uv`` is (k, d) where ``d`` depends on the surface:

========================  ===  ==================================================
surface                   d    parameters
========================  ===  ==================================================
:class:`SphereSurface`    2    (u, v) in [0, 1]^2: longitude 2*pi*u, v = 0 at the
                               south pole (-z), v = 1 at the north pole
:class:`DirectionSphere`  3    any non-zero 3D vector; the surface point is its
                               radial projection (interpolation is exact)
:class:`TorusSurface`     2    (u, v) in [0, 1]^2: around the axis, around the tube
:class:`CylinderSurface`  3    (u, v, patch): patch 0 = side with (u, v) as for the
                               sphere's longitude and height; patch +1 / -1 = top /
                               bottom cap with (u, v) = the planar (x, y)
:class:`PlaneSurface`     2    the plane's local (x, y); the normal may follow a
                               height field while the points stay flat
========================  ===  ==================================================

Seams are duplicated (vertices at u = 0 and u = 1 share a position, not a
parameter), and poles get one vertex per longitude cell, at the cell's middle
longitude, so no triangle interpolates across a wrap-around.  Duplicates are
bit-identical in position and normal.

Generators are called from scene files through :func:`generate`; bad
parameters raise :class:`clrender.errors.SceneError` naming the parameter.
"""
from __future__ import annotations

import inspect
import math
import numbers
from dataclasses import dataclass

import numpy as np

from clrender.errors import SceneError
from clrender.mesh import Mesh

MAX_SEGMENTS = 16384  # one row of a sphere this fine is already 2^15 triangles
MAX_RESOLUTION = 4096
MAX_SUBDIVISIONS = 8  # 20 * 4^8 = 1.3 M triangles
MAX_TRIANGLES = 1 << 22  # 4.2 M: uv_sphere(segments=16384, rings=16384) would be 5e8 (20 GB of faces)


# --------------------------------------------------------------------------
# Analytic surfaces
# --------------------------------------------------------------------------

def _as_params(uv: np.ndarray, d: int) -> np.ndarray:
    uv = np.atleast_2d(np.asarray(uv, dtype=np.float64))
    if uv.shape[-1] != d:
        raise ValueError(f"expected parameters of shape (k, {d}), got {uv.shape}")
    return uv


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


@dataclass(frozen=True)
class SphereSurface:
    """Sphere parametrised by longitude u and latitude v, both in [0, 1].

    ``point(u, v) = center + radius * (sin(pi v) cos(2 pi u), sin(pi v) sin(2 pi u), -cos(pi v))``.
    """

    radius: float = 1.0
    center: tuple = (0.0, 0.0, 0.0)

    def normal(self, uv: np.ndarray) -> np.ndarray:
        uv = _as_params(uv, 2)
        phi, theta = 2.0 * np.pi * uv[:, 0], np.pi * uv[:, 1]
        s = np.sin(theta)
        return np.stack([s * np.cos(phi), s * np.sin(phi), -np.cos(theta)], axis=-1)

    def point(self, uv: np.ndarray) -> np.ndarray:
        return np.asarray(self.center, dtype=np.float64) + self.radius * self.normal(uv)


@dataclass(frozen=True)
class DirectionSphere:
    """Sphere parametrised by 3D directions: ``point(d) = center + radius * d / |d|``.

    Interpolating unit directions across a triangle and projecting radially is
    the parametrisation of a geodesic (ico)sphere: exact everywhere, no seam.
    """

    radius: float = 1.0
    center: tuple = (0.0, 0.0, 0.0)

    def normal(self, uv: np.ndarray) -> np.ndarray:
        return _unit(_as_params(uv, 3))

    def point(self, uv: np.ndarray) -> np.ndarray:
        return np.asarray(self.center, dtype=np.float64) + self.radius * self.normal(uv)


@dataclass(frozen=True)
class TorusSurface:
    """Torus around the z axis: u goes around the axis, v around the tube (v = 0 outside)."""

    major_radius: float = 1.0
    minor_radius: float = 0.35
    center: tuple = (0.0, 0.0, 0.0)

    def normal(self, uv: np.ndarray) -> np.ndarray:
        uv = _as_params(uv, 2)
        phi, psi = 2.0 * np.pi * uv[:, 0], 2.0 * np.pi * uv[:, 1]
        c = np.cos(psi)
        return np.stack([c * np.cos(phi), c * np.sin(phi), np.sin(psi)], axis=-1)

    def point(self, uv: np.ndarray) -> np.ndarray:
        uv = _as_params(uv, 2)
        phi = 2.0 * np.pi * uv[:, 0]
        axis_dir = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=-1)
        centre_line = np.asarray(self.center, dtype=np.float64) + self.major_radius * axis_dir
        return centre_line + self.minor_radius * self.normal(uv)


@dataclass(frozen=True)
class CylinderSurface:
    """Closed or open cylinder around the z axis, z in [-height/2, height/2].

    Parameters are (u, v, patch); the patch id is the same at a triangle's three
    corners, so it survives interpolation (it is rounded to the nearest integer).
    Side (patch 0): longitude 2*pi*u, z = (v - 1/2) * height.  Caps (patch +1 top,
    -1 bottom): (u, v) is the planar (x, y).
    """

    radius: float = 0.5
    height: float = 2.0
    center: tuple = (0.0, 0.0, 0.0)

    def normal(self, uv: np.ndarray) -> np.ndarray:
        uv = _as_params(uv, 3)
        patch = np.rint(uv[:, 2])
        phi = 2.0 * np.pi * uv[:, 0]
        side = np.stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)], axis=-1)
        cap = np.stack([np.zeros_like(phi), np.zeros_like(phi), patch], axis=-1)
        return np.where((patch == 0)[:, None], side, cap)

    def point(self, uv: np.ndarray) -> np.ndarray:
        uv = _as_params(uv, 3)
        patch = np.rint(uv[:, 2])
        phi = 2.0 * np.pi * uv[:, 0]
        side = np.stack([self.radius * np.cos(phi), self.radius * np.sin(phi),
                         (uv[:, 1] - 0.5) * self.height], axis=-1)
        cap = np.stack([uv[:, 0], uv[:, 1], 0.5 * self.height * patch], axis=-1)
        local = np.where((patch == 0)[:, None], side, cap)
        return np.asarray(self.center, dtype=np.float64) + local


@dataclass(frozen=True)
class PlaneSurface:
    """The flat plane z = 0 (local coordinates) carrying the normal field of a height field.

    The points stay flat; the normals are those of
    ``h(x, y) = amplitude * sin(frequency x) sin(frequency y)``:
    ``normalize(-dh/dx, -dh/dy, 1)``.  With ``amplitude = 0`` it is a plain plane.
    """

    amplitude: float = 0.0
    frequency: float = 0.0
    center: tuple = (0.0, 0.0, 0.0)

    def normal(self, uv: np.ndarray) -> np.ndarray:
        uv = _as_params(uv, 2)
        fx, fy = self.frequency * uv[:, 0], self.frequency * uv[:, 1]
        slope = self.amplitude * self.frequency
        dhdx = slope * np.cos(fx) * np.sin(fy)
        dhdy = slope * np.sin(fx) * np.cos(fy)
        return _unit(np.stack([-dhdx, -dhdy, np.ones_like(fx)], axis=-1))

    def point(self, uv: np.ndarray) -> np.ndarray:
        uv = _as_params(uv, 2)
        local = np.stack([uv[:, 0], uv[:, 1], np.zeros(len(uv))], axis=-1)
        return np.asarray(self.center, dtype=np.float64) + local


# --------------------------------------------------------------------------
# Parameter validation (messages name the generator and the parameter)
# --------------------------------------------------------------------------

def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _float(gen: str, name: str, value, *, positive: bool = False) -> float:
    if not _is_number(value) or not math.isfinite(float(value)):
        raise SceneError(f"{gen}: parameter '{name}' must be a finite number (got {value!r})")
    if positive and float(value) <= 0.0:
        raise SceneError(f"{gen}: parameter '{name}' must be > 0 (got {value!r})")
    return float(value)


def _int(gen: str, name: str, value, lo: int, hi: int) -> int:
    if not isinstance(value, numbers.Integral) or isinstance(value, (bool, np.bool_)):
        raise SceneError(f"{gen}: parameter '{name}' must be an integer (got {value!r})")
    if not lo <= int(value) <= hi:
        raise SceneError(f"{gen}: parameter '{name}' must be in {lo}..{hi} (got {value!r})")
    return int(value)


def _check_triangles(gen: str, n: int, how: str) -> None:
    """Refuse a mesh of more than MAX_TRIANGLES before building it (``how`` names the parameters)."""
    if n > MAX_TRIANGLES:
        raise SceneError(f"{gen}: {how} gives {n} triangles, more than the limit of {MAX_TRIANGLES}")


def _bool(gen: str, name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise SceneError(f"{gen}: parameter '{name}' must be true or false (got {value!r})")
    return bool(value)


def _vec3(gen: str, name: str, value) -> tuple:
    try:
        ok = len(value) == 3 and all(_is_number(x) and math.isfinite(float(x)) for x in value)
    except TypeError:
        ok = False
    if not ok:
        raise SceneError(f"{gen}: parameter '{name}' must be 3 finite numbers (got {value!r})")
    return tuple(float(x) for x in value)


# --------------------------------------------------------------------------
# Grid helpers
# --------------------------------------------------------------------------

def _grid_faces(index: np.ndarray) -> np.ndarray:
    """Two triangles per cell of a vertex-index grid ``index[row, col]``.

    Counter-clockwise seen from the side where (column direction) x (row
    direction) points, i.e. outward when columns run east and rows run up.
    """
    a = index[:-1, :-1].ravel()
    b = index[:-1, 1:].ravel()
    c = index[1:, 1:].ravel()
    d = index[1:, :-1].ravel()
    return np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)])


def _grid_uv(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(len(v) * len(u), 2) parameters, row-major: rows follow v, columns follow u."""
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu.ravel(), vv.ravel()], axis=-1)


def _make(name: str, surface, uv: np.ndarray, faces: np.ndarray,
          seams: list[tuple[np.ndarray, np.ndarray]] = ()) -> Mesh:
    """Evaluate ``surface`` at ``uv``; make seam copies (dst <- src) bit-identical."""
    vertices = surface.point(uv)
    normals = surface.normal(uv)
    for dst, src in seams:
        vertices[dst] = vertices[src]
        normals[dst] = normals[src]
    return Mesh(vertices=vertices, faces=np.ascontiguousarray(faces, dtype=np.int32),
                normals=normals, name=name, surface=surface, uv=uv)


# --------------------------------------------------------------------------
# Generators
# --------------------------------------------------------------------------

def uv_sphere(radius: float = 1.0, segments: int = 16, rings: int = 8,
              center=(0.0, 0.0, 0.0)) -> Mesh:
    """A latitude-longitude sphere.

    Parameters
    ----------
    radius : float, default 1.0
    segments : int, default 16
        Cells around the z axis (>= 3).
    rings : int, default 8
        Cells from pole to pole (>= 2).
    center : 3 floats, default (0, 0, 0)

    Returns
    -------
    Mesh
        ``(rings - 1) * (segments + 1) + 2 * segments`` vertices, ``2 * segments * (rings - 1)``
        triangles; ``surface`` is a :class:`SphereSurface`, ``uv`` (n, 2).  The seam column
        is duplicated (u = 0 and u = 1) and each pole has one vertex per cell, at the
        cell's middle longitude, so interpolated parameters never wrap around.

    Examples
    --------
    >>> m = uv_sphere(segments=8, rings=4)
    >>> m.n_vertices, m.n_faces
    (43, 48)
    """
    gen = "uv_sphere"
    radius = _float(gen, "radius", radius, positive=True)
    segments = _int(gen, "segments", segments, 3, MAX_SEGMENTS)
    rings = _int(gen, "rings", rings, 2, MAX_SEGMENTS)
    _check_triangles(gen, 2 * segments * (rings - 1), f"segments {segments} x rings {rings}")
    center = _vec3(gen, "center", center)

    cols = segments + 1
    pole_u = (np.arange(segments) + 0.5) / segments
    uv = np.concatenate([
        np.stack([pole_u, np.zeros(segments)], -1),                        # south pole
        _grid_uv(np.linspace(0.0, 1.0, cols), np.arange(1, rings) / rings),  # rings
        np.stack([pole_u, np.ones(segments)], -1),                         # north pole
    ])
    south = np.arange(segments)
    ring = segments + np.arange((rings - 1) * cols).reshape(rings - 1, cols)
    north = segments + (rings - 1) * cols + south
    j = np.arange(segments)
    faces = np.concatenate([
        np.stack([south, ring[0, j + 1], ring[0, j]], -1),
        _grid_faces(ring),
        np.stack([ring[-1, j], ring[-1, j + 1], north], -1),
    ])
    surface = SphereSurface(radius, center)
    mesh = _make(gen, surface, uv, faces, seams=[(ring[:, -1], ring[:, 0])])
    # sin(pi) is 1.2e-16, not 0: put the pole copies exactly on the axis
    c = np.asarray(center)
    mesh.vertices[south] = c + (0.0, 0.0, -radius)
    mesh.vertices[north] = c + (0.0, 0.0, radius)
    mesh.normals[south] = (0.0, 0.0, -1.0)
    mesh.normals[north] = (0.0, 0.0, 1.0)
    return mesh


_PHI = (1.0 + math.sqrt(5.0)) / 2.0
_ICOSAHEDRON_VERTICES = np.array([
    (-1, _PHI, 0), (1, _PHI, 0), (-1, -_PHI, 0), (1, -_PHI, 0),
    (0, -1, _PHI), (0, 1, _PHI), (0, -1, -_PHI), (0, 1, -_PHI),
    (_PHI, 0, -1), (_PHI, 0, 1), (-_PHI, 0, -1), (-_PHI, 0, 1),
], dtype=np.float64)
_ICOSAHEDRON_FACES = np.array([
    (0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11),
    (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
    (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9),
    (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1),
], dtype=np.int64)


def _subdivide_on_sphere(directions: np.ndarray, faces: np.ndarray):
    """Split every triangle into four at its edge midpoints, projected onto the unit sphere."""
    edges = np.sort(faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    unique, inverse = np.unique(edges, axis=0, return_inverse=True)
    mid = len(directions) + inverse.reshape(-1, 3)  # midpoints of edges 01, 12, 20
    directions = np.concatenate([directions, _unit(directions[unique].sum(axis=1))])
    a, b, c = faces.T
    ab, bc, ca = mid.T
    faces = np.concatenate([np.stack(t, -1) for t in
                            ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))])
    return directions, faces


def icosphere(radius: float = 1.0, subdivisions: int = 2, center=(0.0, 0.0, 0.0)) -> Mesh:
    """A geodesic sphere: an icosahedron subdivided ``subdivisions`` times.

    Parameters
    ----------
    radius : float, default 1.0
    subdivisions : int, default 2
        0..8; each splits every triangle into four (20 * 4**subdivisions triangles).
    center : 3 floats, default (0, 0, 0)

    Returns
    -------
    Mesh
        ``surface`` is a :class:`DirectionSphere` and ``uv`` (n, 3) holds the unit
        direction of each vertex: interpolated directions, projected radially, are
        exactly the surface point the sample stands for (no seam, no poles).

    Examples
    --------
    >>> icosphere(subdivisions=1).n_faces
    80
    """
    gen = "icosphere"
    radius = _float(gen, "radius", radius, positive=True)
    subdivisions = _int(gen, "subdivisions", subdivisions, 0, MAX_SUBDIVISIONS)
    center = _vec3(gen, "center", center)

    directions = _unit(_ICOSAHEDRON_VERTICES)
    faces = _ICOSAHEDRON_FACES.copy()
    # make the base faces counter-clockwise seen from outside, whatever the table's order
    a, b, c = (directions[faces[:, k]] for k in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) < 0
    faces[inward] = faces[inward][:, ::-1]
    for _ in range(subdivisions):
        directions, faces = _subdivide_on_sphere(directions, faces)
    return _make(gen, DirectionSphere(radius, center), directions, faces)


def torus(major_radius: float = 1.0, minor_radius: float = 0.35, segments: int = 32,
          rings: int = 16, center=(0.0, 0.0, 0.0)) -> Mesh:
    """A ring torus around the z axis.

    Parameters
    ----------
    major_radius : float, default 1.0
        Distance from the axis to the tube's centre line.
    minor_radius : float, default 0.35
        Radius of the tube, 0 < minor_radius < major_radius.
    segments : int, default 32
        Cells around the z axis (>= 3).
    rings : int, default 16
        Cells around the tube (>= 3).
    center : 3 floats, default (0, 0, 0)

    Returns
    -------
    Mesh
        ``(segments + 1) * (rings + 1)`` vertices (both seams duplicated),
        ``2 * segments * rings`` triangles; ``surface`` is a :class:`TorusSurface`.

    Examples
    --------
    >>> torus(segments=8, rings=4).n_faces
    64
    """
    gen = "torus"
    major_radius = _float(gen, "major_radius", major_radius, positive=True)
    minor_radius = _float(gen, "minor_radius", minor_radius, positive=True)
    if minor_radius >= major_radius:
        raise SceneError(f"{gen}: parameter 'minor_radius' must be < major_radius "
                         f"(got {minor_radius!r} >= {major_radius!r}): the tube would "
                         f"self-intersect")
    segments = _int(gen, "segments", segments, 3, MAX_SEGMENTS)
    rings = _int(gen, "rings", rings, 3, MAX_SEGMENTS)
    _check_triangles(gen, 2 * segments * rings, f"segments {segments} x rings {rings}")
    center = _vec3(gen, "center", center)

    # rows follow v (around the tube, upward at the outside), columns follow u (east)
    uv = _grid_uv(np.linspace(0.0, 1.0, segments + 1), np.linspace(0.0, 1.0, rings + 1))
    index = np.arange(len(uv)).reshape(rings + 1, segments + 1)
    seams = [(index[:, -1], index[:, 0]), (index[-1, :], index[0, :])]
    return _make(gen, TorusSurface(major_radius, minor_radius, center), uv,
                 _grid_faces(index), seams)


def cylinder(radius: float = 0.5, height: float = 2.0, segments: int = 24, caps: bool = True,
             center=(0.0, 0.0, 0.0)) -> Mesh:
    """A cylinder around the z axis, optionally closed by flat caps.

    Parameters
    ----------
    radius : float, default 0.5
    height : float, default 2.0
        Extent along z, centred on ``center``.
    segments : int, default 24
        Cells around the axis (>= 3).
    caps : bool, default True
        Close both ends with triangle fans.  The rim vertices are duplicated
        (side normals radial, cap normals +-z): the edge is a crease.
    center : 3 floats, default (0, 0, 0)

    Returns
    -------
    Mesh
        ``surface`` is a :class:`CylinderSurface` (analytic with or without caps);
        ``uv`` is (n, 3): (u, v, patch), see the class.

    Examples
    --------
    >>> cylinder(segments=6).n_faces, cylinder(segments=6, caps=False).n_faces
    (24, 12)
    """
    gen = "cylinder"
    radius = _float(gen, "radius", radius, positive=True)
    height = _float(gen, "height", height, positive=True)
    segments = _int(gen, "segments", segments, 3, MAX_SEGMENTS)
    caps = _bool(gen, "caps", caps)
    center = _vec3(gen, "center", center)

    surface = CylinderSurface(radius, height, center)
    cols = segments + 1
    side_uv = _grid_uv(np.linspace(0.0, 1.0, cols), np.array([0.0, 1.0]))
    index = np.arange(2 * cols).reshape(2, cols)  # row 0 bottom, row 1 top
    uv = [np.column_stack([side_uv, np.zeros(2 * cols)])]
    faces = [_grid_faces(index)]
    if caps:
        rim_xy = surface.point(uv[0])[index[0, :-1], :2] - np.asarray(center[:2])
        rims = []  # (cap rim vertices, side rim vertices at the same place)
        for patch, side_row in ((1.0, 1), (-1.0, 0)):
            centre = sum(len(x) for x in uv)
            uv.append(np.column_stack([np.concatenate([[(0.0, 0.0)], rim_xy]),
                                       np.full(segments + 1, patch)]))
            rim = centre + 1 + np.arange(segments)
            fan = np.stack([np.full(segments, centre), rim, np.roll(rim, -1)], -1)
            faces.append(fan if patch > 0 else fan[:, ::-1])  # CCW seen from +z / -z
            rims.append((rim, index[side_row, :-1]))
    mesh = _make(gen, surface, np.concatenate(uv), np.concatenate(faces),
                 seams=[(index[:, -1], index[:, 0])])
    if caps:
        for rim, side in rims:  # positions only: the rim is a crease, normals differ
            mesh.vertices[rim] = mesh.vertices[side]
    return mesh


def _plane_grid(gen: str, surface: PlaneSurface, size: float, resolution: int) -> Mesh:
    _check_triangles(gen, 2 * resolution * resolution, f"resolution {resolution}")
    x = np.linspace(-0.5 * size, 0.5 * size, resolution + 1)
    uv = _grid_uv(x, x)  # columns follow +x, rows follow +y: CCW seen from +z
    index = np.arange(len(uv)).reshape(resolution + 1, resolution + 1)
    return _make(gen, surface, uv, _grid_faces(index))


def wavy_plane(size: float = 10.0, resolution: int = 64, amplitude: float = 0.05,
               frequency: float = 3.0, center=(0.0, 0.0, 0.0)) -> Mesh:
    """A flat square whose vertex normals follow a sinusoidal height field.

    The positions stay on z = 0 (local); only the normals wave, those of
    ``h = amplitude * sin(frequency x) * sin(frequency y)``, so the shading
    shows bumps the geometry does not have (a test of normal interpolation).

    Parameters
    ----------
    size : float, default 10.0
        Side length; the square spans [-size/2, size/2]^2 around ``center``.
    resolution : int, default 64
        Cells per side (1..4096).
    amplitude : float, default 0.05
        Height-field amplitude (any finite value; 0 gives a flat plane).
    frequency : float, default 3.0
        Angular frequency in radians per unit length (finite).
    center : 3 floats, default (0, 0, 0)

    Returns
    -------
    Mesh
        ``surface`` is a :class:`PlaneSurface`; ``uv`` (n, 2) is the local (x, y).

    Examples
    --------
    >>> m = wavy_plane(resolution=4)
    >>> bool(abs(m.vertices[:, 2]).max() == 0.0)
    True
    """
    gen = "wavy_plane"
    size = _float(gen, "size", size, positive=True)
    resolution = _int(gen, "resolution", resolution, 1, MAX_RESOLUTION)
    amplitude = _float(gen, "amplitude", amplitude)
    frequency = _float(gen, "frequency", frequency)
    center = _vec3(gen, "center", center)
    return _plane_grid(gen, PlaneSurface(amplitude, frequency, center), size, resolution)


def plane(size: float = 2.0, resolution: int = 1, center=(0.0, 0.0, 0.0)) -> Mesh:
    """A flat square facing +z.

    Parameters
    ----------
    size : float, default 2.0
        Side length; the square spans [-size/2, size/2]^2 around ``center``.
    resolution : int, default 1
        Cells per side (1..4096): ``2 * resolution**2`` triangles.
    center : 3 floats, default (0, 0, 0)

    Returns
    -------
    Mesh
        Normals +z; ``surface`` is a flat :class:`PlaneSurface`.

    Examples
    --------
    >>> plane().n_faces
    2
    """
    gen = "plane"
    size = _float(gen, "size", size, positive=True)
    resolution = _int(gen, "resolution", resolution, 1, MAX_RESOLUTION)
    center = _vec3(gen, "center", center)
    return _plane_grid(gen, PlaneSurface(0.0, 0.0, center), size, resolution)


GENERATORS = {
    "uv_sphere": uv_sphere,
    "icosphere": icosphere,
    "torus": torus,
    "cylinder": cylinder,
    "wavy_plane": wavy_plane,
    "plane": plane,
}


def generate(name: str, params: dict | None, where: str = "") -> Mesh:
    """Build a built-in mesh by name, as a scene file's ``[[object]]`` asks.

    Parameters
    ----------
    name : str
        A key of :data:`GENERATORS`.
    params : dict or None
        Keyword parameters of the generator.
    where : str
        Prefix for error messages (the scene file and object), e.g.
        ``"scene.toml: object 2"``.

    Returns
    -------
    Mesh

    Raises
    ------
    SceneError
        Unknown generator, unknown parameter, or a bad parameter value; one line
        naming ``where``, the generator and the parameter.

    Examples
    --------
    >>> generate("torus", {"segments": 8, "rings": 4}, "scene.toml").n_faces
    64
    """
    prefix = f"{where}: " if where else ""
    if name not in GENERATORS:
        known = ", ".join(GENERATORS)
        raise SceneError(f"{prefix}unknown mesh generator {name!r} (known: {known})")
    params = {} if params is None else params
    if not isinstance(params, dict):
        raise SceneError(f"{prefix}{name}: 'params' must be a table of parameters "
                         f"(got {params!r})")
    known_params = list(inspect.signature(GENERATORS[name]).parameters)
    for key in params:
        if key not in known_params:
            raise SceneError(f"{prefix}{name}: unknown parameter {key!r} "
                             f"(known: {', '.join(known_params)})")
    try:
        return GENERATORS[name](**params)
    except SceneError as err:
        raise SceneError(f"{prefix}{err}") from None
