"""Scene files: read, validate and write the TOML schema of docs/design.md.

A scene file is the contract between the CLI, the GUI and scripts, so every
mistake in one is a :class:`~clrender.errors.SceneError` of one line that
names the file and the key path at fault, e.g.::

    scene.toml: [camera] position: expected 3 numbers, got 'abc'
    scene.toml: [[object]] #2 material.kd: expected a number >= 0, got -0.5

Tables: ``[render]``, ``[camera]``, ``[ambient]``, ``[[light]]``,
``[[object]]`` and ``[shading]`` (every field of
:class:`~clrender.scene.ShadingOptions`).  Absent keys take the defaults of
the :mod:`clrender.scene` dataclasses; a file without ``[[light]]`` gets
``Scene``'s default lights (``light = []`` asks for none: ambient only).  A file without ``[camera]`` frames
its meshes as VTK's ResetCamera does (:func:`clrender.camera.reset_camera`).

An object's ``mesh`` is a built-in generator when it is a bare name
(``uv_sphere``: no ``.``, no path separator) and otherwise a mesh file,
relative paths resolving against the scene file's folder.  The spec is kept
in ``mesh.info["spec"]`` so that :func:`dump_scene` can write it back.

An object on a mesh file may colour by one of its arrays with add_mesh's keywords (``scalars``,
``cmap``, ``clim``, ...; :mod:`clrender.datacolors` maps them as VTK does), or by the colours
:func:`to_file` stored (``color_data``); docs/design.md, "Colour from a mesh file's data".
"""
from __future__ import annotations

import copy
import math
import os
import re
import tomllib
from dataclasses import fields, replace
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from clrender import datacolors
from clrender.camera import reset_camera
from clrender.errors import MeshError, SceneError
from clrender.mesh import Mesh
from clrender.options import (
    CHOICES,
    COLOR_DATA_KINDS,
    CULLING,
    LIGHT_TYPES,
    LIGHTING_MODELS,
    MAX_N_COLORS,
    MAX_PIXELS,
    MAX_SAMPLES,
    MAX_SIDE,
    MAX_SUBDIVIDE_DEPTH,
    MAX_WALK,
    PROJECTIONS,
    SCALAR_PREFERENCES,
)
from clrender.scene import (
    Camera,
    ColorData,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
    ShadingOptions,
    register_scene_io,
)
from clrender import meshes, meshio, textureio

MESH_SUFFIXES = (".obj", ".ply", ".stl", ".off", ".glb", ".gltf", ".vtk", ".vtp", ".vtu", ".vtm")
"""Mesh files: given where a scene file belongs, they get a hint instead of a TOML syntax error."""

_TOP = ("render", "camera", "ambient", "light", "object", "shading")
_ARRAYS = ("light", "object")  # written [[light]], [[object]]
_RENDER_KEYS = ("width", "height", "background", "lighting_model")
_CAMERA_KEYS = ("position", "focal_point", "view_up", "view_angle", "projection",
                "parallel_scale", "clipping_range")
_AMBIENT_KEYS = ("intensity",)
_LIGHT_KEYS = ("type", "direction", "position", "color", "intensity", "attenuation", "cone_angle",
               "spot_exponent", "camera_light")
_COLOR_KEYS = ("scalars", "preference", "cmap", "clim", "below_color", "above_color", "nan_color", "log_scale",
               "n_colors", "interpolate_before_map", "rgb", "component", "categories", "color_data")
"""An object's colour from its mesh file's data: add_mesh's keywords, and Scene.to_file's color_data."""
_OBJECT_KEYS = ("mesh", "params", "material", "name", "texture") + _COLOR_KEYS
_TEXTURE_KEYS = ("image", "repeat", "interpolate", "scale", "offset")
_MATERIAL_KEYS = ("color", "ka", "kd", "ks", "n", "ambient_color", "specular_color", "lighting", "culling",
                  "backface")
_BACKFACE_KEYS = ("color", "ka", "kd", "ks", "n", "ambient_color", "specular_color")
_SHADING_KEYS = tuple(f.name for f in fields(ShadingOptions))
_GENERATOR_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


# ---------------------------------------------------------------- locations


class _Where:
    """A place in a scene file (file label, table header, key path) that errors name."""

    def __init__(self, file: str, head: str = "", keys: tuple[str, ...] = ()):
        self.file, self.head, self.keys = file, head, keys

    def table(self, head: str) -> "_Where":
        """The place of a table header such as ``[camera]`` or ``[[object]] #2``."""
        return _Where(self.file, head)

    def key(self, name: str) -> "_Where":
        """The place of a key inside this one (``material`` then ``material.kd``)."""
        return _Where(self.file, self.head, self.keys + (name,))

    def __str__(self) -> str:
        path = " ".join(p for p in (self.head, ".".join(self.keys)) if p)
        return f"{self.file}: {path}" if path else self.file

    def error(self, message: str) -> SceneError:
        """A SceneError naming this place."""
        return SceneError(f"{self}: {message}")


