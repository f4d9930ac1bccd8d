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

from clrender.devices import (cl_device, default_device_index, list_devices, pocl_and_llvm, pocl_version,
                              select_device_index, unusable_message, usable, usable_devices)
from clrender.programs import device_inlines_builtins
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
PHONG_OPTIONS = {"mode": "phong", "samples": 1}
SUPERSAMPLE_OPTIONS = {"mode": "supersample", "samples": 16}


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


def vtk_plotter(mesh, size: int, light_kit: bool = True):
    """The same sphere in PyVista (off screen, MSAA off), Phong, the same material: with the
    plotter's default light kit (issue 17's frame), or one scene light along LIGHT_DIRECTION."""
    import pyvista as pv


    m = Material(n=EXPONENT)
    pl = pv.Plotter(off_screen=True, window_size=(size, size), lighting="light kit" if light_kit else "none")
    pl.disable_anti_aliasing()
    pl.add_mesh(mesh_polydata(mesh), smooth_shading=True, color=m.color, ambient=m.ka, diffuse=m.kd,
                specular=m.ks, specular_power=m.n)
    pos, focal, up, angle = CAMERA
    if not light_kit:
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

    def ss_job(dev):
        def run():
            t = get_renderer(dev).render(scene, **SUPERSAMPLE_OPTIONS).timings
            return {"shade_ms": t["shade_ms"], "msamples_per_s": size * size * 16 / t["shade_ms"] / 1e3,
                    "raster_ms": t["raster_setup_ms"] + t["raster_ms"]}
        return run

    def builtins_job(dev):  # the same device with its own (out-of-line) builtins: what inlining gains
        run = job(dev)

        def off():
            os.environ["CLRENDER_INLINE_BUILTINS"] = "0"
            try:
                return run()
            finally:
                os.environ.pop("CLRENDER_INLINE_BUILTINS")
        return off

    jobs = {d: job(d) for d in devices}
    jobs.update({f"ss{d}": ss_job(d) for d in devices})
    inlined = [d for d in devices if device_inlines_builtins(cl_device(d))
               and "CLRENDER_INLINE_BUILTINS" not in os.environ]
    jobs.update({f"builtins{d}": builtins_job(d) for d in inlined})
    res = interleaved(jobs, runs, step)
    info = get_renderer(devices[0]).render(scene, **FRAME_OPTIONS).info
    return {"size": size, "triangles": int(info.get("triangles_in", 0)), "effects": info.get("effects"),
            "devices": {str(d): res[d] for d in devices},
            "supersample": {str(d): res[f"ss{d}"] for d in devices},
            "own_builtins": {str(d): res[f"builtins{d}"] for d in inlined}}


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

    def frame(dev, opts=FRAME_OPTIONS):
        def run():
            t0 = time.perf_counter()
            res = get_renderer(dev).render(scene, **opts)
            wall = (time.perf_counter() - t0) * 1e3
            t = res.timings
            assert np.isfinite(res.rgb).all()
            return {"wall_ms": wall, "raster_ms": t["raster_setup_ms"] + t["raster_ms"], "shade_ms": t["shade_ms"]}
        return run

    for d in devices:
        jobs[f"clrender{d}"] = frame(d)
    jobs[f"phong{devices[0]}"] = frame(devices[0], PHONG_OPTIONS)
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


# ---------------------------------------------------------------------- the profile (docs/profile.md)
PEAK_GFLOPS = 400.0   # PoCL's measured FP32 peak on this machine (issue 17)
PEAK_GBS = 25.0       # and its memory bandwidth
PROFILE_CONFIGS = (("phong x1", {"mode": "phong", "samples": 1}),
                   ("footprint x16", FRAME_OPTIONS),
                   ("supersample x16", {"mode": "supersample", "samples": 16}))
