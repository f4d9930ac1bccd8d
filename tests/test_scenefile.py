"""Tests of clrender.scenefile: parsing, defaults, mesh paths, round trips and every error."""
from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from clrender.errors import SceneError
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, ShadingOptions
from clrender.options import CHOICES as SHADING_CHOICES
from clrender.scenefile import (
    dump_scene,
    load_scene,
    scene_from_dict,
    scene_to_dict,
)

VALID = """\
[render]
width = 64
height = 48
background = [0.1, 0.2, 0.3]

[camera]
position = [0.0, 0.0, 4.0]
focal_point = [0.0, 0.0, 0.0]
view_up = [0.0, 1.0, 0.0]
view_angle = 40.0
projection = "perspective"
parallel_scale = 1.5
clipping_range = [0.5, 10.0]

[ambient]
intensity = 0.25

[[light]]
type = "directional"
direction = [-1.0, -1.0, -1.0]
color = [1.0, 0.9, 0.8]
intensity = 0.8

[[light]]
type = "point"
position = [5.0, 5.0, 5.0]
intensity = 0.5
attenuation = [1.0, 0.1, 0.01]

[shading]
mode = "footprint"
samples = 16
pattern = "stratified"
footprint = "ellipse"
normals = "linear"
field = "hybrid"
edges = "clip"
barycentric = "kahan"
max_anisotropy = 8.0
specular = "phong"
precision = "float64"
subdivide_angle = 60.0
subdivide_depth = 2
adaptive = 0.01

[[object]]
name = "ball"
mesh = "uv_sphere"
params = { radius = 1.0, segments = 16, rings = 8 }
material = { color = [1.0, 0.6, 0.2], ka = 0.2, kd = 0.7, ks = 0.5, n = 40 }

[[object]]
mesh = "icosphere"
material = { color = [0.2, 0.4, 1.0], kd = 0.6 }
"""

MINIMAL = '[[object]]\nmesh = "uv_sphere"\n'

# A closed tetrahedron, counter-clockwise seen from outside, no normals in the file.
TETRA_OBJ = """\
v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
f 1 3 2
f 1 2 4
f 1 4 3
f 2 3 4
"""


def write(folder: Path, text: str, name: str = "scene.toml") -> Path:
    """Write a scene file and return its path."""
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def edited(old: str, new: str) -> str:
    """VALID with one exact, unique substring replaced (so a stale edit fails loudly)."""
    assert VALID.count(old) == 1, f"edit target {old!r} is not unique in VALID"
    return VALID.replace(old, new)


def before_objects(text: str = VALID) -> str:
    """The text up to the first [[object]]."""
    return text[: text.index("[[object]]")]


def scene_error(path: Path) -> str:
    """Load a file that must fail; return the one-line message."""
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert "\n" not in message, message
    return message


# ---------------------------------------------------------------- valid files


