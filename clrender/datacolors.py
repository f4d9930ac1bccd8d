"""Colour from data as VTK maps it, read from an actor's mapper (host side of kernels/colors.h).

Used by the PyVista front end (clrender/plotter/convert.py, an actor's own mapper) and by scene
files (:func:`file_colors`: an object's ``scalars``, ``cmap``, ``clim``... keys, given to
PyVista's ``add_mesh`` on a plotter that is never drawn, so the mapping is add_mesh's own; and
:func:`stored_colors`, the ``color_data`` key that Scene.to_file writes).  VTK and PyVista are
imported inside the functions: a scene file without colour keys never loads them.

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
from pathlib import Path
from typing import Optional

import numpy as np

from clrender.mesh import Mesh
from clrender.meshio import VTK_FORMATS, kept_faces, read_vtk_surface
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


# ---------------------------------------------------------------- scene files: a mesh file's arrays

RGB_ARRAY = "clrender_rgb"
"""Scene.to_file's point array of ColorData kind "rgb" (n, 3), colours in [0, 1]."""
UV_ARRAY = "clrender_table_uv"
"""Scene.to_file's point array of ColorData kind "table": (u, v, 0) per point."""
TABLE_ARRAY = "clrender_table"
"""Scene.to_file's field array of the colour texture, (rows * width, 3) in [0, 1], row by row."""
TABLE_SHAPE_ARRAY = "clrender_table_shape"
"""Scene.to_file's field array [rows, width] of the colour texture."""


class ColorKeyError(ValueError):
    """A scene file's colour key that cannot be honoured; ``key`` names it (the reader adds the
    file and object)."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


def _surface_of(path, fmt: str):
    """The file as VTK reads it, triangulated: for VTK's formats exactly the surface clrender's
    loader takes its vertices and faces from (clrender.meshio.read_vtk_surface)."""
    if fmt in VTK_FORMATS:
        return read_vtk_surface(path)
    import pyvista as pv

    ds = pv.read(str(path))
    if isinstance(ds, pv.MultiBlock):
        ds = ds.combine()
    return (ds if isinstance(ds, pv.PolyData) else ds.extract_surface()).triangulate()


def file_surface(mesh: Mesh, path, key: str):
    """The mesh file's triangulated surface with its point and cell data, checked to hold exactly
    the vertices clrender read from it (in its order); ColorKeyError naming ``key`` otherwise."""
    fmt = str(mesh.info.get("format") or Path(path).suffix.lstrip(".")).lower()
    try:
        surface = _surface_of(path, fmt)
    except Exception as err:  # a format VTK cannot read (glTF, OFF): its arrays are out of reach
        raise ColorKeyError(key, f"VTK cannot read the data arrays of {Path(path).name} "
                                 f"({type(err).__name__}); save the mesh as .vtp") from None
    points = np.asarray(surface.points, np.float64)
    if points.shape != mesh.vertices.shape or not np.array_equal(points, mesh.vertices):
        raise ColorKeyError(key, f"the {points.shape[0]} points VTK reads from {Path(path).name} are not the "
                                 f"{mesh.n_vertices} vertices clrender reads from it, so its data arrays "
                                 "cannot follow them; save the mesh as .vtp")
    return surface


def _triangle_cells(surface, mesh: Mesh, key: str) -> np.ndarray:
    """The VTK cell id of each of the mesh's faces (the loader dropped zero-area triangles)."""
    from vtk.util.numpy_support import vtk_to_numpy

    polys = surface.GetPolys()
    tris = vtk_to_numpy(polys.GetConnectivityArray()).astype(np.int64).reshape(-1, 3)
    first = surface.GetNumberOfVerts() + surface.GetNumberOfLines()  # VTK numbers verts, lines, polys
    kept = kept_faces(mesh.vertices, tris)
    if not np.array_equal(tris[kept], mesh.faces):
        raise ColorKeyError(key, "the file's cells do not follow the triangles clrender reads from it, "
                                 "so cell data cannot; save the mesh as .vtp")
    return first + kept


def _array_names(surface) -> str:
    names = [f"{n} (point)" for n in surface.point_data.keys()] + [f"{n} (cell)" for n in surface.cell_data.keys()]
    return ", ".join(names) or "none"


