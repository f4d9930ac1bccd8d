"""Bad input gets one clear line, exit code 2, no traceback, nothing written (issue 8).

Extends tests/test_cli.py (which runs the CLI as a process on bad scene keys,
types, sizes, devices and a few broken OBJ files): malformed and truncated
mesh files of every kind through the CLI, wrong element counts, sizes refused
before anything is allocated, float64 asked of a device without it, and a
kernel build failure whose one line carries the build log's relevant lines.
The CLI runs in-process here (clrender.cli.main), so a stray exception fails
the test instead of turning into a traceback; test_cli.py covers the process.
"""
from __future__ import annotations

import importlib

import numpy as np
import pytest
import trimesh

from clrender import meshes
from clrender.errors import BuildError, DeviceError
from conftest import DEVICES, run_cli, NO_DEVICE

SCENE = """\
[render]
width = 20
height = 16
[camera]
position = [0.3, -0.4, 4.0]
[[object]]
mesh = "{mesh}"
"""


def write_scene(folder, mesh="icosphere", text=None):
    path = folder / "scene.toml"
    path.write_text(text if text is not None else SCENE.format(mesh=mesh))
    return path




def assert_clean_failure(capsys, args, out_dir, *needles):
    rc, err, out = run_cli(capsys, *args)
    assert rc == 2, f"exit {rc}: {err}"
    assert len(err) == 1, f"expected one line on stderr, got {err}"
    assert err[0].startswith("clrender: error: ") and "Traceback" not in err[0]
    for needle in needles:
        assert needle in err[0], f"{needle!r} not in: {err[0]}"
    assert out == ""
    assert list(out_dir.iterdir()) == [], f"wrote {list(out_dir.iterdir())}"
    return err[0]


@pytest.fixture
def out_dir(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    return d


# ---------------------------------------------------------------- mesh files

SPHERE = meshes.icosphere(subdivisions=1)


def _obj() -> str:
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in SPHERE.vertices.tolist()]
    lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in SPHERE.normals.tolist()]
    lines += ["f " + " ".join(f"{i + 1}//{i + 1}" for i in f) for f in SPHERE.faces.tolist()]
    return "\n".join(lines) + "\n"


def _ply(n_vertices=None, n_faces=None) -> str:
    head = ["ply", "format ascii 1.0", f"element vertex {n_vertices if n_vertices is not None else 42}",
            "property float x", "property float y", "property float z",
            f"element face {n_faces if n_faces is not None else 80}",
            "property list uchar int vertex_indices", "end_header"]
    rows = [" ".join(map(repr, v)) for v in SPHERE.vertices.tolist()]
    rows += ["3 " + " ".join(map(str, f)) for f in SPHERE.faces.tolist()]
    return "\n".join(head + rows) + "\n"


def _binary(fmt: str) -> bytes:
    return trimesh.Trimesh(SPHERE.vertices, SPHERE.faces, process=False).export(file_type=fmt)


def _noise(n, seed) -> bytes:
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


