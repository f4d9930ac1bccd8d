"""One validation of a scene built in Python, run by every render (issue 18).

The scene file is checked as it is read (clrender/scenefile.py); a Scene, Mesh, Material,
Light, Camera or option set built in Python reaches the kernels through here instead, and
the same rules hold: each failure is a ClrenderError subclass naming the object's field
(``objects[0].mesh.faces``), or the scene file where the scene came from one.
"""
from __future__ import annotations

import numpy as np

from clrender.errors import MeshError, OptionError, SceneError
from clrender.options import LIGHT_TYPES, PROJECTIONS



def _number(value, what: str, lo=None, hi=None, lo_open=False, hi_open=False, err=SceneError) -> float:
    """A finite real (no bool) within the bounds, else a one-line error naming ``what``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise err(f"{what} = {value!r}: expected a number")
    v = float(value)
    ok = np.isfinite(v)
    if ok and lo is not None:
        ok = v > lo if lo_open else v >= lo
    if ok and hi is not None:
        ok = v < hi if hi_open else v <= hi
    if not ok:
        lo_s = "" if lo is None else f"{'>' if lo_open else '>='} {lo:g}"
        hi_s = "" if hi is None else f"{'<' if hi_open else '<='} {hi:g}"
        raise err(f"{what} = {value!r}: expected a finite number {' and '.join(x for x in (lo_s, hi_s) if x)}".rstrip())
    return v


def _vector(value, what: str, lo=None, n=3) -> np.ndarray:
    try:
        v = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SceneError(f"{what} = {value!r}: expected {n} numbers") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)) or (lo is not None and np.any(v < lo)):
        bound = f" >= {lo:g}" if lo is not None else ""
        raise SceneError(f"{what} = {value!r}: expected {n} finite numbers{bound}")
    return v


def check_mesh(mesh, what: str) -> None:
    """Vertices (n, 3) finite, faces (m >= 1, 3) integers in [0, n), normals (n, 3) finite."""
    v, f, nrm = mesh.vertices, mesh.faces, mesh.normals
    if not isinstance(v, np.ndarray) or v.ndim != 2 or v.shape[1] != 3 or v.shape[0] == 0:
        raise MeshError(f"{what}.vertices: expected an (n, 3) array, got shape {np.shape(v)}")
    if not np.issubdtype(v.dtype, np.number) or not np.all(np.isfinite(v)):
        raise MeshError(f"{what}.vertices: not all finite numbers")
    if not isinstance(f, np.ndarray) or f.ndim != 2 or f.shape[1] != 3:
        raise MeshError(f"{what}.faces: expected an (m, 3) array, got shape {np.shape(f)}")
    if f.shape[0] == 0:
        raise MeshError(f"{what}.faces: the mesh has no faces")
    if not np.issubdtype(f.dtype, np.integer):
        raise MeshError(f"{what}.faces: expected integer vertex indices, got {f.dtype}")
    bad = (f < 0) | (f >= v.shape[0])
    if bad.any():
        k = int(np.flatnonzero(bad.any(axis=1))[0])
        raise MeshError(f"{what}.faces[{k}] = {f[k].tolist()}: vertex index out of range for {v.shape[0]} vertices")
    if not isinstance(nrm, np.ndarray) or nrm.shape != v.shape:
        raise MeshError(f"{what}.normals: expected shape {v.shape} (one per vertex), got {np.shape(nrm)}")
    if not np.issubdtype(nrm.dtype, np.number) or not np.all(np.isfinite(nrm)):
        k = int(np.flatnonzero(~np.isfinite(np.asarray(nrm, np.float64)).any(axis=1))[0])
        raise MeshError(f"{what}.normals[{k}]: not finite")


def check_material(m, what: str) -> None:
    _vector(m.color, f"{what}.color", lo=0.0)
    for name in ("ka", "kd", "ks", "n"):
        _number(getattr(m, name), f"{what}.{name}", lo=0.0)


def check_light(light, what: str) -> None:
    if light.type not in LIGHT_TYPES:
        raise SceneError(f"{what}.type = {light.type!r}: expected one of {', '.join(LIGHT_TYPES)}")
    _vector(light.color, f"{what}.color", lo=0.0)
    _number(light.intensity, f"{what}.intensity", lo=0.0)
    att = _vector(light.attenuation, f"{what}.attenuation", lo=0.0)
    if not att.any():
        raise SceneError(f"{what}.attenuation = {light.attenuation!r}: not all zero")
    if light.type == "point":
        _vector(light.position, f"{what}.position")
    if light.type == "directional" or light.cone_angle < 90:
        d = _vector(light.direction, f"{what}.direction")
        if not np.any(d):
            raise SceneError(f"{what}.direction: must not be zero")
    _number(light.cone_angle, f"{what}.cone_angle", lo=0.0, hi=180.0, lo_open=True)
    _number(light.spot_exponent, f"{what}.spot_exponent", lo=0.0)


def check_camera(cam, what: str = "camera") -> None:
    pos = _vector(cam.position, f"{what}.position")
    focal = _vector(cam.focal_point, f"{what}.focal_point")
    up = _vector(cam.view_up, f"{what}.view_up")
    if cam.projection not in PROJECTIONS:
        raise SceneError(f"{what}.projection = {cam.projection!r}: expected one of {', '.join(PROJECTIONS)}")
    _number(cam.view_angle, f"{what}.view_angle", lo=0.0, hi=180.0, lo_open=True, hi_open=True)
    _number(cam.parallel_scale, f"{what}.parallel_scale", lo=0.0, lo_open=True)
    with np.errstate(all="ignore"):  # compared scaled, so 1e308 components neither overflow nor warn
        f = (focal - pos) / max(float(np.max(np.abs(focal - pos))), 1e-300)
        u = up / max(float(np.max(np.abs(up))), 1e-300)
        if not np.any(focal != pos):
            raise SceneError(f"{what}.position equals {what}.focal_point")
        if not np.linalg.norm(np.cross(f / np.linalg.norm(f), u / np.linalg.norm(u))) >= 1e-12:
            raise SceneError(f"{what}.view_up = {cam.view_up!r}: zero or parallel to the view direction")
    if cam.clipping_range is not None:
        near, far = (_number(x, f"{what}.clipping_range") for x in _vector(cam.clipping_range,
                                                                          f"{what}.clipping_range", n=2))
        if not 0 < near < far:
            raise SceneError(f"{what}.clipping_range = {cam.clipping_range!r}: expected 0 < near < far")


def check_region(region, W: int, H: int) -> None:
    if region is None:
        return
    if len(region) != 4 or any(isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer))
                               for v in region):
        raise OptionError(f"region {region!r}: expected four integers (col0, row0, w, h)")
    col0, row0, w, h = (int(v) for v in region)
    if col0 < 0 or row0 < 0 or w < 1 or h < 1 or col0 + w > W or row0 + h > H:
        raise OptionError(f"region {region!r}: not inside the {W}x{H} image")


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
    except (SceneError, MeshError) as err:
        raise type(err)(f"{where}{err}") from None
    if isinstance(opts.samples, (bool, np.bool_)):
        raise OptionError(f"--samples {opts.samples!r}: must be an integer between 1 and 256")
    check_region(region, scene.render.width, scene.render.height)
