"""The command line and render-many under hostile input (issue 18, second part).

Every case is one line on stderr, exit code 2, no traceback, nothing written (or, for --resume,
exactly what must be redone).  The CLI runs in-process (clrender.cli.main.main), so a stray
exception fails the test instead of becoming a traceback.
"""
from __future__ import annotations

import json
import os

import numpy as np
import pytest

from conftest import needs_device, run_cli

SCENE = """\
[render]
width = 12
height = 10
{render}
[camera]
position = [0.3, -0.4, 4.0]
{camera}
{extra}
[[object]]
mesh = "icosphere"
"""



def write_scene(folder, name="scene.toml", camera="", extra="", text=None, encoding=None, render=""):
    path = folder / name
    body = text if text is not None else SCENE.format(camera=camera, extra=extra, render=render)
    path.write_bytes(body.encode("utf-8") if encoding is None else encoding + body.encode("utf-8"))
    return path




def one_line(capsys, *args, needles=()):
    rc, err, _ = run_cli(capsys, *args)
    assert rc == 2, f"exit {rc}: {err}"
    assert len(err) == 1, f"expected one line on stderr, got {err}"
    assert err[0].startswith("clrender: error: ") and "Traceback" not in err[0]
    for needle in needles:
        assert needle in err[0], f"{needle!r} not in {err[0]!r}"
    return err[0]


@pytest.fixture
def out_dir(tmp_path):
    d = tmp_path / "out"
    d.mkdir()
    return d


# ---------------------------------------------------------------- --device and CLRENDER_DEVICE


@needs_device
@pytest.mark.parametrize("spec", ["9" * 5000, "²", "١", "99", "-1", "no-such-device-xyz", ""])
def test_bad_device_is_one_line(tmp_path, out_dir, capsys, spec):
    scene = write_scene(tmp_path)
    line = one_line(capsys, "render", scene, "-o", out_dir / "a.png", "--device", spec, needles=["--device"])
    assert len(line) < 300
    assert list(out_dir.iterdir()) == []


@needs_device
@pytest.mark.parametrize("spec", ["9" * 5000, "²", "99", "nothing-matches-this"])
def test_bad_environment_device_is_named_as_such(tmp_path, out_dir, capsys, monkeypatch, spec):
    monkeypatch.setenv("CLRENDER_DEVICE", spec)
    scene = write_scene(tmp_path)
    line = one_line(capsys, "render", scene, "-o", out_dir / "a.png", needles=["CLRENDER_DEVICE"])
    assert "--device" not in line


# ---------------------------------------------------------------- documents


def _nested_toml(depth):
    return "[render]\nwidth = 8\nheight = 8\n[camera]\nposition = " + "[" * depth + "1" + "]" * depth + "\n"


@pytest.mark.parametrize("depth", [1000, 5000, 100_000])
def test_deeply_nested_toml_scene_is_one_line(tmp_path, out_dir, capsys, depth):
    scene = write_scene(tmp_path, text=_nested_toml(depth))
    one_line(capsys, "render", scene, "-o", out_dir / "a.png", needles=[str(scene)])
    assert list(out_dir.iterdir()) == []


@pytest.mark.parametrize("depth", [1000, 5000, 100_000])
@pytest.mark.parametrize("suffix", ["json", "toml"])
def test_deeply_nested_camera_path_is_one_line(tmp_path, out_dir, capsys, depth, suffix):
    write_scene(tmp_path)
    path = tmp_path / f"path.{suffix}"
    if suffix == "json":
        path.write_text('{"scene": "scene.toml", "key": ' + "[" * depth + "]" * depth + "}")
    else:
        path.write_text('scene = "scene.toml"\nkey = ' + "[" * depth + "]" * depth + "\n")
    one_line(capsys, "render-many", "--camera-path", path, "-o", out_dir / "o", "--workers", "0",
             needles=[str(path)])
    assert list(out_dir.iterdir()) == []


