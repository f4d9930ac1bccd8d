"""An actor's texture as VTK applies it, read into a ``ColorData("texture")`` (host side of
kernels/texture.h), and back into a ``vtkTexture`` for :func:`clrender.plotter.convert.to_plotter`.

What VTK 9.7 does (vtkOpenGLPolyDataMapper::ReplaceShaderTCoord, vtkOpenGLTexture::Load;
docs/design.md "Matching VTK"):

* The fragment's whole lit colour, ambient + diffuse + specular, is multiplied by the texel:
  ``gl_FragData[0] = gl_FragData[0] * tcolor`` after the lighting, unclamped (the 8-bit
  framebuffer clamps), on back faces too unless ShowTexturesOnBackface is off.
* Coordinates: the point data's active texture coordinates (1 or 2 components; none: VTK
  draws the actor untextured), interpolated perspective-correctly.
* The image: its active point scalars, unsigned char with 1 (grey), 2 (grey, alpha), 3 (RGB)
  or 4 (RGBA) components, uploaded as they are, row 0 at t = 0; other types go through a
  lookup table (not read here: the texture is then ignored, with a warning).
* Wrap: ``Repeat`` (GL_REPEAT, PyVista's ``texture.repeat = True``, VTK's default) or
  ``ClampToEdge``; filter GL_LINEAR with ``Interpolate``, else GL_NEAREST, for minification
  too (no mipmaps unless ``Mipmap``); ``UseSRGBColorSpace`` decodes the texels from sRGB
  before filtering (done here on the texels).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from clrender.scene import ColorData
from clrender.textureio import image_texels, srgb_to_linear

WRAP_NAMES = {0: "clamp to edge", 1: "repeat", 2: "mirrored repeat", 3: "clamp to border"}


@dataclass
class ActorTexture:
    """What :func:`read_texture` found: ``colors`` per point of the surface (None: nothing to
    render), ``issues`` the (property, reason) pairs clrender does not render."""

    colors: Optional[ColorData] = None
    issues: list = field(default_factory=list)


def _image_of(texture):
    """The texture's input image, its pipeline updated."""
    algo = texture.GetInputAlgorithm() if texture.GetNumberOfInputConnections(0) else None
    if algo is not None:
        algo.Update()
    return texture.GetInput()


def texture_image(texture) -> tuple[Optional[np.ndarray], list]:
    """(the texels (rows, width, 3) in [0, 1], row 0 at t = 0, or None; issues)."""
    rgb, issues = image_texels(_image_of(texture))
    if rgb is not None and texture.GetUseSRGBColorSpace():
        rgb = srgb_to_linear(rgb)
    return rgb, issues


def read_texture(actor, poly) -> ActorTexture:
    """The actor's texture (``actor.GetTexture()``) on ``poly`` (the surface clrender renders).

    Returns
    -------
    ActorTexture
        ``colors`` a ColorData("texture") with (u, v, 0) per point of ``poly``, or None where
        the actor has no texture, VTK draws it without one (no texture coordinates) or the
        texture cannot be read (then ``issues`` says why).
    """
    from vtk.util.numpy_support import vtk_to_numpy

    texture = actor.GetTexture()
    if texture is None:
        return ActorTexture()
    tcoords = poly.GetPointData().GetTCoords()
    if tcoords is None or tcoords.GetNumberOfComponents() not in (1, 2):
        return ActorTexture()  # VTK binds no coordinates: it shows the surface untextured too
    if texture.GetCubeMap():
        return ActorTexture(None, [("texture", "a cube map")])
    image, issues = texture_image(texture)
    if image is None:
        return ActorTexture(None, issues)
    wrap = texture.GetWrap()
    if wrap not in (0, 1):
        issues.append(("texture wrap", f"{WRAP_NAMES.get(wrap, wrap)} wrapping: rendered clamped to the edge"))
    if texture.GetMipmap() and texture.GetInterpolate():
        issues.append(("texture mipmaps", "VTK minifies through mipmaps: sampled bilinearly without them"))
    if texture.GetTransform() is not None:
        issues.append(("texture transform", "VTK transforms the texture coordinates"))
    if not actor.GetProperty().GetShowTexturesOnBackface():
        issues.append(("texture back faces", "VTK leaves the back faces untextured: textured here"))
    uv = vtk_to_numpy(tcoords).astype(np.float64).reshape(-1, tcoords.GetNumberOfComponents())
    values = np.zeros((uv.shape[0], 3))
    values[:, :uv.shape[1]] = uv
    if not np.isfinite(values).all():
        return ActorTexture(None, issues + [("texture", "texture coordinates that are not finite")])
    return ActorTexture(ColorData("texture", values, image, repeat=wrap == 1,
                                  interpolate=bool(texture.GetInterpolate())), issues)


def vtk_texture(colors: ColorData):
    """A pyvista.Texture of a ColorData("texture"): uint8 round(255 x), rows as stored (row 0 at
    t = 0), its repeat and interpolate flags."""
    import pyvista as pv

    texels = np.clip(np.round(np.asarray(colors.table, np.float64) * 255.0), 0, 255).astype(np.uint8)
    rows, width = texels.shape[:2]
    grid = pv.ImageData(dimensions=(width, rows, 1))
    grid.point_data["Image"] = texels.reshape(-1, 3)
    grid.point_data.active_scalars_name = "Image"
    tex = pv.Texture(grid)
    tex.repeat = bool(colors.repeat)
    tex.interpolate = bool(colors.interpolate)
    return tex