def _chosen_array(surface, options: dict) -> tuple[np.ndarray, bool]:
    """(the array add_mesh colours ``surface`` by for ``options``, True where it is point data)."""
    name, where = options["scalars"], options.get("preference")
    in_point, in_cell = name in surface.point_data.keys(), name in surface.cell_data.keys()
    use_point = in_point and (where != "cell") and not (in_cell and where == "cell")
    return np.asarray(surface.point_data[name] if use_point else surface.cell_data[name]), use_point


def _check_options(surface, options: dict, label: str) -> None:
    """What PyVista would refuse or misread, named by key before add_mesh sees it."""
    import pyvista as pv
    from pyvista.plotting.colors import get_cmap_safe

    name = options["scalars"]
    where = options.get("preference")
    in_point, in_cell = name in surface.point_data.keys(), name in surface.cell_data.keys()
    if not ((in_point and where != "cell") or (in_cell and where != "point")):
        kind = {"point": "point ", "cell": "cell "}.get(where, "point or cell ")
        raise ColorKeyError("scalars", f"{label} has no {kind}array {name!r} (it has: {_array_names(surface)})")
    array, use_point = _chosen_array(surface, options)
    if not np.issubdtype(array.dtype, np.number) and array.dtype != bool:
        raise ColorKeyError("scalars", f"array {name!r} of {label} holds {array.dtype} values, not numbers")
    n_comp = 1 if array.ndim == 1 else int(np.prod(array.shape[1:]))
    if options.get("rgb") and n_comp not in (3, 4):
        raise ColorKeyError("rgb", f"array {name!r} has {n_comp} components; rgb = true takes 3 (RGB) or 4 (RGBA)")
    if "component" in options and options["component"] >= n_comp:
        raise ColorKeyError("component", f"array {name!r} has {n_comp} component(s), so component "
                                         f"{options['component']} does not exist (0 .. {n_comp - 1})")
    if "cmap" in options:
        try:
            get_cmap_safe(options["cmap"])
        except Exception:
            raise ColorKeyError("cmap", f"unknown colormap {options['cmap']!r} (a matplotlib or colorcet name, "
                                        "such as 'viridis')") from None
    for key in ("below_color", "above_color", "nan_color"):
        if isinstance(options.get(key), str):
            try:
                pv.Color(options[key])
            except Exception:
                raise ColorKeyError(key, f"unknown colour {options[key]!r} (a name such as 'red', "
                                         "or '#ff0000', or 3 numbers in [0, 1])") from None
    clim = options.get("clim")
    if options.get("log_scale") and clim is not None and clim[0] <= 0:
        raise ColorKeyError("clim", f"log_scale = true needs clim above 0, got {list(clim)}")
    if options.get("log_scale") and clim is None and not n_comp > 1:
        finite = array[np.isfinite(array)] if np.issubdtype(array.dtype, np.floating) else array
        if finite.size and finite.min() <= 0:
            raise ColorKeyError("log_scale", f"array {name!r} reaches {finite.min():g} <= 0, which a log "
                                             "scale cannot show; give clim above 0")


def _quiet_plotter():
    """An off-screen PyVista plotter that is never drawn (no OpenGL context is made); VTK's
    one-line complaint about a missing X display while it picks EGL is kept off stderr."""
    import pyvista as pv
    import vtk

    previous = vtk.vtkLogger.GetCurrentVerbosityCutoff()
    vtk.vtkLogger.SetStderrVerbosity(vtk.vtkLogger.VERBOSITY_OFF)
    try:
        return pv.Plotter(off_screen=True)
    finally:
        vtk.vtkLogger.SetStderrVerbosity(previous)


