"""Texture images: VTK image data to texels, image files read and written through VTK's readers.

Texels are float64 (rows, width, 3) in [0, 1] with row 0 at v = 0: VTK's image order (its
readers put a picture's bottom row first), which is the order kernels/texture.h samples.
An unsigned char image with 1 (grey), 2 (grey, alpha), 3 (RGB) or 4 (RGBA) components is
taken as VTK's vtkOpenGLTexture uploads it: grey repeated to RGB, alpha dropped (reported).
"""
from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from clrender.errors import SceneError

VTK_UNSIGNED_CHAR = 3
READERS = {".png": "vtkPNGReader", ".jpg": "vtkJPEGReader", ".jpeg": "vtkJPEGReader", ".bmp": "vtkBMPReader",
           ".tif": "vtkTIFFReader", ".tiff": "vtkTIFFReader"}
"""Image file suffix -> the VTK reader (what pyvista.read uses for it)."""


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """The sRGB decoding OpenGL applies to an sRGB texture's texels (EXT_texture_sRGB)."""
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def image_texels(image) -> tuple[Optional[np.ndarray], list]:
    """(the texels of a vtkImageData, or None; issues: (property, reason) pairs not rendered)."""
    from vtk.util.numpy_support import vtk_to_numpy

    if image is None or image.GetNumberOfPoints() == 0:
        return None, [("texture", "the texture has no image")]
    scalars = image.GetPointData().GetScalars()
    if scalars is None:
        return None, [("texture", "the texture image has no scalars")]
    nx, ny, nz = image.GetDimensions()
    if nz != 1:
        return None, [("texture", f"a {nx}x{ny}x{nz} texture (3D)")]
    if scalars.GetDataType() != VTK_UNSIGNED_CHAR:
        return None, [("texture", f"texels of type {scalars.GetDataTypeAsString()} (VTK maps them through a "
                                  "lookup table)")]
    comps = scalars.GetNumberOfComponents()
    if comps > 4:
        return None, [("texture", f"texels of {comps} components")]
    raw = vtk_to_numpy(scalars).reshape(ny, nx, comps).astype(np.float64) / 255.0
    rgb = np.repeat(raw[..., :1], 3, axis=2) if comps < 3 else raw[..., :3]
    issues = []
    if comps in (2, 4) and raw[..., -1].min() < 1.0:
        issues.append(("texture alpha", "the texture has transparent texels: rendered opaque"))
    return np.ascontiguousarray(rgb), issues


def read_image(path, where: str) -> np.ndarray:
    """The texels of an image file; a missing or unreadable file is a SceneError naming ``where``
    (the scene file and key) and the file."""
    import vtk

    path = Path(path)
    reader_name = READERS.get(path.suffix.lower())
    if reader_name is None:
        raise SceneError(f"{where}: unsupported image format {path.suffix!r} for {path.name!r} "
                         f"(supported: {', '.join(sorted(READERS))})")
    if not path.is_file():
        raise SceneError(f"{where}: no such image file {path.name!r} (looked for {path})")
    reader = getattr(vtk, reader_name)()
    if not reader.CanReadFile(str(path)):
        raise SceneError(f"{where}: {path.name!r} is not a readable {path.suffix[1:].upper()} image")
    reader.SetFileName(str(path))
    reader.Update()
    texels, issues = image_texels(reader.GetOutput())
    if texels is None:
        raise SceneError(f"{where}: {path.name!r}: {issues[0][1]}")
    return texels


def write_png(texels: np.ndarray, path) -> None:
    """Texels as an 8-bit RGB PNG (round(255 x)), which :func:`read_image` reads back."""
    import vtk
    from vtk.util.numpy_support import numpy_to_vtk

    t = np.clip(np.round(np.asarray(texels, np.float64) * 255.0), 0, 255).astype(np.uint8)
    rows, width = t.shape[:2]
    image = vtk.vtkImageData()
    image.SetDimensions(width, rows, 1)
    arr = numpy_to_vtk(np.ascontiguousarray(t.reshape(-1, 3)), deep=True)
    arr.SetName("Image")
    image.GetPointData().SetScalars(arr)
    writer = vtk.vtkPNGWriter()
    writer.SetFileName(str(path))
    writer.SetInputData(image)
    writer.Write()
