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
from conftest import DEVICES, NO_DEVICE

pytestmark = pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)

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
    # from a neutral folder: `python -m` puts the working folder first on sys.path, and a source tree
    # there would shadow the installed package (every render would then fail alike)
    proc = subprocess.run([sys.executable, "-m", "clrender.cli", "render", str(scene), "--size", SIZE,
                           "-o", str(out_dir / "o.npy")], capture_output=True, text=True, env=env,
                          timeout=300, cwd=out_dir)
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


# ---------------------------------------------------------------- a corpus generated from the schema
# Issue 18's classes beyond the mutations above: huge numbers in every numeric key, wrong types in
# every key, deep nesting, byte order marks, NUL bytes in names.  The keys come from the readers'
# own key lists (clrender/scenefile.py), so a key added there is fuzzed here without an edit; the
# base document below gives each key a valid value, whose TOML type says which types are wrong.

from clrender import scenecolors, scenefile  # noqa: E402

BASE_VALUES = {
    "[render]": {"width": "12", "height": "10", "background": "[0.1, 0.1, 0.2]", "lighting_model": '"clrender"'},
    "[camera]": {"position": "[0.4, -0.6, 4.0]", "focal_point": "[0.0, 0.0, 0.0]", "view_up": "[0.0, 1.0, 0.0]",
                 "view_angle": "35.0", "projection": '"perspective"', "parallel_scale": "1.0",
                 "clipping_range": "[0.5, 20.0]"},
    "[ambient]": {"intensity": "0.2"},
    "[[light]]": {"type": '"point"', "direction": "[-1.0, -1.0, -1.0]", "position": "[2.0, 3.0, 4.0]",
                  "color": "[1.0, 1.0, 1.0]", "intensity": "0.8", "attenuation": "[1.0, 0.0, 0.0]",
                  "cone_angle": "180.0", "spot_exponent": "1.0", "camera_light": "false"},
    "[[object]]": {"mesh": '"uv_sphere"', "params": "{ radius = 0.8, segments = 8, rings = 4 }",
                   "material": "{ color = [0.9, 0.6, 0.3], ka = 0.2, kd = 0.7, ks = 0.5, n = 40.0 }",
                   "name": '"ball"'},
    "[shading]": {"mode": '"footprint"', "samples": "4", "pattern": '"stratified"', "footprint": '"quad"',
                  "normals": '"quadratic"', "field": '"extend"', "edges": '"enlarged"', "barycentric": '"signed"',
                  "max_anisotropy": "16.0", "specular": '"blinn"', "precision": '"float32"',
                  "subdivide_angle": "90.0", "subdivide_depth": "4", "max_walk": "16"},
}
MATERIAL_VALUES = {"color": "[0.9, 0.6, 0.3]", "ka": "0.2", "kd": "0.7", "ks": "0.5", "n": "40.0",
                   "ambient_color": "[0.9, 0.6, 0.3]", "specular_color": "[1.0, 1.0, 1.0]", "lighting": "true",
                   "culling": "\"none\"", "backface": "{ color = [0.2, 0.4, 0.8] }"}
COLOR_VALUES = {"scalars": '"vec"', "preference": '"point"', "cmap": '"viridis"', "clim": "[-0.5, 0.5]",
                "below_color": '"black"', "above_color": "[1.0, 1.0, 1.0]", "nan_color": '"red"', "log_scale": "false",
                "n_colors": "16", "interpolate_before_map": "true", "rgb": "false", "component": "0",
                "categories": "false", "color_data": '"rgb"'}
"""The [[object]] colour keys (on a mesh file with data, data.vtp): the base uses all but color_data,
which excludes the others (a wrong type in it is still named)."""
COLOR_BASE = {k: v for k, v in COLOR_VALUES.items() if k != "color_data"}
SCHEMA_KEYS = {"[render]": scenefile._RENDER_KEYS, "[camera]": scenefile._CAMERA_KEYS,
               "[ambient]": scenefile._AMBIENT_KEYS, "[[light]]": scenefile._LIGHT_KEYS,
               "[[object]]": scenefile._OBJECT_KEYS, "[shading]": scenefile._SHADING_KEYS}
