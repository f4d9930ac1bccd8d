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


# ---------------------------------------------------------------- colour from a mesh file's data
# An object's scalars, cmap, clim, ... keys are PyVista's add_mesh keywords, mapped by VTK's lookup
# table (clrender/datacolors.py); the expected colours here follow vtkLookupTable's rule in numpy
# (index floor((s - lo) / (hi - lo) n), below/above/NaN colours, uint8 by truncation) and
# matplotlib's colormap, independently of VTK.

def _vtk_uint8(rgb):
    """VTK's double -> uint8 colour conversion (truncation), back in [0, 1]."""
    return np.floor(np.asarray(rgb) * 255.0) / 255.0


def _viridis(n):
    from matplotlib import colormaps

    return colormaps["viridis"].resampled(n)(np.arange(n))[:, :3]


@pytest.fixture
def data_mesh(tmp_path):
    """A sphere .vtp with point arrays (height with NaNs, a vector, uint8 colours), a cell array and a
    field array."""
    pv = pytest.importorskip("pyvista")
    s = pv.Sphere(radius=0.8, theta_resolution=16, phi_resolution=10)
    s["height"] = s.points[:, 2].copy()
    s["height"][::7] = np.nan
    s["vec"] = s.points * np.array([1.0, 2.0, 0.5])
    s["positive"] = 1.0 + s.points[:, 0] ** 2
    s["colors"] = (np.abs(s.points) / 0.8 * 255).clip(0, 255).astype(np.uint8)
    s.cell_data["size"] = np.linspace(1.0, 100.0, s.n_cells)
    s.field_data["note"] = np.array([1.0, 2.0])
    s.save(str(tmp_path / "data.vtp"))
    return s


def _object_file(folder, keys: str, mesh="data.vtp"):
    return write(folder, f'[[object]]\nmesh = "{mesh}"\n{keys}\n')


def test_scalars_keys_map_as_the_vtk_lookup_table(tmp_path, data_mesh):
    """Point scalars per vertex: cmap, n_colors, clim, below/above/NaN colours as VTK's table."""
    obj = load_scene(_object_file(tmp_path, 'scalars = "height"\ncmap = "viridis"\nn_colors = 16\n'
                                  'clim = [-0.5, 0.5]\nbelow_color = "black"\nabove_color = [1.0, 1.0, 1.0]\n'
                                  'nan_color = "red"\ninterpolate_before_map = false')).objects[0]
    from clrender.datacolors import lookup_table_colors

    h = data_mesh["height"]
    expected = _vtk_uint8(lookup_table_colors(h, _viridis(16), (-0.5, 0.5), below=(0, 0, 0), above=(1, 1, 1),
                                              nan=(1, 0, 0)))
    assert obj.colors.kind == "rgb" and obj.mesh.info["colors"] == "point colours"
    assert np.isnan(h).sum() > 5 and (h < -0.5).sum() > 5 and (h > 0.5).sum() > 5  # every rule is used
    np.testing.assert_array_equal(obj.colors.values, expected)


def test_interpolate_before_map_gives_the_colour_texture(tmp_path, data_mesh):
    """PyVista's default: a texture coordinate per vertex into the padded table (row 1 the NaN colour)."""
    obj = load_scene(_object_file(tmp_path, 'scalars = "height"\nclim = [-0.5, 0.5]\nnan_color = [0.0, 1.0, 0.0]\n'
                                  'n_colors = 8')).objects[0]
    c = obj.colors
    assert c.kind == "table" and c.table.shape[0] == 2
    np.testing.assert_array_equal(c.table[1, 0], [0.0, 1.0, 0.0])
    h = data_mesh["height"]
    ok = np.isfinite(h)
    assert np.all(c.values[~ok, 1] == 1.0) and np.all(c.values[ok, 1] < 0.5)
    u = c.values[ok, 0]  # increasing with the scalar, as VTK's texture coordinate
    assert np.all(np.diff(u[np.argsort(h[ok])]) >= 0) and u.min() < u.max()


def test_cell_scalars_follow_the_triangles_kept_by_the_loader(tmp_path):
    """Quads triangulated and a zero-area triangle dropped: each triangle keeps its cell's colour,
    on vertices of its own."""
    pv = pytest.importorskip("pyvista")
    n = 5
    pts = np.array([[x, y, 0.0] for x in range(n + 1) for y in (0, 1)], float)
    quads = [[4, 2 * k, 2 * k + 2, 2 * k + 3, 2 * k + 1] for k in range(n)]
    degenerate = [[3, 0, 0, 1]]  # zero area: the loader drops it
    cells = np.hstack(quads[:2] + degenerate + quads[2:])
    poly = pv.PolyData(pts, cells)
    poly.cell_data["k"] = np.array([0, 1, 99, 2, 3, 4], float)  # the quad's column; 99 on the dropped one
    poly.save(str(tmp_path / "strip.vtp"))
    obj = load_scene(_object_file(tmp_path, 'scalars = "k"\ncmap = "viridis"\nclim = [0.0, 5.0]\nn_colors = 5',
                                  mesh="strip.vtp")).objects[0]
    assert obj.mesh.n_faces == 2 * n and obj.mesh.n_vertices == 6 * n
    assert obj.mesh.info["colors"] == "cell colours" and obj.mesh.info["dropped_faces"] == 1
    column = np.floor(obj.mesh.vertices[obj.mesh.faces].mean(axis=1)[:, 0]).astype(int)
    expected = _vtk_uint8(_viridis(5))[column]
    np.testing.assert_array_equal(obj.colors.values.reshape(-1, 3, 3), np.repeat(expected[:, None], 3, axis=1))


