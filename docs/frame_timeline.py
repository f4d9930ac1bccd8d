"""Where the host part of a frame goes: the kernels' OpenCL events against the host clock.

For docs/profile.md.  Renders the bench sphere (100k triangles, one light, 1024x1024) as phong x1
on device 0, or with ``--kit`` bench --perf's whole-frame target: footprint x16 of the PyVista
plotter's scene with its light kit (Scene.from_plotter), and prints, per frame, the wall time, the host time before the first kernel starts ("pre"), after
the last one ends ("post"), the kernels' busy time and the idle gaps between consecutive kernels
(transform, set-up, count, totals, scan, offsets, scatter, tiles, shade).  PoCL's event clock is
mapped onto time.monotonic_ns by a marker's queued stamp (median of 9).

    python docs/frame_timeline.py [frames] [--kit]
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np
import pyopencl as cl

import clrender.shade as shade_module
from clrender.bench.perf import FRAME_OPTIONS, PHONG_OPTIONS, sphere_mesh, sphere_scene, vtk_plotter
from clrender.plotter.convert import from_plotter
from clrender.raster import Rasterizer
from clrender.render import get_renderer


def main(frames: int = 15, kit: bool = False) -> None:
    if kit:
        plotter = vtk_plotter(sphere_mesh(100_000), 1024)
        plotter.render()
        scene, options = from_plotter(plotter), FRAME_OPTIONS
        plotter.close()
    else:
        scene, options = sphere_scene(sphere_mesh(100_000), 1024), PHONG_OPTIONS
    r = get_renderer(0)
    events = []
    visibility, read_output = Rasterizer.visibility, shade_module.Shader._read_output

    def traced_visibility(self, *a, **k):
        out = visibility(self, *a, **k)
        if "events" in out[2]:
            events.extend(out[2]["events"][0] + out[2]["events"][1])
        return out

    def traced_read(self, out, rgb, wait_for=None):
        events.extend(wait_for or [])
        return read_output(self, out, rgb, wait_for)

    Rasterizer.visibility, shade_module.Shader._read_output = traced_visibility, traced_read
    for _ in range(3):
        r.render(scene, **options)
    offsets = []
    for _ in range(9):
        h0 = time.monotonic_ns()
        marker = cl.enqueue_marker(r.queue)
        h1 = time.monotonic_ns()
        marker.wait()
        offsets.append(marker.profile.queued - (h0 + h1) // 2)
    off = float(np.median(offsets))
    rows = []
    for _ in range(frames):
        events.clear()
        t0 = time.monotonic_ns()
        r.render(scene, **options)
        t1 = time.monotonic_ns()
        spans = [(e.profile.start - off, e.profile.end - off) for e in events]
        gaps = [(spans[i + 1][0] - spans[i][1]) / 1e6 for i in range(len(spans) - 1)]
        rows.append([(t1 - t0) / 1e6, (spans[0][0] - t0) / 1e6, (t1 - spans[-1][1]) / 1e6,
                     sum(e - s for s, e in spans) / 1e6, sum(gaps)] + gaps)
        print("wall %.1f  pre %.2f  post %.2f  kernels %.1f  gaps %.2f: %s" % (
            *rows[-1][:5], " ".join(f"{g:.2f}" for g in gaps)))
    med = np.median(np.array(rows), axis=0)
    print("median: wall %.1f  pre %.2f  post %.2f  kernels %.1f  gaps %.2f; load %s"
          % (*med[:5], np.round(os.getloadavg(), 2)))


if __name__ == "__main__":
    numbers = [a for a in sys.argv[1:] if a != "--kit"]
    main(int(numbers[0]) if numbers else 15, "--kit" in sys.argv[1:])