def _spell(value: Any) -> str:
    """A value as the user wrote it: TOML's true/false, Python's repr otherwise."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(map(_spell, value)) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_spell(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _show(value: Any, limit: int = 60) -> str:
    """A short one-line rendering of a user's value for a message."""
    text = _spell(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ---------------------------------------------------------------- value readers


def _is_number(value: Any) -> bool:
    """True for TOML integers and floats; a bool is not a number."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _bounds_text(lo, hi, lo_open: bool, hi_open: bool) -> str:
    """' >= 0', ' > 0' or ' in (0, 180)' for a message."""
    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f" {'<' if hi_open else '<='} {hi:g}"
    return ""


def _in_bounds(x: float, lo, hi, lo_open: bool, hi_open: bool) -> bool:
    """Whether x lies within the (open or closed) bounds."""
    if lo is not None and (x <= lo if lo_open else x < lo):
        return False
    return not (hi is not None and (x >= hi if hi_open else x > hi))


def _number(value: Any, where: _Where, lo=None, hi=None, *, lo_open=False, hi_open=False) -> float:
    """A finite float within the bounds, else a SceneError at ``where``."""
    wanted = "a number" + _bounds_text(lo, hi, lo_open, hi_open)
    if not _is_number(value):
        raise where.error(f"expected {wanted}, got {_show(value)}")
    if not math.isfinite(value):
        raise where.error(f"expected a finite number, got {_show(value)}")
    if not _in_bounds(value, lo, hi, lo_open, hi_open):
        raise where.error(f"expected {wanted}, got {_show(value)}")
    return float(value)


def _integer(value: Any, where: _Where, lo: int, hi: int) -> int:
    """An int in [lo, hi] (a float such as 512.0 is refused: sizes are counts)."""
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise where.error(f"expected an integer in [{lo}, {hi}], got {_show(value)}")
    return value


def _vector(value: Any, where: _Where, n: int, *, nonneg: bool = False) -> tuple[float, ...]:
    """A tuple of n finite floats (each >= 0 if ``nonneg``), else a SceneError."""
    wanted = f"{n} numbers" + (" >= 0" if nonneg else "")
    if not isinstance(value, list) or len(value) != n or not all(map(_is_number, value)):
        raise where.error(f"expected {wanted}, got {_show(value)}")
    if not all(map(math.isfinite, value)):
        raise where.error(f"expected {n} finite numbers, got {_show(value)}")
    if nonneg and min(value) < 0:
        raise where.error(f"expected {wanted}, got {_show(value)}")
    return tuple(float(x) for x in value)


def _direction(value: Any, where: _Where) -> tuple[float, float, float]:
    """A 3-vector of non-zero length (it is normalised later, so any length > 0 will do)."""
    v = _vector(value, where, 3)
    if math.hypot(*v) == 0.0:
        raise where.error(f"expected a direction of non-zero length, got {_show(value)}")
    return v


def _boolean(value: Any, where: _Where) -> bool:
    """true or false, else a SceneError."""
    if not isinstance(value, bool):
        raise where.error(f"expected true or false, got {_show(value)}")
    return value


def _choice(value: Any, where: _Where, choices: tuple[str, ...]) -> str:
    """One of the allowed strings, else a SceneError listing them."""
    if not isinstance(value, str) or value not in choices:
        allowed = ", ".join(repr(c) for c in choices)
        raise where.error(f"expected one of {allowed}, got {_show(value)}")
    return value


def _string(value: Any, where: _Where) -> str:
    """A string, else a SceneError."""
    if not isinstance(value, str):
        raise where.error(f"expected a string, got {_show(value)}")
    return value


def _table(value: Any, where: _Where, allowed: tuple[str, ...]) -> dict:
    """A table whose keys are all allowed, else a SceneError naming the first stray key."""
    if not isinstance(value, dict):
        raise where.error(f"expected a table, got {_show(value)}")
    for key in value:
        if key not in allowed:
            raise where.key(key).error(f"unknown key; allowed: {', '.join(allowed)}")
    return value


def _read(table: dict, where: _Where, readers: dict[str, Callable[[Any, _Where], Any]]) -> dict:
    """Apply each key's reader to the keys present; absent keys are left to the defaults."""
    return {key: readers[key](table[key], where.key(key)) for key in readers if key in table}


# ---------------------------------------------------------------- tables


def _render(table: dict, where: _Where) -> RenderSettings:
    """[render]: image size within MAX_SIDE and MAX_PIXELS, background colour."""
    _table(table, where, _RENDER_KEYS)
    table = {k: v for k, v in table.items() if k != "lighting_model"}  # a Scene field, read apart
    side = lambda v, w: _integer(v, w, 1, MAX_SIDE)  # noqa: E731
    kwargs = _read(table, where, {
        "width": side,
        "height": side,
        "background": lambda v, w: _vector(v, w, 3, nonneg=True),
    })
    render = RenderSettings(**kwargs)
    if render.width * render.height > MAX_PIXELS:
        raise where.key("width").error(
            f"{render.width} x {render.height} = {render.width * render.height} pixels exceeds "
            f"the limit of {MAX_PIXELS} ({MAX_PIXELS // 2**20} megapixels)")
    return render


def _clipping_range(value: Any, where: _Where) -> tuple[float, float]:
    """(near, far) with 0 < near < far."""
    near, far = _vector(value, where, 2)
    if not 0.0 < near < far:
        raise where.error(f"expected [near, far] with 0 < near < far, got {_show(value)}")
    return near, far


def _camera(table: dict, where: _Where) -> Camera:
    """[camera]: VTK's camera; the view must be well defined (see _check_view)."""
    _table(table, where, _CAMERA_KEYS)
    kwargs = _read(table, where, {
        "position": lambda v, w: _vector(v, w, 3),
        "focal_point": lambda v, w: _vector(v, w, 3),
        "view_up": _direction,
        "view_angle": lambda v, w: _number(v, w, 0.0, 180.0, lo_open=True, hi_open=True),
        "projection": lambda v, w: _choice(v, w, PROJECTIONS),
        "parallel_scale": lambda v, w: _number(v, w, 0.0, lo_open=True),
        "clipping_range": _clipping_range,
    })
    camera = Camera(**kwargs)
    _check_view(camera, where)
    return camera


def _check_view(camera: Camera, where: _Where) -> None:
    """The camera must look somewhere, and view_up must not lie along the view direction."""
    d = [f - p for f, p in zip(camera.focal_point, camera.position)]
    length = math.hypot(*d)
    if length == 0.0:
        raise where.key("position").error(
            f"equals focal_point {_show(list(camera.focal_point))}: the camera looks nowhere")
    u = camera.view_up
    cross = (d[1] * u[2] - d[2] * u[1], d[2] * u[0] - d[0] * u[2], d[0] * u[1] - d[1] * u[0])
    if math.hypot(*cross) <= 1e-6 * length * math.hypot(*u):  # sine of their angle
        raise where.key("view_up").error(
            f"{_show(list(u))} is parallel to the view direction (focal_point - position)")


def _ambient(table: dict, where: _Where) -> float:
    """[ambient]: the intensity Ia >= 0."""
    _table(table, where, _AMBIENT_KEYS)
    kwargs = _read(table, where, {"intensity": lambda v, w: _number(v, w, 0.0)})
    return kwargs.get("intensity", Scene().ambient)


def _attenuation(value: Any, where: _Where) -> tuple[float, float, float]:
    """(a0, a1, a2) >= 0, not all zero: the factor is 1/(a0 + a1 d + a2 d^2)."""
    a = _vector(value, where, 3, nonneg=True)
    if max(a) == 0.0:
        raise where.error(f"expected 3 numbers >= 0, not all zero, got {_show(value)}")
    return a


def _light(table: dict, where: _Where) -> Light:
    """One [[light]] table."""
    _table(table, where, _LIGHT_KEYS)
    return Light(**_read(table, where, {
        "type": lambda v, w: _choice(v, w, LIGHT_TYPES),
        "direction": _direction,
        "position": lambda v, w: _vector(v, w, 3),
        "color": lambda v, w: _vector(v, w, 3, nonneg=True),
        "intensity": lambda v, w: _number(v, w, 0.0),
        "attenuation": _attenuation,
        "cone_angle": lambda v, w: _number(v, w, 0.0),
        "spot_exponent": lambda v, w: _number(v, w, 0.0),
        "camera_light": _boolean,
    }))


def _array_of_tables(value: Any, where: _Where, name: str) -> list:
    """The list behind [[name]]; a single [name] table is the usual slip, so say so."""
    if isinstance(value, dict):
        raise where.error(f"expected an array of tables [[{name}]], got a single table [{name}]")
    if not isinstance(value, list):
        raise where.error(f"expected an array of tables [[{name}]], got {_show(value)}")
    return value


def _lights(value: Any, where: _Where) -> list[Light]:
    """All [[light]] tables, in order."""
    items = _array_of_tables(value, where.table("[[light]]"), "light")
    return [_light(t, where.table(f"[[light]] #{i}")) for i, t in enumerate(items, 1)]


def _material(value: Any, where: _Where, keys: tuple[str, ...] = _MATERIAL_KEYS) -> Material:
    """An object's material: colour C >= 0 and ka, kd, ks, n >= 0; VTK's ambient and specular colours,
    lighting (false: unlit), culling and the back faces' material (a table of the same keys)."""
    _table(value, where, keys)
    coefficient = lambda v, w: _number(v, w, 0.0)  # noqa: E731
    colour = lambda v, w: _vector(v, w, 3, nonneg=True)  # noqa: E731
    return Material(**_read(value, where, {
        "color": colour,
        "ka": coefficient,
        "kd": coefficient,
        "ks": coefficient,
        "n": coefficient,
        "ambient_color": colour,
        "specular_color": colour,
        "lighting": _boolean,
        "culling": lambda v, w: _choice(v, w, CULLING),
        "backface": lambda v, w: _material(v, w, _BACKFACE_KEYS),
    }))


def _shading(table: dict, where: _Where) -> ShadingOptions:
    """[shading]: every ShadingOptions field, checked against its allowed values."""
    _table(table, where, _SHADING_KEYS)
    readers: dict[str, Callable[[Any, _Where], Any]] = {
        key: (lambda v, w, c=choices: _choice(v, w, c)) for key, choices in CHOICES.items()
    }
    readers.update({
        "samples": lambda v, w: _integer(v, w, 1, MAX_SAMPLES),
        "max_anisotropy": lambda v, w: _number(v, w, 1.0),
        "subdivide_angle": lambda v, w: _number(v, w, 0.0, 180.0, lo_open=True),
        "subdivide_depth": lambda v, w: _integer(v, w, 0, MAX_SUBDIVIDE_DEPTH),
        "adaptive": lambda v, w: _number(v, w, 0.0),
        "max_walk": lambda v, w: _integer(v, w, 0, MAX_WALK),
    })
    options = ShadingOptions(**_read(table, where, readers))
    root = math.isqrt(options.samples)
    if options.pattern == "stratified" and root * root != options.samples:
        raise where.key("samples").error(
            f"pattern 'stratified' needs a perfect square (1, 4, 9, 16, ...), got "
            f"{options.samples}; use pattern = \"r2\" for any count")
    return options


# ---------------------------------------------------------------- objects and meshes


def _is_generator(spec: str) -> bool:
    """A bare name (uv_sphere) is a built-in generator; anything else is a file path."""
    return bool(_GENERATOR_NAME.match(spec))


def _as_scene_error(call: Callable[[], Mesh], where: _Where) -> Mesh:
    """Run a mesh call; its SceneError/MeshError becomes a SceneError that names the scene file."""
    try:
        return call()
    except (SceneError, MeshError) as err:
        text = str(err)
        if where.file in text and type(err) is SceneError:
            raise
        raise SceneError(text if where.file in text else f"{where}: {text}") from err


def _build_mesh(spec: str, params: dict, where: _Where, folder: Path) -> Mesh:
    """Generate or load an object's mesh, clean it, and remember its spec for dump_scene."""

    label, mesh_label = str(where), str(where.key("mesh"))  # meshio appends the file path
    record: dict[str, Any] = {"mesh": spec, "params": copy.deepcopy(params)}
    if _is_generator(spec):
        raw = _as_scene_error(lambda: meshes.generate(spec, params, label), where)
    else:
        if params:
            raise where.key("params").error(
                f"only built-in generators take params; {spec!r} is a mesh file")
        path = (folder / os.path.expanduser(spec)).resolve()
        if not path.is_file():
            raise where.key("mesh").error(f"no such mesh file {spec!r} (looked for {path})")
        record["path"] = str(path)
        raw = _as_scene_error(lambda: meshio.load_mesh(path, mesh_label), where)
    mesh = _as_scene_error(lambda: meshio.clean_mesh(raw, mesh_label), where)
    mesh.info = {**mesh.info, "spec": record}  # a fresh dict: never alter a shared one
    return mesh


PARAMETER_TEXTURES = {"uv_sphere": "its (u, v) parameters: u = longitude / 360 degrees from +x towards +y, "
                                    "v from the -z pole (0) to the +z pole (1)",
                      "torus": "its (u, v) parameters: u around the z axis, v around the tube, each 0 to 1",
                      "plane": "(x, y) across the square, each 0 to 1 from its -x, -y edge",
                      "wavy_plane": "(x, y) across the square, each 0 to 1 from its -x, -y edge"}
"""The generators' texture coordinates (``texture`` key of an [[object]]); a mesh file's are its own."""


def _generator_tcoords(spec: str, mesh: Mesh) -> Optional[np.ndarray]:
    if spec not in PARAMETER_TEXTURES or mesh.uv is None:
        return None
    uv = np.asarray(mesh.uv, np.float64)[:, :2]
    if spec in ("plane", "wavy_plane"):
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        uv = (uv - lo) / np.where(hi > lo, hi - lo, 1.0)
    return uv


def _texture(table: Any, where: _Where, folder: Path, spec: str, mesh: Mesh) -> ColorData:
    """An object's ``texture = { image = "file.png", repeat, interpolate, scale, offset }``: the
    image through VTK's readers, the mesh's texture coordinates (a file's own, a generator's
    PARAMETER_TEXTURES), u' = scale u + offset."""
    _table(table, where, _TEXTURE_KEYS)
    if "image" not in table:
        raise where.key("image").error("missing: an image file (PNG, JPEG, BMP, TIFF)")
    image = _string(table["image"], where.key("image"))
    path = (folder / os.path.expanduser(image)).resolve()
    texels = textureio.read_image(path, str(where.key("image")))
    repeat = _boolean(table.get("repeat", True), where.key("repeat"))
    interpolate = _boolean(table.get("interpolate", False), where.key("interpolate"))
    scale = _vector(table.get("scale", [1.0, 1.0]), where.key("scale"), 2)
    offset = _vector(table.get("offset", [0.0, 0.0]), where.key("offset"), 2)
    if _is_generator(spec):
        uv = _generator_tcoords(spec, mesh)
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


def _object(table: Any, where: _Where, folder: Path) -> SceneObject:
    """One [[object]]: its mesh (generator or file), material and name."""
    _table(table, where, _OBJECT_KEYS)
    if "mesh" not in table:
        raise where.key("mesh").error("missing: a built-in generator name or a mesh file path")
    spec = _string(table["mesh"], where.key("mesh"))
    if not spec.strip():
        raise where.key("mesh").error("expected a generator name or a mesh file path, got ''")
    params = table.get("params", {})
    if not isinstance(params, dict):
        raise where.key("params").error(f"expected a table, got {_show(params)}")
    material = _material(table.get("material", {}), where.key("material"))
    name = _string(table.get("name", ""), where.key("name"))
    mesh = _build_mesh(spec, params, where, folder)
    colors = None
    if "texture" in table:
        colors = _texture(table["texture"], where.key("texture"), folder, spec, mesh)
    return _with_colors(SceneObject(mesh, material, name, colors), table, where)


# ---------------------------------------------------------------- colour from a mesh file's data


def _color_value(value: Any, where: _Where):
    """A colour: a name or hex string (checked against PyVista's names later), or 3 numbers in [0, 1]."""
    if isinstance(value, str):
        return value
    if not (isinstance(value, list) and len(value) == 3 and all(_is_number(x) and 0.0 <= x <= 1.0 for x in value)):
        raise where.error(f"expected a colour name, '#rrggbb' or 3 numbers in [0, 1], got {_show(value)}")
    return tuple(float(x) for x in value)


def _clim(value: Any, where: _Where) -> tuple[float, float]:
    """[lo, hi] with lo < hi: the scalar range the colour map spans."""
    lo, hi = _vector(value, where, 2)
    if not lo < hi:
        raise where.error(f"expected [low, high] with low < high, got {_show(value)}")
    return lo, hi


def _scalars_name(value: Any, where: _Where) -> str:
    name = _string(value, where)
    if not name:
        raise where.error("expected the name of a point or cell array of the mesh file, got ''")
    return name


_COLOR_READERS: dict[str, Callable[[Any, _Where], Any]] = {
    "scalars": _scalars_name,
    "preference": lambda v, w: _choice(v, w, SCALAR_PREFERENCES),
    "cmap": _string,
    "clim": _clim,
    "below_color": _color_value,
    "above_color": _color_value,
    "nan_color": _color_value,
    "log_scale": _boolean,
    "n_colors": lambda v, w: _integer(v, w, 1, MAX_N_COLORS),
    "interpolate_before_map": _boolean,
    "rgb": _boolean,
    "component": lambda v, w: _integer(v, w, 0, 2**31 - 1),
    "categories": _boolean,
    "color_data": lambda v, w: _choice(v, w, COLOR_DATA_KINDS),
}


def _color_options(table: dict, where: _Where) -> dict:
    """The object's colour keys, read and checked for type and how they combine."""
    options = _read(table, where, _COLOR_READERS)
    if "color_data" in options:
        other = next((k for k in _COLOR_KEYS if k in options and k != "color_data"), None)
        if other:
            raise where.key(other).error("not with color_data (colours Scene.to_file stored, already mapped)")
    elif options and "scalars" not in options:
        first = next(k for k in _COLOR_KEYS if k in options)
        raise where.key(first).error("needs scalars = \"<array name>\": the mesh file's array to colour by")
    return options


def _with_colors(obj: SceneObject, table: dict, where: _Where) -> SceneObject:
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
    raw = {k: copy.deepcopy(table[k]) for k in _COLOR_KEYS if k in table}
    mesh.info = {**mesh.info, "spec": {**spec, "colors": raw}}  # written back by dump_scene
    return replace(obj, mesh=mesh, colors=colors)


def _objects(value: Any, where: _Where, folder: Path) -> list[SceneObject]:
    """All [[object]] tables, in order; a scene needs at least one."""
    items = _array_of_tables(value, where.table("[[object]]"), "object")
    if not items:
        raise where.table("[[object]]").error("no objects: a scene needs at least one [[object]]")
    return [_object(t, where.table(f"[[object]] #{i}"), folder) for i, t in enumerate(items, 1)]


# ---------------------------------------------------------------- reading


_SECTIONS = (("render", _render), ("camera", _camera), ("ambient", _ambient),
             ("shading", _shading))
"""The single tables: document key (= Scene field) and reader."""


def _top_level(data: Any, where: _Where) -> dict:
    """The document's top level: only the known tables."""
    if not isinstance(data, dict):
        raise where.error(f"expected a TOML document (a table), got {_show(data)}")
    for key, value in data.items():
        if key not in _TOP:
            shown = ", ".join(f"[[{k}]]" if k in _ARRAYS else f"[{k}]" for k in _TOP)
            kind = "table" if isinstance(value, (dict, list)) else "key"
            raise where.error(f"unknown {kind} {key!r}; allowed: {shown}")
    return data


def scene_from_dict(data: dict, source: Optional[Path] = None) -> Scene:
    """Build and validate a Scene from a parsed scene document.

    Parameters
    ----------
    data : dict
        The document as ``tomllib`` returns it (tables ``render``, ``camera``,
        ``ambient``, ``light`` (a list), ``object`` (a list), ``shading``).
    source : Path or None, default None
        The file it came from: named in error messages, and its folder is where
        relative mesh paths resolve (the working directory when None).

    Returns
    -------
    Scene
        With ``source`` set; each object's ``mesh.info["spec"]`` records its
        ``mesh`` and ``params`` (and, for files, the resolved ``path``).

    Raises
    ------
    SceneError
        One line naming the file and key path, for any invalid value.

    Examples
    --------
    >>> scene = scene_from_dict({"object": [{"mesh": "uv_sphere"}]})  # doctest: +SKIP
    >>> scene.camera.view_angle  # doctest: +SKIP
    30.0
    """
    where = _Where(str(source) if source is not None else "<scene>")
    _top_level(data, where)
    kwargs: dict[str, Any] = {}
    # Cheap tables first: a typo in [camera] should not wait for a mesh to load.
    for key, read in _SECTIONS:
        if key in data:
            kwargs[key] = read(data[key], where.table(f"[{key}]"))
    if "light" in data:
        kwargs["lights"] = _lights(data["light"], where)
    render_table = data.get("render", {})
    if isinstance(render_table, dict) and "lighting_model" in render_table:
        kwargs["lighting_model"] = _choice(render_table["lighting_model"],
                                           where.table("[render]").key("lighting_model"), LIGHTING_MODELS)
    folder = Path(source).parent if source is not None else Path.cwd()
    kwargs["objects"] = _objects(data.get("object", []), where, folder)
    scene = Scene(**kwargs, source=Path(source) if source is not None else None)
    if "camera" not in data:  # frame the meshes as VTK's ResetCamera, not a fixed eye inside them
        lo, hi = scene.bounds()
        scene.camera = reset_camera(lo, hi, scene.render.width / scene.render.height)
    return scene


def _syntax_error(err: tomllib.TOMLDecodeError, label: str) -> SceneError:
    """tomllib's message as 'file: line L, column C: TOML syntax error: ...'."""
    text = str(err)
    found = re.search(r"\s*\(at line (\d+), column (\d+)\)\s*$", text)
    if found:
        where = f"line {found.group(1)}, column {found.group(2)}"
        text = text[: found.start()]
    else:
        where = "end of file" if "end of document" in text else "syntax"
        text = re.sub(r"\s*\(at end of document\)\s*$", "", text)
    if text.startswith("Cannot overwrite"):
        text += " (a key or table given twice?)"
    return SceneError(f"{label}: {where}: TOML syntax error: {text}")


def _read_text(path: Path) -> str:
    """The file's UTF-8 text, or a SceneError saying why it cannot be read."""
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except IsADirectoryError:
        raise SceneError(f"{path}: is a directory, not a scene file") from None
    except OSError as err:
        raise SceneError(f"{path}: cannot read: {err.strerror or err}") from None
    try:
        # a UTF-8 byte order mark (Windows editors write one) is not part of the document
        return raw.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise SceneError(f"{path}: line {line}: not UTF-8 text (TOML files are UTF-8)") from None


def load_scene(path) -> Scene:
    """Read and validate a TOML scene file.

    Parameters
    ----------
    path : str or Path
        The scene file; relative mesh paths in it resolve against its folder.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        A missing or unreadable file, a TOML syntax error (with its line), or
        any invalid value (naming the key path), always one line.

    See Also
    --------
    scene_from_dict : the validation, for a document already parsed.
    dump_scene : the inverse.

    Examples
    --------
    >>> scene = load_scene("datasets/sphere.toml")  # doctest: +SKIP
    >>> scene.render.width  # doctest: +SKIP
    512
    """
    path = Path(path)
    if path.suffix.lower() in MESH_SUFFIXES:
        raise SceneError(f"{path}: a mesh file, where a scene file (.toml) is expected; write a scene "
                         f"whose [[object]] has mesh = \"{path.name}\" (the README's \"Scene files\")")
    return scene_from_dict(parse_toml(_read_text(path), str(path)), path)


def parse_toml(text: str, label: str) -> dict:
    """A TOML document, or one SceneError line: a syntax error with its line, or nesting too deep
    for the parser (thousands of levels of arrays)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise _syntax_error(err, label) from None
    except RecursionError:
        raise SceneError(f"{label}: nested too deeply for a scene document") from None


# ---------------------------------------------------------------- writing


def _mesh_spec(obj: SceneObject, index: int, base: Optional[Path]) -> dict:
    """The [[object]] mesh/params of an object, from mesh.info['spec'] (paths rebased to ``base``)."""
    spec = obj.mesh.info.get("spec") if isinstance(obj.mesh.info, dict) else None
    if not isinstance(spec, dict) or not isinstance(spec.get("mesh"), str):
        raise SceneError(
            f"object #{index} ({obj.name or obj.mesh.name}): no mesh.info['spec']; only meshes "
            f"from a built-in generator or a file can be written to a scene file")
    mesh = spec["mesh"]
    if "path" in spec and not os.path.isabs(mesh) and base is not None:
        mesh = Path(os.path.relpath(spec["path"], base)).as_posix()  # stay valid from the new folder
    out: dict[str, Any] = {"mesh": mesh}
    if spec.get("params"):
        out["params"] = copy.deepcopy(spec["params"])
    return out


def _object_dict(obj: SceneObject, index: int, base: Optional[Path]) -> dict:
    """One [[object]] table."""
    out = _mesh_spec(obj, index, base)
    if obj.name:
        out["name"] = obj.name
    out["material"] = _material_dict(obj.material)
    out.update(_color_spec(obj))
    texture = obj.mesh.info.get("spec", {}).get("texture") if isinstance(obj.mesh.info, dict) else None
    if texture is not None and getattr(obj.colors, "kind", None) == "texture":
        out["texture"] = {k: copy.deepcopy(v) for k, v in texture.items() if k != "path"}
        if not os.path.isabs(texture["image"]) and base is not None:
            out["texture"]["image"] = Path(os.path.relpath(texture["path"], base)).as_posix()
    return out


def _color_spec(obj: SceneObject) -> dict:
    """The object's colour keys as its scene file gave them (or as Scene.to_file stored them)."""
    spec = obj.mesh.info.get("spec") if isinstance(obj.mesh.info, dict) else None
    return copy.deepcopy(spec.get("colors", {})) if obj.colors is not None and isinstance(spec, dict) else {}


def _material_dict(m: Material) -> dict:
    """A material table: the coefficients, and VTK's properties where they are not the defaults."""
    out = {"color": list(m.color), "ka": m.ka, "kd": m.kd, "ks": m.ks, "n": m.n}
    for key in ("ambient_color", "specular_color"):
        if getattr(m, key) is not None:
            out[key] = list(getattr(m, key))
    if not m.lighting:
        out["lighting"] = False
    if m.culling != "none":
        out["culling"] = m.culling
    if m.backface is not None:
        out["backface"] = {k: v for k, v in _material_dict(m.backface).items() if k in _BACKFACE_KEYS}
    return out


def _light_dict(light: Light) -> dict:
    """One [[light]] table."""
    return {"type": light.type, "direction": list(light.direction),
            "position": list(light.position), "color": list(light.color),
            "intensity": light.intensity, "attenuation": list(light.attenuation),
            "cone_angle": light.cone_angle, "spot_exponent": light.spot_exponent,
            **({"camera_light": True} if light.camera_light else {})}


def _plain(obj) -> dict:
    """A dataclass's fields as a dict, tuples as lists, None values left out (TOML has no null)."""
    out = {}
    for f in fields(obj):
        value = getattr(obj, f.name)
        if value is not None:
            out[f.name] = list(value) if isinstance(value, tuple) else value
    return out


def scene_to_dict(scene: Scene, base: Optional[Path] = None) -> dict:
    """The scene as a document that :func:`scene_from_dict` reads back to an equal Scene.

    Parameters
    ----------
    scene : Scene
        Every object's mesh must carry ``mesh.info["spec"]`` (set by
        :func:`load_scene`; ``{"mesh": name_or_path, "params": {...}}``).
    base : Path or None, default None
        The folder the document will live in: relative mesh file paths are
        rewritten relative to it.  None keeps them as they were written.

    Returns
    -------
    dict

    Raises
    ------
    SceneError
        An object whose mesh has no spec (built from arrays in Python).
    """
    data: dict[str, Any] = {
        "render": {**_plain(scene.render), "lighting_model": scene.lighting_model},
        "camera": _plain(scene.camera),
        "ambient": {"intensity": scene.ambient},
        "light": [_light_dict(light) for light in scene.lights],
        "shading": _plain(scene.shading),
        "object": [_object_dict(o, i, base) for i, o in enumerate(scene.objects, 1)],
    }
    return data


def _toml_string(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped."""
    short = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}
    out = []
    for ch in text:
        if ch in short:
            out.append(short[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _toml_key(key: str) -> str:
    """A bare key when TOML allows one, else a quoted key."""
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else _toml_string(key)


def _toml_value(value: Any) -> str:
    """A TOML inline value for bools, numbers, strings, lists and tables."""
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        value = value.tolist()  # numpy scalars and arrays in params
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # shortest round-trip form; 'nan'/'inf' are TOML too
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{_toml_key(str(k))} = {_toml_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    raise SceneError(f"cannot write {_show(value)} ({type(value).__name__}) to a TOML scene file")


def _toml_table(header: str, table: dict) -> list[str]:
    """A table's header line and key = value lines."""
    return [header] + [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()]


def scene_toml(data: dict) -> str:
    """The TOML text of a scene document (as :func:`scene_to_dict` returns)."""
    lines = ["# clrender scene file (see docs/design.md, 'Scene file')"]
    if not data.get("light", True):
        lines.append("light = []")  # no lights at all, which absence would not say
    for key, value in data.items():
        if key in _ARRAYS:
            for table in value:
                lines += [""] + _toml_table(f"[[{key}]]", table)
        else:
            lines += [""] + _toml_table(f"[{key}]", value)
    return "\n".join(lines) + "\n"


def dump_scene(scene: Scene, path) -> None:
    """Write a scene as a TOML scene file that :func:`load_scene` reads back.

    Parameters
    ----------
    scene : Scene
        Its objects' meshes must come from generators or files
        (``mesh.info["spec"]``, set by :func:`load_scene`).
    path : str or Path
        The file to write; relative mesh file paths are rewritten relative to
        its folder.

    Raises
    ------
    SceneError
        An object without a mesh spec, or a value TOML cannot hold; nothing
        is written then.

    Examples
    --------
    >>> dump_scene(load_scene("a/scene.toml"), "b/copy.toml")  # doctest: +SKIP
    """
    path = Path(path)
    text = scene_toml(scene_to_dict(scene, base=path.parent.resolve()))
    path.write_text(text, encoding="utf-8")


def _write_mesh(mesh: Mesh, path: Path, colors=None) -> None:
    """A mesh and its normals as a .vtp file (VTK's XML PolyData), which load_scene reads back;
    ``colors`` (ColorData) as its arrays: a texture's coordinates as the active texture
    coordinates, other colours as datacolors.color_arrays, read back by ``color_data``."""
    import pyvista as pv  # deferred: only scenes built from arrays need it

    faces = np.hstack([np.full((mesh.n_faces, 1), 3, np.int64), np.asarray(mesh.faces, np.int64)])
    poly = pv.PolyData(np.asarray(mesh.vertices, float), faces.ravel())
    poly.point_data["Normals"] = np.asarray(mesh.normals, float)
    if colors is not None and colors.kind == "texture":
        poly.active_texture_coordinates = np.asarray(colors.values, float)[:, :2]
    else:
        _add_color_arrays(poly, colors)
    poly.save(str(path), binary=True)


def _add_color_arrays(poly, colors) -> None:
    """An object's ColorData as point and field arrays of its .vtp (none without colours)."""
    if colors is None:
        return
    point, field = datacolors.color_arrays(colors)
    for name, array in point.items():
        poly.point_data[name] = array
    for name, array in field.items():
        poly.field_data[name] = array


def _needs_mesh_file(obj: SceneObject) -> bool:
    """Whether to_file must write the object's mesh: it came from neither a generator nor a file, or
    its colours did not come from its scene-file keys (a PyVista scene's scalars or texture)."""
    spec = obj.mesh.info.get("spec") if isinstance(obj.mesh.info, dict) else None
    if not isinstance(spec, dict) or not isinstance(spec.get("mesh"), str):
        return True
    return obj.colors is not None and not spec.get("colors") and not spec.get("texture")


def to_file(scene: Scene, path) -> Path:
    """Write ``scene`` as a TOML scene file at ``path`` and, for every mesh that did not come from
    a generator or a file (a scene taken from a PyVista plotter, a mesh built in Python), the mesh
    as ``<stem>.<k>.vtp`` beside it, so that ``clrender render path`` renders the same scene.

    An object's colour from data (ColorData, a PyVista scene's scalars) is stored in its .vtp, as
    the point array ``clrender_rgb`` (kind "rgb") or ``clrender_table_uv`` with the colour texture
    in the field arrays ``clrender_table`` and ``clrender_table_shape`` (kind "table"), and its
    object gets ``color_data = "rgb"`` or ``"table"``: the colours come back as they were, already
    mapped, so the render is the same.

    Raises
    ------
    SceneError
        A path that is not .toml; nothing is written then.  Colours from data are written as
        the object's ``.vtp`` arrays (``color_data``); a texture as its image ``<stem>.<k>.png`` and
        its coordinates in the object's ``.vtp`` (an object from a scene file keeps its own image,
        mesh and colour keys).
    """
    path = Path(path)
    if path.suffix.lower() != ".toml":
        raise SceneError(f"{path}: a scene file must end in .toml")
    objects, written, images = [], [], []
    for k, obj in enumerate(scene.objects, 1):
        if _needs_mesh_file(obj):
            mesh_path = path.with_name(f"{path.stem}.{k}.vtp")
            written.append((obj.mesh, mesh_path, obj.colors))
            spec = {"mesh": mesh_path.name, "path": str(mesh_path.resolve())}
            if obj.colors is not None and obj.colors.kind == "texture":
                image = path.with_name(f"{path.stem}.{k}.png")
                images.append((obj.colors.table, image))
                spec["texture"] = {"image": image.name, "path": str(image.resolve()),
                                   "repeat": bool(obj.colors.repeat), "interpolate": bool(obj.colors.interpolate)}
            elif obj.colors is not None:
                spec["colors"] = {"color_data": obj.colors.kind}
            obj = replace(obj, mesh=replace(obj.mesh, info={**obj.mesh.info, "spec": spec}))
        objects.append(obj)
    text = scene_toml(scene_to_dict(replace(scene, objects=objects), base=path.parent.resolve()))
    for mesh, mesh_path, colors in written:
        _write_mesh(mesh, mesh_path, colors)
    for texels, image in images:
        textureio.write_png(texels, image)
    path.write_text(text, encoding="utf-8")
    return path


register_scene_io("from_file", load_scene)
register_scene_io("to_file", to_file)