@needs_device
def test_scene_file_with_a_utf8_bom_renders(tmp_path, out_dir, capsys):
    plain = write_scene(tmp_path, "plain.toml")
    bom = write_scene(tmp_path, "bom.toml", encoding=b"\xef\xbb\xbf")
    assert run_cli(capsys, "render", plain, "-o", out_dir / "plain.npy")[0] == 0
    rc, err, _ = run_cli(capsys, "render", bom, "-o", out_dir / "bom.npy")
    assert rc == 0, err
    np.testing.assert_array_equal(np.load(out_dir / "bom.npy"), np.load(out_dir / "plain.npy"))


def test_camera_path_with_a_utf8_bom_is_read(tmp_path):
    from clrender.camerapath import load_camera_path

    write_scene(tmp_path)
    for suffix, body in (("toml", 'scene = "scene.toml"\n[[key]]\nview_angle = 20.0\n'),
                         ("json", '{"scene": "scene.toml", "key": [{"view_angle": 20.0}]}')):
        path = tmp_path / f"path.{suffix}"
        path.write_bytes(b"\xef\xbb\xbf" + body.encode())
        assert load_camera_path(path).keys == [{"view_angle": 20.0}]


@needs_device
@pytest.mark.parametrize("camera, render, needles", [
    ("view_up = [0.0, 1e308, 1e308]", "", []),
    ("view_up = [1e308, 1e308, 1e308]", "", []),
    ("view_up = [0.0, 1e-320, 0.0]", "", []),
    ("position = [1e308, 1e308, 1e308]", "", []),
    ("focal_point = [1e308, -1e308, 1e308]", "", []),
    ("", "background = [1e39, 0.0, 0.0]", ["background"]),
    ("", "background = [3.5e38, 3.5e38, 3.5e38]", ["background"]),
])
def test_float32_overflowing_values_are_one_line_or_a_finite_image(tmp_path, out_dir, capsys, camera, render,
                                                                    needles):
    if camera.startswith("position"):
        text = SCENE.format(camera="", extra="", render=render).replace("position = [0.3, -0.4, 4.0]", camera)
        scene = write_scene(tmp_path, text=text)
    else:
        scene = write_scene(tmp_path, camera=camera, render=render)
    out = out_dir / "a.npy"
    rc, err, _ = run_cli(capsys, "render", scene, "-o", out, "--precision", "float32")
    if rc == 0:  # a valid view: the image must be finite
        assert np.isfinite(np.load(out)).all()
        assert not needles
        return
    assert rc == 2 and len(err) == 1 and err[0].startswith("clrender: error: "), err
    for needle in needles:
        assert needle in err[0]
    assert list(out_dir.iterdir()) == []


# ---------------------------------------------------------------- render-many


def _many(tmp_path, n=2):
    return [write_scene(tmp_path, f"s{i}.toml") for i in range(n)]


@needs_device
def test_render_many_with_a_missing_device_is_one_error_for_the_command(tmp_path, capsys):
    scenes = _many(tmp_path, 3)
    out = tmp_path / "o"
    one_line(capsys, "render-many", *scenes, "-o", out, "--workers", "0", "--device", "99",
             needles=["--device 99"])
    assert not (out / "manifest.json").exists()


def test_render_many_names_a_bad_camera_path_before_the_device(tmp_path, capsys):
    """With no device that builds kernels (pip's PoCL on a CPU its LLVM does not know) a bad camera
    path is still reported as the file's error: the files are read before the device is chosen. (A
    bad scene among several fails alone, so there the device is the whole command's error.)"""
    write_scene(tmp_path)
    bad = tmp_path / "path.json"
    bad.write_text('{"scene": "scene.toml", "frames": ')
    line = one_line(capsys, "render-many", "--camera-path", bad, "-o", tmp_path / "o", "--workers", "0",
                    "--device", "99", needles=[str(bad)])
    assert "--device" not in line
    assert not (tmp_path / "o" / "manifest.json").exists()


def test_too_many_workers_are_refused_without_force(tmp_path, capsys):
    scenes = _many(tmp_path, 1)
    n = 4 * (os.cpu_count() or 1) + 1
    line = one_line(capsys, "render-many", *scenes, "-o", tmp_path / "o", "--workers", n,
                    needles=[f"--workers {n}", "--force"])
    assert str(4 * (os.cpu_count() or 1)) in line
    assert not (tmp_path / "o").exists()


