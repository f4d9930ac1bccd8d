"""Two or more builds of clrender in interleaved rounds (lockstep A/B), for docs/profile.md.

Each build runs in its own process (a git revision exported to a temporary folder, or the
installed package); a round asks every process for one frame of each job in turn, the order
reversed every other round, so load from elsewhere on this shared machine falls on all builds
alike.  Prints the medians per job and build: wall ms of ``Renderer.render`` (or of the
visibility pass alone), its host part (wall minus every kernel's device time), raster set-up
and tile kernel ms, shading ms, and the process's CPU ms (every PoCL thread).

    python docs/ab.py --rounds 11 --jobs phong,footprint,supersample,vis base=760e4f3 new=HEAD
    python docs/ab.py base=760e4f3 new=installed     # the working tree's editable install
    python docs/ab.py --jobs footprint,neighbours base=main new=installed  # edges = "neighbours" (issue 15)

The scene is bench --perf's: the 100k-triangle sphere, one directional light, 1024x1024;
``--scene kit`` takes it from the PyVista plotter instead, with its light kit (5 lights, VTK's
lighting: the whole-frame comparison's scene); ``--scene matte`` the same plotter with PyVista's own
add_mesh material (specular 0), ``--scene scalars`` that material colour-mapped by a point scalar.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

JOBS = ("phong", "footprint", "supersample", "vis")  # also "neighbours": footprint x16, edges = "neighbours"


def alternating_rounds(jobs: dict, rounds: int) -> dict:
    """key -> the results of ``rounds`` calls of jobs[key](), after two warm-up calls each (the first
    builds), every other round in reverse order so that drift falls on all jobs alike."""
    for job in jobs.values():
        job()
        job()
    out, keys = {key: [] for key in jobs}, list(jobs)
    for r in range(rounds):
        for key in (keys if r % 2 == 0 else keys[::-1]):
            out[key].append(jobs[key]())
    return out


def _kit_plotter(poly, size: int, **add_mesh):
    """bench --perf's plotter (light kit, MSAA off, its camera) showing ``poly`` with PyVista's own
    material unless ``add_mesh`` says otherwise."""
    import pyvista as pv

    from clrender.bench.perf import CAMERA

    pl = pv.Plotter(off_screen=True, window_size=(size, size), lighting="light kit")
    pl.disable_anti_aliasing()
    pl.add_mesh(poly, smooth_shading=True, **add_mesh)
    pos, focal, up, angle = CAMERA
    pl.camera_position = [pos, focal, up]
    pl.camera.view_angle = angle
    return pl


def matte_plotter(mesh, size: int):
    """bench --perf's plotter with PyVista's own add_mesh material (specular 0, ambient 0, diffuse 1,
    the theme's colour)."""
    import pyvista as pv

    from clrender.plotter.convert import mesh_polydata

    # the theme's colour, named: the polydata's active array (its normals) would be colour-mapped
    return _kit_plotter(mesh_polydata(mesh), size, color=pv.global_theme.color)


def scalars_plotter(mesh, size: int):
    """bench --perf's plotter, the mesh colour-mapped by a point scalar (its z) in PyVista's
    default colour map, PyVista's own material otherwise: colour from data (COLOR_DATA)."""
    from clrender.plotter.convert import mesh_polydata

    poly = mesh_polydata(mesh)
    poly.point_data["height"] = poly.points[:, 2]
    return _kit_plotter(poly, size, scalars="height", show_scalar_bar=False)


def worker(jobs, device: int, size: int, n_tri: int, scene_name: str = "sphere") -> None:
    """Serve frames: one job name per stdin line, one JSON line of figures back."""
    import numpy as np

    from clrender.bench.perf import FRAME_OPTIONS, PHONG_OPTIONS, SUPERSAMPLE_OPTIONS, sphere_mesh, sphere_scene
    from clrender.camera import ray_camera
    from clrender.render import get_renderer
    from clrender.scene import ShadingOptions

    if scene_name in ("kit", "matte", "scalars"):
        from clrender.bench.perf import vtk_plotter
        from clrender.plotter.convert import from_plotter

        make = {"kit": vtk_plotter, "matte": matte_plotter, "scalars": scalars_plotter}[scene_name]
        plotter = make(sphere_mesh(n_tri), size)
        plotter.render()
        scene = from_plotter(plotter)
        plotter.close()
    else:
        scene = sphere_scene(sphere_mesh(n_tri), size)
    r = get_renderer(device)
    opts = {"phong": PHONG_OPTIONS, "footprint": FRAME_OPTIONS, "supersample": SUPERSAMPLE_OPTIONS,
            "neighbours": {**FRAME_OPTIONS, "edges": "neighbours"}}

    def job(name):
        if name == "vis":
            prepared = r.prepare(scene, ShadingOptions(mode="phong"))
            raycam = ray_camera(scene, size, size)
            t0 = time.perf_counter()
            _, _, t = r.rasterizer.visibility(prepared, raycam, size, size, np.array([[0.5, 0.5]], np.float32))
            r.queue.finish()
            return {"wall": (time.perf_counter() - t0) * 1e3, "setup": t["raster_setup_ms"],
                    "tiles": t["raster_ms"], "device": t["raster_setup_ms"] + t["raster_ms"]}
        t0 = time.perf_counter()
        res = r.render(scene, **opts[name])
        wall, t = (time.perf_counter() - t0) * 1e3, res.timings
        figures = {"wall": wall, "host": wall - t["raster_setup_ms"] - t["raster_ms"] - t["shade_ms"],
                   "setup": t["raster_setup_ms"], "tiles": t["raster_ms"], "shade": t["shade_ms"]}
        if "neighbour_pass_ms" in res.info:  # pass 1, pass 2a, pass 2b device ms; listed and hard pixels
            figures.update(zip(("pass1", "pass2a", "pass2b"), (res.info["neighbour_pass_ms"][0],
                                                                *res.info.get("neighbour_pass2_ms", (0.0, 0.0)))))
            figures["listed"] = res.info["neighbour_pixels"]
            figures["hard"] = res.info.get("neighbour_hard_pixels", 0)
        return figures

    for name in jobs:  # warm-up: builds, uploads, caches
        job(name)
        job(name)
    print("ready", flush=True)
    for line in sys.stdin:
        name = line.strip()
        if not name:
            break
        c0 = time.process_time()
        figures = job(name)
        figures["cpu"] = (time.process_time() - c0) * 1e3
        print(json.dumps(figures), flush=True)


def export(rev: str, into: Path) -> str:
    """A git revision of this checkout as an importable tree (its kernels inside the package)."""
    root = Path(__file__).resolve().parent.parent
    into.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(root), "archive", rev], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    subprocess.run(["cp", "-r", str(into / "kernels"), str(into / "clrender" / "kernels")], check=True)
    return str(into)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("builds", nargs="+", help="name=REV (a git revision) or name=installed")
    p.add_argument("--jobs", default=",".join(JOBS))
    p.add_argument("--rounds", type=int, default=11)
    p.add_argument("--device", type=int, default=0)
    p.add_argument("--size", type=int, default=1024)
    p.add_argument("--triangles", type=int, default=100_000)
    p.add_argument("--scene", choices=("sphere", "kit", "matte", "scalars"), default="sphere")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    jobs = a.jobs.split(",")
    if a.worker:
        return worker(jobs, a.device, a.size, a.triangles, a.scene)
    tmp = Path(tempfile.mkdtemp(prefix="clrender-ab-"))
    procs = {}
    for spec in a.builds:
        name, rev = spec.split("=", 1)
        env = dict(os.environ)
        if rev != "installed":
            env["PYTHONPATH"] = export(rev, tmp / name)
        procs[name] = subprocess.Popen(
            [sys.executable, __file__, "--worker", "--jobs", a.jobs, "--device", str(a.device), "--size",
             str(a.size), "--triangles", str(a.triangles), "--scene", a.scene, "x=installed"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env, cwd=tempfile.gettempdir())
    for proc in procs.values():
        assert proc.stdout.readline().strip() == "ready"
    load_before = os.getloadavg()
    res = {(n, j): {} for j in jobs for n in procs}
    for k in range(a.rounds):
        for j in jobs:
            for n in (list(procs) if k % 2 == 0 else list(procs)[::-1]):
                procs[n].stdin.write(j + "\n")
                procs[n].stdin.flush()
                for key, v in json.loads(procs[n].stdout.readline()).items():
                    res[(n, j)].setdefault(key, []).append(v)
    for proc in procs.values():
        proc.stdin.write("\n")
        proc.stdin.flush()
        proc.wait()
    print(f"device {a.device}, {a.scene}, {a.size}x{a.size}, {a.triangles} triangles, medians of {a.rounds} interleaved rounds; "
          f"load average before {load_before[0]:.2f}, after {os.getloadavg()[0]:.2f}")
    for (n, j), figs in res.items():
        print(f"{j:12s} {n:10s} " + "  ".join(f"{k} {statistics.median(v):7.2f}" for k, v in figs.items()))


if __name__ == "__main__":
    main()
