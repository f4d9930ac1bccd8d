"""What every bench section shares: the scenes, the timing rule, the report a section returns.

A section is a class with a ``name``, ``configure(parser)`` (its own flags), ``enabled(args)``,
optionally ``check(args)`` (validate flags before anything runs), ``steps(ctx)`` (its share of
the one progress bar) and ``run(ctx) -> SectionReport``.  Every section gets the same
:class:`BenchContext`: the device's renderer, the loaded scenes, the reference cache and
:meth:`BenchContext.measure`, the one timing rule (warm-up, then the median of at least 5 runs
of device time).  clrender/bench/command.py lists the sections and writes what they return.
"""
from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from clrender.errors import ClrenderError
from clrender.options import ShadingOptions

FULL_COUNTS = (1, 4, 9, 16, 36, 64)
QUICK_COUNTS = (1, 4, 16)
QUICK_SIZE = (64, 64)
MIN_RUNS = 5


def default_scene_dir() -> Path:
    """The bench scenes shipped inside the package (datasets/bench, installed as clrender.datasets)."""
    return Path(str(resources.files("clrender.datasets") / "bench"))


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
    cache: Any                  # clrender.bench.ground_truth.ReferenceCache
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
    return replace(scene, shading=ShadingOptions(specular=scene.shading.specular))


def bench_command(args) -> str:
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
