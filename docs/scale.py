"""How a frame's cost scales (issue 17): time and memory against triangles, pixels and samples.

    python docs/scale.py [--out docs] [--device 0] [--max-triangles 10000000] [--runs 3]

Every configuration runs in a process of its own (so its peak resident memory, ru_maxrss, is
its own): the bench sphere of clrender/bench/perf.py, footprint x16 unless the sweep varies the
samples, one warm-up frame then the median of ``--runs``.  Figures per configuration: the whole
frame's wall ms, the visibility and shading kernels' device ms, the preparation of a new mesh
(first frame) ms, the peak host memory of the process, the device buffers clrender holds and
the peak of Python-visible allocations (tracemalloc) during one frame, and the process's CPU ms
per frame (every thread; unlike the wall and device times, not inflated where other jobs take
the cores).  Writes scale.json and
scale.png (log-log, with the line of linear growth through the smallest point) to ``--out``.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import time
import tracemalloc

TRIANGLES = (10_000, 100_000, 1_000_000, 3_000_000, 10_000_000)
SIZES = (256, 512, 1024, 2048, 4096)
SAMPLES = (1, 4, 16, 64, 256)
BASE = {"triangles": 100_000, "size": 1024, "samples": 16}


def one(triangles: int, size: int, samples: int, device: int, runs: int) -> dict:
    """One configuration, in this process."""
    from clrender import meshes
    from clrender.bench.perf import sphere_mesh, sphere_scene
    from clrender.render import Renderer

    meshes.MAX_TRIANGLES = max(meshes.MAX_TRIANGLES, 2 * triangles)  # the scene files' guard (4.2 M), lifted here
    mesh = sphere_mesh(triangles)
    scene = sphere_scene(mesh, size)
    opts = {"mode": "footprint", "samples": samples, "normals": "quadratic", "edges": "enlarged"}
    r = Renderer(device)
    t0 = time.perf_counter()
    first = r.render(scene, **opts)
    first_ms = (time.perf_counter() - t0) * 1e3
    rows = []
    for k in range(runs):
        if k == runs - 1:
            tracemalloc.start()
        t0, c0 = time.perf_counter(), time.process_time()
        res = r.render(scene, **opts)
        wall, cpu = (time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3
        t = res.timings
        rows.append((wall, t["raster_setup_ms"] + t["raster_ms"], t["shade_ms"], cpu))
    _, traced = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    import numpy as np

    assert np.isfinite(res.rgb).all() and res.rgb.any()
    med = [statistics.median(c) for c in zip(*rows)]
    return {"triangles": int(first.info.get("triangles_in", mesh.faces.shape[0])), "size": size, "samples": samples,
            "wall_ms": med[0], "visibility_ms": med[1], "shade_ms": med[2], "cpu_ms": med[3],
            "first_frame_ms": first_ms,
            "prepare_ms": first.timings["prepare_ms"],
            "host_peak_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
            "frame_traced_peak_bytes": int(traced),
            "device_bytes": r.rasterizer.device_bytes() + r.shader.device_bytes(),
            "device": res.device}


def spawn(triangles, size, samples, device, runs, timeout) -> dict:
    cmd = [sys.executable, __file__, "--one", f"{triangles},{size},{samples}", "--device", str(device),
           "--runs", str(runs)]
    t0 = time.perf_counter()
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"triangles": triangles, "size": size, "samples": samples, "error": f"over {timeout} s"}
    if out.returncode != 0:
        return {"triangles": triangles, "size": size, "samples": samples,
                "error": (out.stderr.strip().splitlines() or ["?"])[-1]}
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row["process_s"] = time.perf_counter() - t0
    return row


def plot(doc: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 8))
    for col, (key, label) in enumerate((("triangles", "triangles"), ("size", "pixels"), ("samples", "samples per pixel"))):
        rows = [r for r in doc["sweeps"][key] if "error" not in r]
        x = [r["size"] ** 2 if key == "size" else r[key] for r in rows]
        ax = axes[0, col]
        for name, style in (("wall_ms", "o-"), ("visibility_ms", "s--"), ("shade_ms", "^--"), ("cpu_ms", "x-.")):
            if all(name in r for r in rows):
                ax.loglog(x, [max(r[name], 1e-3) for r in rows], style, label=name.replace("_ms", " ms"))
        if x:
            ax.loglog(x, [rows[0]["wall_ms"] * xi / x[0] for xi in x], "k:", label="linear from the first")
        ax.set_xlabel(label)
        ax.set_ylabel("ms")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        ax = axes[1, col]
        for name, style in (("host_peak_bytes", "o-"), ("device_bytes", "s--")):
            ax.loglog(x, [r[name] / 2 ** 20 for r in rows], style, label=name.replace("_bytes", "").replace("_", " "))
        if x:
            ax.loglog(x, [rows[0]["device_bytes"] / 2 ** 20 * xi / x[0] for xi in x], "k:", label="linear from the first")
        ax.set_xlabel(label)
        ax.set_ylabel("MiB")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    pocl = re.search(r"PoCL (\S+)", doc["device"])
    dev = doc["device"].split(" [")[0] + (f", PoCL {pocl.group(1)}" if pocl else "")
    fig.suptitle(f"clrender footprint (x16 unless varied) on {dev}, load {doc['load_before'][0]:.1f}; "
                 f"base {BASE['triangles']} triangles, {BASE['size']}^2 px, {BASE['samples']} samples", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--device", type=int, default=0)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--max-triangles", type=int, default=max(TRIANGLES))
    ap.add_argument("--timeout", type=int, default=900, help="seconds per configuration")
    ap.add_argument("--replot", action="store_true", help="redraw scale.png from --out's scale.json")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.replot:
        with open(os.path.join(a.out, "scale.json")) as f:
            plot(json.load(f), os.path.join(a.out, "scale.png"))
        return
    if a.one:
        tri, size, samples = (int(v) for v in a.one.split(","))
        print(json.dumps(one(tri, size, samples, a.device, a.runs)))
        return
    sweeps = {"triangles": [(n, BASE["size"], BASE["samples"]) for n in TRIANGLES if n <= a.max_triangles],
              "size": [(BASE["triangles"], s, BASE["samples"]) for s in SIZES],
              "samples": [(BASE["triangles"], BASE["size"], s) for s in SAMPLES]}
    doc = {"command": "python docs/scale.py " + " ".join(argv or sys.argv[1:]), "load_before": os.getloadavg(),
           "sweeps": {}}
    for key, configs in sweeps.items():
        doc["sweeps"][key] = []
        for cfg in configs:
            row = spawn(*cfg, a.device, a.runs, a.timeout)
            doc["sweeps"][key].append(row)
            print(key, json.dumps(row), flush=True)
    doc["load_after"] = os.getloadavg()
    doc["device"] = next((r["device"] for rows in doc["sweeps"].values() for r in rows if "device" in r), "?")
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "scale.json"), "w") as f:
        json.dump(doc, f, indent=1)
    plot(doc, os.path.join(a.out, "scale.png"))


if __name__ == "__main__":
    main()
