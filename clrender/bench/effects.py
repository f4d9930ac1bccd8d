"""The effects section of `clrender bench --effects`: per bench scene, the program specialised for
the scene's effect set (clrender/effects.py) against the generic one, and adaptive against fixed
footprint sampling at equal error on the wavy plane."""
from __future__ import annotations

import statistics

import numpy as np

from clrender import meshes
from clrender.bench.context import SectionReport, bench_scene, default_scene_dir
from clrender.errors import OptionError
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject



def _timed(renderer, scenes_kw: dict, repeats: int) -> tuple[dict, dict]:
    """Median shading times of several render calls, interleaved so they share the machine's load.

    ``scenes_kw`` maps a label to (scene, render keywords).  Returns per label
    {"device_ms", "cpu_ms", "device_min_ms"} and the last RenderResult.
    shade_ms is the kernels' event time; shade_cpu_ms this process's CPU time
    while shading, which on a CPU device counts the work whatever else runs.
    """
    for scene, kw in scenes_kw.values():
        renderer.render(scene, **kw)  # warm: build, upload, first-enqueue compile
    dev: dict = {k: [] for k in scenes_kw}
    cpu: dict = {k: [] for k in scenes_kw}
    last: dict = {}
    for _ in range(repeats):
        for k, (scene, kw) in scenes_kw.items():
            last[k] = renderer.render(scene, **kw)
            dev[k].append(last[k].timings["shade_ms"])
            cpu[k].append(last[k].timings["shade_cpu_ms"])
    return ({k: {"device_ms": statistics.median(dev[k]), "device_min_ms": min(dev[k]),
                 "cpu_ms": statistics.median(cpu[k])} for k in scenes_kw}, last)


def bench_specialisation(renderer, scene, repeats: int = 5, **kw) -> dict:
    """Specialised against generic program: median shading times, speedups, largest difference."""
    t, res = _timed(renderer, {"specialised": (scene, dict(kw, specialize=True)),
                               "generic": (scene, dict(kw, specialize=False))}, repeats)
    s, g = t["specialised"], t["generic"]
    return {"specialised": s, "generic": g,
            "speedup_device": g["device_ms"] / max(s["device_ms"], 1e-9),
            "speedup_cpu": g["cpu_ms"] / max(s["cpu_ms"], 1e-9),
            "max_abs_diff": float(np.abs(res["specialised"].rgb - res["generic"].rgb).max()),
            "effects": res["specialised"].info.get("effects", {})}


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)))


def bench_adaptive(renderer, scene, samples: int = 16, reference_samples: int = 256, repeats: int = 5,
                   fixed_counts=(1, 4, 9, 16, 25), refine_counts=(9, 16, 25),
                   tolerances=(0.004, 0.016, 0.064, 0.25, 1e9)) -> dict:
    """Fixed footprint sampling against adaptive at the error of fixed ``samples``.

    The error is the RMSE against footprint sampling with ``reference_samples``
    (the converged footprint average of the same method).  Adaptive runs refine
    with each of ``refine_counts`` at each tolerance (1e9: only where the pilot
    is rejected).  "At equal error" is the cheapest run (by CPU time) of each
    kind whose error does not exceed fixed ``samples``'s; its time is compared
    with that fixed run's.
    """
    ref = renderer.render(scene, mode="footprint", samples=reference_samples).rgb
    runs = {("fixed", n, None): (scene, {"mode": "footprint", "samples": n}) for n in fixed_counts}
    runs.update({("adaptive", n, tol): (scene, {"mode": "footprint", "samples": n, "adaptive": tol})
                 for n in refine_counts for tol in tolerances})
    t, res = _timed(renderer, runs, repeats)
    rows = [dict(kind=k[0], samples=k[1], tol=k[2], rmse=rmse(res[k].rgb, ref),
                 mean_samples=res[k].info["mean_samples"], refined=res[k].info.get("refined_fraction"), **t[k])
            for k in runs]
    fixed = next(r for r in rows if r["kind"] == "fixed" and r["samples"] == samples)
    best = {}
    for kind in ("adaptive", "fixed"):
        equal = [r for r in rows if r["kind"] == kind and r["rmse"] <= fixed["rmse"]]
        best[kind] = min(equal, key=lambda r: r["cpu_ms"]) if equal else None
    a = best["adaptive"]
    return {"rows": rows, "fixed": fixed, "at_equal_error": a, "fixed_at_equal_error": best["fixed"],
            "ratio_cpu": a["cpu_ms"] / fixed["cpu_ms"] if a else None,
            "ratio_device": a["device_ms"] / fixed["device_ms"] if a else None}


