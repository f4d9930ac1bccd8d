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
:func:`to_file` stored (``color_data``), or take a ``texture``: clrender/scenecolors.py reads both;
docs/design.md, "Colour from a mesh file's data".  The value readers are clrender/scenekeys.py's.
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

from clrender import datacolors, meshes, meshio, textureio
from clrender.camera import reset_camera
from clrender.errors import MeshError, SceneError
from clrender.mesh import Mesh
from clrender.options import (
    CHOICES,
    CULLING,
    LIGHT_TYPES,
    LIGHTING_MODELS,
    MAX_PIXELS,
    MAX_SAMPLES,
    MAX_SIDE,
    MAX_SUBDIVIDE_DEPTH,
    MAX_WALK,
    PROJECTIONS,
)
from clrender.scene import (
    Camera,
    Light,
    Material,
    RenderSettings,
    Scene,
    SceneObject,
    ShadingOptions,
    register_scene_io,
)
from clrender.scenecolors import COLOR_KEYS, read_texture, with_colors
from clrender.scenekeys import (Where, as_boolean, as_choice, as_direction, as_integer, as_number, as_string,
                                as_vector, check_table, is_generator, read_keys, show)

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
_OBJECT_KEYS = ("mesh", "params", "material", "name", "texture") + COLOR_KEYS
_MATERIAL_KEYS = ("color", "ka", "kd", "ks", "n", "ambient_color", "specular_color", "lighting", "culling",
                  "backface")
_BACKFACE_KEYS = ("color", "ka", "kd", "ks", "n", "ambient_color", "specular_color")
_SHADING_KEYS = tuple(f.name for f in fields(ShadingOptions))


# ---------------------------------------------------------------- tables


def _render(table: dict, where: Where) -> RenderSettings:
    """[render]: image size within MAX_SIDE and MAX_PIXELS, background colour."""
    check_table(table, where, _RENDER_KEYS)
    table = {k: v for k, v in table.items() if k != "lighting_model"}  # a Scene field, read apart
    side = lambda v, w: as_integer(v, w, 1, MAX_SIDE)  # noqa: E731
    kwargs = read_keys(table, where, {
        "width": side,
        "height": side,
        "background": lambda v, w: as_vector(v, w, 3, nonneg=True),
    })
    render = RenderSettings(**kwargs)
    if render.width * render.height > MAX_PIXELS:
        raise where.key("width").error(
            f"{render.width} x {render.height} = {render.width * render.height} pixels exceeds "
            f"the limit of {MAX_PIXELS} ({MAX_PIXELS // 2**20} megapixels)")
    return render


def _clipping_range(value: Any, where: Where) -> tuple[float, float]:
    """(near, far) with 0 < near < far."""
    near, far = as_vector(value, where, 2)
    if not 0.0 < near < far:
        raise where.error(f"expected [near, far] with 0 < near < far, got {show(value)}")
    return near, far


def _camera(table: dict, where: Where) -> Camera:
    """[camera]: VTK's camera; the view must be well defined (see _check_view)."""
    check_table(table, where, _CAMERA_KEYS)
    kwargs = read_keys(table, where, {
        "position": lambda v, w: as_vector(v, w, 3),
        "focal_point": lambda v, w: as_vector(v, w, 3),
        "view_up": as_direction,
        "view_angle": lambda v, w: as_number(v, w, 0.0, 180.0, lo_open=True, hi_open=True),
        "projection": lambda v, w: as_choice(v, w, PROJECTIONS),
        "parallel_scale": lambda v, w: as_number(v, w, 0.0, lo_open=True),
        "clipping_range": _clipping_range,
    })
    camera = Camera(**kwargs)
    _check_view(camera, where)
    return camera