# Work per item, counted from the kernel sources (a division or square root counts as one flop,
# though each costs 5 to 10 multiply-adds' time): (flops, bytes) per vertex / triangle / tile-pair /
# sample, the bytes being each item's reads and writes of device memory.
STAGE_WORK = {
    "transform": ("vertex", 30, 12 + 32),
    "setup": ("triangle", 200, 12 + 3 * 32 + 96),
    "count_bins": ("triangle", 4, 16),
    "scatter_bins": ("tile pair", 2, 16 + 4 + 4),  # rect, the id and its depth bound (tile_zlo)
    "rasterize": ("sample", 40, 4),
}
SHADE_WORK = {"phong": (150, 4 + 84 + 12), "footprint": (170, 0), "supersample": (150, 4 + 84)}
FOOTPRINT_PIXEL_BYTES = 4 + 84 + 12  # footprint: one id, one triangle record and one colour per pixel


def _stage_items(name, n_vert, n_tri, pairs, samples):
    return {"vertex": n_vert, "triangle": n_tri, "tile pair": pairs, "sample": samples}[STAGE_WORK[name][0]]


def stage_bounds(name, ms, items, flops_per, bytes_per) -> dict:
    """A stage's achieved GFLOP/s, GB/s and its bound: max(flops / peak, bytes / bandwidth)."""
    flops, nbytes = flops_per * items, bytes_per * items
    bound_ms = max(flops / (PEAK_GFLOPS * 1e9), nbytes / (PEAK_GBS * 1e9)) * 1e3
    return {"ms": ms, "items": int(items), "gflops": flops / max(ms, 1e-9) / 1e6,
            "gbs": nbytes / max(ms, 1e-9) / 1e6, "bound_ms": bound_ms, "gap": ms / max(bound_ms, 1e-9)}


def profile_figures(device: int, size: int, n_tri: int, runs: int, step=None) -> dict:
    """Where a frame's time goes: per raster kernel, the shading kernel and the host (the wall
    time less every kernel's device time: Python, uploads, readback, checks), for phong x1,
    footprint x16 and supersample x16 in interleaved rounds, each against its bound."""
    renderer = get_renderer(device)
    scene = sphere_scene(sphere_mesh(n_tri), size)

    def job(opts):
        def run():
            t0 = time.perf_counter()
            res = renderer.render(scene, **opts)
            wall = (time.perf_counter() - t0) * 1e3
            t = res.timings
            device_ms = t["raster_setup_ms"] + t["raster_ms"] + t["shade_ms"]
            out = {"wall_ms": wall, "shade_ms": t["shade_ms"], "prepare_ms": t["prepare_ms"],
                   "host_ms": wall - device_ms, "tile_pairs": 0.0}
            out.update({f"k_{k[len('raster_stage_'):-3]}": v for k, v in t.items() if k.startswith("raster_stage_")})
            return out
        return run

    res = interleaved({name: job(o) for name, o in PROFILE_CONFIGS}, runs, step)
    prepared = renderer.prepare(scene, ShadingOptions(mode="phong"))
    n_vert, n_tri_real = prepared.vertices.shape[0], prepared.n_triangles
    raycam = ray_camera(scene, size, size)
    _, _, vt = renderer.rasterizer.visibility(prepared, raycam, size, size, np.array([[0.5, 0.5]], np.float32))
    pairs = vt["tile_pairs"]
    rows = {}
    for name, opts in PROFILE_CONFIGS:
        r = res[name]
        S = opts["samples"]
        vis_samples = size * size * (1 if opts["mode"] == "footprint" else S)
        stages = {}
        for k in [k[2:] for k in r if k.startswith("k_")]:
            ms = r["k_" + k]["median"]
            if k in STAGE_WORK:
                _, f, b = STAGE_WORK[k]
                stages[k] = stage_bounds(k, ms, _stage_items(k, n_vert, n_tri_real, pairs, vis_samples), f, b)
            else:
                stages[k] = {"ms": ms}
        f, b = SHADE_WORK[opts["mode"]]
        shade = stage_bounds("shade", r["shade_ms"]["median"], size * size * S, f, b)
        if opts["mode"] == "footprint":  # its bytes are per pixel, not per sample
            shade = stage_bounds("shade", r["shade_ms"]["median"], size * size * S, f,
                                 FOOTPRINT_PIXEL_BYTES / S)
        rows[name] = {"wall_ms": r["wall_ms"], "host_ms": r["host_ms"], "prepare_ms": r["prepare_ms"],
                      "stages": stages, "shade": shade, "msamples_per_s": size * size * S / r["shade_ms"]["median"] / 1e3}
    return {"device": device, "size": size, "triangles": int(n_tri_real), "vertices": int(n_vert),
            "tile_pairs": int(pairs), "peak_gflops": PEAK_GFLOPS, "peak_gbs": PEAK_GBS, "configs": rows}


