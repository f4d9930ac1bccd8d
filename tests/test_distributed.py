"""`clrender render-many` on Dask: a LocalCluster of 2 worker processes gives what one process gives.

The claims checked: a sweep's files equal the inline run's and a plain local
render's; tiles stitched from several workers equal the whole render bit for
bit (footprint and supersample, on every device); a worker killed mid-sweep
loses nothing; a bad scene fails alone with one clear line; an interrupted
sweep keeps its finished images and --resume finishes it; camera paths
interpolate the cameras a hand-written scene file would give.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from functools import partial
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("dask.distributed")

from conftest import DEVICES, NO_DEVICE, assert_finite  # noqa: E402

from clrender import distributed as dist  # noqa: E402
from clrender.cli.main import build_parser, main  # noqa: E402
from clrender.cli.args import load_scene_with_overrides  # noqa: E402
from clrender.errors import OptionError  # noqa: E402
from clrender.render import get_renderer  # noqa: E402

pytestmark = pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)

SCENE = """\
[render]
width = {w}
height = {h}
background = [0.05, 0.05, 0.1]
[camera]
position = {eye}
view_angle = 35.0
[[light]]
direction = [-1.0, -0.5, -1.0]
[[object]]
mesh = "{mesh}"
material = {{ color = [1.0, 0.6, 0.2], ks = 0.8, n = 80 }}
[shading]
mode = "{mode}"
samples = {samples}
"""

SCENES = {  # name: (mesh, mode, samples, eye, w, h): each mode shades differently
    "sphere": ("uv_sphere", "footprint", 4, [0.0, 0.0, 4.0], 64, 48),
    "torus": ("torus", "supersample", 4, [0.0, 2.5, 3.0], 48, 40),
    "cylinder": ("cylinder", "phong", 1, [3.0, 1.0, 2.0], 40, 40),
}


def write_scene(folder: Path, name, mesh, mode, samples, eye, w, h) -> Path:
    path = folder / f"{name}.toml"
    path.write_text(SCENE.format(mesh=mesh, mode=mode, samples=samples, eye=eye, w=w, h=h))
    return path


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scenes")
    return [write_scene(folder, name, *spec) for name, spec in SCENES.items()]


@pytest.fixture(scope="module")
def client():
    """The product's own embedded cluster: 2 single-thread worker processes (spawned)."""
    with dist.open_client(workers=2, dashboard_address=":0", quiet=True) as c:
        c.wait_for_workers(2)
        yield c


def cli_args(*argv) -> argparse.Namespace:
    """render-many's parsed flags (the shading overrides the jobs are loaded with)."""
    return build_parser().parse_args(["render-many", "-o", "unused", *argv])


def local_render(path, device=None, *argv) -> np.ndarray:
    """What `clrender render` computes for this scene file in this process."""
    ns = build_parser().parse_args(["render", str(path), "-o", "x.npy", *argv])
    return get_renderer(device).render(load_scene_with_overrides(ns)).rgb


def check_image(rgb, background=(0.05, 0.05, 0.1)):
    """A real render: finite, and an object covers a fair part of it."""
    assert_finite(rgb)
    covered = np.any(np.abs(rgb - np.float32(background)) > 1e-3, axis=-1).mean()
    assert covered > 0.05, f"only {covered:.1%} of the pixels show an object"


def read_manifest(folder: Path) -> dict:
    return json.loads((folder / dist.MANIFEST).read_text())["items"]


# ---------------------------------------------------------------- pure helpers


@pytest.mark.parametrize("w, h, tile", [(96, 80, 32), (64, 48, 64), (65, 33, 16), (1, 300, 256)])
def test_tile_regions_cover_the_image_once(w, h, tile):
    count = np.zeros((h, w), int)
    for region in dist.tile_regions(w, h, tile):
        c0, r0, rw, rh = region or (0, 0, w, h)
        assert 0 < rw <= tile and 0 < rh <= tile or region is None
        count[r0:r0 + rh, c0:c0 + rw] += 1
    assert (count == 1).all()
    assert dist.tile_regions(w, h, 0) == [None]


# ---------------------------------------------------------------- the cluster


def _number(x):
    if x < 0:
        raise OptionError(f"--number {x}: expected a number >= 0")
    return {"v": x}


def _plus(a, b):
    return {"v": a["v"] + b}


