"""The accuracy section's report: error-versus-time plots, image grids, tables.

Drawn from the records of :class:`clrender.bench.AccuracySection` (one per
scene, method and sample count).  The headline error of a record is
``rmse``: the RMSE over interior pixels against the model reference of the
method's own normal model, i.e. what the method's sampling costs (every
scene has one).  ``surface_rmse``, against the analytic surface where a
scene has one, adds the mesh's normal-interpolation error; it gets its own
plot panel and table column.  Plots are matplotlib (Agg), log-log, one line
per method through its sample counts, the Pareto front (no other point both
faster and more accurate) marked.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Optional

import numpy as np
from clrender.bench.metrics import error_image, heatmap, FLIP_NOTE, region_masks
from clrender.bench.context import SectionReport
from clrender.devices import pocl_version

STYLE = {  # label -> (colour, marker, line style)
    "flat": ("#7f7f7f", "o", "-"),
    "gouraud": ("#8c564b", "o", "-"),
    "phong": ("#1f77b4", "o", "-"),
    "quadratic": ("#17becf", "o", "-"),
    "toksvig": ("#9467bd", "D", "-"),
    "toksvig normals=linear": ("#c5b0d5", "D", "-"),
    "footprint": ("#d62728", "s", "-"),
    "footprint field=enlarged": ("#ff7f0e", "s", "--"),
    "footprint field=hybrid": ("#bcbd22", "s", "--"),
    "footprint edges=clip": ("#e377c2", "s", ":"),
    "footprint normals=linear": ("#8b0000", "s", "-."),
    "supersample": ("#2ca02c", "^", "-"),
    "supersample normals=linear": ("#98df8a", "^", "-."),
    "reference": ("#000000", "*", "-"),
}

CSV_FIRST = ("section", "scene", "method", "mode", "samples", "rmse", "surface_rmse", "flip",
             "surface_flip", "psnr", "max_abs", "time_ms", "raster_ms", "shade_ms", "wall_ms")


def _style(label: str):
    return STYLE.get(label, ("#444444", "x", "-"))


def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        if v == 0.0:
            return "0"
        if abs(v) >= 1000 or abs(v) < 1e-3:
            return f"{v:.{digits - 1}e}"
        return f"{v:.{digits}g}"
    return str(v)


# --------------------------------------------------------------------------
# analysis
# --------------------------------------------------------------------------
def pareto_front(points) -> list[int]:
    """Indices of the points (time, error) that no other point beats in both, by increasing time."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def _curve(records, label, key="rmse"):
    pts = sorted(((r["samples"], r["time_ms"], r[key]) for r in records
                  if r["method"] == label and r.get(key) is not None), key=lambda p: p[0])
    return pts


def time_to_reach(records, label: str, target: float, key: str = "rmse") -> Optional[float]:
    """Device time (ms) at which ``label``'s curve first reaches ``target``, log-log interpolated."""
    pts = _curve(records, label, key)
    prev = None
    for _, t, e in pts:
        if e <= target:
            if prev is None or prev[1] <= 0 or e <= 0:
                return t
            (t0, e0), (t1, e1) = prev, (t, e)
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0)) if e1 != e0 else 1.0
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
        prev = (t, e)
    return None


def mark_pareto(records, key: str = "rmse") -> None:
    """Set ``pareto`` on every record of one scene (the reference excluded where its error is 0)."""
    pts = [(i, r["time_ms"], r[key]) for i, r in enumerate(records) if r.get(key) and r[key] > 0]
    front = {pts[j][0] for j in pareto_front([(t, e) for _, t, e in pts])}
    for i, r in enumerate(records):
        r["pareto"] = i in front


