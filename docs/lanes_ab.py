"""8 against 16 (or other) SIMD lanes per work-item, in one process, interleaved rounds, medians (docs/profile.md).

clrender/devices.py picks 512-bit lanes (16 floats) only where they measured faster than 256-bit
ones (8 floats); this script is that measurement.  For each device and shading mode it renders bench
--perf's scene (the 100k-triangle sphere, one directional light, 1024x1024) with ``lanes=8`` and
``lanes=16`` in rotation and prints the shading kernel's and the whole frame's medians; ``vis``
times the raster pass (set-up and tiles) at both widths.

    python docs/lanes_ab.py --rounds 7 --devices 0,1 --jobs phong,footprint,supersample,vis
    python docs/lanes_ab.py --kit --jobs phong,footprint   # the PyVista plotter's scene, its light kit
    python docs/lanes_ab.py --devices 0 --widths 1,4,8,16 --jobs phong,footprint,supersample
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

WIDTHS = (8, 16)


def frame_job(renderer, scene, opts, lanes):
    def run():
        t0 = time.perf_counter()
        res = renderer.render(scene, lanes=lanes, **opts)
        return {"shade_ms": res.timings["shade_ms"], "wall_ms": (time.perf_counter() - t0) * 1e3}
    return run


def vis_job(renderer, scene, lanes):
    from clrender.bench.perf import _visibility_job

    run, _ = _visibility_job(renderer, scene)

    def timed():
        renderer.rasterizer.lanes = lanes  # the raster kernels are built per width (RVW)
        return run()
    return timed


def kit_scene(mesh, size):
    from clrender.bench.perf import vtk_plotter
    from clrender.plotter.convert import from_plotter

    plotter = vtk_plotter(mesh, size)
    plotter.render()
    scene = from_plotter(plotter)
    plotter.close()
    return scene


def main() -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from ab import alternating_rounds

    from clrender.bench.perf import FRAME_OPTIONS, PHONG_OPTIONS, SUPERSAMPLE_OPTIONS, sphere_mesh, sphere_scene
    from clrender.render import get_renderer

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--devices", default="0,1")
    ap.add_argument("--jobs", default="phong,footprint,supersample,vis")
    ap.add_argument("--kit", action="store_true", help="the plotter's scene with its light kit (5 lights, VTK's lighting)")
    ap.add_argument("--widths", default=",".join(map(str, WIDTHS)), help="lanes per work-item to compare")
    args = ap.parse_args()
    modes = {"phong": PHONG_OPTIONS, "footprint": FRAME_OPTIONS, "supersample": SUPERSAMPLE_OPTIONS,
             "neighbours": {**FRAME_OPTIONS, "edges": "neighbours"}}
    scene = kit_scene(sphere_mesh(100_000), 1024) if args.kit else sphere_scene(sphere_mesh(100_000), 1024)
    jobs = {}
    for dev in (int(d) for d in args.devices.split(",")):
        renderer = get_renderer(dev)
        for name in args.jobs.split(","):
            for lanes in (int(w) for w in args.widths.split(",")):
                jobs[(dev, name, lanes)] = (vis_job(renderer, scene, lanes) if name == "vis"
                                            else frame_job(renderer, scene, modes[name], lanes))
    figures = alternating_rounds(jobs, args.rounds)
    keys = list(jobs)
    print("| device | job | lanes | medians, ms |\n|---|---|---|---|")
    for key in keys:
        dev, name, lanes = key
        cells = [f"{k} {statistics.median(f[k] for f in figures[key]):.2f}" for k in figures[key][0]]
        print(f"| {dev} | {name} | {lanes} | " + ", ".join(cells) + " |")


if __name__ == "__main__":
    main()