@pytest.mark.parametrize("on_cluster", [False, True], ids=["inline", "cluster"])
def test_tasks_take_shared_values_and_earlier_results(request, on_cluster):
    c = request.getfixturevalue("client") if on_cluster else None
    base, bad = dist.Task("base", _number, (dist.Shared(20),)), dist.Task("bad", _number, (-1,))
    tasks = [base, bad, dist.Task("a", _plus, (base, 1)), dist.Task("b", _plus, (base, 2)),
             dist.Task("c", _plus, (bad, 3))]
    results = {t.key: r for t, r in dist.run_tasks(c, tasks, progress=False)}
    assert results["base"] == {"v": 20} and results["a"] == {"v": 21} and results["b"] == {"v": 22}
    assert results["bad"] == {"error": "--number -1: expected a number >= 0", "error_type": "OptionError"}
    assert results["c"]["error"].startswith("not run: it needs a result that failed (--number -1")
    with pytest.raises(ValueError, match="not listed before it"):
        list(dist.run_tasks(c, tasks[2:], progress=False))


def test_sweep_on_cluster_equals_inline_and_local(client, scenes, tmp_path, capsys):
    jobs = dist.scene_jobs(scenes, cli_args(), "npy")
    inline = dist.render_many(jobs, tmp_path / "inline", None, progress=False)
    cluster = dist.render_many(jobs, tmp_path / "cluster", client, tile=0, progress=False)
    names = [f"{p.stem}.npy" for p in scenes]
    assert sorted(inline["done"]) == sorted(cluster["done"]) == sorted(names)
    for name, path in zip(names, scenes):
        assert (tmp_path / "inline" / name).read_bytes() == (tmp_path / "cluster" / name).read_bytes()
        rgb = np.load(tmp_path / "cluster" / name)
        check_image(rgb)
        np.testing.assert_array_equal(rgb, local_render(path))
    manifest = read_manifest(tmp_path / "cluster")
    assert {e["status"] for e in manifest.values()} == {"done"}
    assert manifest["sphere.npy"]["mode"] == "footprint" and manifest["sphere.npy"]["samples"] == 4

    # The command line, on the same cluster through --scheduler: its PNG equals `clrender render`'s.
    out = tmp_path / "cli"
    assert main(["render-many", *map(str, scenes), "-o", str(out), "--scheduler",
                 client.scheduler.address, "--mode", "supersample", "--samples", "9"]) == 0
    assert main(["render", str(scenes[0]), "-o", str(tmp_path / "one.png"), "--mode", "supersample",
                 "--samples", "9"]) == 0
    assert (out / "sphere.png").read_bytes() == (tmp_path / "one.png").read_bytes()
    assert "3 rendered, 0 already finished, 0 failed" in capsys.readouterr().out


def test_tiles_stitch_to_the_whole_render_bit_for_bit(client, device_index, tmp_path):
    folder = tmp_path / "scenes"
    folder.mkdir()
    # 96 x 80 in 32 px tiles: 3 x 3 tiles, the last row 16 px high
    paths = [write_scene(folder, mode, "uv_sphere", mode, 9, [0.5, 0.8, 3.0], 96, 80)
             for mode in ("footprint", "supersample")]
    jobs = dist.scene_jobs(paths, cli_args(), "npy")
    summary = dist.render_many(jobs, tmp_path / "out", client, tile=32, device=device_index, progress=False)
    assert sorted(summary["done"]) == ["footprint.npy", "supersample.npy"]
    manifest = read_manifest(tmp_path / "out")
    workers = set()
    for path in paths:
        tiled = np.load(tmp_path / "out" / f"{path.stem}.npy")
        whole = local_render(path, device_index)
        check_image(tiled)
        assert tiled.shape == whole.shape == (80, 96, 3)
        assert np.array_equal(tiled, whole), f"{path.stem}: {np.count_nonzero(tiled != whole)} values differ"
        workers |= set(manifest[f"{path.stem}.npy"]["workers"])
    assert len(workers) == 2, f"the tiles all ran on {workers}"


def test_tiles_of_a_chunked_supersample_render_are_bit_identical(default_renderer, scenes, monkeypatch):
    # Images above MAX_VIS_ENTRIES visibility entries render their samples in chunks; shrink
    # the limit so this small image is one of them (a 4096 x 4096 frame at 4 samples is).
    monkeypatch.setattr(sys.modules["clrender.render"], "MAX_VIS_ENTRIES", 64 * 48 * 4)
    scene = load_scene_with_overrides(build_parser().parse_args(
        ["render", str(scenes[0]), "-o", "x.npy", "--mode", "supersample", "--samples", "9"]))
    whole = default_renderer.render(scene).rgb
    tiled = np.empty_like(whole)
    for c0, r0, w, h in dist.tile_regions(64, 48, 32):
        tiled[r0:r0 + h, c0:c0 + w] = default_renderer.render(scene, region=(c0, r0, w, h)).rgb
    check_image(whole)
    assert np.array_equal(tiled, whole), f"{np.count_nonzero(tiled != whole)} values differ"


