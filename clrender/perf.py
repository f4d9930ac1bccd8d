"""Raster and shading benchmark: ``python -m clrender.perf`` (a benchmark, not a test).

A 100,000-triangle sphere at 512x512 and 1024x1024, ``phong`` (one sample per
pixel) and ``footprint`` x16, on every OpenCL device side by side.  Each figure
is the median of ``--repeat`` frames after one warm-up frame (the warm-up builds
the programs and uploads the mesh; the measured frames only move nothing and
re-render, as an interactive view does).  Stage times are the OpenCL profiling
events' device times:

* raster setup: vertex transform, triangle setup, tile scatter (the host's
  prefix sum and stable sort by tile between them are in ``total`` only);
* raster: the per-tile visibility kernel;
* shade: the shading kernel; Msamples/s = pixels x samples / shade time.

Examples
--------
    python -m clrender.perf
    python -m clrender.perf --sizes 256 --repeat 3 --device 0
"""
from __future__ import annotations

import argparse
import re
import statistics
import sys
import time

from .devices import list_devices
from .errors import ClrenderError
from .meshes import uv_sphere
from .scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

CASES = (("phong", 1), ("footprint", 16))
STAGES = ("raster_setup_ms", "raster_ms", "shade_ms", "msamples_per_s")


def benchmark_scene(segments: int = 250, rings: int = 201) -> Scene:
    """A sphere of 2 * segments * (rings - 1) triangles (100,000 by default) filling most of the view."""
    mesh = uv_sphere(1.0, segments, rings)
    cam = Camera(position=(0.0, -3.2, 1.2), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=40.0)
    lights = [Light("directional", direction=(-0.5, 0.8, -0.6)), Light("headlight", intensity=0.3)]
    return Scene(objects=[SceneObject(mesh, Material((0.9, 0.55, 0.25), 0.2, 0.7, 0.5, 40.0))],
                 lights=lights, camera=cam)


def pocl_version(info) -> str:
    """'PoCL 3.1+debian (LLVM 15.0.6)' from the platform version string."""
    m = re.search(r"PoCL (\S+)", info.platform_version)
    llvm = re.search(r"LLVM [\d.]+", info.platform_version)
    if not m:
        return info.platform_version
    return f"PoCL {m.group(1)}" + (f" ({llvm.group(0)})" if llvm else "")


def measure(renderer, scene: Scene, mode: str, samples: int, repeat: int) -> dict:
    """Median stage times of ``repeat`` frames after one warm-up frame."""
    kw = {"samples": samples} if mode not in ("phong", "gouraud", "flat", "quadratic") else {}
    renderer.render(scene, mode=mode, **kw)
    runs = [renderer.render(scene, mode=mode, **kw).timings for _ in range(repeat)]
    return {k: statistics.median(r[k] for r in runs) for k in STAGES + ("total_ms",)}


def run_benchmark(device_indices, sizes, repeat: int, scene: Scene, out=sys.stdout) -> dict:
    """Measure every (size, case) on every device; print the table; return {(dev, W, mode): medians}."""
    from .render import Renderer

    infos = list_devices()
    n_tri = scene.objects[0].mesh.n_faces
    print(f"clrender raster/shading benchmark: uv_sphere, {n_tri} triangles, "
          f"median of {repeat} frames after 1 warm-up (device times from OpenCL events)", file=out)
    for i in device_indices:
        d = infos[i]
        print(f"  dev{i}: {d.name} | {pocl_version(d)} | {d.compute_units} compute units", file=out)
    results: dict = {}
    for i in device_indices:
        renderer = Renderer(i)
        for W in sizes:
            sc = scene.with_size(W, W)
            for mode, samples in CASES:
                t0 = time.perf_counter()
                results[(i, W, mode)] = measure(renderer, sc, mode, samples, repeat)
                print(f"  ... dev{i} {W}x{W} {mode} x{samples}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    head = f"{'size':>9}  {'mode':<13}" + "".join(
        f" | dev{i}: {'setup':>6} {'raster':>7} {'shade':>7} {'Msamples/s':>10} {'total':>7}" for i in device_indices)
    print(head, file=out)
    print("-" * len(head), file=out)
    for W in sizes:
        for mode, samples in CASES:
            row = f"{f'{W}x{W}':>9}  {f'{mode} x{samples}':<13}"
            for i in device_indices:
                r = results[(i, W, mode)]
                row += (f" |       {r['raster_setup_ms']:6.1f} {r['raster_ms']:7.1f} {r['shade_ms']:7.1f}"
                        f" {r['msamples_per_s']:10.1f} {r['total_ms']:7.1f}")
            print(row, file=out)
    print("(ms per frame; setup = transform + triangle setup + tile scatter, device time; "
          "total = the host's wall time for the frame, readback included)", file=out)
    return results


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m clrender.perf", description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="512,1024", help="image sides, comma separated (default 512,1024)")
    p.add_argument("--repeat", type=int, default=5, help="measured frames per case (default 5)")
    p.add_argument("--device", action="append", default=None,
                   help="device index or name substring (repeatable; default: every device)")
    p.add_argument("--segments", type=int, default=250, help="sphere segments (triangles = 2 s (r - 1))")
    p.add_argument("--rings", type=int, default=201)
    args = p.parse_args(argv)
    try:
        from .devices import select_device_index

        sizes = [int(s) for s in args.sizes.split(",") if s.strip()]
        if not sizes or min(sizes) < 1 or args.repeat < 1:
            raise ClrenderError("--sizes and --repeat must be positive")
        devices = ([select_device_index(d) for d in args.device] if args.device
                   else [d.index for d in list_devices()])
        if not devices:
            from .devices import NO_DEVICE_HINT

            raise ClrenderError(NO_DEVICE_HINT)
        run_benchmark(devices, sizes, args.repeat, benchmark_scene(args.segments, args.rings))
    except ValueError:
        print(f"clrender.perf: error: --sizes {args.sizes!r}: expected integers like 512,1024", file=sys.stderr)
        return 2
    except ClrenderError as err:
        print(f"clrender.perf: error: {err}", file=sys.stderr)
        return err.exit_code
    return 0


if __name__ == "__main__":
    sys.exit(main())