def test_full_file_parses_to_the_expected_dataclasses(tmp_path):
    scene = load_scene(write(tmp_path, VALID))
    assert scene.render == RenderSettings(64, 48, (0.1, 0.2, 0.3))
    assert scene.camera == Camera((0.0, 0.0, 4.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                  40.0, "perspective", 1.5, (0.5, 10.0))
    assert scene.ambient == 0.25
    assert [light.type for light in scene.lights] == ["directional", "point"]
    assert scene.lights[0].color == (1.0, 0.9, 0.8)
    assert scene.lights[0].attenuation == Light().attenuation
    assert scene.lights[1].attenuation == (1.0, 0.1, 0.01)
    assert scene.shading == ShadingOptions("footprint", 16, "stratified", "ellipse", "linear",
                                           "hybrid", "clip", "kahan", 8.0, "phong", "float64",
                                           60.0, 2, 0.01)
    ball, second = scene.objects
    assert ball.name == "ball" and second.name == ""
    assert ball.material == Material((1.0, 0.6, 0.2), 0.2, 0.7, 0.5, 40.0)
    assert second.material == dataclasses.replace(Material(), color=(0.2, 0.4, 1.0), kd=0.6)
    assert ball.mesh.info["spec"] == {"mesh": "uv_sphere",
                                      "params": {"radius": 1.0, "segments": 16, "rings": 8}}
    assert ball.mesh.n_faces > 0 and second.mesh.n_faces > 0
    assert scene.source == tmp_path / "scene.toml"


def test_numbers_come_back_as_python_floats(tmp_path):
    scene = load_scene(write(tmp_path, edited("position = [0.0, 0.0, 4.0]", "position = [0, 0, 4]")))
    assert scene.camera.position == (0.0, 0.0, 4.0)
    assert all(type(x) is float for x in scene.camera.position)
    assert type(scene.objects[0].material.n) is float


def test_absent_keys_take_the_dataclass_defaults(tmp_path):
    scene = load_scene(write(tmp_path, MINIMAL))
    default = Scene()
    assert scene.render == RenderSettings()
    # no [camera]: VTK's ResetCamera framing of the meshes (view angle 30, along -z, view-up +y)
    lo, hi = scene.bounds()
    radius = np.linalg.norm(hi - lo) / 2.0
    expected = (lo + hi) / 2.0 + [0.0, 0.0, radius / np.sin(np.radians(15.0))]
    np.testing.assert_allclose(scene.camera.position, expected, rtol=1e-12)
    np.testing.assert_allclose(scene.camera.focal_point, (lo + hi) / 2.0, atol=1e-12)
    assert scene.camera.view_up == (0.0, 1.0, 0.0) and scene.camera.view_angle == 30.0
    assert scene.lights == default.lights
    assert scene.ambient == default.ambient
    assert scene.shading == ShadingOptions()
    assert scene.objects[0].material == Material()
    assert scene.objects[0].name == ""


def test_partial_tables_keep_the_other_defaults(tmp_path):
    text = MINIMAL + "[camera]\nview_angle = 50\n[[light]]\ntype = \"headlight\"\n"
    scene = load_scene(write(tmp_path, text))
    assert scene.camera == dataclasses.replace(Camera(), view_angle=50.0)
    assert scene.lights == [Light(type="headlight")]


def test_an_empty_light_array_means_no_lights(tmp_path):
    scene = load_scene(write(tmp_path, "light = []\n" + MINIMAL))
    assert scene.lights == []


def test_every_shading_field_is_read(tmp_path):
    assert set(SHADING_CHOICES) <= {f.name for f in dataclasses.fields(ShadingOptions)}
    for key, choices in SHADING_CHOICES.items():
        for choice in choices:
            text = MINIMAL + f'[shading]\n{key} = "{choice}"\n'
            if key == "pattern":
                text += "samples = 4\n"
            assert getattr(load_scene(write(tmp_path, text)).shading, key) == choice


def test_r2_pattern_takes_any_sample_count(tmp_path):
    text = MINIMAL + '[shading]\npattern = "r2"\nsamples = 7\n'
    assert load_scene(write(tmp_path, text)).shading.samples == 7


def test_scene_from_dict_without_a_file(tmp_path):
    scene = scene_from_dict(tomllib.loads(MINIMAL), None)
    assert scene.source is None and len(scene.objects) == 1
    with pytest.raises(SceneError, match=r"^<scene>: \[camera\] view_angle"):
        scene_from_dict({"camera": {"view_angle": 0}, "object": [{"mesh": "uv_sphere"}]}, None)


# ---------------------------------------------------------------- mesh files


def test_relative_mesh_paths_resolve_against_the_scene_folder(tmp_path, monkeypatch):
    write(tmp_path / "meshes", TETRA_OBJ, "tetra.obj")
    path = write(tmp_path / "scenes", '[[object]]\nmesh = "../meshes/tetra.obj"\n')
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")  # the working directory must not matter
    mesh = load_scene(path).objects[0].mesh
    assert mesh.n_vertices == 4 and mesh.n_faces == 4
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0)
    spec = mesh.info["spec"]
    assert spec["mesh"] == "../meshes/tetra.obj"
    assert Path(spec["path"]) == (tmp_path / "meshes" / "tetra.obj").resolve()


def test_a_missing_mesh_file_names_the_scene_object_and_path(tmp_path):
    message = scene_error(write(tmp_path, edited('mesh = "icosphere"', 'mesh = "meshes/nosuch.obj"')))
    assert "scene.toml" in message and "[[object]] #2 mesh" in message
    assert "meshes/nosuch.obj" in message


def test_params_are_only_for_generators(tmp_path):
    write(tmp_path, TETRA_OBJ, "tetra.obj")
    message = scene_error(write(tmp_path, '[[object]]\nmesh = "tetra.obj"\nparams = { radius = 2 }\n'))
    assert "scene.toml" in message and "[[object]] #1 params" in message


