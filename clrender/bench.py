"""`clrender bench`: what accuracy costs in time.

    clrender bench [SCENES...] --out DIR [--quick] [--device D] [--size WxH]

The command is a list of **report sections** (:data:`SECTIONS`), each a class
with a ``name``, ``configure(parser)`` (its own flags), ``enabled(args)``,
optionally ``check(args)`` (validate flags before anything runs), ``steps(ctx)``
(its share of the one progress bar) and ``run(ctx) -> SectionReport``.  Every section
gets the same :class:`BenchContext`: the device's renderer, the loaded
scenes, the reference cache and :meth:`BenchContext.measure`, the one timing
rule (warm-up, then the median of at least 5 runs of device time).  The
bench writes what the sections return, once all of them have run:

* ``results.json``: the command, device, PoCL and library versions, the
  settings, ``records`` (every section's records: one per scene, method and
  sample count) and ``sections`` (each section's own data);
* ``results.csv``: the records, one row each;
* ``results.md``: each section's Markdown, in order;
* each section's files (plots, image grids).

The accuracy section (:class:`AccuracySection`, this module) sweeps every
method at every sample count against the references of
:mod:`clrender.references` with the metrics of :mod:`clrender.metrics`; its
plots and tables are drawn by :mod:`clrender.bench_report`.

Another section (specialised against generic programs, ``--perf``) is a
class named in :data:`SECTIONS` ("module:Class")::

    class PerfSection:
        name = "perf"
        def configure(self, parser):
            parser.add_argument("--perf", action="store_true", help="...")
        def enabled(self, args):
            return args.perf
        def steps(self, ctx):
            return len(ctx.scenes)
        def run(self, ctx):
            rows = []
            for bs in ctx.scenes:
                m = ctx.measure(bench_scene(bs.scene), "footprint", 16)
                rows.append({"scene": bs.name, "method": "footprint", "samples": 16, **m.as_record()})
                ctx.step(bs.name)
            return SectionReport("perf", "## Performance\n...", records=rows, files={})

Its records land in results.json and results.csv with ``section`` set to its
name; ``--sections perf`` runs it alone.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import re
import statistics
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Optional

from .errors import ClrenderError, OptionError

SECTIONS = [
    "clrender.bench:AccuracySection",
    "clrender.perf:PerfSection",  # --perf: issue 7's figures
    "clrender.effects:EffectsSection",  # --effects: issue 6's figures
]
"""Report sections in the order they run and appear in results.md ("module:Class")."""

FULL_COUNTS = (1, 4, 9, 16, 36, 64)
QUICK_COUNTS = (1, 4, 16)
QUICK_SIZE = (64, 64)
MIN_RUNS = 5


def default_scene_dir() -> Path:
    """datasets/bench of the working directory (a checkout), else of the source tree this
    module sits in (an editable install)."""
    here = Path.cwd() / "datasets" / "bench"
    if here.is_dir():
        return here
    return Path(__file__).resolve().parent.parent / "datasets" / "bench"


# --------------------------------------------------------------------------
# the context every section shares
# --------------------------------------------------------------------------
@dataclass
class BenchScene:
    """A scene of the sweep: ``name`` (the file's stem, the output folder) and the loaded Scene."""

    name: str
    path: Path
    scene: Any


@dataclass
class Measurement:
    """Timings of one method: medians over ``runs`` (ms) and the last run's result."""

    result: Any
    time_ms: float            # device time: raster (setup + tiles) + shading
    raster_ms: float
    shade_ms: float
    wall_ms: float            # the whole render() call, host work and transfers included
    runs_ms: list

    def as_record(self) -> dict:
        return {"time_ms": self.time_ms, "raster_ms": self.raster_ms, "shade_ms": self.shade_ms,
                "wall_ms": self.wall_ms, "runs_ms": self.runs_ms, "runs": len(self.runs_ms)}


@dataclass
class SectionReport:
    """What a section hands back; nothing is written until every section has run.

    records : rows for results.json's ``records`` and results.csv
    data : JSON-able, stored as results.json ``sections[name]``
    markdown : appended to results.md
    files : relative path -> function(path) that writes it
    """

    name: str
    markdown: str = ""
    records: list = field(default_factory=list)
    data: Any = None
    files: dict = field(default_factory=dict)


@dataclass
class BenchContext:
    """What every section gets: the parsed arguments, the output folder, the device's renderer and
    DeviceInfo, the scenes, the reference cache, the timing settings and the progress bar.  Time with
    :meth:`measure` (one method) or :meth:`measure_many` (several, round-robin), so that every section
    follows one rule; call :meth:`step` once per unit of work the section's ``steps`` announced."""

    args: argparse.Namespace
    out: Path
    renderer: Any
    device: Any                 # clrender.devices.DeviceInfo
    scenes: list
    cache: Any                  # clrender.references.ReferenceCache
    runs: int
    counts: tuple
    quick: bool
    progress: Any = None

    def measure(self, scene, mode: str, samples: int, **options) -> Measurement:
        """Warm-up (builds the program), then the medians of ``runs`` renders."""
        render = self.renderer.render
        render(scene, mode=mode, samples=samples, **options)
        device, raster, shade, wall = [], [], [], []
        result = None
        for _ in range(self.runs):
            t0 = time.perf_counter()
            result = render(scene, mode=mode, samples=samples, **options)
            wall.append((time.perf_counter() - t0) * 1e3)
            t = result.timings
            raster.append(t["raster_setup_ms"] + t["raster_ms"])
            shade.append(t["shade_ms"])
            device.append(raster[-1] + shade[-1])
        med = statistics.median
        return Measurement(result, med(device), med(raster), med(shade), med(wall), [round(v, 4) for v in device])

    def measure_many(self, jobs: dict):
        """Round-robin timing of several methods: a warm-up round, then ``runs`` timed rounds, so a
        burst of load from elsewhere on the machine falls on every method alike.

        Parameters
        ----------
        jobs : dict key -> (scene, mode, samples, options dict)

        Returns
        -------
        (dict key -> Measurement, dict key -> the ClrenderError or ImportError that stopped it)
        """
        runs = {key: [] for key in jobs}
        last, failed = {}, {}
        for rnd in range(self.runs + 1):
            for key, (scene, mode, samples, options) in jobs.items():
                self.step(f"{key[0]}: {key[1]} x{samples}" if isinstance(key, tuple) else str(key))
                if key in failed:
                    continue
                try:
                    t0 = time.perf_counter()
                    result = self.renderer.render(scene, mode=mode, samples=samples, **options)
                    wall = (time.perf_counter() - t0) * 1e3
                except (ClrenderError, ImportError) as err:
                    failed[key] = err
                    continue
                if rnd:  # round 0 is the warm-up: program builds, first uploads
                    t = result.timings
                    runs[key].append((t["raster_setup_ms"] + t["raster_ms"], t["shade_ms"], wall))
                    last[key] = result
        out = {}
        med = statistics.median
        for key, rows in runs.items():
            if key in failed or not rows:
                continue
            raster, shade, wall = zip(*rows)
            device = [a + b for a, b in zip(raster, shade)]
            out[key] = Measurement(last[key], med(device), med(raster), med(shade), med(wall),
                                   [round(v, 4) for v in device])
        return out, failed

    def step(self, text: str = "") -> None:
        if self.progress is not None:
            if text:
                self.progress.set_postfix_str(text, refresh=False)
            self.progress.update(1)


def bench_scene(scene):
    """The scene with the file's [shading] reset to the defaults (a method's options are its own);
    the specular model is a property of the scene and stays."""
    from .scene import ShadingOptions

    return replace(scene, shading=ShadingOptions(specular=scene.shading.specular))


# --------------------------------------------------------------------------
# the accuracy section
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Method:
    """One line of the error-versus-time plot: a mode with fixed options, at one or more counts."""

    label: str
    mode: str
    options: tuple = ()        # (name, value) pairs beyond the ShadingOptions defaults
    multi: bool = False        # swept over the sample counts

    def opts(self) -> dict:
        return dict(self.options)


def methods() -> list[Method]:
    """The sweep of issue 4: classic modes, the Toksvig competitor, footprint with each field, with
    clipped edges and both normal modes, supersampling with both normal modes.  Unlabelled options
    are the defaults (footprint: quad footprint, quadratic normals, field extend, enlarged edges)."""
    return [
        Method("flat", "flat"),
        Method("gouraud", "gouraud"),
        Method("phong", "phong"),
        Method("quadratic", "quadratic"),
        Method("toksvig", "toksvig", (("normals", "quadratic"),)),
        Method("toksvig normals=linear", "toksvig", (("normals", "linear"),)),
        Method("footprint", "footprint", (), True),
        Method("footprint field=enlarged", "footprint", (("field", "enlarged"),), True),
        Method("footprint field=hybrid", "footprint", (("field", "hybrid"),), True),
        Method("footprint edges=clip", "footprint", (("edges", "clip"),), True),
        Method("footprint edges=neighbours", "footprint", (("edges", "neighbours"),), True),
        Method("footprint normals=linear", "footprint", (("normals", "linear"),), True),
        Method("supersample", "supersample", (("normals", "quadratic"),), True),
        Method("supersample normals=linear", "supersample", (("normals", "linear"),), True),
    ]


REFERENCE_LABEL = "reference"


class AccuracySection:
    """Every method at every sample count: error against the references, time on the device."""

    name = "accuracy"

    def configure(self, parser) -> None:
        parser.add_argument("--methods", default=None,
                            help="comma-separated method labels to run (default: all; see results.md)")

    def enabled(self, args) -> bool:
        return True

    def check(self, args) -> None:
        """Validate the section's flags before anything is measured or written."""
        self.selected(args)

    def selected(self, args) -> list[Method]:
        chosen = methods()
        if getattr(args, "methods", None):
            wanted = [w.strip() for w in args.methods.split(",") if w.strip()]
            known = {m.label for m in chosen}
            for w in wanted:
                if w not in known:
                    raise OptionError(f"--methods {w!r}: unknown method (known: {', '.join(sorted(known))})")
            chosen = [m for m in chosen if m.label in wanted]
        return chosen

    def steps(self, ctx) -> int:
        per_scene = sum(len(ctx.counts) if m.multi else 1 for m in self.selected(ctx.args))
        return len(ctx.scenes) * (per_scene * (ctx.runs + 1) + 2)

    def run(self, ctx) -> SectionReport:
        from . import bench_report

        records, skipped, scenes = [], [], {}
        chosen = self.selected(ctx.args)
        for bs in ctx.scenes:
            rec, skip, shown, refs = self._scene(ctx, bs, chosen)
            records += rec
            skipped += skip
            scenes[bs.name] = (rec, shown, refs)
        report = bench_report.accuracy_report(ctx, records, skipped, scenes)
        report.data = {"skipped": skipped, "methods": [m.label for m in chosen], "counts": list(ctx.counts)}
        return report

    def _scene(self, ctx, bs: BenchScene, chosen):
        from .metrics import region_masks
        from .references import compute_references

        scene = bench_scene(bs.scene)
        ctx.step(f"{bs.name}: references")
        refs = compute_references(ctx.renderer, scene, cache=ctx.cache)
        masks = region_masks(refs.coverage, refs.silhouette)
        jobs = {(bs.name, m.label, S): (scene, m.mode, S, m.opts())
                for m in chosen for S in (ctx.counts if m.multi else (1,))}
        measured, failed = ctx.measure_many(jobs)
        records, shown = [], {}
        for key, m in measured.items():
            records.append(self._record(ctx, bs, scene, key[1], key[2], m, refs, masks))
            shown[key[1]] = m.result.rgb  # counts ascend: the largest stays
        skipped = [{"scene": k[0], "method": k[1], "samples": k[2], "error": str(e)} for k, e in failed.items()]
        ctx.step(f"{bs.name}: reference")
        records.append(self._reference_record(ctx, bs, scene, refs, masks))
        return records, skipped, shown, refs

    def _reference_record(self, ctx, bs, scene, refs, masks) -> dict:
        """The model reference rendered once more and compared with the (cached) one: its error must be
        zero.  One timed run: it is not a method, and at 256 samples it is the sweep's slowest render."""
        from .references import reference_precision

        precision = reference_precision(ctx.renderer)
        t0 = time.perf_counter()
        res = ctx.renderer.render(scene, mode="supersample", samples=refs.samples, pattern="stratified",
                                  normals="quadratic", precision=precision)
        wall = (time.perf_counter() - t0) * 1e3
        t = res.timings
        raster = t["raster_setup_ms"] + t["raster_ms"]
        m = Measurement(res, raster + t["shade_ms"], raster, t["shade_ms"], wall, [round(raster + t["shade_ms"], 4)])
        rgb = res.rgb_native if res.rgb_native is not None else res.rgb
        rec = self._record(ctx, bs, scene, REFERENCE_LABEL, refs.samples, m, refs, masks, rgb=rgb)
        rec["reference_cached"] = bool(refs.info["model_quadratic"]["cached"])
        return rec

    def _record(self, ctx, bs, scene, label, S, m: Measurement, refs, masks, rgb=None) -> dict:
        from .metrics import compare
        from .references import normal_model

        res = m.result
        rgb = res.rgb if rgb is None else rgb
        model = normal_model(res.options)
        rec = {"scene": bs.name, "method": label, "mode": res.mode, "samples": S,
               "normals": res.options.normals if res.mode in ("footprint", "supersample", "toksvig") else
               ("quadratic" if res.mode == "quadratic" else "linear"),
               "field": res.options.field if res.mode == "footprint" else None,
               "edges": res.options.edges if res.mode == "footprint" else None,
               "precision": res.options.precision, "reference_normals": model,
               "width": scene.render.width, "height": scene.render.height,
               "triangles": int(res.info.get("triangles_in", 0)),
               "prepare_info": {k: v for k, v in res.info.items() if isinstance(v, (bool, int, float, str))},
               **m.as_record(),
               "msamples_per_s": scene.render.width * scene.render.height * S / max(m.shade_ms, 1e-9) / 1e3}
        rec.update(compare(refs.model[model], rgb, masks))
        if refs.surface is not None:  # --quick spares the second FLIP (about as costly as the render)
            rec.update(compare(refs.surface, rgb, masks, flip=not ctx.quick, prefix="surface_"))
        rec["device"] = ctx.device.label
        return rec


# --------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------
def _load_sections() -> list:
    out = []
    for spec in SECTIONS:
        module, _, cls = spec.partition(":")
        out.append(getattr(importlib.import_module(module), cls)())
    return out


def configure(parser: argparse.ArgumentParser) -> None:
    from .cli_render import add_device_arguments

    parser.add_argument("scenes", nargs="*", metavar="SCENE",
                        help="scene files (default: every datasets/bench/*.toml)")
    parser.add_argument("--out", "-o", required=True, help="output folder (created)")
    parser.add_argument("--quick", action="store_true",
                        help=f"about a minute: {QUICK_SIZE[0]}x{QUICK_SIZE[1]} pixels, samples "
                             f"{', '.join(map(str, QUICK_COUNTS))}")
    parser.add_argument("--size", default=None, help="WxH for every scene (default: each file's own)")
    parser.add_argument("--runs", type=int, default=MIN_RUNS, help=f"timed runs after the warm-up (>= {MIN_RUNS})")
    parser.add_argument("--cache", default=None,
                        help="reference cache folder (default: $CLRENDER_CACHE or ~/.cache/clrender/refs)")
    parser.add_argument("--no-cache", action="store_true", help="compute references afresh, store none")
    parser.add_argument("--sections", default=None,
                        help="comma-separated report sections to run (default: every enabled one)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_device_arguments(parser)
    for section in _load_sections():
        section.configure(parser)


def _scenes(args, size) -> list[BenchScene]:
    from .errors import SceneError
    from .scene import Scene

    paths = [Path(p) for p in args.scenes] or sorted(default_scene_dir().glob("*.toml"))
    if not paths:
        raise SceneError(f"no scene files given and none in {default_scene_dir()}")
    out, names = [], set()
    for p in paths:
        scene = Scene.from_file(p)
        if size:
            scene = scene.with_size(*size)
        name = p.stem
        k = 2
        while name in names:  # two files of one name from different folders
            name = f"{p.stem}_{k}"
            k += 1
        names.add(name)
        out.append(BenchScene(name, p, scene))
    return out


def _versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version(), "platform": platform.platform()}
    for pkg in ("clrender", "numpy", "pyopencl", "matplotlib", "flip-evaluator", "pocl-binary-distribution"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def pocl_version(info) -> Optional[str]:
    m = re.search(r"PoCL (\S+)", f"{info.platform_version} {info.driver_version}")
    return m.group(1) if m else None


def _device_record(info) -> dict:
    return {"label": info.label, "name": info.name, "platform": info.platform,
            "platform_version": info.platform_version, "driver_version": info.driver_version,
            "pocl": pocl_version(info), "type": info.type, "compute_units": info.compute_units,
            "fp64": info.fp64}


def _shown_path(path: Path) -> str:
    """Relative to the working folder where it is inside it (results stay valid in a clone)."""
    rel = os.path.relpath(Path(path).resolve())
    return str(path) if rel.startswith("..") else rel


def _command(args) -> str:
    parts = ["clrender", "bench", *args.scenes, "--out", str(args.out)]
    for flag in ("quick", "no_cache", "no_progress"):
        if getattr(args, flag, False):
            parts.append("--" + flag.replace("_", "-"))
    for flag in ("size", "device", "cache", "sections", "methods"):
        if getattr(args, flag, None):
            parts += ["--" + flag, str(getattr(args, flag))]
    if args.runs != MIN_RUNS:
        parts += ["--runs", str(args.runs)]
    return " ".join(parts)


def _check_out(path: str) -> Path:
    out = Path(path).expanduser()
    if out.exists() and not out.is_dir():
        raise OptionError(f"--out {path}: exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OptionError(f"--out {path}: cannot create the folder ({err.strerror})") from None
    return out


def _chosen_sections(args) -> list:
    sections = _load_sections()
    if args.sections:
        wanted = [s.strip() for s in args.sections.split(",") if s.strip()]
        known = {s.name for s in sections}
        for w in wanted:
            if w not in known:
                raise OptionError(f"--sections {w!r}: unknown section (known: {', '.join(sorted(known))})")
        return [s for s in sections if s.name in wanted]
    return [s for s in sections if s.enabled(args)]


def run(args) -> int:
    from .cli_render import parse_size
    from .devices import list_devices
    from .references import ReferenceCache
    from .render import _check_size, get_renderer

    if args.runs < MIN_RUNS:
        raise OptionError(f"--runs {args.runs}: at least {MIN_RUNS} timed runs (the median of 5 or more)")
    size = parse_size(args.size) or (QUICK_SIZE if args.quick else None)
    if size:
        _check_size(*size)
    if getattr(args, "perf", False) and not args.sections:  # --perf (clrender/perf.py): no accuracy sweep
        args.sections = ",".join(s.name for s in _load_sections() if s.enabled(args) and s.name != "accuracy")
    sections = _chosen_sections(args)
    for section in sections:
        if hasattr(section, "check"):
            section.check(args)
    scenes = _scenes(args, size)
    out = _check_out(args.out)
    renderer = get_renderer(args.device)
    device = list_devices()[renderer.device_index]
    cache = ReferenceCache(None) if args.no_cache else (
        ReferenceCache(args.cache) if args.cache else ReferenceCache())
    ctx = BenchContext(args, out, renderer, device, scenes, cache, args.runs,
                       QUICK_COUNTS if args.quick else FULL_COUNTS, bool(args.quick))
    t0 = time.perf_counter()
    reports = _run_sections(ctx, sections)
    _write_outputs(ctx, reports, time.perf_counter() - t0)
    print(f"clrender bench: {sum(len(r.records) for r in reports)} records in "
          f"{time.perf_counter() - t0:.0f} s on {device.label}; wrote {out}/results.md", file=sys.stderr)
    return 0


def _run_sections(ctx, sections) -> list:
    from tqdm import tqdm

    total = sum(s.steps(ctx) for s in sections)
    tty = sys.stderr.isatty()
    with tqdm(total=total, desc="bench", unit="run", disable=ctx.args.no_progress, file=sys.stderr,
              mininterval=0.2 if tty else 5.0, dynamic_ncols=True) as bar:
        ctx.progress = bar
        reports = [s.run(ctx) for s in sections]
        ctx.progress = None
    return reports


def _write_outputs(ctx, reports, seconds: float) -> None:
    from . import bench_report

    records = [{"section": rep.name, **r} for rep in reports for r in rep.records]
    header = {"command": _command(ctx.args), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
              "seconds": round(seconds, 1), "device": _device_record(ctx.device), "versions": _versions(),
              "settings": {"quick": ctx.quick, "runs": ctx.runs, "warmup": 1, "counts": list(ctx.counts),
                           "size": ctx.args.size or (f"{QUICK_SIZE[0]}x{QUICK_SIZE[1]}" if ctx.quick else None),
                           "scenes": {s.name: _shown_path(s.path) for s in ctx.scenes}}}
    doc = {**header, "records": records, "sections": {r.name: r.data for r in reports}}
    writers: dict[str, Callable[[Path], None]] = {
        "results.json": lambda p: p.write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n"),
        "results.csv": lambda p: bench_report.write_csv(p, records),
        "results.md": lambda p: p.write_text(bench_report.markdown_header(header)
                                             + "\n".join(r.markdown for r in reports)),
    }
    for rep in reports:
        writers.update(rep.files)
    for rel, write in writers.items():
        path = ctx.out / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.part{path.suffix}")
        try:
            write(tmp)
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