def add_mesh_colors(surface, options: dict, label: str) -> MappedColors:
    """The colours VTK gives ``surface`` for ``add_mesh(surface, **options)``: PyVista builds the
    mapper and its lookup table (cmap, clim, below/above/NaN colours, log scale, n_colors,
    categories, rgb, component or magnitude, interpolate_before_map) and :func:`map_scalars` maps
    the mapper's input as a render would."""
    _check_options(surface, options, label)
    plotter = _quiet_plotter()
    try:
        try:
            actor = plotter.add_mesh(surface, show_scalar_bar=False, **options)
        except Exception as err:
            text = (str(err).strip().splitlines() or [type(err).__name__])[0][:160]
            raise ColorKeyError("scalars", f"PyVista's add_mesh refuses these colour keys: {text}") from None
        mapper = actor.GetMapper()
        mapper.Update()
        data = mapper.GetInputDataObject(0, 0) if mapper.GetNumberOfInputConnections(0) else mapper.GetInput()
        if data is None or data.GetNumberOfPoints() != surface.n_points or data.GetNumberOfCells() != surface.n_cells:
            raise ColorKeyError("scalars", "PyVista's add_mesh changed the surface, so its colours cannot be "
                                           "placed on clrender's vertices")
        mapped = map_scalars(mapper, data)
    finally:
        plotter.close()
    if mapped is None:
        raise ColorKeyError("scalars", f"VTK shows no colours from array {options['scalars']!r}")
    if mapped.translucent:  # VTK would draw it in its translucent pass; clrender draws opaque surfaces
        raise ColorKeyError("scalars", f"array {options['scalars']!r} gives colours with alpha below 1, "
                                       "which clrender does not render (opacity); give 3 components")
    return mapped


def _unweld(mesh: Mesh) -> Mesh:
    """Three vertices of its own per triangle, so that a cell's colour stays flat on it."""
    corners = np.asarray(mesh.faces, np.int64).reshape(-1)
    faces = np.arange(corners.size, dtype=np.int32).reshape(-1, 3)
    return Mesh(mesh.vertices[corners], faces, mesh.normals[corners], name=mesh.name,
                info={**mesh.info, "colors": "cell colours"})


def file_colors(mesh: Mesh, path, options: dict, label: str) -> tuple[Mesh, ColorData]:
    """(the mesh, cell-coloured meshes with vertices of their own per triangle; its ColorData) for
    a scene object whose mesh file ``path`` (loaded and cleaned as ``mesh``) is coloured by
    ``options`` (add_mesh's keywords, validated for type).  ColorKeyError naming a key otherwise."""
    surface = file_surface(mesh, path, "scalars")
    mapped = add_mesh_colors(surface, options, label)
    if not mapped.per_cell:
        info = "scalars interpolated, then mapped" if mapped.data.kind == "table" else "point colours"
        return Mesh(mesh.vertices, mesh.faces, mesh.normals, mesh.name, mesh.surface, mesh.uv,
                    {**mesh.info, "colors": info}), mapped.data
    cells = _triangle_cells(surface, mesh, "scalars")
    values = mapped.data.values[np.repeat(cells, 3)]
    return _unweld(mesh), ColorData(mapped.data.kind, values, mapped.data.table)


def _whole_file_table(surface, options: dict) -> dict:
    """What add_mesh derives from the whole array (the scalar range without ``clim``, the number
    of colours with ``categories = true``), as explicit keywords: where the loader dropped cells,
    the array on the kept ones alone would give another range."""
    if options.get("rgb") or ("clim" in options and options.get("categories") is not True):
        return {}
    plotter = _quiet_plotter()
    try:
        mapper = plotter.add_mesh(surface, show_scalar_bar=False, **options).GetMapper()
        out = {} if "clim" in options else {"clim": tuple(float(x) for x in mapper.GetScalarRange())}
        if options.get("categories") is True:
            out["categories"] = int(mapper.GetLookupTable().GetNumberOfTableValues())
    finally:
        plotter.close()
    return out


