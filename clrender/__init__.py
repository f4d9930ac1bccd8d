"""clrender: a data-parallel OpenCL renderer for measuring what shading accuracy costs.

It implements Romanyuk's observer-dependent Phong shading (footprint-averaged
Blinn-Phong on enlarged triangles with spherically blended normals) beside the
classic flat, Gouraud, Phong and quadratic modes and a supersampled reference.

>>> import clrender
>>> scene = clrender.Scene.from_file("datasets/sphere.toml")
>>> result = clrender.render(scene, mode="footprint", samples=16)
"""
__version__ = "0.1.0"  # the one home of the version: pyproject.toml reads it

from clrender.errors import ClrenderError
from clrender.mesh import Mesh
from clrender.render import RenderResult, Renderer, render
from clrender.options import ShadingOptions
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject
# The scene readers and writers register Scene.from_file, from_plotter and to_plotter.
from clrender import scenefile as _scenefile  # noqa: F401
from clrender.plotter import convert as _convert  # noqa: F401

__all__ = ["Camera", "ClrenderError", "Light", "Material", "Mesh", "RenderResult", "RenderSettings",
           "Renderer", "Scene", "SceneObject", "ShadingOptions", "render"]
