"""Camera paths: one scene seen from a sequence of cameras (the frames of `clrender render-many`).

A camera path file (TOML, or JSON with the same keys) names a scene file and
lists camera keys; ``frames`` frames (default: one per key) are spread evenly
along the keys, each camera linearly interpolated between its two
neighbouring keys (the first frame is the first key, the last frame the last
key, exactly)::

    scene = "sphere.toml"        # relative to this file
    frames = 48                  # optional
    [[key]]
    position = [4.0, 0.0, 0.0]
    [[key]]
    position = [0.0, 0.0, 4.0]
    view_angle = 20.0

A key holds any of the scene file's ``[camera]`` keys (position, focal_point,
view_up, view_angle, projection, parallel_scale, clipping_range); those it
leaves out keep the previous key's values, and the first key's come from the
scene's own ``[camera]``.  Errors are one line naming the file and the key,
like the scene file's (``orbit.toml: [[key]] #2 position: expected 3 numbers``).
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from clrender.errors import SceneError
from clrender.scene import Camera
from clrender.scenefile import _camera, _check_view, _read_text, parse_toml
from clrender.scenekeys import Where, as_integer, show

MAX_FRAMES = 100_000
_TOP_KEYS = ("scene", "frames", "key")
_LERPED = ("position", "focal_point", "view_up", "view_angle", "parallel_scale", "clipping_range")


@dataclass
class CameraPath:
    """A parsed camera path: the scene file it moves through and its keys, validated.

    ``keys`` are the key tables as written (each a dict of [camera] keys); they
    become cameras in :meth:`cameras`, once the scene's own camera is known.
    """

    source: Path
    scene: Path
    frames: int
    keys: list[dict]

    def cameras(self, base: Camera) -> list[Camera]:
        """The camera of every frame, starting from the scene's camera ``base``.

        Raises
        ------
        SceneError
            A key with an invalid value, keys that change the projection, or an
            interpolated view that looks nowhere (names the file and the key).
        """
        where = Where(str(self.source))
        keyed, previous = [], _camera_table(base)
        for i, table in enumerate(self.keys, 1):
            key_where = where.table(f"[[key]] #{i}")
            camera = _camera({**previous, **table}, key_where)  # unknown keys and bad values named here
            if keyed and camera.projection != keyed[0].projection:
                raise key_where.key("projection").error(
                    f"{camera.projection!r} differs from key #1's {keyed[0].projection!r}: "
                    f"a camera path cannot interpolate between projections")
            keyed.append(camera)
            previous = _camera_table(camera)
        frames = [interpolate(keyed, self.frames, f) for f in range(self.frames)]
        for f, camera in enumerate(frames):
            _check_view(camera, where.table(f"frame {f} (between the keys around it)"))
        return frames


def _camera_table(camera: Camera) -> dict:
    """A Camera as the [camera] table that would give it (tuples as lists, None left out)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(camera).items() if v is not None}


def _lerp(a, b, w: float):
    """(1 - w) a + w b, per component for vectors; exactly a at w = 0 and b at w = 1."""
    if isinstance(a, tuple):
        return tuple((1.0 - w) * x + w * y for x, y in zip(a, b))
    return (1.0 - w) * a + w * b


def interpolate(keys: list[Camera], frames: int, f: int) -> Camera:
    """Frame ``f`` of ``frames`` spread evenly along ``keys`` (linear between neighbouring keys).

    Parameters
    ----------
    keys : list of Camera, at least one, all with the same projection
    frames : int >= 1
    f : int in [0, frames)

    Returns
    -------
    Camera
        ``keys[0]`` at f = 0 and ``keys[-1]`` at f = frames - 1 exactly; the
        clipping range is interpolated only where both keys give one.
    """
    if len(keys) == 1 or frames == 1:
        return keys[0]
    u = f * (len(keys) - 1) / (frames - 1)
    i = min(int(u), len(keys) - 2)
    w = u - i
    a, b = keys[i], keys[i + 1]
    values = {}
    for name in _LERPED:
        va, vb = getattr(a, name), getattr(b, name)
        values[name] = _lerp(va, vb, w) if va is not None and vb is not None else None
    return Camera(projection=a.projection, **values)


def _parse(path: Path) -> dict:
    """The document of a .toml or .json camera path file (syntax errors with their line)."""
    text = _read_text(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        try:
            return json.loads(text)
        except json.JSONDecodeError as err:
            raise SceneError(f"{path}: line {err.lineno}, column {err.colno}: JSON syntax error: "
                             f"{err.msg}") from None
        except RecursionError:
            raise SceneError(f"{path}: nested too deeply for a camera path") from None
    if suffix != ".toml":
        raise SceneError(f"{path}: a camera path must be a .toml or .json file")
    return parse_toml(text, str(path))


def load_camera_path(path) -> CameraPath:
    """Read and check a camera path file (see the module's docstring for the format).

    Parameters
    ----------
    path : str or Path
        A .toml or .json file; its ``scene`` resolves against its folder.

    Returns
    -------
    CameraPath

    Raises
    ------
    SceneError
        One line naming the file and the key at fault.

    Examples
    --------
    >>> cp = load_camera_path("datasets/orbit.toml")  # doctest: +SKIP
    >>> cameras = cp.cameras(Scene.from_file(cp.scene).camera)  # doctest: +SKIP
    """
    path = Path(path)
    where = Where(str(path))
    data = _parse(path)
    if not isinstance(data, dict):
        raise where.error(f"expected a table of scene, frames and key, got {show(data)}")
    for name in data:
        if name not in _TOP_KEYS:
            raise where.error(f"unknown key {name!r}; allowed: scene, frames, [[key]]")
    scene = data.get("scene")
    if not isinstance(scene, str) or not scene.strip():
        raise where.key("scene").error("missing: the scene file the camera moves through"
                                       if scene is None else f"expected a file name, got {show(scene)}")
    if "\0" in scene:
        raise where.key("scene").error(f"{show(scene)}: a file name cannot hold a NUL byte")
    try:
        scene_path = (path.parent / Path(scene).expanduser()).resolve()
        found = scene_path.is_file()
    except (OSError, RuntimeError, ValueError) as err:  # too long; a symlink loop (RuntimeError < 3.13)
        raise where.key("scene").error(f"{show(scene)}: {getattr(err, 'strerror', None) or err}") from None
    if not found:
        raise where.key("scene").error(f"no such scene file {show(scene)} (looked for {scene_path})")
    keys = data.get("key")
    if not isinstance(keys, list) or not keys or not all(isinstance(k, dict) for k in keys):
        raise where.table("[[key]]").error(
            "expected at least one [[key]] table of camera keys" if keys is None
            else f"expected an array of tables [[key]], got {show(keys)}")
    frames = as_integer(data.get("frames", len(keys)), where.key("frames"), 1, MAX_FRAMES)
    return CameraPath(path, scene_path, frames, keys)