def profile_markdown(p: dict) -> list:
    L = [f"### Profile: where a frame's time goes (device {p['device']}, {p['size']}x{p['size']}, "
         f"{p['triangles']} triangles, {p['tile_pairs']} tile pairs; bounds at {p['peak_gflops']:.0f} GFLOP/s, "
         f"{p['peak_gbs']:.0f} GB/s)", "",
         "| frame | stage | ms (median) | items | GFLOP/s | GB/s | bound ms | measured / bound |",
         "|---|---|---|---|---|---|---|---|"]
    for name, r in p["configs"].items():
        for k, st in list(r["stages"].items()) + [("shade", r["shade"])]:
            if "gap" in st:
                L.append(f"| {name} | {k} | {st['ms']:.2f} | {st['items']} | {st['gflops']:.1f} | {st['gbs']:.1f} | "
                         f"{st['bound_ms']:.2f} | {st['gap']:.0f}x |")
            else:
                L.append(f"| {name} | {k} | {st['ms']:.2f} | | | | | |")
        L.append(f"| {name} | host (wall - kernels; prepare lookup {r['prepare_ms']['median']:.1f}) | "
                 f"{r['host_ms']['median']:.1f} | | | | | |")
        L.append(f"| {name} | **whole frame (wall)** | **{r['wall_ms']['median']:.1f}** | | | | | "
                 f"shading {r['msamples_per_s']:.0f} M samples/s |")
    return L + [""]


# ---------------------------------------------------------------------- report
def _mb(n) -> str:
    return f"{n / 2**20:.1f} MiB"


