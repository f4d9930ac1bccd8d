"""The scene model: objects (mesh + material), lights, camera, render settings.

Built from a TOML scene file (:meth:`Scene.from_file`, parsed and validated in
:mod:`clrender.scenefile`) or from Python objects.  Everything here is plain
data; the pipeline stages read it.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Optional

import numpy as np

from .mesh import Mesh

Vec3 = tuple[float, float, float]

MODES = ("flat", "gouraud", "phong", "quadratic", "footprint", "supersample", "toksvig")
LIGHT_TYPES = ("directional", "point", "headlight")


@dataclass
class Material:
    """Equation (1)'s coefficients: colour C, ka, kd, ks and the specular exponent n."""

    color: Vec3 = (1.0, 1.0, 1.0)
    ka: float = 0.2
    kd: float = 0.7
    ks: float = 0.5
    n: float = 40.0
    # VTK's separate colours (None: the colour C for ambient; for specular white in the
    # clrender model, C in the VTK model, as vtkProperty::SetColor sets it)
    ambient_color: Optional[Vec3] = None
    specular_color: Optional[Vec3] = None
    # False: unlit, I = ka Ca + kd C (VTK's lighting off, or a renderer without lights)
    lighting: bool = True
    # "front" or "back": those faces are not drawn (VTK's culling; they hide nothing)
    culling: str = "none"
    # the back faces' material (VTK's backface property: its colours, coefficients, exponent)
    backface: Optional["Material"] = None


@dataclass
class ColorData:
    """Colour from data per vertex of an object's mesh (clrender/colormap.py builds it).

    kind "rgb": ``values`` (n, 3) colours in [0, 1], interpolated over each triangle
    (VTK's colours mapped per vertex, cell colours on vertices of their own).
    kind "table": ``values`` (n, 3) texture coordinates (u, v, unused), interpolated
    and looked up in ``table`` (rows, width, 3) per shading sample, nearest texel,
    clamped at the edges (VTK's interpolate-before-map colour texture: row 0 the
    colour map with below and above range colours at its ends, row 1 the NaN colour).
    The colour replaces the ambient and diffuse colour of eq. (1)."""

    kind: str
    values: np.ndarray
    table: Optional[np.ndarray] = None


