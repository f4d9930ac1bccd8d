"""An object's colour sources in a scene file: a ``texture = { image, repeat, interpolate, scale,
offset }`` table, or its mesh file's data arrays coloured with add_mesh's keywords (``scalars``,
``cmap``, ``clim``, ...; :mod:`clrender.datacolors` maps them as VTK does), or the colours
:func:`clrender.scenefile.to_file` stored (``color_data``); docs/design.md, "Colour from a mesh
file's data" and "Textures".  Read by clrender/scenefile.py's ``[[object]]``.
"""
from __future__ import annotations

import copy
import os
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from clrender import datacolors, meshio, textureio
from clrender.mesh import Mesh
from clrender.options import COLOR_DATA_KINDS, MAX_N_COLORS, SCALAR_PREFERENCES
from clrender.scene import ColorData, SceneObject
from clrender.scenekeys import (Where, as_boolean, as_choice, as_integer, as_string, as_vector, check_table,
                                is_generator, is_number, read_keys, show)

COLOR_KEYS = ("scalars", "preference", "cmap", "clim", "below_color", "above_color", "nan_color", "log_scale",
              "n_colors", "interpolate_before_map", "rgb", "component", "categories", "color_data")
"""An object's colour from its mesh file's data: add_mesh's keywords, and Scene.to_file's color_data."""
TEXTURE_KEYS = ("image", "repeat", "interpolate", "scale", "offset")
"""The keys of an object's ``texture`` table."""

# ---------------------------------------------------------------- textures


PARAMETER_TEXTURES = {"uv_sphere": "its (u, v) parameters: u = longitude / 360 degrees from +x towards +y, "
                                    "v from the -z pole (0) to the +z pole (1)",
                      "torus": "its (u, v) parameters: u around the z axis, v around the tube, each 0 to 1",
                      "plane": "(x, y) across the square, each 0 to 1 from its -x, -y edge",
                      "wavy_plane": "(x, y) across the square, each 0 to 1 from its -x, -y edge"}
"""The generators' texture coordinates (``texture`` key of an [[object]]); a mesh file's are its own."""


def generator_tcoords(spec: str, mesh: Mesh) -> Optional[np.ndarray]:
    if spec not in PARAMETER_TEXTURES or mesh.uv is None:
        return None
    uv = np.asarray(mesh.uv, np.float64)[:, :2]
    if spec in ("plane", "wavy_plane"):
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        uv = (uv - lo) / np.where(hi > lo, hi - lo, 1.0)
    return uv


def read_texture(table: Any, where: Where, folder: Path, spec: str, mesh: Mesh) -> ColorData:
    """An object's ``texture = { image = "file.png", repeat, interpolate, scale, offset }``: the
    image through VTK's readers, the mesh's texture coordinates (a file's own, a generator's
    PARAMETER_TEXTURES), u' = scale u + offset."""
    check_table(table, where, TEXTURE_KEYS)
    if "image" not in table:
        raise where.key("image").error("missing: an image file (PNG, JPEG, BMP, TIFF)")
    image = as_string(table["image"], where.key("image"))
    path = (folder / os.path.expanduser(image)).resolve()
    texels = textureio.read_image(path, str(where.key("image")))
    repeat = as_boolean(table.get("repeat", True), where.key("repeat"))
    interpolate = as_boolean(table.get("interpolate", False), where.key("interpolate"))
    scale = as_vector(table.get("scale", [1.0, 1.0]), where.key("scale"), 2)
    offset = as_vector(table.get("offset", [0.0, 0.0]), where.key("offset"), 2)
    if is_generator(spec):
        uv = generator_tcoords(spec, mesh)
        if uv is None:
            raise where.error(f"the generator {spec!r} has no texture coordinates "
                              f"(those that have: {', '.join(PARAMETER_TEXTURES)})")
    else:
        uv = meshio.texture_coordinates(mesh.info["spec"]["path"], str(where))
        if uv is None:
            raise where.error(f"the mesh file {spec!r} has no texture coordinates")
        if len(uv) != mesh.n_vertices:
            raise where.error(f"the mesh file {spec!r} has {len(uv)} texture coordinates for "
                              f"{mesh.n_vertices} vertices")
    uv = uv * np.asarray(scale) + np.asarray(offset)
    if not np.isfinite(uv).all():
        raise where.error(f"texture coordinates of {spec!r} times scale {list(scale)} are not finite")
    record = {"image": image, "path": str(path), "repeat": repeat, "interpolate": interpolate}
    record.update({k: list(v) for k, v in (("scale", scale), ("offset", offset)) if k in table})
    mesh.info["spec"]["texture"] = record
    return ColorData("texture", np.column_stack([uv, np.zeros(len(uv))]), texels, repeat, interpolate)


