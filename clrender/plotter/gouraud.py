"""Genuine Gouraud shading in VTK.

VTK's 'gouraud' interpolation is not Gouraud: its OpenGL2 shaders light every
fragment with the interpolated normal, byte-identical to 'phong' (docs/design.md,
"Matching VTK").  A genuine Gouraud render lights each *vertex* on the host,
with VTK's own lighting model (:func:`vtk_lighting`), stores the colours as
uint8 RGB point scalars and lets VTK interpolate them across each triangle
(perspective-correct, linearly in RGB) with lighting off, ambient 0 and
diffuse 1, so the fragment colour is the interpolated vertex colour.

Gouraud means colour *and* light at the vertices, interpolated: an object's
colour from data (:class:`~clrender.scene.ColorData`) is taken at each corner
and enters the corner's lighting, and only the lit corner colours are
interpolated.  Kind "rgb": the corner's colour (clamped to [0, 1]) is the
ambient and diffuse colour of eq. (1), the specular keeps its own (as VTK's
mapped scalars do).  Kind "table": the colour table's nearest texel at the
corner's (u, v), clamped at the edges (kernels/colors.h's lookup), likewise.
Kind "texture": the lit corner colour times the texel at the corner's (u, v)
(repeat or clamp, nearest or bilinear, :func:`clrender.oracle.texture.sample_texture`),
as VTK multiplies its whole fragment colour by the texture.  So a table or an
image is sampled at the vertices only: detail inside a triangle (a colour
map's band, a checker square) is lost, as it is in every per-vertex Gouraud,
clrender's own ``gouraud`` mode included.

Two-sided lighting is decided per triangle, as fixed-function OpenGL did: a
triangle seen from its back gets the colours lit with the flipped normals.
Each triangle therefore owns its three corners (the colours of a shared
vertex differ between a front and a back triangle).  A back triangle is lit
with the material's back-face material where it has one (VTK's backface
property); a material with lighting off gives ka Ca + kd C at its corners;
culled faces are culled by VTK (the actor's culling).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from clrender.camera import camera_frame
from clrender.lights import is_spot, vtk_single_headlight
from clrender.oracle.texture import sample_texture
from clrender.scene import Scene, world_lights

RGB_NAME = "gouraud_rgb"


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def vtk_lighting(P, N, V, material, lights, ambient: float, view_direction, tint_specular: bool = True,
                 color=None):
    """VTK's fragment lighting (kernels/lighting.h ``VTK_LIGHTING``) in float64 numpy.

    Parameters
    ----------
    P, N, V : (k, 3) float
        Points, unit normals facing the viewer, unit vectors towards the camera position.
    material : Material
    lights : list of Light
    ambient : float
        Ia; VTK's ambient term is Ia ka C.
    view_direction : (3,) float
        The camera's unit forward direction (headlights travel along it).
    tint_specular : bool, default True
        For a material without its own specular colour: the material colour (VTK's SetColor);
        False: white.
    color : (k, 3) float, optional
        Colour from data per point: the ambient and diffuse colour there (the specular keeps
        the material's, as VTK's mapped scalars leave it).

    Returns
    -------
    (k, 3) float64 linear RGB, unclamped.
    """
    P, N, V = (np.asarray(a, float) for a in (P, N, V))
    f = np.asarray(view_direction, float)
    diffuse = np.zeros_like(P)
    specular = np.zeros_like(P)
    n = float(material.n)
    single = vtk_single_headlight(lights)
    for light in lights:
        Lc = np.asarray(light.color, float) * float(light.intensity)
        if light.type == "headlight" and single:
            df = np.maximum(_dot(N, -f), 1e-6)  # VTK's lone-headlight shader: N.z in view space
            sf = df ** n
        else:
            att = np.ones(P.shape[0])
            if light.type == "point":
                d = P - np.asarray(light.position, float)
                dist = np.linalg.norm(d, axis=1)
                Ld = d / np.where(dist > 0, dist, 1.0)[:, None]
                att = 1.0 / np.maximum(light.attenuation[0] + dist * (light.attenuation[1]
                                                                      + dist * light.attenuation[2]), 1e-300)
                if is_spot(light):
                    axis = np.asarray(light.direction, float)
                    cone_dot = _dot(Ld, axis / np.linalg.norm(axis))
                    inside = cone_dot >= np.cos(np.radians(light.cone_angle))
                    att = np.where(inside, att * np.maximum(cone_dot, 0.0) ** light.spot_exponent, 0.0)
                L = -Ld
            else:
                travel = f if light.type == "headlight" else np.asarray(light.direction, float)
                L = np.broadcast_to(-travel / np.linalg.norm(travel), P.shape)
            ndl = _dot(N, L)
            df = np.maximum(0.0, att * ndl)
            R = 2.0 * ndl[:, None] * N - L
            sf = np.where(df > 0, att * np.maximum(_dot(R, V), 1e-5) ** n, 0.0)
        diffuse += df[:, None] * Lc
        specular += sf[:, None] * Lc
    C = np.asarray(material.color, float)
    if material.specular_color is not None:  # set explicitly (vtkProperty::SetSpecularColor)
        Cs = np.asarray(material.specular_color, float)
    else:
        Cs = C if tint_specular else np.ones(3)
    Ca = C if material.ambient_color is None else np.asarray(material.ambient_color, float)
    if color is not None:
        C = Ca = np.asarray(color, float)
    return ambient * material.ka * Ca + material.kd * C * diffuse + material.ks * Cs * specular


def _corner_view(scene: Scene, points):
    """Unit vectors from points to the camera position, the forward direction, parallel flag."""
    fr = camera_frame(scene.camera)
    V = fr.eye - points
    V /= np.maximum(np.linalg.norm(V, axis=-1, keepdims=True), 1e-300)
    return V, fr


def corner_data(obj):
    """Colour from data at each triangle's corners: (data colour (3m, 3) or None, texel (3m, 3) or None).

    The data colour (kinds "rgb" and "table") replaces the ambient and diffuse colour; the texel
    (kind "texture") multiplies the lit colour.  Both are taken at the corner itself (Gouraud)."""
    cd = getattr(obj, "colors", None)
    if cd is None:
        return None, None
    X = np.asarray(cd.values, float)[np.asarray(obj.mesh.faces, np.int64).reshape(-1)]
    if cd.kind == "rgb":
        return np.clip(X[:, :3], 0.0, 1.0), None
    table = np.asarray(cd.table, float)
    if cd.kind == "table":  # nearest texel, clamped (kernels/colors.h table_texel)
        rows, width = table.shape[:2]
        col = np.clip(np.floor(X[:, 0] * width), 0, width - 1).astype(np.int64)
        row = np.clip(np.floor(X[:, 1] * rows), 0, rows - 1).astype(np.int64)
        return table[row, col], None
    return None, sample_texture(table, X[:, 0], X[:, 1], cd.repeat, cd.interpolate)


def corner_colors(scene: Scene, obj) -> np.ndarray:
    """(3m, 3) float64 colours of each triangle's corners, lit per vertex with the colour from data
    at the vertex (:func:`corner_data`), two-sided per triangle."""
    mesh = obj.mesh
    faces = np.asarray(mesh.faces, np.int64)
    v = np.asarray(mesh.vertices, float)
    A, B, C = (v[faces[:, i]] for i in range(3))
    Ng = np.cross(B - A, C - A)
    _, fr = _corner_view(scene, A)
    if scene.camera.projection == "parallel":
        front = Ng @ (-fr.f) >= 0
    else:
        front = _dot(Ng, fr.eye - (A + B + C) / 3.0) >= 0  # the screen winding's sign
    P = v[faces.reshape(-1)]
    N = np.asarray(mesh.normals, float)[faces.reshape(-1)]
    N = np.where(np.repeat(front, 3)[:, None], N, -N)
    V, _ = _corner_view(scene, P)
    color, texel = corner_data(obj)
    front3 = np.repeat(front, 3)
    rgb = np.zeros_like(P)
    back_material = obj.material.backface or obj.material  # VTK's backface property, seen from behind
    for sel, material in ((front3, obj.material), (~front3, back_material)):
        if sel.any():
            rgb[sel] = _lit(scene, fr, P[sel], N[sel], V[sel], material, None if color is None else color[sel])
    return rgb if texel is None else rgb * texel


def _lit(scene: Scene, fr, P, N, V, material, color):
    """The corners lit with ``material`` (:func:`vtk_lighting`), or unlit ka Ca + kd C where its
    lighting is off (VTK's lighting off), the data colour replacing C and Ca."""
    if not material.lighting:
        C = np.broadcast_to(np.asarray(material.color, float), P.shape)
        Ca = C if material.ambient_color is None else np.broadcast_to(np.asarray(material.ambient_color, float),
                                                                         P.shape)
        if color is not None:
            C = Ca = color
        return material.ka * Ca + material.kd * C
    return vtk_lighting(P, N, V, material, world_lights(scene), scene.ambient, fr.f,
                        tint_specular=getattr(scene, "lighting_model", "clrender") == "vtk", color=color)


def to_uint8(rgb: np.ndarray) -> np.ndarray:
    """VTK's colour storage: clamp to [0, 1], round(x * 255)."""
    return np.round(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)


def gouraud_polydata(scene: Scene, obj):
    """pyvista.PolyData of ``obj`` with one vertex per triangle corner and RGB_NAME uint8 colours."""
    import pyvista as pv

    faces = np.asarray(obj.mesh.faces, np.int64)
    m = faces.shape[0]
    points = np.asarray(obj.mesh.vertices, float)[faces.reshape(-1)]
    cells = np.hstack([np.full((m, 1), 3, np.int64), np.arange(3 * m, dtype=np.int64).reshape(m, 3)])
    poly = pv.PolyData(points, cells.ravel())
    poly.point_data[RGB_NAME] = to_uint8(corner_colors(scene, obj))
    return poly


@dataclass
class GouraudActors:
    """The actors of a genuine Gouraud view and their polydata, updated in place per camera."""

    actors: list
    polys: list
    host_ms: float = 0.0

    def update(self, scene: Scene) -> float:
        """Relight every vertex for ``scene``'s camera and lights; returns host ms."""
        t0 = time.perf_counter()
        for obj, poly in zip(scene.objects, self.polys):
            poly.point_data[RGB_NAME][:] = to_uint8(corner_colors(scene, obj))
            poly.GetPointData().GetArray(RGB_NAME).Modified()  # the mapper re-uploads the colours
            poly.Modified()
        self.host_ms = (time.perf_counter() - t0) * 1e3
        return self.host_ms


def add_gouraud_actors(plotter, scene: Scene) -> GouraudActors:
    """Add the scene's objects to ``plotter``'s active renderer as genuine Gouraud actors."""
    t0 = time.perf_counter()
    actors, polys = [], []
    for k, obj in enumerate(scene.objects):
        poly = gouraud_polydata(scene, obj)
        culling = obj.material.culling if obj.material.culling in ("front", "back") else None
        actor = plotter.add_mesh(poly, scalars=RGB_NAME, rgb=True, lighting=False, ambient=0.0, diffuse=1.0,
                                 name=f"gouraud {obj.name or k}", show_scalar_bar=False, culling=culling)
        actors.append(actor)
        polys.append(poly)
    return GouraudActors(actors, polys, (time.perf_counter() - t0) * 1e3)