@dataclass
class Light:
    """A light.  ``direction`` is the way a directional light travels; a headlight
    shines from the camera along the view direction; ``attenuation`` (a0, a1, a2)
    scales a point light by 1/(a0 + a1 d + a2 d^2).

    A point light with ``cone_angle`` below 90 degrees is a spot light (VTK's):
    ``direction`` is then its axis, ``cone_angle`` the half-angle of its cone and
    ``spot_exponent`` the falloff (cos to the axis)^e inside it.  Spot cones are
    part of the VTK lighting model (``Scene.lighting_model = "vtk"``) only."""

    type: str = "directional"
    direction: Vec3 = (-1.0, -1.0, -1.0)
    position: Vec3 = (5.0, 5.0, 5.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    attenuation: Vec3 = (1.0, 0.0, 0.0)
    cone_angle: float = 180.0
    spot_exponent: float = 1.0


@dataclass
class Camera:
    """VTK's camera conventions: view_angle is the vertical field of view in degrees;
    parallel_scale the half-height of a parallel view.  ``clipping_range`` (near, far)
    is derived from the scene's bounds when None, as VTK's ResetCameraClippingRange."""

    position: Vec3 = (0.0, 0.0, 4.0)
    focal_point: Vec3 = (0.0, 0.0, 0.0)
    view_up: Vec3 = (0.0, 1.0, 0.0)
    view_angle: float = 30.0
    projection: str = "perspective"
    parallel_scale: float = 1.0
    clipping_range: Optional[tuple[float, float]] = None


@dataclass
class RenderSettings:
    width: int = 512
    height: int = 512
    background: Vec3 = (0.0, 0.0, 0.0)


@dataclass
class ShadingOptions:
    """Every open choice of METHOD.md as an option (defaults chosen by measurement, see README).

    mode : one of MODES
    samples : samples per pixel (footprint, supersample), 1..256
    pattern : "stratified" (k x k, samples must be a square) or "r2" (low discrepancy)
    footprint : "quad" (rays through the pixel square) or "ellipse" (the paper's, Jacobian at the centre)
    normals : "linear" or "quadratic" (eq. (2))
    field : "enlarged" | "hybrid" | "extend" (which normal field the footprint samples)
    edges : "enlarged" (reject by eq. (3) against the enlarged triangle) | "clip" (original triangle)
    barycentric : "signed" | "sides" (paper's side-length form, naive Heron) | "kahan"
    max_anisotropy : clamp of the footprint's elongation at grazing angles
    specular : "blinn" (N.H, eq. (1)) or "phong" (R.V, VTK's)
    precision : "float32" or "float64"
    subdivide_angle : the 90-degree rule's threshold, degrees
    subdivide_depth : how many rounds of edge subdivision at most
    """

    mode: str = "phong"
    samples: int = 1
    pattern: str = "stratified"
    footprint: str = "quad"
    normals: str = "quadratic"
    field: str = "extend"
    edges: str = "enlarged"
    barycentric: str = "signed"
    max_anisotropy: float = 16.0
    specular: str = "blinn"
    precision: str = "float32"
    subdivide_angle: float = 90.0
    subdivide_depth: int = 4
    adaptive: Optional[float] = None

    def with_(self, **changes) -> "ShadingOptions":
        """A copy with ``changes`` applied (None values are ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


@dataclass
class SceneObject:
    mesh: Mesh
    material: Material = field(default_factory=Material)
    name: str = ""
    colors: Optional[ColorData] = None


@dataclass
class Scene:
    """A renderable scene.

    Examples
    --------
    >>> from clrender import Scene, meshes
    >>> scene = Scene(objects=[SceneObject(meshes.uv_sphere())])
    """

    objects: list[SceneObject] = field(default_factory=list)
    lights: list[Light] = field(default_factory=lambda: [Light()])
    camera: Camera = field(default_factory=Camera)
    ambient: float = 0.2
    render: RenderSettings = field(default_factory=RenderSettings)
    shading: ShadingOptions = field(default_factory=ShadingOptions)
    source: Optional[Path] = None
    # "clrender": eq. (1) as DESIGN.md states it; "vtk": VTK's own lighting
    # (R.V specular, specular and ambient tinted by the colour, its single-
    # headlight case and spot cones), set by from_plotter so renders match VTK's.
    lighting_model: str = "clrender"
    # what the source (a PyVista plotter) shows that is not rendered, "<actor>: <property>"
    ignored: list = field(default_factory=list)

    @classmethod
    def from_file(cls, path) -> "Scene":
        """Read and validate a TOML scene file (see DESIGN.md's schema)."""
        from .scenefile import load_scene

        return load_scene(path)

    @classmethod
    def from_plotter(cls, plotter, renderer=None) -> "Scene":
        """The scene a PyVista plotter shows (see :func:`clrender.pyvista_scene.from_plotter`)."""
        from .pyvista_scene import from_plotter

        return from_plotter(plotter, renderer)

    def to_plotter(self, plotter=None, **kwargs):
        """A PyVista plotter showing this scene (see :func:`clrender.pyvista_scene.to_plotter`)."""
        from .pyvista_scene import to_plotter

        return to_plotter(self, plotter, **kwargs)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.min([o.mesh.vertices.min(axis=0) for o in self.objects], axis=0)
        hi = np.max([o.mesh.vertices.max(axis=0) for o in self.objects], axis=0)
        return lo, hi

    def with_size(self, width: int, height: int) -> "Scene":
        return replace(self, render=replace(self.render, width=int(width), height=int(height)))

    def with_shading(self, **changes) -> "Scene":
        return replace(self, shading=self.shading.with_(**changes))