# --------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------
def _plot_panel(ax, records, key: str, title: str) -> None:
    labels = list(dict.fromkeys(r["method"] for r in records))
    pts = []
    for label in labels:
        curve = [(t, e, s) for s, t, e in _curve(records, label, key) if e is not None and e > 0]
        if not curve:
            continue
        colour, marker, ls = _style(label)
        ts, es, ss = zip(*curve)
        ax.plot(ts, es, ls=ls, marker=marker, color=colour, ms=5, lw=1.4 if label == "footprint" else 1.0,
                label=label)
        if len(curve) > 1:
            for t, e, s in curve:
                ax.annotate(str(s), (t, e), textcoords="offset points", xytext=(3, 3), fontsize=6, color=colour)
        pts += curve
    if pts:
        front = [pts[i] for i in pareto_front([(t, e) for t, e, _ in pts])]
        ft, fe, _ = zip(*front)
        ax.step(ft, fe, where="post", color="k", lw=0.8, alpha=0.5, zorder=0)
        ax.plot(ft, fe, ls="none", marker="o", ms=10, mfc="none", mec="k", mew=0.8, label="Pareto front")
    from matplotlib.ticker import NullFormatter

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("device time per frame (ms): raster + shading, median")
    ax.set_ylabel("RMSE, interior pixels")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="both", alpha=0.25)


def plot_scene(path: Path, name: str, records, has_surface: bool, subtitle: str) -> None:
    """The scene's error-versus-time figure: model reference, and the surface reference where there is one."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("rmse", "against the model reference (same mesh and normal model)")]
    if has_surface:
        panels.append(("surface_rmse", "against the surface reference (analytic normals)"))
    width = 6.0 * len(panels) + 2.4  # room for the legend on the right
    fig, axes = plt.subplots(1, len(panels), figsize=(width, 5.2), squeeze=False)
    for ax, (key, title) in zip(axes[0], panels):
        _plot_panel(ax, records, key, title)
    handles, labels = axes[0][-1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center right", fontsize=7, frameon=False)
    fig.suptitle(f"{name}: error versus time ({subtitle})", fontsize=10)
    fig.subplots_adjust(left=0.8 / width, right=1 - 2.5 / width, bottom=0.11, top=0.86, wspace=0.25)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def plot_overview(path: Path, per_scene: dict, subtitle: str) -> None:
    """Every scene's headline error versus time, one panel each."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(per_scene)
    cols = min(2, n)
    rows = -(-n // cols)
    width, height = 5.6 * cols + 2.4, 4.6 * rows + 0.6
    fig, axes = plt.subplots(rows, cols, figsize=(width, height), squeeze=False)
    for ax, (name, (records, size)) in zip(axes.ravel(), per_scene.items()):
        _plot_panel(ax, records, "rmse", f"{name}, {size} (against the model reference)")
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="center right", fontsize=8, frameon=False)
    fig.suptitle(f"clrender bench: error versus time ({subtitle})", fontsize=11)
    fig.subplots_adjust(left=0.8 / width, right=1 - 2.6 / width, bottom=0.6 / height, top=1 - 0.7 / height,
                        wspace=0.22, hspace=0.35)
    fig.savefig(path, dpi=100, format="png")
    plt.close(fig)


def plot_grid(path: Path, name: str, entries: list, vmax: float) -> None:
    """Renders and error heatmaps: ``entries`` (title, rgb, reference or None), the first the reference."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt


    cols = min(7, len(entries))
    rows = -(-len(entries) // cols)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(1.9 * cols, 2.0 * 2 * rows), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for k, (title, rgb, reference) in enumerate(entries):
        r, c = divmod(k, cols)
        axes[2 * r][c].imshow(np.clip(rgb, 0.0, 1.0), interpolation="nearest")
        axes[2 * r][c].set_title(title, fontsize=6)
        if reference is not None:
            err = error_image(reference, rgb)
            axes[2 * r + 1][c].imshow(heatmap(err, vmax), interpolation="nearest")
            axes[2 * r + 1][c].set_title(f"max {err.max():.3g}", fontsize=6)
    fig.suptitle(f"{name}: renders (largest sample count) and |error| against the model reference of each "
                 f"method's normal model (magma, black 0 to white {vmax:.3g})", fontsize=8, y=0.995)
    fig.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=1 - 0.1 / rows, wspace=0.04, hspace=0.22)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def grid_entries(records, shown: dict, refs) -> list:
    """(title, image, its reference) per method at its largest count, the quadratic model reference first."""
    largest, normals = {}, {}
    for r in records:
        if r["method"] in shown and r["samples"] >= largest.get(r["method"], 0):
            largest[r["method"]] = r["samples"]
            normals[r["method"]] = r["reference_normals"]
    entries = [("reference (model, quadratic)", refs.model["quadratic"], None)]
    for label, rgb in shown.items():
        title = f"{label} x{largest[label]}" if largest[label] > 1 else label
        entries.append((title, rgb, refs.model[normals[label]]))
    return entries


def heat_scale(entries: list, interior: np.ndarray) -> float:
    """Phong's 99th-percentile interior error: the baseline every heatmap is drawn against."""

    for title, rgb, reference in entries:
        if title == "phong" and interior.any():
            return max(float(np.percentile(error_image(reference, rgb)[interior], 99)), 1e-3)
    return 0.1