@pytest.mark.parametrize("ext", ["vtu", "vtm"])
def test_point_data_follows_the_extracted_surface(tmp_path, ext):
    """A volume's outer surface and a MultiBlock's blocks: the colours follow the vertices kept
    (checked against the vertices' own z, which the array holds)."""
    pv = pytest.importorskip("pyvista")
    grid = pv.ImageData(dimensions=(4, 3, 5), spacing=(0.5, 0.5, 0.25)).cast_to_unstructured_grid()
    grid["z"] = grid.points[:, 2].copy()
    data = grid if ext == "vtu" else pv.MultiBlock([grid, grid.translate((3.0, 0, 0), inplace=False)])
    data.save(str(tmp_path / f"vol.{ext}"))
    obj = load_scene(_object_file(tmp_path, 'scalars = "z"\ncmap = "viridis"\nclim = [0.0, 1.0]\n'
                                  'interpolate_before_map = false', mesh=f"vol.{ext}")).objects[0]
    from clrender.datacolors import lookup_table_colors

    assert obj.mesh.n_vertices < grid.n_points * (1 if ext == "vtu" else 2)  # inner points dropped
    expected = _vtk_uint8(lookup_table_colors(obj.mesh.vertices[:, 2], _viridis(256), (0.0, 1.0)))
    np.testing.assert_array_equal(obj.colors.values, expected)


def test_ply_colours_with_rgb(tmp_path, data_mesh):
    """A PLY's vertex colours (VTK reads them as 'RGB'), direct with rgb = true."""
    data_mesh.save(str(tmp_path / "c.ply"), texture="colors")
    obj = load_scene(_object_file(tmp_path, 'scalars = "RGB"\nrgb = true', mesh="c.ply")).objects[0]
    np.testing.assert_array_equal(obj.colors.values, data_mesh["colors"] / 255.0)


COLOUR_ERRORS = [
    ('scalars = "nope"', "scalars: data.vtp has no point or cell array 'nope' (it has: Normals (point), height"),
    ('scalars = "note"', "scalars: data.vtp has no point or cell array 'note'"),  # field data is not drawn
    ('scalars = ""', "scalars: expected the name"),
    ("scalars = 3", "scalars: expected a string"),
    ('scalars = "size"\npreference = "point"', "scalars: data.vtp has no point array 'size'"),
    ('scalars = "height"\npreference = "edge"', "preference: expected one of 'point', 'cell'"),
    ('scalars = "height"\ncmap = "nope"', "cmap: unknown colormap 'nope'"),
    ('scalars = "height"\ncmap = 3', "cmap: expected a string"),
    ('scalars = "height"\nclim = [1.0, 0.0]', "clim: expected [low, high] with low < high"),
    ('scalars = "height"\nclim = [0.0, nan]', "clim: expected 2 finite numbers"),
    ('scalars = "height"\nclim = "x"', "clim: expected 2 numbers"),
    ('scalars = "height"\nnan_color = "blurple"', "nan_color: unknown colour 'blurple'"),
    ('scalars = "height"\nnan_color = [2.0, 0.0, 0.0]', "nan_color: expected a colour name"),
    ('scalars = "height"\nbelow_color = [1.0, 0.0]', "below_color: expected a colour name"),
    ('scalars = "height"\nabove_color = true', "above_color: expected a colour name"),
    ('scalars = "height"\nn_colors = 0', "n_colors: expected an integer in [1, 65536]"),
    ('scalars = "height"\nn_colors = 1.5', "n_colors: expected an integer"),
    ('scalars = "vec"\ncomponent = 3', "component: array 'vec' has 3 component(s), so component 3 does not exist"),
    ('scalars = "vec"\ncomponent = -1', "component: expected an integer in [0, "),
    ('scalars = "height"\nlog_scale = "yes"', "log_scale: expected true or false"),
    ('scalars = "height"\nlog_scale = true\nclim = [0.0, 1.0]', "clim: log_scale = true needs clim above 0"),
    ('scalars = "height"\nlog_scale = true', "log_scale: array 'height' reaches"),
    ('scalars = "height"\nrgb = true', "rgb: array 'height' has 1 components"),
    ('scalars = "height"\ninterpolate_before_map = 1', "interpolate_before_map: expected true or false"),
    ('scalars = "height"\ncategories = "x"', "categories: expected true or false"),
    ('cmap = "viridis"', 'cmap: needs scalars = "<array name>"'),
    ('nan_color = "red"', 'nan_color: needs scalars'),
    ('color_data = "rgb"', "color_data: data.vtp has no array 'clrender_rgb' (Scene.to_file writes it)"),
    ('color_data = "table"', "color_data: data.vtp has no array 'clrender_table_uv'"),
    ('color_data = "hsv"', "color_data: expected one of 'rgb', 'table'"),
    ('color_data = "rgb"\nscalars = "height"', "scalars: not with color_data"),
]


