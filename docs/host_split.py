"""Where the host part of a frame goes, function by function, for docs/profile.md.

Wraps the renderer's host steps (validation, the range check, the effect set, the packed lights
and materials, the camera, the finiteness check, the shading's uploads) with a timer, renders the
plotter's scene (bench --perf's 100k-triangle sphere, its light kit, 1024x1024) 21 times after 3
warm-up frames on device 0, and prints each step's median ms per frame, largest first.  The
``_raster`` and ``_shade`` rows hold the kernels' waits too (the pair count's readback, the image's).

    python docs/host_split.py [phong|footprint]
"""
from __future__ import annotations

import importlib
import statistics
import sys
import time

import clrender.shade as shade_module
from clrender.bench.perf import FRAME_OPTIONS, PHONG_OPTIONS, sphere_mesh, vtk_plotter
from clrender.plotter.convert import from_plotter

render_module = importlib.import_module("clrender.render")  # the module, not clrender.render()
FRAMES = 21
STEPS = {render_module: ["validate", "check_value_range", "derive_effects", "ray_camera", "pack_lights",
                         "pack_materials", "check_finite", "sample_offsets"],
         render_module.Renderer: ["_fingerprints", "prepare", "_frame", "_raster", "_shade"],
         shade_module.Shader: ["stage", "_read_output"]}


def timed(owner, name: str, acc: dict) -> None:
    """owner.name replaced by a wrapper that adds each call's ms to acc[name]."""
    f = getattr(owner, name)

    def wrapper(*a, **k):
        t = time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            acc.setdefault(name, []).append((time.perf_counter() - t) * 1e3)
    setattr(owner, name, wrapper)


def main(mode: str = "phong") -> None:
    acc: dict = {}
    for owner, names in STEPS.items():
        for name in names:
            timed(owner, name, acc)
    plotter = vtk_plotter(sphere_mesh(100_000), 1024)
    plotter.render()
    scene = from_plotter(plotter)
    plotter.close()
    options = PHONG_OPTIONS if mode == "phong" else FRAME_OPTIONS
    r = render_module.get_renderer(0)
    for _ in range(3):
        r.render(scene, **options)
    acc.clear()
    walls = []
    for _ in range(FRAMES):
        t = time.perf_counter()
        r.render(scene, **options)
        walls.append((time.perf_counter() - t) * 1e3)
    print(f"{mode}: wall {statistics.median(walls):.2f} ms, medians of {FRAMES} frames")
    for name, ms in sorted(acc.items(), key=lambda kv: -statistics.median(kv[1])):
        print(f"  {name:20s} {sum(ms) / FRAMES:7.3f} ms a frame ({len(ms) // FRAMES} calls)")


if __name__ == "__main__":
    main(*sys.argv[1:2])