def test_an_unreadable_mesh_file_is_a_scene_error(tmp_path):
    write(tmp_path, "v 0 0 0\nv 1 0 0\n", "points.obj")  # no faces
    message = scene_error(write(tmp_path, '[[object]]\nmesh = "points.obj"\n'))
    assert "scene.toml" in message and "[[object]] #1" in message and "points.obj" in message


def test_an_unknown_generator_names_the_scene_file(tmp_path):
    message = scene_error(write(tmp_path, edited('mesh = "icosphere"', 'mesh = "no_such_shape"')))
    assert "scene.toml" in message and "no_such_shape" in message


def test_a_bad_generator_param_names_the_scene_file(tmp_path):
    message = scene_error(write(tmp_path, edited("radius = 1.0", "radius = -1.0")))
    assert "scene.toml" in message and "#1" in message


# ---------------------------------------------------------------- round trips


def assert_same_scene(a: Scene, b: Scene) -> None:
    """Everything but the source and the file paths' spelling is equal."""
    for name in ("render", "camera", "lights", "ambient", "shading"):
        assert getattr(a, name) == getattr(b, name), name
    assert len(a.objects) == len(b.objects)
    for x, y in zip(a.objects, b.objects):
        assert (x.material, x.name) == (y.material, y.name)
        assert x.mesh.info["spec"].get("params") == y.mesh.info["spec"].get("params")
        np.testing.assert_array_equal(x.mesh.vertices, y.mesh.vertices)
        np.testing.assert_array_equal(x.mesh.faces, y.mesh.faces)


def test_dump_then_load_round_trips(tmp_path):
    write(tmp_path / "in" / "meshes", TETRA_OBJ, "tetra.obj")
    text = VALID + '\n[[object]]\nname = "tet \\"quoted\\" \\\\ ünï"\nmesh = "meshes/tetra.obj"\n'
    original = load_scene(write(tmp_path / "in", text))
    copy_path = tmp_path / "out" / "deeper" / "copy.toml"
    copy_path.parent.mkdir(parents=True)
    dump_scene(original, copy_path)
    again = load_scene(copy_path)
    assert_same_scene(original, again)
    assert again.objects[2].name == 'tet "quoted" \\ ünï'
    assert again.objects[2].mesh.info["spec"]["mesh"] == "../../in/meshes/tetra.obj"
    dump_scene(again, tmp_path / "out" / "twice.toml")  # a second trip changes nothing else
    assert_same_scene(again, load_scene(tmp_path / "out" / "twice.toml"))


def test_round_trip_of_defaults_and_no_lights(tmp_path):
    original = load_scene(write(tmp_path, "light = []\n" + MINIMAL))
    dump_scene(original, tmp_path / "copy.toml")
    again = load_scene(tmp_path / "copy.toml")
    assert_same_scene(original, again)
    assert again.lights == [] and again.camera.clipping_range is None


def test_scene_to_dict_is_what_scene_from_dict_reads(tmp_path):
    original = load_scene(write(tmp_path, VALID))
    data = scene_to_dict(original)
    assert data["object"][0] == {"mesh": "uv_sphere", "name": "ball",
                                 "params": {"radius": 1.0, "segments": 16, "rings": 8},
                                 "material": {"color": [1.0, 0.6, 0.2], "ka": 0.2, "kd": 0.7,
                                              "ks": 0.5, "n": 40.0}}
    assert_same_scene(original, scene_from_dict(data, tmp_path / "scene.toml"))


def test_dump_refuses_a_mesh_without_a_spec(tmp_path):
    scene = load_scene(write(tmp_path, MINIMAL))
    scene.objects[0].mesh.info.pop("spec")
    with pytest.raises(SceneError, match="object #1"):
        dump_scene(scene, tmp_path / "copy.toml")
    assert not (tmp_path / "copy.toml").exists()


# ---------------------------------------------------------------- errors

