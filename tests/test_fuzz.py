"""Fuzzing the CLI with mutated scene and mesh files (issue 8).

Valid files are mutated with a fixed seed: byte flips, truncation, deleted
and duplicated lines and keys, numbers swapped for NaN, infinities, huge,
tiny, negative values, strings and tables, strings swapped for other
strings.  For every mutant `clrender render` either renders (a finite image
of the requested size, exit 0) or fails cleanly (exit 2, one line on stderr,
nothing written); never a traceback, a hang or a crash.  The CLI runs
in-process (clrender.cli.main) with a per-case alarm; a subset also runs as a
process with a timeout, which catches crashes of the process itself.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from clrender import meshes
from clrender.cli.main import main
from conftest import DEVICES

pytestmark = pytest.mark.skipif(not DEVICES, reason="no OpenCL device")

SEED = 20240608
SIZE = "12x10"
CASE_SECONDS = 60

SCENE = """\
[render]
width = 40
height = 30
background = [0.1, 0.1, 0.2]

[camera]
position = [0.4, -0.6, 4.0]
focal_point = [0.0, 0.0, 0.0]
view_up = [0.0, 1.0, 0.0]
view_angle = 35.0

[ambient]
intensity = 0.2

[[light]]
type = "directional"
direction = [-1.0, -1.0, -1.0]
color = [1.0, 1.0, 1.0]
intensity = 0.8

[[light]]
type = "point"
position = [2.0, 3.0, 4.0]
intensity = 0.5
attenuation = [1.0, 0.0, 0.0]

[[object]]
mesh = "icosphere"
params = { radius = 0.8, subdivisions = 1, center = [-0.5, 0.0, 0.0] }
material = { color = [0.9, 0.6, 0.3], ka = 0.2, kd = 0.7, ks = 0.5, n = 40.0 }

[[object]]
mesh = "m.obj"
material = { color = [0.3, 0.7, 0.9], ka = 0.2, kd = 0.7, ks = 0.5, n = 40.0 }