# --------------------------------------------------------------------------
# tables
# --------------------------------------------------------------------------
def markdown_header(header: dict) -> str:
    dev = header["device"]
    v = header["versions"]
    s = header["settings"]
    lines = ["# clrender bench results", "",
             f"Command: `{header['command']}`  ", f"Created: {header['created']} ({header['seconds']} s)  ",
             f"Device: {dev['name']} ({dev['type']}, {dev['compute_units']} compute units), "
             f"PoCL {dev['pocl'] or '-'}: {dev['platform_version']}  ",
             "Versions: " + ", ".join(f"{k} {val}" for k, val in v.items() if val and k != "platform") + "  ",
             f"Timing: 1 warm-up, then the median of {s['runs']} runs; device time = raster (setup + tiles) + "
             "shading, from OpenCL profiling events; wall = the whole render() call.", ""]
    return "\n".join(lines) + "\n"


SUMMARY_METHODS = ("phong", "quadratic", "toksvig", "toksvig normals=linear", "footprint",
                   "footprint normals=linear", "supersample")


def _summary_rows(records, phong) -> list[str]:
    rows = []
    for label in SUMMARY_METHODS:
        for r in (r for r in records if r["method"] == label):
            gain = None
            if r["time_ms"] > phong["time_ms"] and r is not phong:
                gain = (phong["rmse"] - r["rmse"]) / (r["time_ms"] - phong["time_ms"])
            rows.append(f"| {r['method']} | {r['samples']} | {_fmt(r['time_ms'])} | {_fmt(r['rmse'])} | "
                        f"{_fmt(r['rmse'] / phong['rmse'] if phong['rmse'] else None)} | "
                        f"{_fmt(r['time_ms'] / phong['time_ms'])} | {_fmt(gain)} | "
                        f"{_fmt(r.get('surface_rmse'))} | {_fmt(r['flip'])} |")
    return rows