# ---------------------------------------------------------------- colour from a mesh file's data


def _color_value(value: Any, where: Where):
    """A colour: a name or hex string (checked against PyVista's names later), or 3 numbers in [0, 1]."""
    if isinstance(value, str):
        return value
    if not (isinstance(value, list) and len(value) == 3 and all(is_number(x) and 0.0 <= x <= 1.0 for x in value)):
        raise where.error(f"expected a colour name, '#rrggbb' or 3 numbers in [0, 1], got {show(value)}")
    return tuple(float(x) for x in value)


def _clim(value: Any, where: Where) -> tuple[float, float]:
    """[lo, hi] with lo < hi: the scalar range the colour map spans."""
    lo, hi = as_vector(value, where, 2)
    if not lo < hi:
        raise where.error(f"expected [low, high] with low < high, got {show(value)}")
    return lo, hi


def _scalars_name(value: Any, where: Where) -> str:
    name = as_string(value, where)
    if not name:
        raise where.error("expected the name of a point or cell array of the mesh file, got ''")
    return name


_COLOR_READERS: dict[str, Callable[[Any, Where], Any]] = {
    "scalars": _scalars_name,
    "preference": lambda v, w: as_choice(v, w, SCALAR_PREFERENCES),
    "cmap": as_string,
    "clim": _clim,
    "below_color": _color_value,
    "above_color": _color_value,
    "nan_color": _color_value,
    "log_scale": as_boolean,
    "n_colors": lambda v, w: as_integer(v, w, 1, MAX_N_COLORS),
    "interpolate_before_map": as_boolean,
    "rgb": as_boolean,
    "component": lambda v, w: as_integer(v, w, 0, 2**31 - 1),
    "categories": as_boolean,
    "color_data": lambda v, w: as_choice(v, w, COLOR_DATA_KINDS),
}


def _color_options(table: dict, where: Where) -> dict:
    """The object's colour keys, read and checked for type and how they combine."""
    options = read_keys(table, where, _COLOR_READERS)
    if "color_data" in options:
        other = next((k for k in COLOR_KEYS if k in options and k != "color_data"), None)
        if other:
            raise where.key(other).error("not with color_data (colours Scene.to_file stored, already mapped)")
    elif options and "scalars" not in options:
        first = next(k for k in COLOR_KEYS if k in options)
        raise where.key(first).error("needs scalars = \"<array name>\": the mesh file's array to colour by")
    return options


def add_mesh_options(raw: dict, label: str) -> dict:
    """add_mesh's keywords from the colour keys a scene file gave (``spec["colors"]``, as written),
    read as :func:`with_colors` reads them; ``color_data`` is not one of them."""
    options = _color_options(raw, Where(label))
    options.pop("color_data", None)
    return options


def with_colors(obj: SceneObject, table: dict, where: Where) -> SceneObject:
    """The object coloured by its mesh file's data, as PyVista's add_mesh with the same keys
    (clrender.datacolors), or by the colours Scene.to_file stored (``color_data``)."""
    options = _color_options(table, where)
    if not options:
        return obj
    key = "color_data" if "color_data" in options else "scalars"
    if obj.colors is not None:
        raise where.key(key).error("not with texture: an object takes its colour from one source")
    spec = obj.mesh.info["spec"]
    if "path" not in spec:
        raise where.key(key).error(f"{spec['mesh']!r} is a built-in generator; only mesh files carry data arrays")
    label = Path(spec["path"]).name
    try:
        if key == "color_data":
            mesh, colors = obj.mesh, datacolors.stored_colors(obj.mesh, spec["path"], options[key], label)
        else:
            mesh, colors = datacolors.file_colors(obj.mesh, spec["path"], options, label)
    except datacolors.ColorKeyError as err:
        raise where.key(err.key).error(str(err)) from None
    raw = {k: copy.deepcopy(table[k]) for k in COLOR_KEYS if k in table}
    mesh.info = {**mesh.info, "spec": {**spec, "colors": raw}}  # written back by dump_scene
    return replace(obj, mesh=mesh, colors=colors)
