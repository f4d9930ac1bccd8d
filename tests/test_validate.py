"""Issue 18: a scene built in Python is validated at render() time, each error naming the field."""
from __future__ import annotations

import subprocess
from pathlib import Path
import sys

import numpy as np
import pytest

from clrender.errors import ClrenderError, MeshError, OptionError, SceneError

from conftest import needs_device
from test_reliability import small_scene


def _set(path, value):
    def change(scene):
        obj, *rest = path.split(".")
        target = {"cam": scene.camera, "mat": scene.objects[0].material, "light": scene.lights[0],
                  "mesh": scene.objects[0].mesh, "scene": scene}[obj]
        setattr(target, rest[0], value(target) if callable(value) else value)
    return change


BAD = [
    ("cam.view_angle", 0.0, SceneError, "camera.view_angle"),
    ("cam.view_angle", 200.0, SceneError, "camera.view_angle"),
    ("cam.view_angle", 180.0, SceneError, "camera.view_angle"),  # the scene file's bound: open at 180
    ("cam.parallel_scale", 0.0, SceneError, "camera.parallel_scale"),
    ("cam.projection", "fisheye", SceneError, "camera.projection"),
    ("cam.clipping_range", (5.0, 1.0), SceneError, "camera.clipping_range"),
    ("cam.view_up", (0.0, 1e308, 1e308), None, None),  # valid: must render, no warning
    ("cam.view_up", (0.0, 0.0, 0.0), SceneError, "camera.view_up"),
    ("mat.kd", -1.0, SceneError, "objects[0].material.kd"),
    ("mat.n", float("nan"), SceneError, "objects[0].material.n"),
    ("light.type", "spot", SceneError, "lights[0].type"),
    ("light.intensity", float("inf"), SceneError, "lights[0].intensity"),
    ("light.intensity", -1.0, SceneError, "lights[0].intensity"),  # the scene file's bound: >= 0
    ("mesh.faces", lambda m: np.vstack([m.faces, [[0, 1, len(m.vertices)]]]).astype(np.int32), MeshError,
     "objects[0].mesh.faces"),
    ("mesh.faces", lambda m: np.vstack([m.faces, [[0, 1, -1]]]).astype(np.int32), MeshError, "objects[0].mesh.faces"),
    ("mesh.faces", lambda m: m.faces.astype(float), MeshError, "integer"),
    ("mesh.faces", lambda m: m.faces[:0], MeshError, "no faces"),
    ("mesh.normals", lambda m: np.where(np.arange(len(m.normals))[:, None] == 3, np.nan, m.normals), MeshError,
     r"objects\[0\].mesh.normals\[3\]"),
    ("mesh.normals", lambda m: m.normals[:-1], MeshError, "objects[0].mesh.normals"),
    ("scene.ambient", -0.5, SceneError, "ambient"),
    ("light.attenuation", (0.0, 0.0, 0.0), SceneError, "lights[0].attenuation"),
    # tuples and lists of Python floats take validate's fast path: each bound still holds
    ("light.color", (1.0, float("nan"), 1.0), SceneError, "lights[0].color"),
    ("mat.color", [0.5, -0.1, 0.5], SceneError, "objects[0].material.color"),
    ("cam.position", (float("inf"), 0.0, 4.0), SceneError, "camera.position"),
    ("light.color", (1.0, 1.0), SceneError, "lights[0].color"),
]


@pytest.mark.parametrize("path,value,error,field", BAD, ids=[f"{b[0]}={b[3] or 'ok'}-{i}" for i, b in enumerate(BAD)])
def test_python_objects_are_validated_naming_the_field(default_renderer, path, value, error, field):
    scene = small_scene()
    _set(path, value)(scene)
    if error is None:
        assert np.isfinite(default_renderer.render(scene, mode="phong").rgb).all()
        return
    with pytest.raises(error) as err:
        default_renderer.render(scene, mode="phong")
    msg = str(err.value)
    assert "\n" not in msg
    assert field.replace("\\", "") in msg.replace("\\", "") or __import__("re").search(field, msg), msg


@pytest.mark.parametrize("kw,fragment", [({"samples": True}, "--samples"), ({"region": (0.5, 0, 4, 4)}, "region"),
                                         ({"region": (0, 0, 99, 4)}, "region")])
def test_options_are_validated(default_renderer, kw, fragment):
    with pytest.raises(OptionError, match=fragment):
        default_renderer.render(small_scene(), mode="footprint", **({"samples": 4} | kw))


@needs_device
def test_no_numpy_warning_reaches_stderr(tmp_path):
    """A mesh at 1e200 and a view_up of 1e308: the one-line error (or image), nothing else on stderr."""
    here = str(Path(__file__).resolve().parent)
    code = (f"import numpy as np, sys; sys.path.insert(0, {here!r}); from test_reliability import small_scene;"
            "from clrender import render; from clrender.errors import ClrenderError\n"
            "s = small_scene(); s.camera.view_up = (0.0, 1e308, 1e308); render(s, mode='phong')\n"
            "s = small_scene(1e200)\n"
            "try: render(s, mode='phong')\n"
            "except ClrenderError as e: print('ERR', e)\n")
    # from a neutral folder: `python -c` puts the working folder first on sys.path, and a source tree
    # there would shadow the installed package
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stderr == "", proc.stderr[-2000:]
    assert proc.stdout.startswith("ERR ") and proc.stdout.count("\n") == 1


def test_exactly_64_megapixels_is_the_limit():
    """8192 x 8192 = 64 Mi pixels is allowed, one pixel more is not (the documented limit, by hand)."""
    from clrender.options import check_size

    check_size(8192, 8192)
    check_size(16384, 4096)
    with pytest.raises(OptionError, match="--size"):
        check_size(8192, 8193)


def test_a_mesh_spoiled_in_place_after_a_frame_is_refused(default_renderer):
    """A camera move skips the scan of meshes whose content was validated and prepared before
    (clrender/render.py); a mesh changed in place has another digest and is scanned again."""
    scene = small_scene()
    mesh = scene.objects[0].mesh
    assert np.isfinite(default_renderer.render(scene, mode="phong").rgb).all()
    assert np.isfinite(default_renderer.render(scene, mode="phong").rgb).all()  # the skip: same content
    mesh.vertices[0, 1] = np.nan
    with pytest.raises(MeshError, match=r"objects\[0\]\.mesh\.vertices"):
        default_renderer.render(scene, mode="phong")
    mesh.vertices[0, 1] = 0.0
    mesh.faces[0, 0] = mesh.vertices.shape[0]
    with pytest.raises(MeshError, match=r"objects\[0\]\.mesh\.faces\[0\]"):
        default_renderer.render(scene, mode="phong")