def _dies_once(marker, scene, camera, region, device):
    """A render task whose first attempt anywhere kills its worker process (as a crashing driver would)."""
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return dist.render_part(scene, camera, region, device)
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
    os._exit(1)


def test_a_worker_killed_mid_sweep_loses_nothing(client, scenes, tmp_path):
    jobs = dist.scene_jobs(scenes, cli_args(), "npy")
    marker = tmp_path / "died"
    summary = dist.render_many(jobs, tmp_path / "out", client, tile=32, progress=False,
                               task=partial(_dies_once, str(marker)))
    assert marker.exists(), "no worker died: the test did not test anything"
    assert sorted(summary["done"]) == sorted(f"{p.stem}.npy" for p in scenes) and not summary["failed"]
    for path in scenes:
        np.testing.assert_array_equal(np.load(tmp_path / "out" / f"{path.stem}.npy"), local_render(path))


def test_a_bad_scene_fails_alone_with_its_error_once(client, scenes, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(scenes[0].read_text().replace("view_angle = 35.0", "view_angle = 35.0\nzoom = 2"))
    missing = tmp_path / "missing.toml"
    out = tmp_path / "out"
    argv = ["render-many", str(scenes[0]), str(bad), str(scenes[1]), str(missing), "-o", str(out),
            "--scheduler", client.scheduler.address, "--format", "npy"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("clrender: error:")]
    assert lines == [f"clrender: error: {bad}: [camera] zoom: unknown key; allowed: position, focal_point, "
                     f"view_up, view_angle, projection, parallel_scale, clipping_range",
                     f"clrender: error: {missing}: no such scene file"]
    manifest = read_manifest(out)
    assert manifest["bad.npy"]["status"] == manifest["missing.npy"]["status"] == "error"
    assert "zoom" in manifest["bad.npy"]["error"]
    for path in scenes[:2]:
        assert manifest[f"{path.stem}.npy"]["status"] == "done"
        np.testing.assert_array_equal(np.load(out / f"{path.stem}.npy"), local_render(path))
    assert not (out / "bad.npy").exists() and not (out / "missing.npy").exists()

    # A scene that loads but fails on the worker (here: nothing left to render) is an error record too.
    jobs = dist.scene_jobs(scenes[:2], cli_args(), "npy")
    jobs[0].scene = jobs[0].scene.__class__(objects=[], render=jobs[0].scene.render)
    summary = dist.render_many(jobs, tmp_path / "out2", client, progress=False)
    assert summary["failed"] == ["sphere.npy"] and summary["done"] == ["torus.npy"]
    assert not summary["internal"]
    entry = read_manifest(tmp_path / "out2")["sphere.npy"]
    assert entry["error"] == "the scene has no objects" and entry["error_type"] == "SceneError"
    assert capsys.readouterr().err.count("the scene has no objects") == 1


# ---------------------------------------------------------------- inline: resume, camera paths, errors


def test_an_interrupted_sweep_keeps_its_images_and_resume_finishes_it(scenes, tmp_path, capsys):
    jobs = dist.scene_jobs(scenes, cli_args(), "npy")
    out = tmp_path / "out"
    second = jobs[1].scene

    def interrupted(scene, camera, region, device):
        if scene is second:
            raise KeyboardInterrupt  # Ctrl-C while the second image renders
        return dist.render_part(scene, camera, region, device)

    with pytest.raises(KeyboardInterrupt):
        dist.render_many(jobs, out, None, task=interrupted, progress=False)
    assert list(read_manifest(out)) == ["sphere.npy"] and (out / "sphere.npy").exists()
    first = (out / "sphere.npy").stat().st_mtime_ns

    argv = ["render-many", *map(str, scenes), "-o", str(out), "--workers", "0", "--format", "npy"]
    assert main([*argv, "--resume"]) == 0
    assert "2 rendered, 1 already finished, 0 failed" in capsys.readouterr().out
    assert (out / "sphere.npy").stat().st_mtime_ns == first
    for path in scenes:
        np.testing.assert_array_equal(np.load(out / f"{path.stem}.npy"), local_render(path))
    (out / "torus.npy").unlink()  # a finished output deleted since is rendered again
    assert main([*argv, "--resume"]) == 0
    assert "1 rendered, 2 already finished, 0 failed" in capsys.readouterr().out
    # Other settings are another sweep: --resume renders everything again.
    assert main([*argv, "--resume", "--mode", "supersample", "--samples", "16"]) == 0
    assert "3 rendered, 0 already finished" in capsys.readouterr().out
    np.testing.assert_array_equal(np.load(out / "cylinder.npy"),
                                  local_render(scenes[2], None, "--mode", "supersample", "--samples", "16"))


def test_camera_path_frames_are_the_interpolated_cameras(scenes, tmp_path):
    sphere = scenes[0]
    (tmp_path / "orbit.toml").write_text(f"""\
scene = "{sphere}"
frames = 5
[[key]]
position = [4.0, 0.0, 0.0]
[[key]]
position = [0.0, 0.0, 4.0]
view_angle = 25.0
""")
    (tmp_path / "orbit.json").write_text(json.dumps({
        "scene": str(sphere), "frames": 5,
        "key": [{"position": [4.0, 0.0, 0.0]}, {"position": [0.0, 0.0, 4.0], "view_angle": 25.0}]}))
    for path in ("orbit.toml", "orbit.json"):
        assert main(["render-many", "--camera-path", str(tmp_path / path), "-o", str(tmp_path / path[6:]),
                     "--workers", "0", "--format", "npy"]) == 0
    # The cameras worked out by hand, as scene files: frame f sits at t = f / 4 between the keys.
    text = sphere.read_text()
    for f in range(5):
        t = f / 4
        camera = f"position = [{4 - 4 * t!r}, 0.0, {4 * t!r}]\nview_angle = {35 + (25 - 35) * t!r}"
        frame = tmp_path / f"frame{f}.toml"
        frame.write_text(text.replace("position = [0.0, 0.0, 4.0]\nview_angle = 35.0", camera))
        expected = local_render(frame)
        check_image(expected)
        for kind in ("toml", "json"):
            np.testing.assert_array_equal(np.load(tmp_path / kind / f"orbit_{f:04d}.npy"), expected)
    assert len(list((tmp_path / "toml").glob("orbit_*.npy"))) == 5


@pytest.mark.parametrize("body, message", [
    ('scene = "{s}"\nzoom = 1\n[[key]]\n', "unknown key 'zoom'; allowed: scene, frames, [[key]]"),
    ('scene = "{s}"\n[[key]]\nposition = [1.0, 0.0, 3.0]\n[[key]]\nposition = "abc"\n',
     "[[key]] #2 position: expected 3 numbers, got 'abc'"),
    ('scene = "{s}"\n[[key]]\n[[key]]\nprojection = "parallel"\n',
     "[[key]] #2 projection: 'parallel' differs from key #1's 'perspective'"),
    ('scene = "nowhere.toml"\n[[key]]\n', "scene: no such scene file 'nowhere.toml'"),
    ('scene = "{s}"\nframes = 0\n[[key]]\n', "frames: expected an integer in [1, 100000], got 0"),
    ('scene = "{s}"\n[[key]]\nposition = [0.0, 0.0, 0.0]\n', "[[key]] #1 position: equals focal_point"),
])
def test_camera_path_errors_name_the_file_and_key(scenes, tmp_path, capsys, body, message):
    path = tmp_path / "path.toml"
    path.write_text(body.format(s=scenes[0]))
    out = tmp_path / "out"
    assert main(["render-many", "--camera-path", str(path), "-o", str(out), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"clrender: error: {path}: ") and message in err and "\n" not in err
    assert not out.exists()


@pytest.mark.parametrize("extra, message", [
    (["--camera-path", "x.toml"], "give scene files or --camera-path FILE"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "--workers sizes the embedded cluster"),
    (["--tile", "-1"], "--tile -1"),
    (["--workers", "-1"], "--workers -1"),
    (["--mode", "blurry"], "--mode 'blurry'"),
])
def test_option_errors_are_one_line_and_write_nothing(scenes, tmp_path, capsys, extra, message):
    out = tmp_path / "out"
    assert main(["render-many", str(scenes[0]), "-o", str(out), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err
    assert not out.exists()


def test_two_scenes_with_one_name_are_refused(scenes, tmp_path, capsys):
    other = tmp_path / "sphere.toml"
    other.write_text(scenes[0].read_text())
    assert main(["render-many", str(scenes[0]), str(other), "-o", str(tmp_path / "out"), "--workers", "0"]) == 2
    assert "would both write sphere.png" in capsys.readouterr().err