def report_markdown(doc: dict) -> str:
    """The report as Markdown tables (also what the command prints)."""
    L = ["## Performance", "",
         f"Command: `{doc['command']}`  ",
         f"Load average before / after: {doc['load_before']} / {doc['load_after']} "
         f"(a shared {os.cpu_count()}-core machine: compare figures of one table, measured in interleaved rounds)  ",
         f"Timing: 1 warm-up, then the median (min) of {doc['runs']} runs.", ""]
    L += ["Devices:", ""] + [f"* device {d['index']}: {d['name']}, {d['pocl']} ({d['platform_version']})"
                             for d in doc["devices"]]
    L += [f"* not measured: {m}" for m in doc.get("unusable", [])] + [""]
    sh = doc["shading"]
    L += [f"### Shading pass: footprint x16, quadratic normals, enlarged edges, one light + ambient, "
          f"n = {EXPONENT:g} (integer), {sh['size']}x{sh['size']}, {sh['triangles']} triangles", "",
          "| device | PoCL | shade ms, median (min) | M samples/s, median (best) |", "|---|---|---|---|"]
    for d in doc["devices"]:
        r = sh["devices"][str(d["index"])]
        L.append(f"| {d['index']}: {d['name']} | {d['pocl']} | {r['shade_ms']['median']:.1f} "
                 f"({r['shade_ms']['min']:.1f}) | {r['msamples_per_s']['median']:.0f} ({size_best(r):.0f}) |")
    for d, r in sh.get("own_builtins", {}).items():
        L.append(f"| {d}: the same, its own out-of-line builtins (CLRENDER_INLINE_BUILTINS=0) | | "
                 f"{r['shade_ms']['median']:.1f} ({r['shade_ms']['min']:.1f}) | {r['msamples_per_s']['median']:.0f} "
                 f"({size_best(r):.0f}) |")
    L += ["", "Supersample x16 (per-sample visibility, every sample shaded), same scene and rounds:", "",
          "| device | shade ms, median (min) | M samples/s, median (best) | visibility ms |", "|---|---|---|---|"]
    for d in doc["devices"]:
        r = sh["supersample"][str(d["index"])]
        L.append(f"| {d['index']}: {d['name']} | {r['shade_ms']['median']:.1f} ({r['shade_ms']['min']:.1f}) | "
                 f"{r['msamples_per_s']['median']:.0f} ({size_best(r):.0f}) | {r['raster_ms']['median']:.1f} |")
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
        name = ("VTK's Phong, 1 sample, MSAA off (PyVista, light kit, screenshot included)" if key == "vtk"
                else f"clrender phong x1, device {key[-1]}" if key.startswith("phong")
                else f"clrender footprint x16, device {key[-1]}")
        L.append(f"| {name} | {w['median']:.1f} ({w['min']:.1f}) | {extra} | {ratio} |")
    m = doc["memory"]
    L += ["", f"### Memory (device {m['device']}, footprint x16, {m['size']}x{m['size']}, {m['triangles']} triangles)",
          "", f"* device buffers held: {_mb(m['device_bytes'])} (raster {_mb(m['raster_bytes'])}, shading "
          f"{_mb(m['shade_bytes'])}); largest: "
          + ", ".join(f"{k} {_mb(v)}" for k, v in m["largest_raster_buffers"].items()),
          f"* host peak during one frame (tracemalloc): {_mb(m['host_peak_bytes'])}",
          f"* a camera move: {m['camera_move_allocations']} buffers allocated, "
          f"{m['camera_move_geometry_uploads']} geometry uploads", ""]
    if "profile" in doc:
        L += profile_markdown(doc["profile"])
    if "methods" in doc:
        L += methods_markdown(doc["methods"]) + [""]
    L += targets_markdown(doc)
    return "\n".join(L)