@pytest.mark.parametrize("keys, message", COLOUR_ERRORS, ids=[f"{i:02d}" for i in range(len(COLOUR_ERRORS))])
def test_each_bad_colour_key_names_the_file_object_and_key(tmp_path, data_mesh, keys, message):
    text = scene_error(_object_file(tmp_path, keys))
    assert text.startswith(str(tmp_path / "scene.toml") + ": [[object]] #1 " + message.split(":")[0] + ":"), text
    assert message in text, text


def test_translucent_colours_are_refused(tmp_path):
    """RGBA colours with alpha below 1: VTK draws them translucent, clrender cannot; said, not ignored."""
    pv = pytest.importorskip("pyvista")
    s = pv.Sphere(theta_resolution=8, phi_resolution=6)
    s["rgba"] = np.tile(np.array([200, 100, 50, 128], np.uint8), (s.n_points, 1))
    s.save(str(tmp_path / "t.vtp"))
    text = scene_error(_object_file(tmp_path, 'scalars = "rgba"\nrgb = true', mesh="t.vtp"))
    assert "[[object]] #1 scalars: array 'rgba' gives colours with alpha below 1" in text


def test_colour_keys_need_a_mesh_file(tmp_path):
    text = scene_error(_object_file(tmp_path, 'scalars = "height"', mesh="uv_sphere"))
    assert "[[object]] #1 scalars: 'uv_sphere' is a built-in generator; only mesh files carry data arrays" in text


def test_colour_keys_on_a_format_without_the_array(tmp_path):
    """An OBJ carries no scalars: the message lists what VTK reads from it."""
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    text = scene_error(_object_file(tmp_path, 'scalars = "h"', mesh="t.obj"))
    assert "[[object]] #1 scalars: t.obj has no point or cell array 'h'" in text


def test_stored_colour_data_that_is_damaged(tmp_path):
    """color_data's arrays of the wrong shape or range are refused, naming color_data."""
    pv = pytest.importorskip("pyvista")
    s = pv.Sphere(theta_resolution=8, phi_resolution=6)
    s["clrender_rgb"] = np.full((s.n_points, 3), 2.0)
    s["clrender_table_uv"] = np.zeros((s.n_points, 3))
    s.field_data["clrender_table"] = np.zeros((5, 3))
    s.field_data["clrender_table_shape"] = np.array([2, 3])
    s.save(str(tmp_path / "d.vtp"))
    assert "color_data: array 'clrender_rgb' of d.vtp leaves [0, 1]" in scene_error(
        _object_file(tmp_path, 'color_data = "rgb"', mesh="d.vtp"))
    assert "color_data: array 'clrender_table' of d.vtp has shape (5, 3)" in scene_error(
        _object_file(tmp_path, 'color_data = "table"', mesh="d.vtp"))


def test_a_bad_colour_key_exits_2_with_one_line(tmp_path, data_mesh, capsys):
    from clrender.cli.main import main

    path = _object_file(tmp_path, 'scalars = "height"\ncmap = "nope"')
    try:
        rc = main(["render", str(path), "--size", "8x8", "-o", str(tmp_path / "o.npy")])
    except SystemExit as stop:
        rc = stop.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "[[object]] #1 cmap: unknown colormap" in err[0], err
    assert "Traceback" not in "\n".join(err) and not (tmp_path / "o.npy").exists()


def test_dump_scene_writes_the_colour_keys_back(tmp_path, data_mesh):
    src = _object_file(tmp_path, 'scalars = "vec"\ncomponent = 1\ncmap = "viridis"\ninterpolate_before_map = false')
    scene = load_scene(src)
    (tmp_path / "sub").mkdir()
    dump_scene(scene, tmp_path / "sub" / "copy.toml")
    text = (tmp_path / "sub" / "copy.toml").read_text()
    assert 'mesh = "../data.vtp"' in text and 'scalars = "vec"' in text and "component = 1" in text
    np.testing.assert_array_equal(load_scene(tmp_path / "sub" / "copy.toml").objects[0].colors.values,
                                  scene.objects[0].colors.values)