def scene_summary(name: str, records, has_surface: bool) -> str:
    """Footprint against phong, Toksvig and supersampling on one scene, in numbers."""
    phong = next((r for r in records if r["method"] == "phong"), None)
    out = [f"### {name}: footprint against phong, Toksvig and supersampling", "",
           "RMSE over interior pixels against the model reference of each method's normal model"
           + ("; the surface column against the analytic surface." if has_surface else
              " (no surface reference: a mesh file, or colour data such as a texture)."), ""]
    if phong is None:
        return "\n".join(out + ["(phong was not run)", ""])
    out += ["| method | samples | device ms | RMSE | RMSE / phong | time / phong | RMSE removed per extra ms | "
            "RMSE surface | FLIP |", "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    out += _summary_rows(records, phong)
    out.append("")
    for frac in (0.5, 0.25):
        target = phong["rmse"] * frac
        reach = []
        for label in ("footprint", "footprint normals=linear", "supersample", "toksvig"):
            t = time_to_reach(records, label, target)
            reach.append(f"{label} {_fmt(t) + ' ms' if t else 'never (in this sweep)'}")
        out.append(f"- to reach {frac:g} x phong's RMSE ({_fmt(target)}): " + ", ".join(reach)
                   + f"; phong itself takes {_fmt(phong['time_ms'])} ms")
    front = [f"{r['method']} x{r['samples']}" for r in sorted(records, key=lambda r: r["time_ms"])
             if r.get("pareto")]
    out += [f"- Pareto front (RMSE against the model reference): {', '.join(front)}", ""]
    return "\n".join(out)


def scene_table(name: str, records) -> str:
    head = ("| method | S | device ms | raster ms | shade ms | wall ms | RMSE model | RMSE surface | max abs | "
            "PSNR dB | FLIP | RMSE silhouette | Pareto |")
    out = [f"### {name}: every method", "", head, "|---|---:|" + "---:|" * 10 + ":---:|"]
    for r in records:
        out.append(f"| {r['method']} | {r['samples']} | {_fmt(r['time_ms'])} | {_fmt(r['raster_ms'])} | "
                   f"{_fmt(r['shade_ms'])} | {_fmt(r['wall_ms'])} | {_fmt(r['rmse'])} | "
                   f"{_fmt(r.get('surface_rmse'))} | {_fmt(r['max_abs'])} | {_fmt(r['psnr'])} | "
                   f"{_fmt(r['flip'])} | {_fmt(r['rmse_silhouette'])} | {'*' if r.get('pareto') else ''} |")
    return "\n".join(out) + "\n"


def accuracy_report(ctx, records, skipped, scenes: dict):
    """The SectionReport of the accuracy sweep: markdown, records and the figure writers."""

    subtitle = f"{ctx.device.name}, PoCL {pocl_version(ctx.device) or '?'}"
    sizes = {s.name: f"{s.scene.render.width}x{s.scene.render.height}" for s in ctx.scenes}
    md = ["## Accuracy versus time", "",
          "RMSE: over interior pixels (covered, away from silhouettes) against the model reference (256 "
          "stratified samples per pixel, float64, the same mesh and the method's own normal model): what "
          "the method's sampling costs. RMSE surface: against the surface reference (the analytic surface's "
          "normals), where the scene has one: the mesh's normal interpolation counts too. Silhouette pixels "
          "are reported apart (RMSE silhouette). FLIP: mean over interior pixels, against the model "
          "reference. Plots: `error_vs_time.png` (all scenes), `<scene>/error_vs_time.png`, "
          "`<scene>/grid.png` (renders and error heatmaps).", ""]
    if FLIP_NOTE:
        md += [f"Note: {FLIP_NOTE}.", ""]
    if skipped:
        md += ["Skipped (errors):", ""] + [f"- {s['scene']}: {s['method']} x{s['samples']}: {s['error']}"
                                           for s in skipped] + [""]
    files, overview = {}, {}
    for name, (recs, shown, refs) in scenes.items():
        has_surface = refs.surface is not None
        mark_pareto(recs)
        overview[name] = (recs, sizes[name])
        md += [scene_summary(name, recs, has_surface), scene_table(name, recs)]
        files[f"{name}/error_vs_time.png"] = (lambda p, n=name, r=recs, h=has_surface:
                                              plot_scene(p, n, r, h, f"{subtitle}, {sizes[n]}"))
        entries = grid_entries(recs, shown, refs)
        vmax = heat_scale(entries, region_masks(refs.coverage, refs.silhouette)["interior"])
        files[f"{name}/grid.png"] = lambda p, n=name, e=entries, v=vmax: plot_grid(p, n, e, v)
    if overview:
        files["error_vs_time.png"] = lambda p: plot_overview(p, overview, subtitle)
    return SectionReport("accuracy", "\n".join(md), records, None, files)


def write_csv(path: Path, records) -> None:
    keys = list(CSV_FIRST)
    for r in records:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in records:
            w.writerow({k: (json.dumps(v, sort_keys=True) if isinstance(v, (dict, list)) else v)
                        for k, v in r.items()})
