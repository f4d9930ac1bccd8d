"""The performance section of `clrender bench --perf` (a benchmark, not a test).

Every figure is one warm-up, then the median and the minimum of ``--runs`` >= 5 runs;
configurations compared with each other run in interleaved rounds, so load from elsewhere on
this shared machine falls on all of them alike:

* shading pass: footprint, 16 samples, quadratic normals, enlarged edges, one directional light
  and ambient, an integer exponent (n = 32, built in as repeated squaring), SIZE x SIZE, on every
  device given (default: the first two, Debian's PoCL and the wheel's): M samples/s from the
  kernel's profiling events;
* visibility pass (clrender/raster.py): device ms (all raster kernels) for 10k, 100k and 1M
  triangles at SIZE, and 256 .. 2048 px square at 100k;
* a whole frame, footprint x16, SIZE x SIZE, 100k triangles: the wall time of ``Renderer.render``
  (prepare lookup, both passes, transfers, the image in host memory) against VTK's own 1-sample
  Phong render of the same PyVista scene (off screen, ``plotter.screenshot`` included), same run;
* memory: device bytes held after a frame (clrender keeps and only grows its buffers: a camera
  move allocates and uploads nothing, tests/test_perf_invariants.py) and the peak of host
  allocations during one frame (tracemalloc, which sees numpy's buffers).

    clrender bench --perf --out DIR [--runs 9] [--perf-devices 0,1] [--size WxH]
"""
from __future__ import annotations

import os
import statistics
import time
from dataclasses import replace

import numpy as np

from clrender.devices import list_devices, pocl_and_llvm, select_device_index
from clrender.errors import OptionError
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions
from clrender.render import Renderer, get_renderer
from clrender import meshes
from clrender.plotter.convert import mesh_polydata, from_plotter
from clrender.camera import ray_camera
from clrender.bench.context import SectionReport, bench_command

MIN_RUNS = 5
FRAME_TRIANGLES = 100_000
VIS_TRIANGLES = (10_000, 100_000, 1_000_000)
VIS_SIZES = (256, 512, 1024, 2048)
QUICK = {"size": 128, "vis_triangles": (2_000, 10_000), "vis_sizes": (64, 128), "frame_triangles": 10_000}
FRAME_OPTIONS = {"mode": "footprint", "samples": 16, "normals": "quadratic", "edges": "enlarged"}
EXPONENT = 32.0


# ---------------------------------------------------------------------- scenes
def sphere_mesh(n_triangles: int):
    """A UV sphere with about ``n_triangles`` triangles (2 segments (rings - 1))."""

    segments = max(3, int(round((n_triangles / 2) ** 0.5 * 1.1)))
    rings = max(3, int(round(n_triangles / (2 * segments))) + 1)
    return meshes.uv_sphere(1.0, segments, rings)


CAMERA = ((3.0, 1.0, 1.5), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 40.0)  # position, focal point, up, view angle
LIGHT_DIRECTION = (-0.8, -0.5, -0.6)


def sphere_scene(mesh, size: int):
    """The clrender scene: one directional light, ambient, an integer exponent."""
    pos, focal, up, angle = CAMERA
    return Scene(objects=[SceneObject(mesh, Material(n=EXPONENT), "sphere")],
                 lights=[Light(direction=LIGHT_DIRECTION)], ambient=1.0,
                 camera=Camera(position=pos, focal_point=focal, view_up=up, view_angle=angle),
                 render=RenderSettings(size, size))


def vtk_plotter(mesh, size: int):
    """The same sphere in PyVista (off screen, no MSAA): one light, Phong, the same material."""
    import pyvista as pv


    m = Material(n=EXPONENT)
    pl = pv.Plotter(off_screen=True, window_size=(size, size), lighting="none")
    pl.disable_anti_aliasing()
    pl.add_mesh(mesh_polydata(mesh), smooth_shading=True, color=m.color, ambient=m.ka, diffuse=m.kd,
                specular=m.ks, specular_power=m.n)
    pos, focal, up, angle = CAMERA
    pl.add_light(pv.Light(position=tuple(-np.asarray(LIGHT_DIRECTION)), focal_point=(0.0, 0.0, 0.0),
                          light_type="scene light", positional=False))
    pl.camera_position = [pos, focal, up]
    pl.camera.view_angle = angle
    return pl


