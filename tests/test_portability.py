"""Every OpenCL device renders the same images (issue 8: device portability).

A few scenes (datasets/hardcases: a sphere and a torus with a point light, a
plane crossing the near plane, specular exponents 0 to 1e4), every render
variant, float32 (and float64 for one scene) on every device found, compared
with the default device within 1e-5 relative; then the same variants, both
precisions, in a process started with POCL_DEVICES=basic (PoCL's
single-threaded device, of every PoCL platform present), compared with this
process's default device.  The basic devices render the scenes whose
specialised programs (clrender/effects.py) are the unit scene's, so every
variant's program runs there in both precisions; the exponents scene's own
builds (its exponents 0 to 1e4 take pow from the buffer) run on every pthread
device above, and basic differs from pthread in how work-groups run, not in
the work-items' arithmetic.

docs/design.md measured the spreads: float32 within about 1e-5 relative across
devices and flags (Oclgrind vs PoCL 1.2e-7, fast-relaxed-math 5e-6).
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve()
HARDCASES = HERE.parent.parent / "datasets" / "hardcases"
SCENES = ("unit", "near_plane", "exponents")
VARIANTS = (
    ("flat", {"mode": "flat"}),
    ("gouraud", {"mode": "gouraud"}),
    ("phong", {"mode": "phong"}),
    ("quadratic", {"mode": "quadratic"}),
    ("supersample", {"mode": "supersample", "samples": 4}),
    ("toksvig", {"mode": "toksvig", "samples": 4}),
    ("footprint-extend", {"mode": "footprint", "samples": 4, "field": "extend"}),
    ("footprint-hybrid", {"mode": "footprint", "samples": 4, "field": "hybrid"}),
    ("footprint-enlarged", {"mode": "footprint", "samples": 4, "field": "enlarged"}),
    ("footprint-sides", {"mode": "footprint", "samples": 4, "barycentric": "sides", "normals": "linear"}),
    ("footprint-ellipse-clip", {"mode": "footprint", "samples": 4, "footprint": "ellipse", "edges": "clip"}),
)
FLOAT64_SCENE = "unit"
RELATIVE = 1e-5


# the scenes of the POCL_DEVICES=basic process: near_plane shares every program with unit (the same
# light types, one integer exponent 40), exponents would build 11 more (~3 s each on a basic device)
BASIC_SCENES = ("unit", "near_plane")


def runs(scenes=SCENES):
    """(key, scene name, options) of everything each device renders."""
    out = [(f"{s}/{v}", s, o) for s in scenes for v, o in VARIANTS]
    out += [(f"{FLOAT64_SCENE}/{v}/float64", FLOAT64_SCENE, {**o, "precision": "float64"}) for v, o in VARIANTS]
    return out


def render_all(device, scenes=SCENES) -> dict:
    """key -> image (float64 for the float64 runs) on one device."""
    from clrender.render import get_renderer
    from clrender.scene import Scene

    renderer = get_renderer(device)
    loaded = {name: Scene.from_file(HARDCASES / f"{name}.toml") for name in scenes}
    images = {}
    for key, name, opts in runs(scenes):
        res = renderer.render(loaded[name], **opts)
        images[key] = res.rgb_native if res.rgb_native is not None else res.rgb
    return images


def assert_agree(got: dict, want: dict, what: str) -> None:
    from conftest import assert_finite

    assert got.keys() == want.keys()
    for key in want:
        a, b = np.asarray(got[key], np.float64), np.asarray(want[key], np.float64)
        assert_finite(a, f"{what} {key}")
        rel = np.abs(a - b) / np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-2)
        assert rel.max() <= RELATIVE, f"{what} {key}: relative difference {rel.max():.3g} > {RELATIVE:g}"


ORACLE_TOLERANCE = 1e-4
"""Kernel float64 against clrender/oracle/'s float64 (tests/test_footprint.py holds the same bound)."""