def wavy_plane_scene(size: int = 256) -> Scene:
    """The adaptive target's scene: datasets/bench/wavy_plane.toml where present, else a built-in
    wavy plane seen obliquely with its highlight in view."""

    path = default_scene_dir() / "wavy_plane.toml"
    if path.is_file():
        return Scene.from_file(path).with_size(size, size).with_shading(mode="footprint", samples=16)
    mesh = meshes.wavy_plane(size=8.0, resolution=128, amplitude=0.05, frequency=8.0)
    return Scene(objects=[SceneObject(mesh, Material(color=(0.8, 0.5, 0.3), ka=0.2, kd=0.6, ks=0.6, n=80),
                                      "wavy")],
                 lights=[Light(direction=(0.0, -1.0, -0.6))],
                 camera=Camera(position=(0.0, -4.5, 1.6), focal_point=(0.0, 0.5, 0.0), view_up=(0, 0, 1),
                               view_angle=45.0),
                 render=RenderSettings(size, size)).with_shading(mode="footprint", samples=16)


EFFECTS_SIZE = 1024  # the benchmark's image side


def _bench_mode(scene: Scene) -> Scene:
    """The scene's own footprint or supersample settings, else the paper's footprint x16."""
    if scene.shading.mode in ("footprint", "supersample"):
        return scene
    return scene.with_shading(mode="footprint", samples=16)


class EffectsSection:
    """`clrender bench --effects`: per bench scene, the specialised against the generic shading
    program, and adaptive against fixed footprint sampling at equal error on the wavy plane."""

    name = "effects"

    def configure(self, parser) -> None:
        parser.add_argument("--effects", action="store_true",
                            help="also measure specialised vs generic programs and adaptive vs fixed sampling")
        parser.add_argument("--effects-size", type=int, default=None, metavar="N",
                            help=f"with --effects: render N x N (default {EFFECTS_SIZE}, --quick 64): at "
                                 "small sizes a frame's fixed costs hide the shading's")

    def enabled(self, args) -> bool:
        return bool(getattr(args, "effects", False))

    def check(self, args) -> None:
        n = getattr(args, "effects_size", None)
        if n is not None and not 1 <= n <= 4096:
            raise OptionError(f"--effects-size {n}: expected 1 .. 4096")

    def steps(self, ctx) -> int:
        return len(ctx.scenes) + 1

    def _size(self, ctx) -> int:
        return ctx.args.effects_size or (64 if ctx.quick else EFFECTS_SIZE)

    def run(self, ctx):
        records, lines = [], ["## Specialised against generic programs", "",
                              "| scene | mode | generic ms | specialised ms | speedup (device) | speedup (CPU) | max diff |",
                              "|---|---|---:|---:|---:|---:|---:|"]
        wavy, size = None, self._size(ctx)
        lines[0] += f" ({size}x{size})"
        for bs in ctx.scenes:
            scene = _bench_mode(bench_scene(bs.scene).with_size(size, size))
            row = bench_specialisation(ctx.renderer, scene, repeats=ctx.runs)
            g, s = row["generic"], row["specialised"]
            records.append({"scene": bs.name, "method": "specialised/generic", "samples": scene.shading.samples,
                            "generic_ms": g["device_ms"], "specialised_ms": s["device_ms"],
                            "speedup_device": row["speedup_device"], "speedup_cpu": row["speedup_cpu"],
                            "max_abs_diff": row["max_abs_diff"]})
            lines.append(f"| {bs.name} | {scene.shading.mode} x{scene.shading.samples} | {g['device_ms']:.2f} | "
                         f"{s['device_ms']:.2f} | {row['speedup_device']:.2f} | {row['speedup_cpu']:.2f} | "
                         f"{row['max_abs_diff']:.1e} |")
            if "wavy" in bs.name:
                wavy = bench_scene(bs.scene).with_size(size, size).with_shading(mode="footprint", samples=16)
            ctx.step(bs.name)
        a = bench_adaptive(ctx.renderer, wavy if wavy is not None else wavy_plane_scene(size), repeats=ctx.runs)
        ctx.step("adaptive")
        lines += ["", f"## Adaptive against fixed footprint sampling (wavy plane, {size}x{size}, error against "
                  "footprint x256)", "",
                  "| run | device ms | CPU ms | RMSE | samples/px |", "|---|---:|---:|---:|---:|"]
        for row in a["rows"]:
            what = f"fixed x{row['samples']}" if row["kind"] == "fixed" else \
                f"adaptive x{row['samples']} tol {row['tol']:g}"
            lines.append(f"| {what} | {row['device_ms']:.2f} | {row['cpu_ms']:.2f} | {row['rmse']:.3e} | "
                         f"{row['mean_samples']:.2f} |")
            records.append({"scene": "wavy_plane", "method": what, "samples": row["samples"],
                            "rmse": row["rmse"], "time_ms": row["device_ms"], "cpu_ms": row["cpu_ms"],
                            "mean_samples": row["mean_samples"]})
        ratio = a["ratio_cpu"]
        lines.append("")
        lines.append(f"At fixed x16's error, the cheapest adaptive run takes {ratio:.2f} of its CPU time "
                     f"({a['ratio_device']:.2f} of its kernel time)."
                     if ratio is not None else "No adaptive run reached fixed x16's error.")
        return SectionReport("effects", "\n".join(lines) + "\n", records=records,
                             data={"adaptive_ratio_cpu": ratio, "adaptive_ratio_device": a["ratio_device"],
                                   "size": size})