def gl_renderer() -> str:
    """The OpenGL renderer VTK draws with (Mesa llvmpipe here), from PyVista's GPU report."""
    import pyvista as pv

    try:
        info = pv.GPUInfo()
        return f"{info.renderer}, OpenGL {info.version}"
    except Exception as err:  # the report needs its own off-screen window
        return f"unknown ({type(err).__name__})"


# ---------------------------------------------------------------------- timing
def summary(values) -> dict:
    """Median and minimum of a list of ms (the list kept)."""
    return {"median": statistics.median(values), "min": min(values), "runs": [round(v, 3) for v in values]}


def interleaved(jobs: dict, runs: int, step=None) -> dict:
    """Round-robin: one warm-up round, then ``runs`` rounds; job() -> dict of ms figures."""
    out = {k: {} for k in jobs}
    for rnd in range(runs + 1):
        for key, job in jobs.items():
            figures = job()
            if step:
                step()
            if rnd:
                for name, v in figures.items():
                    out[key].setdefault(name, []).append(v)
    return {k: {name: summary(v) for name, v in figs.items()} for k, figs in out.items()}


def _device_label(index: int) -> dict:
    d = list_devices()[index]
    return {"index": index, "name": d.name, "pocl": pocl_and_llvm(d), "platform_version": d.platform_version,
            "driver": d.driver_version, "compute_units": d.compute_units}


# ---------------------------------------------------------------------- the figures
def shading_figures(devices, size: int, n_tri: int, runs: int, step=None) -> dict:
    """Footprint x16 shading pass, M samples/s per device (interleaved rounds)."""

    scene = sphere_scene(sphere_mesh(n_tri), size)

    def job(dev):
        def run():
            res = get_renderer(dev).render(scene, **FRAME_OPTIONS)
            t = res.timings
            return {"shade_ms": t["shade_ms"], "msamples_per_s": size * size * 16 / t["shade_ms"] / 1e3}
        return run

    res = interleaved({d: job(d) for d in devices}, runs, step)
    info = get_renderer(devices[0]).render(scene, **FRAME_OPTIONS).info
    return {"size": size, "triangles": int(info.get("triangles_in", 0)), "effects": info.get("effects"),
            "devices": {str(d): res[d] for d in devices}}


def _visibility_job(renderer, scene):
    W, H = scene.render.width, scene.render.height
    prepared = renderer.prepare(scene, ShadingOptions(mode="phong"))
    raycam = ray_camera(scene, W, H)
    centre = np.array([[0.5, 0.5]], np.float32)

    def run():
        t0 = time.perf_counter()
        _, _, t = renderer.rasterizer.visibility(prepared, raycam, W, H, centre)
        renderer.queue.finish()
        return {"device_ms": t["raster_setup_ms"] + t["raster_ms"], "setup_ms": t["raster_setup_ms"],
                "tiles_ms": t["raster_ms"], "wall_ms": (time.perf_counter() - t0) * 1e3}
    return run, prepared.n_triangles