OPTIONAL = {("[shading]", "adaptive"),  # None by default: the base leaves it out (mode footprint takes it)
            ("[[object]]", "texture")}  # needs an image file beside the scene: tests/test_texture.py's errors


def test_the_corpus_base_covers_every_schema_key():
    for table, keys in SCHEMA_KEYS.items():
        missing = set(keys) - set(BASE_VALUES[table]) - {k for t, k in OPTIONAL if t == table}
        if table == "[[object]]":
            missing -= set(COLOR_VALUES)
        assert not missing, f"{table}: no base value for {sorted(missing)}"
    assert set(scenefile._MATERIAL_KEYS) == set(MATERIAL_VALUES)
    assert set(scenecolors.COLOR_KEYS) == set(COLOR_VALUES)


def write_data_mesh(folder) -> None:
    """data.vtp: a small sphere with a vector point array 'vec' (the colour keys' mesh file)."""
    import pyvista as pv

    sphere = pv.Sphere(radius=0.8, theta_resolution=8, phi_resolution=6)
    sphere["vec"] = sphere.points * np.array([1.0, 2.0, 0.5])
    sphere.save(str(folder / "data.vtp"))


def corpus_toml(table_values) -> str:
    out = []
    for table, values in table_values.items():
        out.append(table)
        out += [f"{k} = {v}" for k, v in values.items()]
        out.append("")
    return "\n".join(out)


def _kind(raw: str) -> str:
    if raw in ("true", "false"):
        return "bool"
    if raw.startswith('"'):
        return "string"
    if raw.startswith("{"):
        return "table"
    if raw.startswith("["):
        return "vector"
    return "number"


HUGE = {"number": ["1e308", "-1e308", "1.7976931348623157e308", "1e-320", "99999999999999999999999999999",
                   "-99999999999999999999999999999", "inf", "nan"],
        "vector": ["[1e308, 1e308, 1e308]", "[-1e308, 1e308, -1e308]", "[1e-320, 1e-320, 1e-320]",
                   "[99999999999999999999999999999, 0, 0]"]}
WRONG_TYPES = {"string": '"x"', "bool": "true", "number": "7", "float": "2.5", "array": "[1, 2]",
               "strings": '["a", "b", "c"]', "table": "{ a = 1 }", "datetime": "1979-05-27T07:32:00Z",
               "date": "1979-05-27", "empty": "[]", "nested": "[[1.0, 2.0, 3.0]]", "mixed": '[1.0, "2", 3.0]'}
RIGHT = {"string": {"string"}, "number": {"number", "float"}, "vector": set(), "table": {"table", "empty"},
         "bool": {"bool"}}


def _keyed_cases():
    cases = []
    for table, values in BASE_VALUES.items():
        for key, raw in values.items():
            kind = _kind(raw)
            for value in HUGE.get(kind, []):
                cases.append((f"huge-{table.strip('[]')}.{key}={value}", table, key, value, False))
            for name, value in WRONG_TYPES.items():
                if name in RIGHT[kind] or (key == "params" and name in ("table", "empty")) \
                        or (key == "clipping_range" and name == "array"):  # [1, 2]: a valid (near, far)
                    continue
                cases.append((f"type-{table.strip('[]')}.{key}={name}", table, key, value, True))
    for key, raw in MATERIAL_VALUES.items():
        kind = _kind(raw)
        for value in HUGE.get(kind, []):
            cases.append((f"huge-material.{key}={value}", "material", key, value, False))
        for name, value in WRONG_TYPES.items():
            if name not in RIGHT[kind]:
                cases.append((f"type-material.{key}={name}", "material", key, value, True))
    for key, raw in COLOR_VALUES.items():
        kind = _kind(raw)
        for value in HUGE.get(kind, []):
            cases.append((f"huge-colour.{key}={value}", "colour", key, value, False))
        for name, value in WRONG_TYPES.items():
            if name not in RIGHT[kind] and not (key == "clim" and name == "array"):  # [1, 2]: a valid clim
                cases.append((f"type-colour.{key}={name}", "colour", key, value, True))
    return cases


