"""clrender's frame against VTK's for everyday PyVista plotters, in one process, interleaved rounds.

For docs/profile.md.  bench --perf's 100k-triangle sphere at 1024x1024 with the plotter's light
kit, in three materials: bench --perf's own (specular 0.5, n = 32: issue 17's frame), PyVista's
add_mesh defaults (specular 0, the theme's colour) and those defaults colour-mapped by a point
scalar (colour from data).  Per plotter: VTK's render plus screenshot (MSAA off, Mesa llvmpipe),
clrender footprint x16 and phong x1 of ``from_plotter``'s scene, all on the one shared renderer
of device 0 as a script would use it.  Medians of ``--rounds``.

    python docs/plotters.py --rounds 7
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path


def timed(job):
    """job as a call that returns its wall ms."""
    def run():
        t0 = time.perf_counter()
        job()
        return (time.perf_counter() - t0) * 1e3
    return run


def vtk_frame(pl):
    pl.render()
    return pl.screenshot(return_img=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--device", type=int, default=0)
    args = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from ab import alternating_rounds, matte_plotter, scalars_plotter

    from clrender.bench.perf import sphere_mesh, vtk_plotter
    from clrender.plotter.convert import from_plotter
    from clrender.render import get_renderer

    renderer = get_renderer(args.device)
    mesh = sphere_mesh(100_000)
    jobs, plotters = {}, []
    for name, make in (("bench --perf's material", vtk_plotter), ("PyVista's add_mesh defaults", matte_plotter),
                       ("the defaults, colour-mapped", scalars_plotter)):
        pl = make(mesh, 1024)
        pl.render()
        scene = from_plotter(pl)
        plotters.append(pl)
        jobs[(name, "VTK")] = lambda pl=pl: vtk_frame(pl)
        jobs[(name, "clrender footprint x16")] = lambda s=scene: renderer.render(s, mode="footprint", samples=16)
        jobs[(name, "clrender phong x1")] = lambda s=scene: renderer.render(s, mode="phong")
    wall = alternating_rounds({key: timed(job) for key, job in jobs.items()}, args.rounds)
    keys = list(jobs)
    print("| plotter | renderer | frame ms | against VTK |\n|---|---|---|---|")
    for key in keys:
        ms, vtk = statistics.median(wall[key]), statistics.median(wall[(key[0], "VTK")])
        print(f"| {key[0]} | {key[1]} | {ms:.1f} | {ms / vtk:.2f}x |")
    for pl in plotters:
        pl.close()


if __name__ == "__main__":
    main()
