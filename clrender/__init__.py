"""clrender: a data-parallel OpenCL renderer for measuring what shading accuracy costs.

It implements Romanyuk's observer-dependent Phong shading (footprint-averaged
Blinn-Phong on enlarged triangles with spherically blended normals) beside the
classic flat, Gouraud, Phong and quadratic modes and a supersampled reference.

>>> import clrender
>>> scene = clrender.Scene.from_file("datasets/sphere.toml")
>>> result = clrender.render(scene, mode="footprint", samples=16)
"""
from .errors import ClrenderError
from .mesh import Mesh
from .render import RenderResult, Renderer, render
from .scene import Camera, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions

__all__ = ["Camera", "ClrenderError", "Light", "Material", "Mesh", "RenderResult", "RenderSettings",
           "Renderer", "Scene", "SceneObject", "ShadingOptions", "render"]
__version__ = "0.1.0"