# (old text, new text, what the message must contain besides the file name)
EDITS = [
    # TOML syntax, with tomllib's line number
    ("width = 64", "width = = 64", "line 2"),
    ('projection = "perspective"', 'projection = "perspective', "line 11, column 26"),
    ("height = 48", "height = 48\nwidth = 3", "line 4, column 10"),  # a key given twice
    # unknown tables and keys, listing the allowed ones
    ("[ambient]", "[lighting]", "'lighting'; allowed: [render], [camera]"),
    ("[render]", "frobnicate = 1\n[render]", "unknown key 'frobnicate'"),
    ("height = 48", "height = 48\ndepth = 3", "[render] depth: unknown key; allowed: width"),
    ("view_angle = 40.0", "view_angle = 40.0\nfov = 3", "[camera] fov: unknown key"),
    ("intensity = 0.25", "intensity = 0.25\ncolor = 1", "[ambient] color: unknown key"),
    ("intensity = 0.5", "intensity = 0.5\nspot = 30", "[[light]] #2 spot: unknown key"),
    ("adaptive = 0.01", "adaptive = 0.01\nquality = 3", "[shading] quality: unknown key; allowed: mode"),
    ('name = "ball"', 'name = "ball"\ncolour = 1', "[[object]] #1 colour: unknown key"),
    ("kd = 0.6 }", "kd = 0.6, shine = 3 }", "[[object]] #2 material.shine: unknown key"),
    # [render]
    ("width = 64", 'width = "64"', "[render] width: expected an integer"),
    ("width = 64", "width = 64.0", "[render] width: expected an integer"),
    ("width = 64", "width = true", "[render] width: expected an integer"),
    ("width = 64", "width = 0", "[render] width: expected an integer in [1, 16384]"),
    ("height = 48", "height = 16385", "[render] height: expected an integer in [1, 16384]"),
    ("width = 64\nheight = 48", "width = 16384\nheight = 16384", "64 megapixels"),
    ("background = [0.1, 0.2, 0.3]", "background = [0.1, 0.2]", "[render] background: expected 3 numbers"),
    ("background = [0.1, 0.2, 0.3]", 'background = "abc"', "[render] background: expected 3 numbers"),
    ("background = [0.1, 0.2, 0.3]", "background = [true, 0.2, 0.3]", "got [true, 0.2, 0.3]"),
    ("background = [0.1, 0.2, 0.3]", "background = [-0.1, 0.2, 0.3]", "[render] background: expected 3 numbers >= 0"),
    ("background = [0.1, 0.2, 0.3]", "background = [nan, 0.2, 0.3]", "[render] background: expected 3 finite"),
    # [camera]
    ("position = [0.0, 0.0, 4.0]", 'position = "abc"', "[camera] position: expected 3 numbers, got 'abc'"),
    ("position = [0.0, 0.0, 4.0]", "position = [0.0, 4.0]", "[camera] position: expected 3 numbers"),
    ("position = [0.0, 0.0, 4.0]", "position = [0.0, 0.0, 4.0, 1.0]", "[camera] position"),
    ("position = [0.0, 0.0, 4.0]", "position = [0.0, 0.0, inf]", "[camera] position: expected 3 finite"),
    ("position = [0.0, 0.0, 4.0]", "position = [0.0, 0.0, 0.0]", "[camera] position: equals focal_point"),
    ("focal_point = [0.0, 0.0, 0.0]", "focal_point = [0.0, 0.0, 4.0]", "[camera] position: equals focal_point"),
    ("focal_point = [0.0, 0.0, 0.0]", "focal_point = [0, 0]", "[camera] focal_point"),
    ("view_up = [0.0, 1.0, 0.0]", "view_up = [0.0, 0.0, 0.0]", "[camera] view_up: expected a direction of non-zero length"),
    ("view_up = [0.0, 1.0, 0.0]", "view_up = [0.0, 0.0, 2.0]", "[camera] view_up: [0.0, 0.0, 2.0] is parallel"),
    ("view_up = [0.0, 1.0, 0.0]", "view_up = [0.0, 0.0, -1.0]", "[camera] view_up"),
    ("view_angle = 40.0", "view_angle = 0", "[camera] view_angle: expected a number in (0, 180)"),
    ("view_angle = 40.0", "view_angle = 180", "[camera] view_angle: expected a number in (0, 180)"),
    ("view_angle = 40.0", "view_angle = -5.0", "[camera] view_angle"),
    ("view_angle = 40.0", "view_angle = true", "[camera] view_angle: expected a number in (0, 180), got true"),
    ("view_angle = 40.0", 'view_angle = "40"', "[camera] view_angle: expected a number"),
    ("view_angle = 40.0", "view_angle = nan", "[camera] view_angle: expected a finite number"),
    ("view_angle = 40.0", "view_angle = inf", "[camera] view_angle: expected a finite number"),
    ('projection = "perspective"', 'projection = "ortho"', "[camera] projection: expected one of 'perspective', 'parallel'"),
    ('projection = "perspective"', "projection = 1", "[camera] projection"),
    ("parallel_scale = 1.5", "parallel_scale = 0.0", "[camera] parallel_scale: expected a number > 0"),
    ("parallel_scale = 1.5", "parallel_scale = -1", "[camera] parallel_scale"),
    ("clipping_range = [0.5, 10.0]", "clipping_range = [10.0, 0.5]", "[camera] clipping_range: expected [near, far]"),
    ("clipping_range = [0.5, 10.0]", "clipping_range = [0.0, 10.0]", "[camera] clipping_range"),
    ("clipping_range = [0.5, 10.0]", "clipping_range = [0.5]", "[camera] clipping_range: expected 2 numbers"),
    # [ambient]
    ("intensity = 0.25", "intensity = -0.1", "[ambient] intensity: expected a number >= 0"),
    ("intensity = 0.25", 'intensity = "0.25"', "[ambient] intensity: expected a number"),
    # [[light]]
    ('type = "directional"', 'type = "spot"', "[[light]] #1 type: expected one of 'directional'"),
    ("direction = [-1.0, -1.0, -1.0]", "direction = [0, 0, 0]", "[[light]] #1 direction: expected a direction of non-zero length"),
    ("direction = [-1.0, -1.0, -1.0]", "direction = [-1.0, -1.0]", "[[light]] #1 direction: expected 3 numbers"),
    ("position = [5.0, 5.0, 5.0]", "position = [5.0, nan, 5.0]", "[[light]] #2 position: expected 3 finite"),
    ("color = [1.0, 0.9, 0.8]", "color = [1.0, -0.9, 0.8]", "[[light]] #1 color: expected 3 numbers >= 0"),
    ("color = [1.0, 0.9, 0.8]", "color = [1.0, nan, 0.8]", "[[light]] #1 color: expected 3 finite"),
    ("intensity = 0.8", "intensity = -1.0", "[[light]] #1 intensity: expected a number >= 0"),
    ("intensity = 0.8", "intensity = false", "[[light]] #1 intensity"),
    ("attenuation = [1.0, 0.1, 0.01]", "attenuation = [0, 0, 0]", "[[light]] #2 attenuation: expected 3 numbers >= 0, not all zero"),
    ("attenuation = [1.0, 0.1, 0.01]", "attenuation = [1.0, -0.1, 0.01]", "[[light]] #2 attenuation"),
    ("attenuation = [1.0, 0.1, 0.01]", "attenuation = [1.0, 0.1]", "[[light]] #2 attenuation"),
    # [shading]
    ('mode = "footprint"', 'mode = "bogus"', "[shading] mode: expected one of 'flat'"),
    ("samples = 16", "samples = 8", "[shading] samples: pattern 'stratified' needs a perfect square"),
    ("samples = 16", "samples = 0", "[shading] samples: expected an integer in [1, 256]"),
    ("samples = 16", "samples = 257", "[shading] samples: expected an integer in [1, 256]"),
    ("samples = 16", "samples = 16.0", "[shading] samples: expected an integer"),
    ('pattern = "stratified"', 'pattern = "random"', "[shading] pattern: expected one of 'stratified', 'r2'"),
    ('footprint = "ellipse"', 'footprint = "circle"', "[shading] footprint: expected one of 'quad', 'ellipse'"),
    ('normals = "linear"', 'normals = "cubic"', "[shading] normals: expected one of 'linear', 'quadratic'"),
    ('field = "hybrid"', 'field = "other"', "[shading] field: expected one of 'enlarged', 'hybrid', 'extend'"),
    ('edges = "clip"', 'edges = "soft"', "[shading] edges: expected one of 'enlarged', 'clip'"),
    ('barycentric = "kahan"', 'barycentric = "heron"', "[shading] barycentric: expected one of 'signed', 'sides', 'kahan'"),
    ('specular = "phong"', 'specular = "ward"', "[shading] specular: expected one of 'blinn', 'phong'"),
    ('precision = "float64"', 'precision = "float16"', "[shading] precision: expected one of 'float32', 'float64'"),
    ("max_anisotropy = 8.0", "max_anisotropy = 0.5", "[shading] max_anisotropy: expected a number >= 1"),
    ("max_anisotropy = 8.0", "max_anisotropy = nan", "[shading] max_anisotropy: expected a finite number"),
    ("subdivide_angle = 60.0", "subdivide_angle = 0.0", "[shading] subdivide_angle: expected a number in (0, 180]"),
    ("subdivide_depth = 2", "subdivide_depth = -1", "[shading] subdivide_depth: expected an integer in [0, 16]"),
    ("adaptive = 0.01", "adaptive = -0.01", "[shading] adaptive: expected a number >= 0"),
    # [[object]]
    ("kd = 0.6 }", "kd = -0.6 }", "[[object]] #2 material.kd: expected a number >= 0"),
    ("ka = 0.2,", "ka = -0.2,", "[[object]] #1 material.ka: expected a number >= 0"),
    ("ks = 0.5,", "ks = -0.5,", "[[object]] #1 material.ks: expected a number >= 0"),
    ("n = 40 }", "n = -1 }", "[[object]] #1 material.n: expected a number >= 0"),
    ("n = 40 }", 'n = "40" }', "[[object]] #1 material.n: expected a number"),
    ("n = 40 }", "n = true }", "[[object]] #1 material.n: expected a number"),
    ("color = [1.0, 0.6, 0.2]", "color = [1.0, -0.6, 0.2]", "[[object]] #1 material.color: expected 3 numbers >= 0"),
    ("color = [1.0, 0.6, 0.2]", "color = [1.0, nan, 0.2]", "[[object]] #1 material.color: expected 3 finite"),
    ("color = [0.2, 0.4, 1.0]", "color = [0.2, 0.4]", "[[object]] #2 material.color: expected 3 numbers"),
    ("material = { color = [0.2, 0.4, 1.0], kd = 0.6 }", "material = 3", "[[object]] #2 material: expected a table"),
    ('mesh = "icosphere"\n', "", "[[object]] #2 mesh: missing"),
    ('mesh = "icosphere"', "mesh = 3", "[[object]] #2 mesh: expected a string"),
    ('mesh = "icosphere"', 'mesh = ""', "[[object]] #2 mesh"),
    ("params = { radius = 1.0, segments = 16, rings = 8 }", "params = 3", "[[object]] #1 params: expected a table"),
    ('name = "ball"', "name = 5", "[[object]] #1 name: expected a string"),
]


