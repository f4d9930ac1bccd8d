"""`clrender bench --quick`, run once in-process on the default device, and its outputs checked.

The run is `--quick --size 40x40` (quick's counts and timing rule, 40 x 40 instead of quick's own
64 x 64): what these tests check (every method and scene present, every figure finite, the
reference's zeros, supersampling's error falling with the count, the surface references, the
files) does not depend on the size, and 40 x 40 leaves every scene over 100 interior pixels (the
teapot, the smallest, measured 428 at 64 x 64)."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from clrender.bench import accuracy, context, metrics
from clrender.bench import report as bench_report
from conftest import DEVICES, NO_DEVICE

pytestmark = pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)

# figures that are None by design: options of other modes; the second FLIP --quick spares
NONE_ALLOWED = {"field", "edges", "surface_flip", "surface_flip_silhouette"}
QUICK_TEST_SIZE = "40x40"  # the module docstring says why not quick's 64 x 64


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    from clrender.cli.main import main

    root = tmp_path_factory.mktemp("bench")
    out = root / "out"
    rc = main(["bench", "--quick", "--size", QUICK_TEST_SIZE, "--out", str(out), "--cache", str(root / "refs"),
               "--no-progress"])
    assert rc == 0
    doc = json.loads((out / "results.json").read_text())
    doc["records"] = [r for r in doc["records"] if r["section"] == "accuracy"]
    return out, doc


def test_every_method_on_every_scene(quick):
    out, doc = quick
    scenes = {p.stem for p in context.default_scene_dir().glob("*.toml")}
    assert len(scenes) >= 4
    assert doc["sections"]["accuracy"]["skipped"] == []
    seen = {(r["scene"], r["method"], r["samples"]) for r in doc["records"]}
    # methods whose options refuse colour data (a texture): only on the scenes that have it, and said so
    refused = {(s["scene"], s["method"], s["samples"]) for s in doc["sections"]["accuracy"]["not_applicable"]}
    assert {k[0] for k in refused} <= {"checker_plane"}, refused
    assert all(("field=" in k[1] or "edges=neighbours" in k[1]) for k in refused), refused
    assert "Not applicable" in (out / "results.md").read_text() or not refused
    for scene in scenes:
        for m in accuracy.methods():
            for S in (context.QUICK_COUNTS if m.multi else (1,)):
                assert (scene, m.label, S) in seen | refused, (scene, m.label, S)
                assert not ((scene, m.label, S) in seen and (scene, m.label, S) in refused)
        assert (scene, accuracy.REFERENCE_LABEL, 256) in seen
    assert len(doc["records"]) == len(seen)


def test_every_figure_is_finite(quick):
    _, doc = quick
    for r in doc["records"]:
        for key in ("scene", "method", "samples", "rmse", "flip", "time_ms", "device"):
            assert key in r
        for key, value in r.items():
            if value is None:
                silhouette_empty = key.endswith("_silhouette") and r["pixels_silhouette"] == 0
                flip_absent = "flip" in key and not metrics.flip_available()
                assert key in NONE_ALLOWED or silhouette_empty or flip_absent, (r["method"], key)
            elif isinstance(value, float):
                assert math.isfinite(value), (r["scene"], r["method"], key)
        assert r["time_ms"] > 0 and r["wall_ms"] >= r["time_ms"] * 0.5
        assert r["runs"] >= 5 or r["method"] == accuracy.REFERENCE_LABEL
        assert r["pixels_interior"] > 100


def test_metrics_score_a_hand_made_error():
    """What the records' rmse, max_abs and rmse_silhouette mean, on a known error: one channel of one
    interior pixel off by 0.1 gives max_abs 0.1 and rmse 0.1 / sqrt(3 n) over n interior pixels, and
    the silhouette, untouched, 0 (so the reference's zeros below are a measurement, not a tautology)."""
    ref = np.random.default_rng(3).uniform(0.0, 1.0, (6, 8, 3))
    coverage = np.ones((6, 8))
    coverage[0] = 0.0
    silhouette = np.zeros((6, 8), bool)
    silhouette[1] = True
    masks = metrics.region_masks(coverage, silhouette)
    n = int(masks["interior"].sum())
    assert n == 32
    test = ref.copy()
    test[4, 5, 2] += 0.1
    got = metrics.compare(ref, test, masks, flip=False)
    assert math.isclose(got["max_abs"], 0.1, rel_tol=1e-12)
    assert math.isclose(got["rmse"], 0.1 / math.sqrt(3 * n), rel_tol=1e-12)
    assert got["rmse_silhouette"] == 0.0 and got["max_abs_silhouette"] == 0.0
    assert got["pixels_interior"] == n and got["pixels_silhouette"] == 8
    assert metrics.compare(ref, ref, masks, flip=False)["rmse"] == 0.0


def test_the_reference_against_itself_is_zero(quick):
    """The reference's record goes through the same metrics.compare as every method's (checked on a
    known error above), so its zeros say the pipeline scores the reference against itself."""
    _, doc = quick
    refs = [r for r in doc["records"] if r["method"] == accuracy.REFERENCE_LABEL]
    assert len(refs) >= 4
    for r in refs:
        assert r["rmse"] == 0.0 and r["max_abs"] == 0.0 and r["rmse_silhouette"] == 0.0
        if metrics.flip_available():
            assert r["flip"] == 0.0
        assert r["precision"] == "float64" or not doc["device"]["fp64"]


def test_supersample_error_falls_with_samples(quick):
    _, doc = quick
    for scene in {r["scene"] for r in doc["records"]}:
        for label in ("supersample", "supersample normals=linear"):
            curve = sorted((r["samples"], r["rmse"]) for r in doc["records"]
                           if r["scene"] == scene and r["method"] == label)
            errors = [e for _, e in curve]
            assert len(errors) == len(context.QUICK_COUNTS)
            assert all(a > b for a, b in zip(errors, errors[1:])), (scene, label, curve)


def test_surface_references_where_the_scene_has_one(quick):
    _, doc = quick
    by_scene = {r["scene"]: r for r in doc["records"] if r["method"] == "phong"}
    assert "surface_rmse" not in by_scene["teapot"]  # a mesh file: no analytic surface
    for name in ("coarse_sphere", "torus_grazing", "wavy_plane"):
        assert by_scene[name]["surface_rmse"] > 0


def test_device_versions_and_files(quick):
    out, doc = quick
    dev = doc["device"]
    assert dev["label"] and dev["platform_version"]
    assert bool(dev["pocl"]) == ("PoCL" in dev["platform_version"])  # PoCL's release, where it is PoCL
    assert doc["versions"]["numpy"] and doc["command"].startswith("clrender bench")
    assert doc["settings"]["runs"] >= 5 and doc["settings"]["counts"] == list(context.QUICK_COUNTS)
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    rows = [row for row in rows if row["section"] == "accuracy"]
    assert len(rows) == len(doc["records"]) and rows[0]["scene"] and float(rows[0]["time_ms"]) > 0
    md = (out / "results.md").read_text()
    assert "## Accuracy versus time" in md and "| footprint | 16 |" in md
    from PIL import Image

    pngs = [out / "error_vs_time.png"] + [out / s / f for s in {r["scene"] for r in doc["records"]}
                                          for f in ("error_vs_time.png", "grid.png")]
    for p in pngs:
        with Image.open(p) as im:
            assert im.size[0] > 300 and np.asarray(im).std() > 5  # a drawing, not a blank page
    assert not list(out.rglob(".*part*"))


def test_user_errors_write_nothing(tmp_path, capsys):
    from clrender.cli.main import main

    out = tmp_path / "o"
    assert main(["bench", str(tmp_path / "missing.toml"), "--out", str(out)]) == 2
    assert main(["bench", "--out", str(out), "--runs", "3"]) == 2
    assert main(["bench", "--out", str(out), "--methods", "phong,nonsense"]) == 2
    assert main(["bench", "--out", str(out), "--size", "0x5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("clrender: error:") for line in err)
    assert "missing.toml" in err[0] and "--runs" in err[1] and "nonsense" in err[2]
    assert not out.exists()


def test_pareto_front_and_time_to_reach():
    pts = [(1.0, 0.5), (2.0, 0.6), (2.0, 0.2), (4.0, 0.3), (8.0, 0.1), (0.5, 0.9)]
    assert bench_report.pareto_front(pts) == [5, 0, 2, 4]
    recs = [{"method": "m", "samples": s, "time_ms": t, "rmse": e}
            for s, t, e in ((1, 1.0, 0.4), (4, 4.0, 0.1), (16, 16.0, 0.05))]
    assert bench_report.time_to_reach(recs, "m", 0.4) == 1.0
    assert bench_report.time_to_reach(recs, "m", 0.2) == pytest.approx(2.0)  # log-log halfway
    assert bench_report.time_to_reach(recs, "m", 0.01) is None


def test_effects_section(tmp_path):
    """`clrender bench --effects --sections effects`: specialised against generic programs per
    scene (their images within 1e-6) and adaptive against fixed sampling on the wavy plane,
    in the report and results.json (tiny sizes; the figures themselves are a benchmark's)."""
    from clrender.cli.main import main

    out = tmp_path / "out"
    rc = main(["bench", "datasets/bench/wavy_plane.toml", "--quick", "--effects", "--sections", "effects",
               "--effects-size", "48", "--out", str(out), "--cache", str(tmp_path / "refs"), "--no-progress"])
    assert rc == 0
    doc = json.loads((out / "results.json").read_text())
    recs = [r for r in doc["records"] if r["section"] == "effects"]
    spec = [r for r in recs if r["method"] == "specialised/generic"]
    assert len(spec) == 1 and spec[0]["max_abs_diff"] <= 1e-6
    assert spec[0]["speedup_device"] > 0 and math.isfinite(spec[0]["speedup_cpu"])
    fixed16 = [r for r in recs if r["method"] == "fixed x16"]
    assert len(fixed16) == 1 and fixed16[0]["mean_samples"] == 16 and fixed16[0]["rmse"] > 0
    adaptive = [r for r in recs if r["method"].startswith("adaptive")]
    from clrender.adaptive import PILOT_SAMPLES

    # the pilot's points for every covered pixel, the refined ones' samples on top
    assert adaptive and all(PILOT_SAMPLES <= r["mean_samples"] <= PILOT_SAMPLES + r["samples"] for r in adaptive)
    assert doc["sections"]["effects"]["size"] == 48
    md = (out / "results.md").read_text()
    assert "## Specialised against generic programs (48x48)" in md and "wavy plane, 48x48" in md