KEYED_CASES = _keyed_cases()


def _keyed_document(table, key, value) -> str:
    values = {t: dict(v) for t, v in BASE_VALUES.items()}
    if table == "material":
        material = dict(MATERIAL_VALUES, **{key: value})
        values["[[object]]"]["material"] = "{ " + ", ".join(f"{k} = {v}" for k, v in material.items()) + " }"
    elif table == "colour":
        values["[[object]]"] = colour_object(**{key: value})
    else:
        values[table][key] = value
    return corpus_toml(values)


def colour_object(**changes) -> dict:
    """The base [[object]] on data.vtp (mesh files take no params) with every colour key but color_data."""
    table = {k: v for k, v in BASE_VALUES["[[object]]"].items() if k != "params"}
    return {**table, "mesh": '"data.vtp"', **COLOR_BASE, **changes}


def run_cli(tmp_path, capsys, text: bytes | str, extra=()):
    scene = tmp_path / "scene.toml"
    scene.write_bytes(text.encode() if isinstance(text, str) else text)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_SECONDS)
    try:
        rc = main(["render", str(scene), "--size", SIZE, "-o", str(out_dir / "o.npy"), *extra])
    except SystemExit as stop:
        rc = stop.code
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    captured = capsys.readouterr()
    err_lines = captured.err.strip().splitlines()
    return rc, err_lines, check_outcome(rc, err_lines, captured.out if rc != 0 else "", out_dir, str(scene))


def test_the_corpus_base_renders(tmp_path, capsys):
    rc, err, outcome = run_cli(tmp_path, capsys, corpus_toml(BASE_VALUES))
    assert outcome == "rendered", err


def test_the_colour_base_renders(tmp_path, capsys):
    write_data_mesh(tmp_path)
    rc, err, outcome = run_cli(tmp_path, capsys, corpus_toml({**BASE_VALUES, "[[object]]": colour_object()}))
    assert outcome == "rendered", err


@pytest.mark.parametrize("case, table, key, value, wrong_type", KEYED_CASES, ids=[c[0] for c in KEYED_CASES])
def test_every_key_huge_or_of_the_wrong_type(tmp_path, capsys, case, table, key, value, wrong_type):
    """A wrong type in any key: refused, exit 2, one line naming the key, nothing written.  A huge
    number: a finite image or the same clean refusal (1e308 is a valid spot exponent)."""
    if table == "colour":
        write_data_mesh(tmp_path)
    rc, err, outcome = run_cli(tmp_path, capsys, _keyed_document(table, key, value))
    if wrong_type:
        assert outcome == "refused", f"{case}: a wrong type was accepted"
    if outcome == "refused" and (wrong_type or value not in ("inf", "nan")):
        assert key in err[0] or table in err[0] or "scene.toml" in err[0], f"{case}: {err[0]}"
    if wrong_type:
        assert key in err[0], f"{case}: the message does not name {key!r}: {err[0]}"


def _deep_table(depth):
    return "{ a = " * depth + "1" + " }" * depth


def _deep_array(depth):
    return "[" * depth + "1.0" + "]" * depth


DEEP_CASES = [(f"{t.strip('[]')}.{k}-{kind}{d}", t, k, (_deep_table if kind == "table" else _deep_array)(d))
              for t, k in [("[camera]", "position"), ("[[light]]", "color"), ("[[object]]", "params"),
                           ("[[object]]", "material"), ("[shading]", "samples"), ("[render]", "background")]
              for kind in ("table", "array") for d in (3, 200, 3000)]


@pytest.mark.parametrize("case, table, key, value", DEEP_CASES, ids=[c[0] for c in DEEP_CASES])
def test_deep_nesting_in_every_kind_of_key(tmp_path, capsys, case, table, key, value):
    values = {t: dict(v) for t, v in BASE_VALUES.items()}
    values[table][key] = value
    rc, err, outcome = run_cli(tmp_path, capsys, corpus_toml(values))
    assert outcome == "refused", case
    assert "scene.toml" in err[0], err[0]


