"""The `clrender` command line, run as a real process (python -m clrender.cli).

Every invalid input of the core issue ends with exit code 2, exactly one line
on stderr that names the file and the key or element at fault, no traceback,
and no output file (not even a temporary one).
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile

import numpy as np
import pytest
from PIL import Image

from clrender.devices import default_device_index, list_devices

from conftest import DEVICES, UNUSABLE, two_devices, NO_DEVICE

pytestmark = pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)

SCENE = """\
[render]
width = 36
height = 28
background = [0.1, 0.2, 0.3]
[camera]
position = [0.0, -3.0, 1.5]
view_up = [0.0, 0.0, 1.0]
[[light]]
type = "directional"
direction = [-1.0, 1.0, -1.0]
[[object]]
mesh = "{mesh}"
{params}
"""


def clrender(*args, env=None, cwd=None):
    """Run the CLI; from a neutral folder, since `python -m` puts the working directory first on
    sys.path and the repository root would shadow an installed package."""
    full_env = {k: v for k, v in os.environ.items() if k != "CLRENDER_DEVICE"}
    full_env.update(env or {})
    return subprocess.run([sys.executable, "-m", "clrender.cli", *map(str, args)], capture_output=True,
                          text=True, env=full_env, cwd=cwd or tempfile.gettempdir(), timeout=600)


def write_scene(folder, name="scene.toml", mesh="icosphere", params='params = { subdivisions = 1 }', text=None):
    path = folder / name
    path.write_text(text if text is not None else SCENE.format(mesh=mesh, params=params))
    return path


def test_devices_lists_every_device_and_marks_the_default():
    proc = clrender("devices")
    assert proc.returncode == 0, proc.stderr
    infos = list_devices()
    lines = proc.stdout.splitlines()
    rows = [ln for ln in lines if ln[:1] in "* " and ln[1:2].isdigit()]
    assert len(rows) == len(infos) >= 1
    if len(infos) < 2:  # pip alone brings one PoCL; CI adds Debian's, and then the table must list both
        pytest.skip("needs two devices (Debian's pocl-opencl-icd beside the wheel's PoCL) to check the marking")
    for d, row in zip(infos, rows):
        assert str(d.index) in row.split()[0] and d.name in row and d.driver_version in row
        assert ("yes" if d.fp64 else "no") in row.split()
    marked = [r for r in rows if r.startswith("*")]
    assert len(marked) == 1 and marked[0].startswith(f"*{default_device_index()}")
    for d, row in zip(infos, rows):  # the last column: whether the device builds kernels
        assert row.split("  ")[-1].strip().startswith("yes" if d.index in DEVICES else "no: ")


def test_unusable_device_is_one_line_error(tmp_path):
    """A device whose compiler refuses every kernel (the wheel's PoCL 3.0 on a CPU its LLVM 14 does
    not know, such as AMD's Zen 5): selecting it is a one-line error that names it and says why,
    by index and in the environment; nothing is written."""
    infos = list_devices()
    bad = [d for d in infos if d.index not in DEVICES]
    if not bad:
        pytest.skip("every device here builds kernels")
    scene = write_scene(tmp_path)
    for d in bad:
        for args, env in ((("--device", str(d.index)), None), ((), {"CLRENDER_DEVICE": str(d.index)})):
            proc = clrender("render", scene, *args, "-o", tmp_path / "o.png", env=env)
            assert proc.returncode == 2, proc.stderr
            lines = proc.stderr.strip().splitlines()
            assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
            assert f"device {d.index} ({d.name}" in lines[0] and "cannot build kernels: error:" in lines[0]
            assert not (tmp_path / "o.png").exists()
    assert any(m.startswith(f"device {bad[0].index} ") for m in UNUSABLE)


def test_render_writes_png_and_npy_and_prints_one_timing_line(tmp_path):
    scene = write_scene(tmp_path)
    npy, png = tmp_path / "out.npy", tmp_path / "out.png"
    proc = clrender("render", scene, "--mode", "phong", "-o", npy)
    assert proc.returncode == 0, proc.stderr
    out = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    assert len(out) == 1 and "ms" in out[0] and "phong" in out[0] and "Msamples/s" in out[0]
    rgb = np.load(npy)
    assert rgb.dtype == np.float32 and rgb.shape == (28, 36, 3)
    assert np.isfinite(rgb).all()
    assert np.allclose(rgb[0, 0], [0.1, 0.2, 0.3])            # row 0 is the top: a corner is background
    assert (np.abs(rgb[14, 18] - [0.1, 0.2, 0.3]) > 0.05).any()  # the sphere in the middle
    proc = clrender("render", scene, "--mode", "footprint", "--samples", "4", "--size", "20x16", "-o", png)
    assert proc.returncode == 0, proc.stderr
    img = np.asarray(Image.open(png))
    assert img.shape == (16, 20, 3) and img.dtype == np.uint8
    assert tuple(img[0, 0]) == (26, 51, 76)                   # round(0.1*255), round(0.2*255), round(0.3*255)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npy", "out.png", "scene.toml"]


def _unique_substring(d, infos):
    """A piece of d's platform version that no other device's name or platform contains."""
    others = [(o.name + " " + o.platform + " " + o.platform_version).lower() for o in infos if o.index != d.index]
    for token in d.platform_version.split() + d.name.split("-"):
        if len(token) >= 3 and not any(token.lower() in h for h in others):
            return token
    pytest.skip(f"device {d.index} has no unique name substring")


@pytest.mark.parametrize("how", ["--device index", "--device name", "CLRENDER_DEVICE index",
                                 "CLRENDER_DEVICE name"])
def test_device_selection(tmp_path, how):
    scene = write_scene(tmp_path)
    infos = list_devices()
    for d in infos:
        if d.index not in DEVICES:
            continue  # test_unusable_device_is_one_line_error
        spec = str(d.index) if how.endswith("index") else _unique_substring(d, infos)
        if how.startswith("--device"):
            proc = clrender("render", scene, "--device", spec, "-o", tmp_path / "o.npy")
        else:
            proc = clrender("render", scene, "-o", tmp_path / "o.npy", env={"CLRENDER_DEVICE": spec})
        assert proc.returncode == 0, proc.stderr
        assert d.label in proc.stdout, f"{how} {spec!r} did not render on device {d.index}: {proc.stdout}"


def test_device_flag_overrides_environment(tmp_path):
    scene = write_scene(tmp_path)
    infos = list_devices()
    first, second = two_devices()
    proc = clrender("render", scene, "--device", str(second), "-o", tmp_path / "o.npy",
                    env={"CLRENDER_DEVICE": str(first)})
    assert proc.returncode == 0, proc.stderr
    assert infos[second].label in proc.stdout


# ---------------------------------------------------------------- invalid inputs
OBJ_NAN = "v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n"
OBJ_RANGE = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 3 7\n"
OBJ_EMPTY = "# no vertices, no faces\n"


def _case_obj(text):
    def make(folder):
        (folder / "bad.obj").write_text(text)
        return ["render", write_scene(folder, mesh="bad.obj", params=""), "-o"], ["scene.toml", "[[object]]", "bad.obj"]
    return make


def _case_scene(text, *needles):
    def make(folder):
        return ["render", write_scene(folder, text=text), "-o"], ["scene.toml", *needles]
    return make


def _case_args(*extra, needles=()):
    def make(folder):
        return ["render", write_scene(folder), *extra, "-o"], list(needles)
    return make


GOOD = SCENE.format(mesh="icosphere", params="")
INVALID = {
    "nan-vertex-in-obj": (_case_obj(OBJ_NAN), ["vertex"]),
    "face-index-out-of-range": (_case_obj(OBJ_RANGE), ["face", "7"]),
    "empty-mesh": (_case_obj(OBJ_EMPTY), []),
    "missing-mesh-file": (_case_scene(SCENE.format(mesh="nowhere.obj", params=""), "nowhere.obj"), ["mesh"]),
    "unknown-key": (_case_scene(GOOD.replace("[camera]", "[camera]\nzoom = 2.0"), "zoom"), ["camera"]),
    "unknown-table": (_case_scene(GOOD + "\n[lighting]\nx = 1\n", "lighting"), []),
    "wrong-type": (_case_scene(GOOD.replace("width = 36", 'width = "wide"'), "width"), ["render"]),
    "wrong-type-vector": (_case_scene(GOOD.replace("[0.1, 0.2, 0.3]", "[0.1, 0.2]"), "background"), []),
    "nan-in-scene": (_case_scene(GOOD.replace("[0.0, -3.0, 1.5]", "[nan, -3.0, 1.5]"), "position"), []),
    "absurd-size-in-scene": (_case_scene(GOOD.replace("width = 36\nheight = 28", "width = 16000\nheight = 16000"),
                                         "width"), []),
    "bad-size": (_case_args("--size", "12xx3", needles=["--size"]), []),
    "zero-size": (_case_args("--size", "0x10", needles=["--size"]), []),
    "absurd-size": (_case_args("--size", "100000x100000", needles=["--size"]), []),
    "bad-mode": (_case_args("--mode", "glossy", needles=["--mode", "glossy"]), []),
    "bad-samples": (_case_args("--mode", "phong", "--samples", "4", needles=["--samples"]), []),
    "bad-device": (_case_args("--device", "no-such-device-xyz", needles=["--device"]), []),
    "missing-scene-file": (lambda folder: (["render", folder / "absent.toml", "-o"], ["absent.toml"]), []),
    "toml-syntax": (_case_scene(GOOD.replace("[render]", "[render"), "line 1"), []),
}


@pytest.mark.parametrize("case", sorted(INVALID))
def test_invalid_input_one_line_exit_2_nothing_written(tmp_path, case):
    make, more_needles = INVALID[case]
    args, needles = make(tmp_path)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    proc = clrender(*args, out_dir / "image.png")
    assert proc.returncode == 2, f"{case}: exit {proc.returncode}\n{proc.stderr}"
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, f"{case}: expected one line on stderr, got:\n{proc.stderr}"
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    for needle in needles + more_needles:
        assert needle in lines[0], f"{case}: {needle!r} not named in: {lines[0]}"
    assert list(out_dir.iterdir()) == [], f"{case}: wrote {list(out_dir.iterdir())}"


@pytest.mark.parametrize("where", ["missing-folder", "folder-is-a-file", "bad-suffix", "output-is-a-folder"])
def test_unwritable_output_one_line_exit_2(tmp_path, where):
    scene = write_scene(tmp_path)
    (tmp_path / "plain-file").write_text("x")
    (tmp_path / "dir.png").mkdir()
    out = {"missing-folder": tmp_path / "no" / "such" / "o.png",
           "folder-is-a-file": tmp_path / "plain-file" / "o.png",
           "bad-suffix": tmp_path / "o.jpg",
           "output-is-a-folder": tmp_path / "dir.png"}[where]
    before = sorted(p.name for p in tmp_path.rglob("*"))
    proc = clrender("render", scene, "-o", out)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "-o" in lines[0] and out.name in lines[0]
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_float64_where_unsupported(tmp_path):
    lacking = [d for d in list_devices() if not d.fp64]
    if not lacking:
        pytest.skip("every device here has fp64")
    out = tmp_path / "o.npy"
    proc = clrender("render", write_scene(tmp_path), "--precision", "float64", "--device", lacking[0].index, "-o", out)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "float64" in proc.stderr and not out.exists()


def test_zero_area_triangles_are_dropped_not_fatal(tmp_path):
    (tmp_path / "m.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 2 2 0\nf 1 2 3\nf 1 1 4\nf 1 2 2\n")
    scene = write_scene(tmp_path, mesh="m.obj", params="")
    proc = clrender("render", scene, "-o", tmp_path / "o.npy")
    assert proc.returncode == 0, proc.stderr
    assert np.isfinite(np.load(tmp_path / "o.npy")).all()


def test_no_device_at_all_says_how_to_get_one(tmp_path):
    """With the ICD loader pointed at an empty vendor list there is no OpenCL platform."""
    env = {"OCL_ICD_VENDORS": str(tmp_path / "no-vendors")}
    proc = clrender("devices", env=env)
    if proc.returncode == 0:
        pytest.skip("the ICD loader here ignores OCL_ICD_VENDORS")
    assert "pip install pocl-binary-distribution" in proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr
    out = tmp_path / "o.png"
    proc = clrender("render", write_scene(tmp_path), "-o", out, env=env)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1
    assert "pip install pocl-binary-distribution" in proc.stderr and not out.exists()