def test_worker_cap_is_four_per_core():
    from clrender.distributed import check_workers, max_workers

    assert max_workers() == 4 * (os.cpu_count() or 1)
    check_workers(max_workers(), force=False)
    check_workers(max_workers() + 1, force=True)
    check_workers(None, force=False)
    check_workers(0, force=False)


@pytest.mark.parametrize("text", ["[]", '{"items": []}', '{"items": 3}', '{"items": {"a.png": 3}}',
                                  '{"items": {"a.png": {"status": ["done"]}}}', '"x"', "null", "{",
                                  '{"items": {"a.png": {"status": "done", "fingerprint": {}, "output": 3}}}',
                                  "[" * 100_000])
def test_resume_manifest_of_the_wrong_shape_is_one_line(tmp_path, capsys, text):
    scenes = _many(tmp_path, 1)
    out = tmp_path / "o"
    out.mkdir()
    (out / "manifest.json").write_text(text)
    one_line(capsys, "render-many", *scenes, "-o", out, "--workers", "0", "--resume",
             needles=["--resume", "manifest.json"])
    assert (out / "manifest.json").read_text() == text  # left as it was


@needs_device
@pytest.mark.parametrize("fmt", ["npy", "png"])
def test_resume_verifies_each_output_and_rerenders_what_fails(tmp_path, capsys, fmt):
    scenes = _many(tmp_path, 4)
    out = tmp_path / "o"
    args = ["render-many", *scenes, "-o", out, "--workers", "0", "--format", fmt]
    assert run_cli(capsys, *args)[0] == 0
    files = [out / f"s{i}.{fmt}" for i in range(4)]
    good = files[0].read_bytes()
    files[1].write_bytes(good[: len(good) // 2])           # truncated
    files[2].write_bytes(b"")                               # empty
    if fmt == "npy":                                        # loads, wrong shape
        np.save(files[3], np.zeros((3, 3, 3), np.float32))
    else:
        from PIL import Image
        Image.fromarray(np.zeros((3, 3, 3), np.uint8)).save(files[3])
    rc, err, out_text = run_cli(capsys, *args, "--resume")
    assert rc == 0, err
    assert "3 rendered, 1 already finished" in out_text
    for f in files[1:]:
        assert f.read_bytes() == good


@needs_device
def test_resume_rerenders_an_npy_with_a_nan(tmp_path, capsys):
    scenes = _many(tmp_path, 1)
    out = tmp_path / "o"
    args = ["render-many", *scenes, "-o", out, "--workers", "0", "--format", "npy"]
    assert run_cli(capsys, *args)[0] == 0
    f = out / "s0.npy"
    good = np.load(f)
    bad = good.copy()
    bad[0, 0, 0] = np.nan
    np.save(f, bad)
    rc, err, out_text = run_cli(capsys, *args, "--resume")
    assert rc == 0 and "1 rendered, 0 already finished" in out_text, (err, out_text)
    np.testing.assert_array_equal(np.load(f), good)


@pytest.mark.parametrize("name", ["a\x00b.toml", "\x00"])
@pytest.mark.parametrize("suffix", ["toml", "json"])
def test_nul_byte_in_a_camera_path_scene_name_is_one_line(tmp_path, capsys, name, suffix):
    path = tmp_path / f"path.{suffix}"
    if suffix == "json":
        path.write_text(json.dumps({"scene": name, "key": [{"view_angle": 20.0}]}))
    else:
        path.write_text('scene = "' + name.replace("\x00", "\\u0000") + '"\n[[key]]\nview_angle = 20.0\n')
    one_line(capsys, "render-many", "--camera-path", path, "-o", tmp_path / "o", "--workers", "0",
             needles=[str(path), "scene"])
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name", ["a\x00b", "x" * 5000, "/dev/null/x"])
def test_unusable_output_folder_is_one_line(tmp_path, capsys, name):
    scenes = _many(tmp_path, 1)
    one_line(capsys, "render-many", *scenes, "-o", name if name.startswith("/") else tmp_path / name,
             "--workers", "0")