@pytest.mark.parametrize("old, new, key", EDITS, ids=[f"{i:02d}:{e[2][:40]}" for i, e in enumerate(EDITS)])
def test_each_broken_variant_names_the_file_and_key(tmp_path, old, new, key):
    message = scene_error(write(tmp_path, edited(old, new)))
    assert message.startswith(str(tmp_path / "scene.toml") + ": "), message
    assert key in message, message


@pytest.mark.parametrize("text, key", [
    (before_objects(), "[[object]]: no objects"),
    ("object = []\n" + before_objects(), "[[object]]: no objects"),
    ("ambient = 0.25\n" + MINIMAL, "[ambient]: expected a table, got 0.25"),
    ("shading = 3\n" + MINIMAL, "[shading]: expected a table, got 3"),
    ("render = [64, 48]\n" + MINIMAL, "[render]: expected a table"),
    (before_objects() + '[object]\nmesh = "uv_sphere"\n', "got a single table [object]"),
    ('[light]\ntype = "point"\n' + MINIMAL, "[[light]]: expected an array of tables [[light]]"),
    ("light = 3\n" + MINIMAL, "[[light]]: expected an array of tables"),
    ("light = [3]\n" + MINIMAL, "[[light]] #1: expected a table"),
    ("object = [3]\n", "[[object]] #1: expected a table"),
])
def test_structural_errors(tmp_path, text, key):
    message = scene_error(write(tmp_path, text))
    assert "scene.toml" in message and key in message, message


def test_a_missing_scene_file(tmp_path):
    message = scene_error(tmp_path / "nowhere.toml")
    assert "nowhere.toml" in message and "no such scene file" in message


def test_a_directory_is_not_a_scene_file(tmp_path):
    assert "is a directory" in scene_error(tmp_path)


def test_a_file_that_is_not_utf8(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_bytes(b"[render]\nwidth = 64 # \xff\n")
    message = scene_error(path)
    assert "scene.toml: line 2: not UTF-8" in message


def test_a_syntax_error_at_the_end_of_the_file(tmp_path):
    message = scene_error(write(tmp_path, MINIMAL + "[camera"))
    assert "scene.toml" in message and "TOML syntax error" in message