def test_deep_dotted_table_headers(tmp_path, capsys):
    """[object.params.a.a.a...]: thousands of header levels, one line."""
    text = corpus_toml(BASE_VALUES) + "\n[shading." + ".".join(["a"] * 3000) + "]\nx = 1\n"
    rc, err, outcome = run_cli(tmp_path, capsys, text)
    assert outcome == "refused" and "scene.toml" in err[0], err


BOM = "\ufeff".encode()
BOM_CASES = {
    "utf8-bom": (BOM + corpus_toml(BASE_VALUES).encode(), "rendered"),
    "two-boms": (BOM + BOM + corpus_toml(BASE_VALUES).encode(), "refused"),
    "bom-mid-file": (corpus_toml(BASE_VALUES).replace("[camera]", "\ufeff[camera]").encode(), "refused"),
    "bom-in-a-key": (corpus_toml(BASE_VALUES).replace("view_angle", "view\ufeff_angle").encode(), "refused"),
    "utf16-le-bom": (b"\xff\xfe" + corpus_toml(BASE_VALUES).encode("utf-16-le"), "refused"),
    "utf16-be-bom": (b"\xfe\xff" + corpus_toml(BASE_VALUES).encode("utf-16-be"), "refused"),
    "utf32-bom": (b"\xff\xfe\x00\x00" + corpus_toml(BASE_VALUES).encode("utf-32-le"), "refused"),
    "bom-only": (BOM, "refused"),
}


@pytest.mark.parametrize("case", sorted(BOM_CASES))
def test_byte_order_marks(tmp_path, capsys, case):
    text, expected = BOM_CASES[case]
    rc, err, outcome = run_cli(tmp_path, capsys, text)
    assert outcome == expected, (case, err)


def _with(table, key, value):
    values = {t: dict(v) for t, v in BASE_VALUES.items()}
    values[table][key] = value
    return corpus_toml(values)


NUL_CASES = {
    "mesh-path-escaped": (_with("[[object]]", "mesh", '"m\\u0000.obj"') , "mesh"),
    "mesh-path-dir-escaped": (_with("[[object]]", "mesh", '"sub\\u0000/m.obj"'), "mesh"),
    "generator-escaped": (_with("[[object]]", "mesh", '"uv_sphere\\u0000"'), "mesh"),
    "choice-escaped": (_with("[shading]", "mode", '"phong\\u0000"'), "mode"),
    "light-type-escaped": (_with("[[light]]", "type", '"point\\u0000"'), "type"),
    "param-key-escaped": (_with("[[object]]", "params", '{ "rad\\u0000ius" = 0.8 }'), "parameter"),
    "raw-nul-in-string": (_with("[[object]]", "name", '"ba\x00ll"'), "scene.toml"),
    "raw-nul-in-key": (_with("[camera]", "view_angle", "35.0").replace("view_angle", "view\x00angle"), "scene.toml"),
    "raw-nul-at-start": ("\x00" + corpus_toml(BASE_VALUES), "scene.toml"),
}


@pytest.mark.parametrize("case", sorted(NUL_CASES))
def test_nul_bytes_in_names(tmp_path, capsys, case):
    text, needle = NUL_CASES[case]
    rc, err, outcome = run_cli(tmp_path, capsys, text)
    assert outcome == "refused", case
    assert needle in err[0], err[0]


def test_a_nul_byte_in_an_object_name_is_only_a_label(tmp_path, capsys):
    """name is a label, never a path: "\\u0000" in it renders (and is not an error)."""
    rc, err, outcome = run_cli(tmp_path, capsys, _with("[[object]]", "name", '"ba\\u0000ll"'))
    assert outcome == "rendered", err


@pytest.mark.parametrize("path", ["o\x00.npy", "out/\x00/o.npy"])
def test_a_nul_byte_in_the_output_path(tmp_path, capsys, path):
    scene = tmp_path / "scene.toml"
    scene.write_text(corpus_toml(BASE_VALUES))
    try:
        rc = main(["render", str(scene), "--size", SIZE, "-o", str(tmp_path / path)])
    except SystemExit as stop:
        rc = stop.code
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "NUL" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]