def _check_view(camera: Camera, where: Where) -> None:
    """The camera must look somewhere, and view_up must not lie along the view direction."""
    d = [f - p for f, p in zip(camera.focal_point, camera.position)]
    length = math.hypot(*d)
    if length == 0.0:
        raise where.key("position").error(
            f"equals focal_point {show(list(camera.focal_point))}: the camera looks nowhere")
    u = camera.view_up
    cross = (d[1] * u[2] - d[2] * u[1], d[2] * u[0] - d[0] * u[2], d[0] * u[1] - d[1] * u[0])
    if math.hypot(*cross) <= 1e-6 * length * math.hypot(*u):  # sine of their angle
        raise where.key("view_up").error(
            f"{show(list(u))} is parallel to the view direction (focal_point - position)")


def _ambient(table: dict, where: Where) -> float:
    """[ambient]: the intensity Ia >= 0."""
    check_table(table, where, _AMBIENT_KEYS)
    kwargs = read_keys(table, where, {"intensity": lambda v, w: as_number(v, w, 0.0)})
    return kwargs.get("intensity", Scene().ambient)


def _attenuation(value: Any, where: Where) -> tuple[float, float, float]:
    """(a0, a1, a2) >= 0, not all zero: the factor is 1/(a0 + a1 d + a2 d^2)."""
    a = as_vector(value, where, 3, nonneg=True)
    if max(a) == 0.0:
        raise where.error(f"expected 3 numbers >= 0, not all zero, got {show(value)}")
    return a


def _light(table: dict, where: Where) -> Light:
    """One [[light]] table."""
    check_table(table, where, _LIGHT_KEYS)
    return Light(**read_keys(table, where, {
        "type": lambda v, w: as_choice(v, w, LIGHT_TYPES),
        "direction": as_direction,
        "position": lambda v, w: as_vector(v, w, 3),
        "color": lambda v, w: as_vector(v, w, 3, nonneg=True),
        "intensity": lambda v, w: as_number(v, w, 0.0),
        "attenuation": _attenuation,
        "cone_angle": lambda v, w: as_number(v, w, 0.0),
        "spot_exponent": lambda v, w: as_number(v, w, 0.0),
        "camera_light": as_boolean,
    }))


def _array_of_tables(value: Any, where: Where, name: str) -> list:
    """The list behind [[name]]; a single [name] table is the usual slip, so say so."""
    if isinstance(value, dict):
        raise where.error(f"expected an array of tables [[{name}]], got a single table [{name}]")
    if not isinstance(value, list):
        raise where.error(f"expected an array of tables [[{name}]], got {show(value)}")
    return value


def _lights(value: Any, where: Where) -> list[Light]:
    """All [[light]] tables, in order."""
    items = _array_of_tables(value, where.table("[[light]]"), "light")
    return [_light(t, where.table(f"[[light]] #{i}")) for i, t in enumerate(items, 1)]


def _material(value: Any, where: Where, keys: tuple[str, ...] = _MATERIAL_KEYS) -> Material:
    """An object's material: colour C >= 0 and ka, kd, ks, n >= 0; VTK's ambient and specular colours,
    lighting (false: unlit), culling and the back faces' material (a table of the same keys)."""
    check_table(value, where, keys)
    coefficient = lambda v, w: as_number(v, w, 0.0)  # noqa: E731
    colour = lambda v, w: as_vector(v, w, 3, nonneg=True)  # noqa: E731
    return Material(**read_keys(value, where, {
        "color": colour,
        "ka": coefficient,
        "kd": coefficient,
        "ks": coefficient,
        "n": coefficient,
        "ambient_color": colour,
        "specular_color": colour,
        "lighting": as_boolean,
        "culling": lambda v, w: as_choice(v, w, CULLING),
        "backface": lambda v, w: _material(v, w, _BACKFACE_KEYS),
    }))


