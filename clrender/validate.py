"""One validation of a scene built in Python, run by every render (issue 18).

The scene file is checked as it is read (clrender/scenefile.py); a Scene, Mesh, Material,
Light, Camera or option set built in Python reaches the kernels through here instead, and
the same rules hold: each failure is a ClrenderError subclass naming the object's field
(``objects[0].mesh.faces``), or the scene file where the scene came from one.
"""
from __future__ import annotations

import math

import numpy as np

from clrender.errors import MeshError, OptionError, SceneError, show
from clrender.layout import CULL_CODES
from clrender.options import LIGHT_TYPES, LIGHTING_MODELS, PROJECTIONS
from clrender.hostmath import cross3



def _number(value, what: str, lo=None, hi=None, lo_open=False, hi_open=False, err=SceneError) -> float:
    """A finite real (no bool) within the bounds, else a one-line error naming ``what``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise err(f"{what} = {show(value)}: expected a number")
    v = float(value)
    ok = np.isfinite(v)
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v < hi if hi_open else v <= hi
    if not ok:
        lo_s = "" if lo is None else f"{'>' if lo_open else '>='} {lo:g}"
        hi_s = "" if hi is None else f"{'<' if hi_open else '<='} {hi:g}"
        raise err(f"{what} = {show(value)}: expected a finite number {' and '.join(x for x in (lo_s, hi_s) if x)}".rstrip())
    return v


def _vector(value, what: str, lo=None, n=3) -> np.ndarray:
    # a tuple or list of finite Python floats in range, what scene files and the plotter give, passes
    # without numpy's conversions (about 4 us of a frame's validation per vector); the rest as below
    if (type(value) in (tuple, list) and len(value) == n and all(type(c) is float for c in value)
            and all(math.isfinite(c) and (lo is None or c >= lo) for c in value)):
        return np.array(value, np.float64)
    try:  # numbers only: numpy would read "1" as 1.0 and True as 1.0
        raw = np.asarray(value)
        if isinstance(value, str) or raw.dtype.kind not in "iuf":
            raise TypeError(raw.dtype)
        v = raw.astype(np.float64)
    except (TypeError, ValueError):
        raise SceneError(f"{what} = {show(value)}: expected {n} numbers") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)) or (lo is not None and np.any(v < lo)):
        bound = f" >= {lo:g}" if lo is not None else ""
        raise SceneError(f"{what} = {show(value)}: expected {n} finite numbers{bound}")
    return v


def check_mesh(mesh, what: str) -> None:
    """Vertices (n, 3) finite, faces (m >= 1, 3) integers in [0, n), normals (n, 3) finite."""
    v, f, nrm = mesh.vertices, mesh.faces, mesh.normals
    if not isinstance(v, np.ndarray) or v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
        raise MeshError(f"{what}.vertices: expected an (n, 3) array, got shape {np.shape(v)}")
    if v.dtype.kind not in "iuf" or not np.all(np.isfinite(v)):  # real numbers: no bool, complex, str
        raise MeshError(f"{what}.vertices: not all finite numbers")
    if not isinstance(f, np.ndarray) or f.ndim != 2 or f.shape[1] != 3:
        raise MeshError(f"{what}.faces: expected an (m, 3) array, got shape {np.shape(f)}")
    if f.shape[0] == 0:
        raise MeshError(f"{what}.faces: the mesh has no faces")
    if f.dtype.kind not in "iu":  # bool is not an index
        raise MeshError(f"{what}.faces: expected integer vertex indices, got {f.dtype}")
    bad = (f < 0) | (f >= v.shape[0])
    if bad.any():
        k = int(np.flatnonzero(bad.any(axis=1))[0])
        raise MeshError(f"{what}.faces[{k}] = {f[k].tolist()}: vertex index out of range for {v.shape[0]} vertices")
    if not isinstance(nrm, np.ndarray) or nrm.shape != v.shape:
        raise MeshError(f"{what}.normals: expected shape {v.shape} (one per vertex), got {np.shape(nrm)}")
    if nrm.dtype.kind not in "iuf":
        raise MeshError(f"{what}.normals: expected real numbers, got {nrm.dtype}")
    if not np.all(np.isfinite(nrm)):
        k = int(np.flatnonzero(~np.isfinite(np.asarray(nrm, np.float64)).any(axis=1))[0])
        raise MeshError(f"{what}.normals[{k}]: not finite")


def check_material(m, what: str, backface_allowed: bool = True) -> None:
    _vector(m.color, f"{what}.color", lo=0.0)
    for name in ("ambient_color", "specular_color"):  # None: the colour C (VTK's separate colours)
        if getattr(m, name, None) is not None:
            _vector(getattr(m, name), f"{what}.{name}", lo=0.0)
    for name in ("ka", "kd", "ks", "n"):
        _number(getattr(m, name), f"{what}.{name}", lo=0.0)
    if not isinstance(getattr(m, "lighting", True), (bool, np.bool_)):
        raise SceneError(f"{what}.lighting = {show(m.lighting)}: expected True or False")
    culling = getattr(m, "culling", "none")
    if not isinstance(culling, str) or culling not in CULL_CODES:
        raise SceneError(f"{what}.culling = {show(culling)}: expected one of {', '.join(CULL_CODES)}")
    back = getattr(m, "backface", None)
    if back is not None:
        if not backface_allowed or not hasattr(back, "color"):  # the kernels read one level only
            raise SceneError(f"{what}.backface = {show(back)}: expected a Material without a backface")
        check_material(back, f"{what}.backface", backface_allowed=False)


def check_light(light, what: str) -> None:
    if not isinstance(light.type, str) or light.type not in LIGHT_TYPES:
        raise SceneError(f"{what}.type = {show(light.type)}: expected one of {', '.join(LIGHT_TYPES)}")
    _vector(light.color, f"{what}.color", lo=0.0)
    _number(light.intensity, f"{what}.intensity", lo=0.0)
    att = _vector(light.attenuation, f"{what}.attenuation", lo=0.0)
    if not att.any():
        raise SceneError(f"{what}.attenuation = {show(light.attenuation)}: not all zero")
    if light.type == "point":
        _vector(light.position, f"{what}.position")
    cone = _number(light.cone_angle, f"{what}.cone_angle", lo=0.0, hi=180.0, lo_open=True)
    if light.type == "directional" or cone < 90:
        d = _vector(light.direction, f"{what}.direction")
        if not np.any(d):
            raise SceneError(f"{what}.direction: must not be zero")
    _number(light.spot_exponent, f"{what}.spot_exponent", lo=0.0)


def check_camera(cam, what: str = "camera") -> None:
    pos = _vector(cam.position, f"{what}.position")
    focal = _vector(cam.focal_point, f"{what}.focal_point")
    up = _vector(cam.view_up, f"{what}.view_up")
    if not isinstance(cam.projection, str) or cam.projection not in PROJECTIONS:
        raise SceneError(f"{what}.projection = {show(cam.projection)}: expected one of {', '.join(PROJECTIONS)}")
    _number(cam.view_angle, f"{what}.view_angle", lo=0.0, hi=180.0, lo_open=True, hi_open=True)
    _number(cam.parallel_scale, f"{what}.parallel_scale", lo=0.0, lo_open=True)
    with np.errstate(all="ignore"):  # compared scaled, so 1e308 components neither overflow nor warn
        f = (focal - pos) / max(float(np.max(np.abs(focal - pos))), 1e-300)
        u = up / max(float(np.max(np.abs(up))), 1e-300)
        if not np.any(focal != pos):
            raise SceneError(f"{what}.position equals {what}.focal_point")
        if not np.linalg.norm(cross3(f / np.linalg.norm(f), u / np.linalg.norm(u))) >= 1e-12:
            raise SceneError(f"{what}.view_up = {show(cam.view_up)}: zero or parallel to the view direction")
    if cam.clipping_range is not None:
        near, far = (_number(x, f"{what}.clipping_range") for x in _vector(cam.clipping_range,
                                                                          f"{what}.clipping_range", n=2))
        if not 0 < near < far:
            raise SceneError(f"{what}.clipping_range = {show(cam.clipping_range)}: expected 0 < near < far")


def check_region(region, W: int, H: int) -> None:
    if region is None:
        return
    try:
        values = tuple(region)
    except TypeError:
        values = ()
    if len(values) != 4 or any(isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer))
                               for v in values):
        raise OptionError(f"region {show(region)}: expected four integers (col0, row0, w, h)")
    col0, row0, w, h = (int(v) for v in values)
    if col0 < 0 or row0 < 0 or w < 1 or h < 1 or col0 + w > W or row0 + h > H:
        raise OptionError(f"region {show(region)}: not inside the {W}x{H} image")


def validate(scene, opts, region=None, meshes: bool = True) -> None:
    """Every field of ``scene`` a render reads, and ``region``; errors name the field.
    ``meshes`` False skips the meshes' arrays: the renderer passes it when their content (its
    digest) is that of meshes it validated and prepared before."""
    where = f"{scene.source}: " if scene.source is not None else ""
    try:
        with np.errstate(all="ignore"):
            for k, obj in enumerate(scene.objects):
                if meshes:
                    check_mesh(obj.mesh, f"objects[{k}].mesh")
                check_material(obj.material, f"objects[{k}].material")
            for k, light in enumerate(scene.lights):
                check_light(light, f"lights[{k}]")
            check_camera(scene.camera)
            _number(scene.ambient, "ambient", lo=0.0)
            _vector(scene.render.background, "render.background")
            model = getattr(scene, "lighting_model", "clrender")
            if not isinstance(model, str) or model not in LIGHTING_MODELS:
                raise SceneError(f"lighting_model = {show(model)}: expected one of {', '.join(LIGHTING_MODELS)}")
    except (SceneError, MeshError) as err:
        raise type(err)(f"{where}{err}") from None
    if isinstance(opts.samples, (bool, np.bool_)):
        raise OptionError(f"--samples {show(opts.samples)}: must be an integer between 1 and 256")
    check_region(region, scene.render.width, scene.render.height)
