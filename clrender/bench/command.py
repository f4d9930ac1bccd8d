"""`clrender bench`: what accuracy costs in time, one command for every measurement.

    clrender bench [SCENES...] --out DIR [--quick] [--device D] [--size WxH] [--perf] [--effects]

The command runs a list of **report sections** (:data:`SECTIONS`; the interface is described in
clrender/bench/context.py) and writes what they return, once all of them have run:

* ``results.json``: the command, device, PoCL and library versions, the settings, ``records``
  (every section's records: one per scene, method and sample count) and ``sections`` (each
  section's own data);
* ``results.csv``: the records, one row each;
* ``results.md``: each section's Markdown, in order;
* each section's files (plots, image grids).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from importlib import metadata
from pathlib import Path
from typing import Callable

from tqdm import tqdm

from clrender.bench import report as bench_report
from clrender.bench.accuracy import AccuracySection
from clrender.bench.context import (FULL_COUNTS, MIN_RUNS, QUICK_COUNTS, QUICK_SIZE, BenchContext, BenchScene,
                                    bench_command, default_scene_dir)
from clrender.bench.effects import EffectsSection
from clrender.bench.ground_truth import ReferenceCache
from clrender.bench.perf import PerfSection
from clrender.cli.args import add_device_arguments, parse_size
from clrender.devices import device_record, list_devices
from clrender.errors import OptionError, SceneError
from clrender.options import check_size
from clrender.render import get_renderer
from clrender.scene import Scene

SECTIONS = (AccuracySection, PerfSection, EffectsSection)
"""Report sections in the order they run and appear in results.md: the accuracy sweep, --perf
(whole-frame and per-pass figures against VTK) and --effects (specialised programs, adaptive
sampling)."""


# --------------------------------------------------------------------------
# the command
# --------------------------------------------------------------------------
def _load_sections() -> list:
    return [section() for section in SECTIONS]


def configure(parser: argparse.ArgumentParser) -> None:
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
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for pkg in ("clrender", "numpy", "pyopencl", "matplotlib", "flip-evaluator", "pocl-binary-distribution"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = None
    return out


def _shown_path(path: Path) -> str:
    """Relative to the working folder where it is inside it (results stay valid in a clone)."""
    rel = os.path.relpath(Path(path).resolve())
    return str(path) if rel.startswith("..") else rel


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
    if args.runs < MIN_RUNS:
        raise OptionError(f"--runs {args.runs}: at least {MIN_RUNS} timed runs (the median of 5 or more)")
    size = parse_size(args.size) or (QUICK_SIZE if args.quick else None)
    if size:
        check_size(*size)
    if getattr(args, "perf", False) and not args.sections:  # --perf (clrender/bench/perf.py): no accuracy sweep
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
    total = sum(s.steps(ctx) for s in sections)
    tty = sys.stderr.isatty()
    with tqdm(total=total, desc="bench", unit="run", disable=ctx.args.no_progress, file=sys.stderr,
              mininterval=0.2 if tty else 5.0, dynamic_ncols=True) as bar:
        ctx.progress = bar
        reports = [s.run(ctx) for s in sections]
        ctx.progress = None
    return reports


def _write_outputs(ctx, reports, seconds: float) -> None:
    records = [{"section": rep.name, **r} for rep in reports for r in rep.records]
    header = {"command": bench_command(ctx.args), "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
              "seconds": round(seconds, 1), "device": device_record(ctx.device), "versions": _versions(),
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
