"""Colour from data as VTK maps it, read from an actor's mapper (host side of kernels/colors.h).

VTK maps scalars in one of two ways (vtkMapper::MapScalars):

* ``InterpolateScalarsBeforeMapping`` (PyVista's default) with point scalars mapped
  through a lookup table: a texture coordinate per point (u on the table padded by
  one texel each side for the below- and above-range colours, v = 0.49, or v = 1 for
  NaN) into a 2-row colour texture (row 0 the table, row 1 the NaN colour), sampled
  per fragment with the nearest texel.  Here: ``ColorData("table", (u, v, 0), texture)``,
  looked up per shading sample by the kernel.
* otherwise (interpolation off, cell scalars, direct RGB(A) colours, ``rgb=True``):
  one uint8 colour per point, interpolated, or per cell, flat.  Here:
  ``ColorData("rgb", colours / 255)`` (cell colours on vertices of their own).

Everything that decides the colours (cmap, clim, below/above/NaN colours, log
scale, n_colors, categories, vector magnitude or component, the colour mode) is
VTK's own: a copy of the actor's mapper maps the very surface clrender renders, so
the texels and coordinates are VTK's to the bit.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from clrender.scene import ColorData


@dataclass
class MappedColors:
    """VTK's mapping of one surface: ``data`` per point (``per_cell`` False) or per cell."""

    data: ColorData
    per_cell: bool
    translucent: bool = False
    """An alpha below 1 anywhere in the colours or the colour texture (``opacity=`` a transfer
    function, ``nan_opacity``, RGBA scalars): VTK then draws the actor in its translucent pass --
    even where every fragment it draws is opaque (a ``nan_opacity`` with no NaN showed 34/255 off)."""


def _scalars(mapper, poly):
    """(the array VTK colours by, 0 point / 1 cell / 2 field data) or (None, -1)."""
    import vtk

    flag = vtk.reference(0)
    arr = vtk.vtkAbstractMapper.GetScalars(poly, mapper.GetScalarMode(), mapper.GetArrayAccessMode(),
                                           mapper.GetArrayId(), mapper.GetArrayName(), flag)
    return arr, int(flag)


def map_scalars(mapper, poly) -> Optional[MappedColors]:
    """VTK's colours for ``poly`` (the actor's surface, vtkPolyData) as ``mapper`` maps them;
    None where the mapper shows no scalars (the property colour).  Field-data scalars raise
    ValueError."""
    from vtk.util.numpy_support import vtk_to_numpy
    import vtk

    if not mapper.GetScalarVisibility():
        return None
    arr, flag = _scalars(mapper, poly)
    if arr is None:
        return None
    if flag == 2:
        raise ValueError("scalars from field data")
    pm = vtk.vtkPolyDataMapper()
    pm.ShallowCopy(mapper)  # the lookup table, scalar range and modes, the array, interpolation
    pm.SetInputData(poly)
    colors = pm.MapScalars(1.0)
    tex, coords = pm.GetColorTextureMap(), pm.GetColorCoordinates()
    if tex is not None and coords is not None and flag == 0:
        w, h, _ = tex.GetDimensions()
        raw = vtk_to_numpy(tex.GetPointData().GetScalars()).reshape(h, w, -1)
        texels = raw[..., :3] / 255.0
        uv = vtk_to_numpy(coords).astype(np.float64).reshape(-1, coords.GetNumberOfComponents())
        values = np.zeros((uv.shape[0], 3))
        values[:, :min(2, uv.shape[1])] = uv[:, :2]
        translucent = raw.shape[2] == 4 and raw[..., 3].min() < 255
        return MappedColors(ColorData("table", values, texels.astype(np.float64)), False, bool(translucent))
    if colors is None:
        return None
    rgb = vtk_to_numpy(colors).reshape(-1, colors.GetNumberOfComponents()).astype(np.float64)
    translucent = rgb.shape[1] in (2, 4) and rgb.shape[0] > 0 and rgb[:, -1].min() < 255
    if rgb.shape[1] < 3:  # luminance (+ alpha)
        rgb = np.repeat(rgb[:, :1], 3, axis=1)
    return MappedColors(ColorData("rgb", rgb[:, :3] / 255.0), flag == 1, bool(translucent))


def lookup_table_colors(values, table, clim, below=None, above=None, nan=(0.5, 0.5, 0.5), log=False):
    """An independent numpy mapping of scalars through a linear table (vtkLookupTable's rule:
    index floor((s - lo) / (hi - lo) * n), clamped, below/above-range colours outside, NaN
    colour for NaN; log10 of s and the range with ``log``), for checking VTK's colours."""
    s = np.asarray(values, np.float64)
    table = np.asarray(table, np.float64)
    lo, hi = (np.log10(clim[0]), np.log10(clim[1])) if log else clim
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.log10(s) if log else s
        n = table.shape[0]
        idx = np.clip(np.floor((t - lo) / (hi - lo) * n), 0, n - 1)
    out = table[np.nan_to_num(idx).astype(np.int64)]
    if below is not None:
        out[t < lo] = below
    if above is not None:
        out[t > hi] = above
    out[np.isnan(s)] = nan
    return out