def target_rows(doc: dict) -> list:
    """(target, measured, met) for issue 17's targets, from this run's figures."""
    rows = []
    fr = doc["frame"]["results"]
    d0 = str(doc["devices"][0]["index"])
    vtk = fr.get("vtk", {}).get("wall_ms", {}).get("median")
    if vtk:
        fp, ph = fr[f"clrender{d0}"]["wall_ms"]["median"], fr[f"phong{d0}"]["wall_ms"]["median"]
        rows.append(("whole frame footprint x16 <= 0.5 x VTK's 1-sample Phong frame",
                     f"{fp:.1f} ms / {vtk:.1f} ms = {fp / vtk:.2f}x", fp / vtk <= 0.5))
        rows.append(("whole frame phong x1 <= 0.2 x VTK's frame", f"{ph:.1f} ms / {vtk:.1f} ms = {ph / vtk:.2f}x",
                     ph / vtk <= 0.2))
    vis = [r for r in doc["visibility"]["rows"] if r["size"] == doc["shading"]["size"]
           and abs(r["triangles"] - FRAME_TRIANGLES) < FRAME_TRIANGLES // 10]
    if vis:
        v = vis[0]["device_ms"]["median"]
        rows.append(("visibility (set-up + raster) <= 8 ms", f"{v:.1f} ms", v <= 8.0))
    sh = doc["shading"]
    fp = sh["devices"][d0]["msamples_per_s"]["median"]
    ss = sh["supersample"][d0]["msamples_per_s"]["median"]
    rows.append(("footprint shading >= 1000 M samples/s", f"{fp:.0f} M samples/s", fp >= 1000))
    rows.append(("supersample shading >= 200 M samples/s", f"{ss:.0f} M samples/s", ss >= 200))
    if len(doc["devices"]) > 1:
        d1 = str(doc["devices"][1]["index"])
        a = sh["devices"][d0]["shade_ms"]["median"]
        b = sh["devices"][d1]["shade_ms"]["median"]
        fa, fb = fr[f"clrender{d0}"]["wall_ms"]["median"], fr[f"clrender{d1}"]["wall_ms"]["median"]
        rows.append((f"footprint x16 on device {d1} within 1.5 x device {d0}",
                     f"shading {b:.1f} / {a:.1f} ms = {b / a:.2f}x; whole frame {fb:.1f} / {fa:.1f} ms = {fb / fa:.2f}x",
                     b / a <= 1.5 and fb / fa <= 1.5))
    else:
        rows += [("footprint x16 on a second device within 1.5 x device " + d0, f"not measured: {m}", None)
                 for m in doc.get("unusable", [])]
    return rows


def targets_markdown(doc: dict) -> list:
    L = ["### Targets (this run, medians of interleaved rounds)", "", "| target | measured | met |",
         "|---|---|---|"]
    L += [f"| {t} | {m} | {'-' if ok is None else 'yes' if ok else '**no**'} |" for t, m, ok in target_rows(doc)]
    return L + [""]


def size_best(r) -> float:
    """The best M samples/s of a shading row (from its fastest run)."""
    return max(r["msamples_per_s"]["runs"])


def collect(devices, size, runs, vis_triangles=VIS_TRIANGLES, vis_sizes=VIS_SIZES, frame_triangles=FRAME_TRIANGLES,
            vtk=True, command="python -m clrender.perf", step=None) -> dict:
    """Every figure of the report, as a JSON-able dict."""
    if runs < MIN_RUNS:
        raise OptionError(f"--runs {runs}: at least {MIN_RUNS} timed runs (the median of 5 or more)")
    doc = {"command": command, "runs": runs, "load_before": [round(v, 2) for v in os.getloadavg()],
           "devices": [_device_label(d) for d in devices],
           "unusable": [unusable_message(d) for d in list_devices() if not usable(d)]}
    doc["shading"] = shading_figures(devices, size, frame_triangles, runs, step)
    doc["visibility"] = visibility_figures(devices[0], size, vis_triangles, vis_sizes, runs, step)
    doc["frame"] = frame_figures(devices, size, frame_triangles, runs, vtk, step)
    doc["memory"] = memory_figures(devices[0], size, frame_triangles)
    doc["methods"] = method_figures(devices[0], size, frame_triangles, runs, step)
    doc["profile"] = profile_figures(devices[0], size, frame_triangles, runs, step)
    doc["load_after"] = [round(v, 2) for v in os.getloadavg()]
    return doc


def _default_devices() -> list:
    """The default device, then a second that builds kernels: a PoCL one first (the target
    compares the wheel's PoCL with Debian's), else another platform's (Intel's CPU runtime)."""
    first = default_device_index()
    rest = sorted((d for d in usable_devices() if d.index != first),
                  key=lambda d: (pocl_version(d) is None, d.index))
    return [first, *(d.index for d in rest)][:2]


def parse_devices(text) -> list:
    """Device indices from "0,1" or names (default: the first two devices)."""
    return [select_device_index(t.strip()) for t in text.split(",") if t.strip()] if text else _default_devices()


# ---------------------------------------------------------------------- the bench section
class PerfSection:
    """``clrender bench --perf``: this module's report as a bench section."""

    name = "perf"

    def configure(self, parser) -> None:
        parser.add_argument("--perf", action="store_true",
                            help="only the performance report (clrender/bench/perf.py): shading and "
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
        return (ctx.runs + 1) * (3 * n_dev + configs + n_dev + 2 + len(PROFILE_CONFIGS) + len(NEIGHBOUR_METHODS))

    def run(self, ctx):
        size, tris, sizes, frame_tris = self._sizes(ctx)
        doc = collect(parse_devices(ctx.args.perf_devices), size, ctx.runs, tris, sizes, frame_tris,
                      command=bench_command(ctx.args), step=ctx.step)
        text = report_markdown(doc)
        print(text)
        return SectionReport(self.name, markdown=text + "\n", data=doc)