def visibility_figures(device: int, size: int, tri_counts, sizes, runs: int, step=None) -> dict:
    """Visibility pass ms over triangle counts (at ``size``) and image sizes (at 100k or the middle count)."""

    renderer = get_renderer(device)
    base = FRAME_TRIANGLES if FRAME_TRIANGLES in tri_counts else tri_counts[len(tri_counts) // 2]
    configs = [(n, size) for n in tri_counts] + [(base, s) for s in sizes if s != size]
    rows = []
    meshes_by_n = {n: sphere_mesh(n) for n in sorted({n for n, _ in configs})}
    for n, s in configs:
        job, n_real = _visibility_job(renderer, sphere_scene(meshes_by_n[n], s))
        fig = interleaved({0: job}, runs, step)[0]
        rows.append({"triangles": n_real, "size": s, **fig})
    return {"device": device, "rows": rows}


def frame_figures(devices, size: int, n_tri: int, runs: int, vtk: bool = True, step=None) -> dict:
    """Whole frames, footprint x16, per device, against VTK's 1-sample Phong (interleaved rounds)."""

    mesh = sphere_mesh(n_tri)
    jobs, out = {}, {"size": size, "options": FRAME_OPTIONS}
    plotter = None
    if vtk:
        try:
            plotter = vtk_plotter(mesh, size)
            plotter.render()
        except Exception as err:  # no pyvista / no GL: the clrender figures still stand
            out["vtk_error"] = f"{type(err).__name__}: {err}"
            plotter = None
    if plotter is not None:
        scene = from_plotter(plotter)  # exactly the plotter's view, in VTK's lighting model
        out["vtk_renderer"] = gl_renderer()

        def vtk_frame():
            t0 = time.perf_counter()
            plotter.render()
            img = plotter.screenshot(return_img=True)
            assert img.shape[:2] == (size, size)
            return {"wall_ms": (time.perf_counter() - t0) * 1e3}
        jobs["vtk"] = vtk_frame
    else:
        scene = sphere_scene(mesh, size)
    out["scene"] = "the PyVista plotter's scene (Scene.from_plotter)" if plotter is not None else "sphere_scene"

    def frame(dev):
        def run():
            t0 = time.perf_counter()
            res = get_renderer(dev).render(scene, **FRAME_OPTIONS)
            wall = (time.perf_counter() - t0) * 1e3
            t = res.timings
            assert np.isfinite(res.rgb).all()
            return {"wall_ms": wall, "raster_ms": t["raster_setup_ms"] + t["raster_ms"], "shade_ms": t["shade_ms"]}
        return run

    for d in devices:
        jobs[f"clrender{d}"] = frame(d)
    res = interleaved(jobs, runs, step)
    out["triangles"] = int(sum(o.mesh.faces.shape[0] for o in scene.objects))
    out["results"] = res
    if plotter is not None:
        plotter.close()
    return out


NEIGHBOUR_METHODS = {  # issue 15's time targets: neighbours against footprint enlarged and supersample
    "footprint x16 enlarged": {**FRAME_OPTIONS},
    "footprint x16 neighbours": {**FRAME_OPTIONS, "edges": "neighbours"},
    "supersample x16": {"mode": "supersample", "samples": 16, "normals": "quadratic"},
    "supersample x4": {"mode": "supersample", "samples": 4, "normals": "quadratic"},
}


def method_figures(device: int, size: int, n_tri: int, runs: int, step=None) -> dict:
    """Whole frames of the edge policies and supersampling on one device (interleaved rounds):
    wall, raster and shade ms, and the neighbours policy's listed pixels."""
    scene = sphere_scene(sphere_mesh(n_tri), size)
    renderer = get_renderer(device)
    info = {}

    def frame(name, opts):
        def run():
            t0 = time.perf_counter()
            res = renderer.render(scene, **opts)
            wall = (time.perf_counter() - t0) * 1e3
            assert np.isfinite(res.rgb).all()
            if "neighbour_pixels" in res.info:
                info[name] = {"neighbour_pixels": res.info["neighbour_pixels"]}
            t = res.timings
            return {"wall_ms": wall, "raster_ms": t["raster_setup_ms"] + t["raster_ms"], "shade_ms": t["shade_ms"]}
        return run

    res = interleaved({k: frame(k, o) for k, o in NEIGHBOUR_METHODS.items()}, runs, step)
    return {"device": device, "size": size, "triangles": int(scene.objects[0].mesh.faces.shape[0]),
            "results": res, "info": info}


def methods_markdown(m: dict) -> list:
    """The edge-policy table: medians and ratios against footprint enlarged and supersample x16."""
    res = m["results"]
    base = res["footprint x16 enlarged"]["wall_ms"]["median"]
    ss = res["supersample x16"]["wall_ms"]["median"]
    L = ["", f"### Edge policies (device {m['device']}, {m['size']}x{m['size']}, {m['triangles']} triangles)", "",
         "| method | wall ms, median (min) | raster ms | shade ms | vs footprint enlarged | vs supersample x16 |",
         "|---|---|---|---|---|---|"]
    for key, r in res.items():
        w = r["wall_ms"]["median"]
        L.append(f"| {key} | {w:.1f} ({r['wall_ms']['min']:.1f}) | {r['raster_ms']['median']:.1f} | "
                 f"{r['shade_ms']['median']:.1f} | {w / base:.2f}x | {w / ss:.2f}x |")
    for key, v in m["info"].items():
        L.append(f"\n{key}: {v['neighbour_pixels']} pixels listed for the rule")
    return L


def memory_figures(device: int, size: int, n_tri: int) -> dict:
    """Device bytes held after a frame and the peak host allocation during one (tracemalloc),
    on a renderer of its own (the shared ones hold buffers grown by the other figures)."""
    import tracemalloc


    renderer = Renderer(device)
    scene = sphere_scene(sphere_mesh(n_tri), size)
    renderer.render(scene, **FRAME_OPTIONS)  # warm: prepared mesh cached, buffers held
    counts = (renderer.rasterizer.allocations, renderer.shader.allocations, renderer.rasterizer.uploads)
    tracemalloc.start()
    tracemalloc.reset_peak()
    moved = replace(scene, camera=replace(scene.camera, position=(3.0, -1.0, 1.4)))
    renderer.render(moved, **FRAME_OPTIONS)
    _, host_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    raster = renderer.rasterizer.buffers()
    top = sorted(((k, b.size) for k, b in raster.items()), key=lambda kv: -kv[1])[:6]
    return {"device": device, "size": size, "triangles": n_tri,
            "device_bytes": renderer.rasterizer.device_bytes() + renderer.shader.device_bytes(),
            "raster_bytes": renderer.rasterizer.device_bytes(), "shade_bytes": renderer.shader.device_bytes(),
            "largest_raster_buffers": dict(top), "host_peak_bytes": int(host_peak),
            "camera_move_allocations": (renderer.rasterizer.allocations - counts[0])
            + (renderer.shader.allocations - counts[1]),
            "camera_move_geometry_uploads": renderer.rasterizer.uploads - counts[2]}


# ---------------------------------------------------------------------- report
def _mb(n) -> str:
    return f"{n / 2**20:.1f} MiB"


def report_markdown(doc: dict) -> str:
    """The report as Markdown tables (also what the command prints)."""
    L = ["## Performance (issue 7)", "",
         f"Command: `{doc['command']}`  ",
         f"Load average before / after: {doc['load_before']} / {doc['load_after']} "
         f"(a shared {os.cpu_count()}-core machine: compare figures of one table, measured in interleaved rounds)  ",
         f"Timing: 1 warm-up, then the median (min) of {doc['runs']} runs.", ""]
    L += ["Devices:", ""] + [f"* device {d['index']}: {d['name']}, {d['pocl']} ({d['platform_version']})"
                             for d in doc["devices"]] + [""]
    sh = doc["shading"]
    L += [f"### Shading pass: footprint x16, quadratic normals, enlarged edges, one light + ambient, "
          f"n = {EXPONENT:g} (integer), {sh['size']}x{sh['size']}, {sh['triangles']} triangles", "",
          "| device | PoCL | shade ms, median (min) | M samples/s, median (best) |", "|---|---|---|---|"]
    for d in doc["devices"]:
        r = sh["devices"][str(d["index"])]
        L.append(f"| {d['index']}: {d['name']} | {d['pocl']} | {r['shade_ms']['median']:.1f} "
                 f"({r['shade_ms']['min']:.1f}) | {r['msamples_per_s']['median']:.0f} ({size_best(r):.0f}) |")
    vis = doc["visibility"]
    L += ["", f"### Visibility pass (device {vis['device']}; device ms = every raster kernel, setup + tiles)", "",
          "| triangles | size | device ms | setup ms | tiles ms | wall ms | ms per M triangles | ns per pixel |",
          "|---|---|---|---|---|---|---|---|"]
    for r in vis["rows"]:
        dm = r["device_ms"]["median"]
        L.append(f"| {r['triangles']} | {r['size']} | {dm:.1f} ({r['device_ms']['min']:.1f}) | "
                 f"{r['setup_ms']['median']:.1f} | {r['tiles_ms']['median']:.1f} | {r['wall_ms']['median']:.1f} | "
                 f"{dm / (r['triangles'] / 1e6):.0f} | {dm * 1e6 / r['size'] ** 2:.1f} |")
    fr = doc["frame"]
    L += ["", f"### Whole frame: footprint x16, {fr['size']}x{fr['size']}, {fr['triangles']} triangles, "
          f"against VTK's 1-sample Phong ({fr.get('vtk_renderer', fr.get('vtk_error', 'not run'))})", "",
          "| renderer | wall ms | raster ms | shade ms | vs VTK |", "|---|---|---|---|---|"]
    res = fr["results"]
    vtk_ms = res["vtk"]["wall_ms"]["median"] if "vtk" in res else None
    for key, r in res.items():
        w = r["wall_ms"]
        ratio = f"{w['median'] / vtk_ms:.2f}x" if vtk_ms else "-"
        extra = (f"{r['raster_ms']['median']:.1f} | {r['shade_ms']['median']:.1f}" if "raster_ms" in r else "- | -")
        name = "VTK (PyVista, screenshot included)" if key == "vtk" else f"clrender, device {key[-1]}"
        L.append(f"| {name} | {w['median']:.1f} ({w['min']:.1f}) | {extra} | {ratio} |")
    m = doc["memory"]
    L += ["", f"### Memory (device {m['device']}, footprint x16, {m['size']}x{m['size']}, {m['triangles']} triangles)",
          "", f"* device buffers held: {_mb(m['device_bytes'])} (raster {_mb(m['raster_bytes'])}, shading "
          f"{_mb(m['shade_bytes'])}); largest: "
          + ", ".join(f"{k} {_mb(v)}" for k, v in m["largest_raster_buffers"].items()),
          f"* host peak during one frame (tracemalloc): {_mb(m['host_peak_bytes'])}",
          f"* a camera move: {m['camera_move_allocations']} buffers allocated, "
          f"{m['camera_move_geometry_uploads']} geometry uploads"]
    if "methods" in doc:
        L += methods_markdown(doc["methods"])
    L.append("")
    return "\n".join(L)


def size_best(r) -> float:
    """The best M samples/s of a shading row (from its fastest run)."""
    return max(r["msamples_per_s"]["runs"])


def collect(devices, size, runs, vis_triangles=VIS_TRIANGLES, vis_sizes=VIS_SIZES, frame_triangles=FRAME_TRIANGLES,
            vtk=True, command="python -m clrender.perf", step=None) -> dict:
    """Every figure of the report, as a JSON-able dict."""
    if runs < MIN_RUNS:
        raise OptionError(f"--runs {runs}: at least {MIN_RUNS} timed runs (the median of 5 or more)")
    doc = {"command": command, "runs": runs, "load_before": [round(v, 2) for v in os.getloadavg()],
           "devices": [_device_label(d) for d in devices]}
    doc["shading"] = shading_figures(devices, size, frame_triangles, runs, step)
    doc["visibility"] = visibility_figures(devices[0], size, vis_triangles, vis_sizes, runs, step)
    doc["frame"] = frame_figures(devices, size, frame_triangles, runs, vtk, step)
    doc["memory"] = memory_figures(devices[0], size, frame_triangles)
    doc["methods"] = method_figures(devices[0], size, frame_triangles, runs, step)
    doc["load_after"] = [round(v, 2) for v in os.getloadavg()]
    return doc


def _default_devices() -> list:
    return [d.index for d in list_devices()][:2]


def parse_devices(text) -> list:
    """Device indices from "0,1" or names (default: the first two devices)."""
    return [select_device_index(t.strip()) for t in text.split(",") if t.strip()] if text else _default_devices()


# ---------------------------------------------------------------------- the bench section
class PerfSection:
    """``clrender bench --perf``: this module's report as a bench section."""

    name = "perf"

    def configure(self, parser) -> None:
        parser.add_argument("--perf", action="store_true",
                            help="only the performance report of issue 7 (clrender/bench/perf.py): shading and "
                                 "visibility passes on both PoCL builds, a whole frame against VTK, memory")
        parser.add_argument("--perf-devices", default=None,
                            help="devices for --perf, comma-separated (default: the first two)")

    def enabled(self, args) -> bool:
        return bool(getattr(args, "perf", False))

    def _sizes(self, ctx):
        size = int(ctx.args.size.lower().split("x")[0]) if ctx.args.size else (QUICK["size"] if ctx.quick else 1024)
        if ctx.quick:
            return size, QUICK["vis_triangles"], QUICK["vis_sizes"], QUICK["frame_triangles"]
        return size, VIS_TRIANGLES, VIS_SIZES, FRAME_TRIANGLES

    def steps(self, ctx) -> int:
        size, tris, sizes, _ = self._sizes(ctx)
        n_dev = len(parse_devices(ctx.args.perf_devices))
        configs = len(tris) + len([s for s in sizes if s != size])
        return (ctx.runs + 1) * (n_dev + configs + n_dev + 1 + len(NEIGHBOUR_METHODS))

    def run(self, ctx):
        size, tris, sizes, frame_tris = self._sizes(ctx)
        doc = collect(parse_devices(ctx.args.perf_devices), size, ctx.runs, tris, sizes, frame_tris,
                      command=bench_command(ctx.args), step=ctx.step)
        text = report_markdown(doc)
        print(text)
        return SectionReport(self.name, markdown=text + "\n", data=doc)