def _shading(table: dict, where: Where) -> ShadingOptions:
    """[shading]: every ShadingOptions field, checked against its allowed values."""
    check_table(table, where, _SHADING_KEYS)
    readers: dict[str, Callable[[Any, Where], Any]] = {
        key: (lambda v, w, c=choices: as_choice(v, w, c)) for key, choices in CHOICES.items()
    }
    readers.update({
        "samples": lambda v, w: as_integer(v, w, 1, MAX_SAMPLES),
        "max_anisotropy": lambda v, w: as_number(v, w, 1.0),
        "subdivide_angle": lambda v, w: as_number(v, w, 0.0, 180.0, lo_open=True),
        "subdivide_depth": lambda v, w: as_integer(v, w, 0, MAX_SUBDIVIDE_DEPTH),
        "adaptive": lambda v, w: as_number(v, w, 0.0),
        "max_walk": lambda v, w: as_integer(v, w, 0, MAX_WALK),
    })
    options = ShadingOptions(**read_keys(table, where, readers))
    root = math.isqrt(options.samples)
    if options.pattern == "stratified" and root * root != options.samples:
        raise where.key("samples").error(
            f"pattern 'stratified' needs a perfect square (1, 4, 9, 16, ...), got "
            f"{options.samples}; use pattern = \"r2\" for any count")
    return options


# ---------------------------------------------------------------- objects and meshes


def _as_scene_error(call: Callable[[], Mesh], where: Where) -> Mesh:
    """Run a mesh call; its SceneError/MeshError becomes a SceneError that names the scene file."""
    try:
        return call()
    except (SceneError, MeshError) as err:
        text = str(err)
        if where.file in text and type(err) is SceneError:
            raise
        raise SceneError(text if where.file in text else f"{where}: {text}") from err


def _build_mesh(spec: str, params: dict, where: Where, folder: Path) -> Mesh:
    """Generate or load an object's mesh, clean it, and remember its spec for dump_scene."""

    label, mesh_label = str(where), str(where.key("mesh"))  # meshio appends the file path
    record: dict[str, Any] = {"mesh": spec, "params": copy.deepcopy(params)}
    if is_generator(spec):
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


def _object(table: Any, where: Where, folder: Path) -> SceneObject:
    """One [[object]]: its mesh (generator or file), material and name."""
    check_table(table, where, _OBJECT_KEYS)
    if "mesh" not in table:
        raise where.key("mesh").error("missing: a built-in generator name or a mesh file path")
    spec = as_string(table["mesh"], where.key("mesh"))
    if not spec.strip():
        raise where.key("mesh").error("expected a generator name or a mesh file path, got ''")
    params = table.get("params", {})
    if not isinstance(params, dict):
        raise where.key("params").error(f"expected a table, got {show(params)}")
    material = _material(table.get("material", {}), where.key("material"))
    name = as_string(table.get("name", ""), where.key("name"))
    mesh = _build_mesh(spec, params, where, folder)
    colors = None
    if "texture" in table:
        colors = read_texture(table["texture"], where.key("texture"), folder, spec, mesh)
    return with_colors(SceneObject(mesh, material, name, colors), table, where)


def _objects(value: Any, where: Where, folder: Path) -> list[SceneObject]:
    """All [[object]] tables, in order; a scene needs at least one."""
    items = _array_of_tables(value, where.table("[[object]]"), "object")
    if not items:
        raise where.table("[[object]]").error("no objects: a scene needs at least one [[object]]")
    return [_object(t, where.table(f"[[object]] #{i}"), folder) for i, t in enumerate(items, 1)]


# ---------------------------------------------------------------- reading


_SECTIONS = (("render", _render), ("camera", _camera), ("ambient", _ambient),
             ("shading", _shading))
"""The single tables: document key (= Scene field) and reader."""


def _top_level(data: Any, where: Where) -> dict:
    """The document's top level: only the known tables."""
    if not isinstance(data, dict):
        raise where.error(f"expected a TOML document (a table), got {show(data)}")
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
    where = Where(str(source) if source is not None else "<scene>")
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
        kwargs["lighting_model"] = as_choice(render_table["lighting_model"],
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
    raise SceneError(f"cannot write {show(value)} ({type(value).__name__}) to a TOML scene file")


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
