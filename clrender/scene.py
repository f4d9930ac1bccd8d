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

from clrender.mesh import Mesh
from clrender.options import ShadingOptions
from clrender.hostmath import cross3

Vec3 = tuple[float, float, float]

# Readers and writers of scenes live above the model (clrender.scenefile, clrender.plotter.convert)
# and register themselves here, so that Scene.from_file and Scene.from_plotter exist without the
# model importing its own consumers.
_SCENE_IO: dict = {}


def register_scene_io(name: str, function) -> None:
    """Make ``function`` the implementation of Scene's ``name`` method (from_file, from_plotter,
    to_plotter)."""
    _SCENE_IO[name] = function


def _scene_io(name: str, module: str):
    if name not in _SCENE_IO:
        raise ImportError(f"Scene.{name} needs {module}, which could not be imported")
    return _SCENE_IO[name]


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
    """Colour from data per vertex of an object's mesh (clrender/datacolors.py builds it from VTK's
    mapping, for a PyVista actor or a scene file's ``scalars`` keys).

    kind "rgb": ``values`` (n, 3) colours in [0, 1], interpolated over each triangle
    (VTK's colours mapped per vertex, cell colours on vertices of their own).
    kind "table": ``values`` (n, 3) texture coordinates (u, v, unused), interpolated
    and looked up in ``table`` (rows, width, 3) per shading sample, nearest texel,
    clamped at the edges (VTK's interpolate-before-map colour texture: row 0 the
    colour map with below and above range colours at its ends, row 1 the NaN colour).
    The colour replaces the ambient and diffuse colour of eq. (1).

    kind "texture": ``values`` (n, 3) texture coordinates (u, v, unused), interpolated;
    ``table`` (rows, width, 3) the image in [0, 1], row 0 at v = 0 (VTK's image order, the
    bottom row of a picture), texel centres at (i + 0.5) / width.  The texel sampled per
    shading sample (bilinear with ``interpolate``, else nearest; wrapped with ``repeat``,
    else clamped to the edge texels) multiplies the whole lit colour, ambient, diffuse and
    specular, as VTK's fragment shader does (docs/design.md "Matching VTK")."""

    kind: str
    values: np.ndarray
    table: Optional[np.ndarray] = None
    repeat: bool = True          # kind "texture": GL_REPEAT, else GL_CLAMP_TO_EDGE
    interpolate: bool = False    # kind "texture": GL_LINEAR, else GL_NEAREST (VTK's defaults)


@dataclass
class Light:
    """A light.  ``direction`` is the way a directional light travels; a headlight
    shines from the camera along the view direction; ``attenuation`` (a0, a1, a2)
    scales a point light by 1/(a0 + a1 d + a2 d^2).

    A point light with ``cone_angle`` below 90 degrees is a spot light (VTK's):
    ``direction`` is then its axis, ``cone_angle`` the half-angle of its cone and
    ``spot_exponent`` the falloff (cos to the axis)^e inside it.  Spot cones are
    part of the VTK lighting model (``Scene.lighting_model = "vtk"``) only.

    ``camera_light``: a light fixed to the camera (VTK's camera lights, the
    light kit's: SetLightTypeToCameraLight).  Its ``direction`` and ``position``
    are then in VTK's camera-light coordinates (the camera at (0, 0, 1) looking
    at the origin, view-up +y, one unit = the camera's distance to its focal
    point), so the light turns with the camera; :func:`world_lights` places it."""

    type: str = "directional"
    direction: Vec3 = (-1.0, -1.0, -1.0)
    position: Vec3 = (5.0, 5.0, 5.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    intensity: float = 1.0
    attenuation: Vec3 = (1.0, 0.0, 0.0)
    cone_angle: float = 180.0
    spot_exponent: float = 1.0
    camera_light: bool = False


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


def _camera_light_transform(camera: Camera):
    """(rotation, origin, scale) of VTK's camera-light coordinates (vtkCamera's
    CameraLightTransform: the inverse view transform, scaled by the distance, shifted by -z)."""
    eye = np.asarray(camera.position, float)
    focal = np.asarray(camera.focal_point, float)
    back = eye - focal
    distance = float(np.linalg.norm(back))
    back = back / distance
    right = cross3(camera.view_up, back)
    right /= np.linalg.norm(right)
    up = cross3(back, right)
    return np.stack([right, up, back], axis=1), focal, distance


def world_lights(scene: "Scene") -> list:
    """The scene's lights in world coordinates for its camera: camera lights (``camera_light``) placed
    where the camera puts them, every other light as it is."""
    if not any(light.camera_light for light in scene.lights):
        return list(scene.lights)
    rot, focal, distance = _camera_light_transform(scene.camera)
    out = []
    for light in scene.lights:
        if light.camera_light:
            light = replace(light, camera_light=False,
                            direction=tuple(float(c) for c in rot @ np.asarray(light.direction, float)),
                            position=tuple(float(c) for c in focal + distance * (rot @ np.asarray(light.position,
                                                                                                   float))))
        out.append(light)
    return out


@dataclass
class RenderSettings:
    width: int = 512
    height: int = 512
    background: Vec3 = (0.0, 0.0, 0.0)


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
    # "clrender": eq. (1) as docs/method.md states it; "vtk": VTK's own lighting
    # (R.V specular, specular and ambient tinted by the colour, its single-
    # headlight case and spot cones), set by from_plotter so renders match VTK's.
    lighting_model: str = "clrender"
    # what the source (a PyVista plotter) shows that is not rendered, "<actor>: <property>"
    ignored: list = field(default_factory=list)

    @classmethod
    def from_file(cls, path) -> "Scene":
        """Read and validate a TOML scene file (see the README's schema)."""
        return _scene_io("from_file", "clrender.scenefile")(path)

    @classmethod
    def from_plotter(cls, plotter, renderer=None) -> "Scene":
        """The scene a PyVista plotter shows (see :func:`clrender.plotter.convert.from_plotter`)."""
        return _scene_io("from_plotter", "clrender.plotter.convert (PyVista)")(plotter, renderer)

    def to_file(self, path):
        """Write the scene as a TOML scene file and its meshes (see :func:`clrender.scenefile.to_file`)."""
        return _scene_io("to_file", "clrender.scenefile")(self, path)

    def to_plotter(self, plotter=None, **kwargs):
        """A PyVista plotter showing this scene (see :func:`clrender.plotter.convert.to_plotter`)."""
        return _scene_io("to_plotter", "clrender.plotter.convert (PyVista)")(self, plotter, **kwargs)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.min([o.mesh.vertices.min(axis=0) for o in self.objects], axis=0)
        hi = np.max([o.mesh.vertices.max(axis=0) for o in self.objects], axis=0)
        return lo, hi

    def with_size(self, width: int, height: int) -> "Scene":
        return replace(self, render=replace(self.render, width=int(width), height=int(height)))

    def with_shading(self, **changes) -> "Scene":
        return replace(self, shading=self.shading.with_(**changes))