def file_array(mesh: Mesh, path, options: dict) -> tuple[np.ndarray, bool, dict]:
    """(the mesh file's array that ``add_mesh(**options)`` colours by, True where it is per cell,
    keywords to add to ``options``), aligned with ``mesh`` as :func:`file_colors` returned it: per
    vertex (the loader keeps the file's vertex order), or per face (the file's cells less the
    zero-area triangles the loader dropped, whose values still count in the range: see
    :func:`_whole_file_table`; cell-coloured meshes have vertices of their own per triangle).  So
    that VTK can be given the same keywords and the same data (clrender/plotter/convert.py).
    ColorKeyError where the file no longer holds what ``mesh`` was read from."""
    fmt = str(mesh.info.get("format") or Path(path).suffix.lstrip(".")).lower()
    try:
        surface = _surface_of(path, fmt)
        array, use_point = _chosen_array(surface, options)
    except Exception as err:  # the file changed or went since the scene was read
        raise ColorKeyError("scalars", f"{Path(path).name} cannot be read again ({type(err).__name__})") from None
    points = np.asarray(surface.points, np.float64)
    if use_point:
        if points.shape != mesh.vertices.shape or not np.array_equal(points, mesh.vertices):
            raise ColorKeyError("scalars", f"{Path(path).name} no longer holds the vertices the object was read from")
        return array, False, {}
    from vtk.util.numpy_support import vtk_to_numpy

    tris = vtk_to_numpy(surface.GetPolys().GetConnectivityArray()).astype(np.int64).reshape(-1, 3)
    kept = kept_faces(points, tris)
    corners = np.asarray(mesh.faces, np.int64)
    if tris[kept].shape != corners.shape or not np.array_equal(points[tris[kept]], mesh.vertices[corners]):
        raise ColorKeyError("scalars", f"{Path(path).name} no longer holds the triangles the object was read from")
    first = surface.GetNumberOfVerts() + surface.GetNumberOfLines()  # VTK numbers verts, lines, polys
    extra = _whole_file_table(surface, options) if kept.size < tris.shape[0] else {}
    return array[first + kept], True, extra


# ---------------------------------------------------------------- Scene.to_file's encoding

def color_arrays(colors: ColorData) -> tuple[dict, dict]:
    """(point arrays, field arrays) that hold ``colors`` in a .vtp (read back by :func:`stored_colors`)."""
    values = np.asarray(colors.values, np.float64)
    if colors.kind == "rgb":
        return {RGB_ARRAY: values}, {}
    table = np.asarray(colors.table, np.float64)
    return ({UV_ARRAY: values},
            {TABLE_ARRAY: table.reshape(-1, 3), TABLE_SHAPE_ARRAY: np.array(table.shape[:2], np.int64)})


def _stored(arrays, name: str, label: str, shape_tail: tuple, rows: Optional[int] = None) -> np.ndarray:
    if name not in arrays.keys():
        raise ColorKeyError("color_data", f"{label} has no array {name!r} (Scene.to_file writes it)")
    a = np.asarray(arrays[name], np.float64)
    if a.shape[1:] != shape_tail or (rows is not None and a.shape[0] != rows) or not np.isfinite(a).all():
        raise ColorKeyError("color_data", f"array {name!r} of {label} has shape {a.shape} or non-finite values, "
                                          "not what Scene.to_file writes")
    return a


def stored_colors(mesh: Mesh, path, kind: str, label: str) -> ColorData:
    """The ColorData that Scene.to_file stored in the mesh file (``color_data = "rgb"`` or ``"table"``)."""
    surface = file_surface(mesh, path, "color_data")
    n = mesh.n_vertices
    if kind == "rgb":
        rgb = _stored(surface.point_data, RGB_ARRAY, label, (3,), n)
        if rgb.min() < 0 or rgb.max() > 1:
            raise ColorKeyError("color_data", f"array {RGB_ARRAY!r} of {label} leaves [0, 1]")
        return ColorData("rgb", rgb)
    uv = _stored(surface.point_data, UV_ARRAY, label, (3,), n)
    shape = _stored(surface.field_data, TABLE_SHAPE_ARRAY, label, (), 2).astype(np.int64)
    if shape.min() < 1:
        raise ColorKeyError("color_data", f"array {TABLE_SHAPE_ARRAY!r} of {label} is {shape.tolist()}")
    table = _stored(surface.field_data, TABLE_ARRAY, label, (3,), int(shape[0] * shape[1]))
    if table.min() < 0 or table.max() > 1:
        raise ColorKeyError("color_data", f"array {TABLE_ARRAY!r} of {label} leaves [0, 1]")
    return ColorData("table", uv, table.reshape(int(shape[0]), int(shape[1]), 3))