[shading]
mode = "footprint"
samples = 4
field = "extend"
"""

SPHERE = meshes.icosphere(subdivisions=1, radius=0.6, center=(0.6, 0.2, 0.0))


def _obj() -> bytes:
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in SPHERE.vertices.tolist()]
    lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in SPHERE.normals.tolist()]
    lines += ["f " + " ".join(f"{i + 1}//{i + 1}" for i in f) for f in SPHERE.faces.tolist()]
    return ("\n".join(lines) + "\n").encode()


def _ply_ascii() -> bytes:
    head = ["ply", "format ascii 1.0", f"element vertex {SPHERE.n_vertices}", "property float x",
            "property float y", "property float z", "property float nx", "property float ny", "property float nz",
            f"element face {SPHERE.n_faces}", "property list uchar int vertex_indices", "end_header"]
    rows = [" ".join(map(repr, (*v, *n))) for v, n in zip(SPHERE.vertices.tolist(), SPHERE.normals.tolist())]
    rows += ["3 " + " ".join(map(str, f)) for f in SPHERE.faces.tolist()]
    return ("\n".join(head + rows) + "\n").encode()


def _ply_binary() -> bytes:
    return trimesh.Trimesh(SPHERE.vertices, SPHERE.faces, vertex_normals=SPHERE.normals,
                           process=False).export(file_type="ply")


MESHES = {"m.obj": _obj(), "m.ply": _ply_ascii(), "b.ply": _ply_binary()}

NUMBERS = ["nan", "inf", "-inf", "+inf", "1e308", "-1e308", "3.5e38", "1e39", "-1", "0", "0.0", "-0.0",
           "1e-320", "1e-30", "99999999999999999999", "16384", "65537", "7", "2.5", '"x"', "true", "[]",
           "[1, 2]", "{}", "[nan, 0.0, 1.0]"]
STRINGS = ['"flat"', '"gouraud"', '"footprint"', '"supersample"', '"toksvig"', '"point"', '"headlight"',
           '"parallel"', '"enlarged"', '"hybrid"', '"sides"', '"kahan"', '"ellipse"', '"clip"', '"r2"',
           '"float64"', '"phong"', '""', '"nonsense"', '"../../nowhere.obj"', '"uv_sphere"', '"m.ply"',
           '"b.ply"', "3", "[1.0, 2.0, 3.0]"]
MESH_NUMBERS = [b"nan", b"inf", b"-inf", b"1e39", b"1e308", b"-1", b"0", b"1e-45", b"99999999999", b"x",
                b"1e30", b"-0"]

_NUMBER = re.compile(rb"(?<![\w.])[-+]?(?:\d+\.?\d*(?:[eE][-+]?\d+)?)(?![\w.])")
_STRING = re.compile(rb'"[^"\n]*"')


def _lines_op(data: bytes, rng, op: str) -> bytes:
    lines = data.split(b"\n")
    k = int(rng.integers(len(lines)))
    if op == "delete":
        del lines[k]
    else:
        lines.insert(k, lines[k])
    return b"\n".join(lines)


def _swap(data: bytes, rng, pattern, choices) -> bytes:
    spans = [m.span() for m in pattern.finditer(data)]
    if not spans:
        return data
    a, b = spans[int(rng.integers(len(spans)))]
    new = choices[int(rng.integers(len(choices)))]
    return data[:a] + (new if isinstance(new, bytes) else new.encode()) + data[b:]


def _delete_key(data: bytes, rng) -> bytes:
    keys = [m.span() for m in re.finditer(rb"(?m)(?:^|, |\{ )([a-z_]+ = [^,}\n]+)", data)]
    if not keys:
        return data
    a, b = keys[int(rng.integers(len(keys)))]
    return data[:a] + data[b:]


def mutate(data: bytes, rng, op: str, numbers, strings=None) -> bytes:
    if op == "flip":
        out = bytearray(data)
        for _ in range(int(rng.integers(1, 4))):
            out[int(rng.integers(len(out)))] = int(rng.integers(256))
        return bytes(out)
    if op == "truncate":
        return data[: int(rng.integers(len(data)))]
    if op in ("delete", "duplicate"):
        return _lines_op(data, rng, op)
    if op == "number":
        return _swap(data, rng, _NUMBER, numbers)
    if op == "numbers":  # several at once: values that pass one by one may not together
        for _ in range(3):
            data = _swap(data, rng, _NUMBER, numbers)
        return data
    if op == "string":
        return _swap(data, rng, _STRING, strings)
    if op == "delete_key":
        return _delete_key(data, rng)
    raise ValueError(op)


SCENE_OPS = ("flip", "truncate", "delete", "duplicate", "number", "number", "numbers", "string", "string",
             "delete_key")
MESH_OPS = ("flip", "truncate", "delete", "duplicate", "number", "numbers")


def _cases():
    rng = np.random.default_rng(SEED)
    cases = []
    for i in range(110):
        op = SCENE_OPS[i % len(SCENE_OPS)]
        cases.append((f"scene-{i:03d}-{op}", "scene", op, int(rng.integers(2**31))))
    for name in MESHES:
        for i in range(24):
            op = MESH_OPS[i % len(MESH_OPS)]
            cases.append((f"{name}-{i:02d}-{op}", name, op, int(rng.integers(2**31))))
    return cases


CASES = _cases()


def build(folder, target: str, op: str, seed: int):
    """Write the scene and meshes into folder with `target` mutated; return the scene path."""
    rng = np.random.default_rng(seed)
    scene = SCENE.encode()
    files = dict(MESHES)
    if target == "scene":
        scene = mutate(scene, rng, op, NUMBERS, STRINGS)
    else:
        files[target] = mutate(files[target], rng, op, MESH_NUMBERS)
        scene = scene.replace(b'mesh = "m.obj"', f'mesh = "{target}"'.encode())
    for name, data in files.items():
        (folder / name).write_bytes(data)
    path = folder / "scene.toml"
    path.write_bytes(scene)
    return path


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang(f"no result within {CASE_SECONDS} s")


def check_outcome(rc, err_lines, out, out_dir, case):
    files = sorted(p.name for p in out_dir.iterdir())
    if rc == 0:
        assert files == ["o.npy"], f"{case}: rendered but wrote {files}"
        img = np.load(out_dir / "o.npy")
        assert img.shape == (10, 12, 3) and img.dtype == np.float32, f"{case}: {img.shape} {img.dtype}"
        assert np.isfinite(img).all(), f"{case}: {int((~np.isfinite(img)).sum())} non-finite values"
        return "rendered"
    assert rc == 2, f"{case}: exit code {rc}; stderr {err_lines}"
    assert len(err_lines) == 1, f"{case}: expected one line on stderr, got {err_lines}"
    assert err_lines[0].startswith("clrender: error: ") and "Traceback" not in err_lines[0], err_lines
    assert out == "", f"{case}: stdout {out!r}"
    assert files == [], f"{case}: failed but wrote {files}"
    return "refused"


@pytest.mark.parametrize("case, target, op, seed", CASES, ids=[c[0] for c in CASES])
def test_mutant_renders_or_fails_cleanly(tmp_path, capsys, case, target, op, seed):
    scene = build(tmp_path, target, op, seed)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_SECONDS)
    try:
        rc = main(["render", str(scene), "--size", SIZE, "-o", str(out_dir / "o.npy")])
    except SystemExit as stop:  # argparse
        rc = stop.code
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    captured = capsys.readouterr()
    check_outcome(rc, captured.err.strip().splitlines(), captured.out if rc != 0 else "", out_dir, case)
    if rc == 0:
        assert len(captured.out.strip().splitlines()) == 1, captured.out


SUBPROCESS_CASES = CASES[3::17]


@pytest.mark.parametrize("case, target, op, seed", SUBPROCESS_CASES, ids=[c[0] for c in SUBPROCESS_CASES])
def test_mutant_as_a_process(tmp_path, case, target, op, seed):
    """The same contract for a real process: no crash (signal), no traceback, no hang."""
    scene = build(tmp_path, target, op, seed)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "CLRENDER_DEVICE"}
    proc = subprocess.run([sys.executable, "-m", "clrender.cli.main", "render", str(scene), "--size", SIZE,
                           "-o", str(out_dir / "o.npy")], capture_output=True, text=True, env=env,
                          timeout=300)
    assert "Traceback" not in proc.stderr, proc.stderr
    ours = [ln for ln in proc.stderr.splitlines() if ln.startswith("clrender")]
    assert proc.returncode in (0, 2), f"{case}: exit {proc.returncode}: {proc.stderr[-2000:]}"
    check_outcome(proc.returncode, ours, "", out_dir, case)


def test_the_fuzz_exercises_both_outcomes(tmp_path, capsys):
    """The mutations are neither all fatal nor all harmless: some render, most are refused."""
    outcomes = []
    for case, target, op, seed in CASES[:30]:
        folder = tmp_path / case
        folder.mkdir()
        scene = build(folder, target, op, seed)
        try:
            rc = main(["render", str(scene), "--size", SIZE, "-o", str(folder / "o.npy")])
        except SystemExit as stop:
            rc = stop.code
        capsys.readouterr()
        outcomes.append(rc)
    assert outcomes.count(0) >= 3 and outcomes.count(2) >= 10, outcomes