def assert_matches_oracle(images: dict) -> None:
    """Each float64 run of the default device equals the independent float64 oracle."""
    from clrender import oracle
    from clrender.prepare import needs_subdivision
    from clrender.scene import Scene

    scene = Scene.from_file(HARDCASES / f"{FLOAT64_SCENE}.toml")
    for key, name, opts in runs():
        if not key.endswith("/float64") or opts["mode"] == "toksvig":  # the oracle has no toksvig
            continue
        full = scene.shading.with_(**opts)
        if full.mode in ("flat", "gouraud", "phong", "quadratic") and "samples" not in opts:
            full = full.with_(samples=1)
        if needs_subdivision(full):  # the oracle renders the meshes as given (test_footprint.py
            continue                 # checks the subdividing fields against it on the subdivided mesh)
        want = oracle.render_reference(scene, full)
        mask = want["face"] >= 0
        assert mask.sum() > 50, f"{key}: too few covered pixels"
        err = np.abs(np.asarray(images[key], np.float64) - want["rgb"]).max(axis=2)[mask]
        # a ray on a face boundary may land on the neighbouring face in one of the two: a few pixels
        share = (err < ORACLE_TOLERANCE).mean()
        assert share >= 0.95, f"{key}: only {share:.2%} of covered pixels within {ORACLE_TOLERANCE:g} of the oracle"


_reference: dict = {}


def default_images() -> dict:
    from clrender.devices import default_device_index

    if not _reference:
        _reference.update(render_all(default_device_index()))
    return _reference


@pytest.fixture
def device_images(device_index):
    return render_all(device_index)


def test_every_device_agrees_with_the_default(device_index, device_images):
    from clrender.devices import default_device_index, list_devices

    if device_index == default_device_index():  # the default itself: against the float64 oracle
        assert len(device_images) == len(runs())
        assert_matches_oracle(device_images)
        return
    assert_agree(device_images, default_images(), f"device {device_index} ({list_devices()[device_index].label})")


def test_pocl_basic_devices_agree(tmp_path):
    """POCL_DEVICES=basic in a fresh process: every PoCL platform's single-threaded device."""
    from conftest import DEVICES, NO_DEVICE

    if not DEVICES:
        pytest.skip(NO_DEVICE)
    env = {k: v for k, v in os.environ.items() if k != "CLRENDER_DEVICE"}
    env["POCL_DEVICES"] = "basic"
    proc = subprocess.run([sys.executable, str(HERE), str(tmp_path)], capture_output=True, text=True, env=env,
                          timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    files = sorted(tmp_path.glob("device-*.npz"))
    names = (tmp_path / "devices.txt").read_text().splitlines()
    if not any("basic" in n for n in names):
        pytest.skip(f"no PoCL 'basic' device appeared with POCL_DEVICES=basic: {names}")
    assert len(files) == len(names)
    want = {key: image for key, image in default_images().items()
            if key in {k for k, _, _ in runs(BASIC_SCENES)}}
    assert len(want) == len(runs(BASIC_SCENES))
    for f, name in zip(files, names):
        with np.load(f) as data:
            got = {k.replace("|", "/"): data[k] for k in data.files}
        assert_agree(got, want, f"POCL_DEVICES=basic {name}")


def _child(out_dir: str) -> None:
    """Render BASIC_SCENES' runs on every device of this process (started with POCL_DEVICES=basic)."""
    from clrender.devices import usable_devices

    out = Path(out_dir)
    names = []
    for info in usable_devices():  # test_cli.py: those that cannot build kernels
        images = render_all(info.index, BASIC_SCENES)
        np.savez(out / f"device-{info.index:02d}.npz", **{k.replace("/", "|"): v for k, v in images.items()})
        names.append(info.label)
    (out / "devices.txt").write_text("\n".join(names) + "\n")


if __name__ == "__main__":
    sys.path.insert(0, str(HERE.parent))
    _child(sys.argv[1])
