"""The accuracy section of `clrender bench`: every method at every sample count against the
references of clrender/bench/ground_truth.py, with the metrics of clrender/bench/metrics.py; its
plots and tables are drawn by clrender/bench/report.py."""
from __future__ import annotations

import time
from dataclasses import dataclass

from clrender.bench import report as bench_report
from clrender.bench.context import BenchScene, Measurement, SectionReport, bench_scene
from clrender.bench.ground_truth import compute_references, reference_precision
from clrender.bench.metrics import compare, region_masks
from clrender.errors import OptionError
from clrender.options import normal_model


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
        records, skipped, refused, scenes = [], [], [], {}
        chosen = self.selected(ctx.args)
        for bs in ctx.scenes:
            rec, skip, shown, refs = self._scene(ctx, bs, chosen)
            records += rec
            skipped += [s for s in skip if not s["refused"]]
            refused += [s for s in skip if s["refused"]]
            scenes[bs.name] = (rec, shown, refs)
        report = bench_report.accuracy_report(ctx, records, skipped, scenes)
        if refused:  # a method's option refusing the scene's colour data (a texture, scalars): by design
            report.markdown += "\n".join(["", "Not applicable (the method refuses the scene's colour data):", ""]
                                         + [f"- {s['scene']}: {s['method']} x{s['samples']}: {s['error']}"
                                            for s in refused] + [""])
        report.data = {"skipped": skipped, "not_applicable": refused, "methods": [m.label for m in chosen],
                       "counts": list(ctx.counts)}
        return report

    def _scene(self, ctx, bs: BenchScene, chosen):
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
        data = any(getattr(o, "colors", None) is not None for o in scene.objects)
        skipped = [{"scene": k[0], "method": k[1], "samples": k[2], "error": str(e),
                    "refused": data and isinstance(e, OptionError)} for k, e in failed.items()]
        ctx.step(f"{bs.name}: reference")
        records.append(self._reference_record(ctx, bs, scene, refs, masks))
        return records, skipped, shown, refs

    def _reference_record(self, ctx, bs, scene, refs, masks) -> dict:
        """The model reference rendered once more and compared with the (cached) one: its error must be
        zero.  One timed run: it is not a method, and at 256 samples it is the sweep's slowest render."""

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
        res = m.result
        rgb = res.rgb if rgb is None else rgb
        model = normal_model(res.options)
        rec = {"scene": bs.name, "method": label, "mode": res.mode, "samples": S,
               "normals": normal_model(res.options),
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