OBJ, PLY = _obj(), _ply()
BAD_MESHES = {
    # name: (file name, contents, words the message must contain)
    "obj-cut-in-the-vertices": ("m.obj", OBJ[: OBJ.index("\nv ", 300) + 6], ["m.obj", "no triangles"]),
    "obj-binary-garbage": ("m.obj", _noise(3000, 1), ["m.obj"]),
    "obj-vertex-index-0": ("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 0 2 4\n",
                           ["m.obj", "face 1", "vertex 0", "start at 1"]),
    "obj-non-numeric-coordinate": ("m.obj", "v 0 0 0\nv 1 a 0\nv 0 1 0\nf 1 2 3\n", ["m.obj"]),
    "obj-two-vertex-face": ("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", ["m.obj", "no triangles"]),
    "obj-lines-only": ("m.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n", ["m.obj", "no triangles"]),
    "obj-overflowing-coordinate": ("m.obj", "v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n",
                                   ["m.obj", "vertex 1", "non-finite"]),
    "obj-huge-index": ("m.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999\n", ["m.obj", "out of range"]),
    "ply-more-vertices-declared": ("m.ply", _ply(n_vertices=52), ["m.ply", "52 vertices"]),
    "ply-fewer-vertices-declared": ("m.ply", _ply(n_vertices=39), ["m.ply", "39 vertices"]),
    "ply-more-faces-declared": ("m.ply", _ply(n_faces=85), ["m.ply", "85 faces"]),
    "ply-absurd-count": ("m.ply", _ply(n_vertices=10 ** 12), ["m.ply", "1000000000000"]),
    "ply-face-index-out-of-range": ("m.ply", PLY.replace("\n3 0 ", "\n3 500 ", 1), ["m.ply", "face 0", "500"]),
    "ply-negative-index": ("m.ply", PLY.replace("\n3 0 ", "\n3 -1 ", 1), ["m.ply", "face 0", "-1"]),
    "ply-binary-cut": ("m.ply", _binary("ply")[: len(_binary("ply")) // 2], ["m.ply", "PLY"]),
    "ply-binary-header-only": ("m.ply", _binary("ply")[: _binary("ply").index(b"end_header") + 11], ["m.ply"]),
    "ply-garbage-after-magic": ("m.ply", b"ply\n" + _noise(3000, 2), ["m.ply"]),
    "ply-empty": ("m.ply", b"", ["m.ply"]),
    "stl-cut": ("m.stl", _binary("stl")[: len(_binary("stl")) * 2 // 3], ["m.stl"]),
    "stl-garbage": ("m.stl", _noise(3000, 3), ["m.stl"]),
    "off-cut": ("m.off", "OFF\n4 2 0\n0 0 0\n1 0 0\n", ["m.off"]),
    "glb-garbage": ("m.glb", b"glTF" + _noise(200, 4), ["m.glb"]),
}


@pytest.mark.parametrize("case", sorted(BAD_MESHES))
def test_malformed_mesh_file(tmp_path, out_dir, capsys, case):
    name, data, needles = BAD_MESHES[case]
    mesh = tmp_path / name
    mesh.write_bytes(data if isinstance(data, bytes) else data.encode())
    scene = write_scene(tmp_path, mesh=name)
    line = assert_clean_failure(capsys, ["render", scene, "-o", out_dir / "o.png"], out_dir, "scene.toml", *needles)
    assert len(line) < 400


def test_obj_cut_inside_its_last_face_renders_the_faces_before(tmp_path, out_dir, capsys):
    """An OBJ has no counts, so a cut in the face list is not detectable: the partial face is
    dropped and the rest renders (the other formats declare counts and say 'truncated')."""
    if not DEVICES:
        pytest.skip(NO_DEVICE)
    (tmp_path / "m.obj").write_text(OBJ[: OBJ.rindex("\nf ") + 6])
    rc, err, _ = run_cli(capsys, "render", write_scene(tmp_path, mesh="m.obj"), "-o", out_dir / "o.npy")
    assert rc == 0, err
    assert np.isfinite(np.load(out_dir / "o.npy")).all()


# ---------------------------------------------------------------- sizes

@pytest.mark.parametrize("size", ["0x0", "1x0", "0x1", "-4x4", "4x"])
def test_empty_or_malformed_sizes(tmp_path, out_dir, capsys, size):
    assert_clean_failure(capsys, ["render", write_scene(tmp_path), "--size", size, "-o", out_dir / "o.png"],
                         out_dir, "--size")


def _no_device_work(monkeypatch):
    """Fail the test if anything reaches the device or prepares a mesh."""
    render = importlib.import_module("clrender.render")  # clrender.render is also a function

    def refuse(*args, **kwargs):
        raise AssertionError("the size was not refused before allocating")

    monkeypatch.setattr(render, "prepare_scene", refuse)
    monkeypatch.setattr(render.Renderer, "__init__", refuse)


@pytest.mark.parametrize("size", ["100000x100000", "8193x8193", "16384x4097", "1000000000x1"])
def test_sizes_beyond_the_limit_are_refused_before_allocating(tmp_path, out_dir, capsys, monkeypatch, size):
    from clrender.options import MAX_PIXELS

    _no_device_work(monkeypatch)
    line = assert_clean_failure(capsys, ["render", write_scene(tmp_path), "--size", size, "-o", out_dir / "o.png"],
                                out_dir, "--size", size)
    assert "limit" in line and str(MAX_PIXELS) in line, line


def test_scene_file_size_beyond_the_limit_names_the_limit(tmp_path, out_dir, capsys, monkeypatch):
    from clrender.options import MAX_PIXELS

    _no_device_work(monkeypatch)
    text = SCENE.format(mesh="icosphere").replace("width = 20\nheight = 16", "width = 16384\nheight = 16384")
    line = assert_clean_failure(capsys, ["render", write_scene(tmp_path, text=text), "-o", out_dir / "o.png"],
                                out_dir, "scene.toml", "width", "limit", str(MAX_PIXELS))
    assert "16384" in line


def test_python_api_refuses_a_huge_size_before_preparing(monkeypatch):
    from clrender.errors import OptionError
    from clrender.render import Renderer
    from clrender.scene import Scene, SceneObject

    if not DEVICES:
        pytest.skip(NO_DEVICE)
    render = importlib.import_module("clrender.render")  # clrender.render is also a function

    renderer = render.get_renderer()
    monkeypatch.setattr(render, "prepare_scene", lambda *a, **k: pytest.fail("prepared a mesh"))
    scene = Scene(objects=[SceneObject(SPHERE)]).with_size(100000, 100000)
    with pytest.raises(OptionError, match="limit"):
        Renderer.render(renderer, scene)


@pytest.mark.parametrize("mesh, params, needles", [
    ("uv_sphere", "{ segments = 16384, rings = 16384 }", ["segments 16384", "rings 16384"]),
    ("torus", "{ segments = 4096, rings = 1024 }", ["segments 4096"]),
    ("wavy_plane", "{ resolution = 4096 }", ["resolution 4096"]),
])
def test_generator_beyond_the_triangle_limit_is_refused_before_building(tmp_path, out_dir, capsys, monkeypatch,
                                                                        mesh, params, needles):
    from clrender.meshes import MAX_TRIANGLES

    _no_device_work(monkeypatch)
    text = SCENE.format(mesh=mesh) + f"params = {params}\n"
    assert_clean_failure(capsys, ["render", write_scene(tmp_path, text=text), "-o", out_dir / "o.png"], out_dir,
                         "scene.toml", mesh, "limit", str(MAX_TRIANGLES), *needles)


@pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)
def test_subdivision_beyond_the_triangle_budget_is_refused(tmp_path, out_dir, capsys):
    """A tiny subdivide_angle at depth 16 quadrupled an icosphere 16 times (memory exhausted);
    now the 90-degree rule's subdivision stops at its budget with one line."""
    text = SCENE.format(mesh="icosphere") + ("params = { subdivisions = 1 }\n[shading]\nmode = \"footprint\"\n"
                                             "field = \"enlarged\"\nsubdivide_angle = 0.01\nsubdivide_depth = 16\n")
    assert_clean_failure(capsys, ["render", write_scene(tmp_path, text=text), "-o", out_dir / "o.png"], out_dir,
                         "subdivide_angle 0.01", "subdivide_depth 16", "4194304")


@pytest.mark.parametrize("device_index", DEVICES or [pytest.param(None, marks=pytest.mark.skip(NO_DEVICE))])
def test_the_largest_allowed_image_fits_every_device(device_index):
    """Every buffer the size limit allows fits the device's largest allocation: the float64
    output image, the footprint's visibility buffer and a supersample chunk."""
    from clrender.devices import cl_device
    from clrender.options import MAX_PIXELS
    from clrender.render import MAX_VIS_ENTRIES

    dev = cl_device(device_index)
    largest = max(3 * MAX_PIXELS * 8, MAX_PIXELS * 4, MAX_VIS_ENTRIES * 4)
    assert largest <= dev.max_mem_alloc_size, (
        f"{dev.name}: {largest} bytes allowed by the size limit, max_mem_alloc_size {dev.max_mem_alloc_size}")


# ---------------------------------------------------------------- float64 without fp64

class _WithoutFp64:
    """A device as Shader sees it, minus cl_khr_fp64 (no device here lacks it)."""

    def __init__(self, device):
        self._device = device

    def __getattr__(self, name):
        return getattr(self._device, name)

    @property
    def extensions(self):
        return " ".join(e for e in self._device.extensions.split() if e != "cl_khr_fp64")


@pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)
def test_float64_on_a_device_without_fp64(tmp_path, out_dir, capsys, monkeypatch):
    from clrender.render import get_renderer

    renderer = get_renderer()
    monkeypatch.setattr(renderer.shader, "device", _WithoutFp64(renderer.device))
    line = assert_clean_failure(capsys, ["render", write_scene(tmp_path), "--precision", "float64",
                                         "-o", out_dir / "o.npy"], out_dir, "float64", "fp64")
    assert renderer.device.name.strip() in line
    # the same device still renders float32
    rc, err, _ = run_cli(capsys, "render", write_scene(tmp_path), "-o", out_dir / "o.npy")
    assert rc == 0, err


@pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)
def test_float64_check_raises_device_error(monkeypatch):
    from clrender.render import get_renderer
    from clrender.scene import Scene, SceneObject

    renderer = get_renderer()
    monkeypatch.setattr(renderer.shader, "device", _WithoutFp64(renderer.device))
    scene = Scene(objects=[SceneObject(SPHERE)]).with_size(8, 8)
    with pytest.raises(DeviceError, match="float64"):
        renderer.render(scene, precision="float64")


# ---------------------------------------------------------------- kernel build failures

def _program(defines):
    from clrender.devices import cl_device, context_and_queue, default_device_index
    from clrender.programs import get_program

    i = default_device_index()
    ctx, _ = context_and_queue(i)
    return get_program(ctx, cl_device(i), "shade.cl", defines)


@pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)
def test_build_failure_in_a_header_shows_its_log_lines():
    with pytest.raises(BuildError) as err:
        _program({"VW": 5})  # there is no float5
    line = str(err.value)
    assert "\n" not in line
    assert "shade.cl" in line and "-DVW=5" in line
    assert "error:" in line and "float5" in line and "common.h" in line, line
    assert line.count("error:") <= 12


@pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)
def test_build_failure_in_the_entry_file_names_it_not_a_temporary_copy():
    with pytest.raises(BuildError) as err:  # footprint without a FIELD_* switch: shade.cl's #error
        _program({"VW": 1, "MODE_FOOTPRINT": True})
    line = str(err.value)
    assert "\n" not in line and "tempfile" not in line
    assert "shade.cl:" in line and "error:" in line, line


@pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)
def test_build_failure_through_the_cli(tmp_path, out_dir, capsys, monkeypatch):
    import clrender.shade as shade

    real = shade.shading_defines
    monkeypatch.setattr(shade, "shading_defines", lambda *a, **k: {**real(*a, **k), "VW": 5})
    assert_clean_failure(capsys, ["render", write_scene(tmp_path), "-o", out_dir / "o.png"], out_dir,
                         "building shade.cl", "float5")
