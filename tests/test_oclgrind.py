"""Every kernel runs clean under Oclgrind (issue 8: memory safety).

Oclgrind (the Debian package) simulates an OpenCL device and checks every
memory access of every work-item: out-of-bounds and invalid accesses always,
data races with --data-races, uses of uninitialised values with
--uninitialized.  Under `oclgrind python ...` its simulator is the only
OpenCL platform in the process, so this file re-runs itself as a driver
(``python tests/test_oclgrind.py JOB DIR``) under oclgrind: tiny images
(8 x 8, 4 samples), every kernel of raster.cl (both rasteriser variants,
1 and 4 samples, both projections), shade.cl in every mode, normal field,
edge policy, barycentric form, footprint shape, precision and lane width
(the adaptive pair included), and every kernel of mathtest.cl in both
precisions.  Each test requires zero Oclgrind reports and checks that every
``__kernel`` of its source ran:

* raster.cl, and shade.cl behind the real raster pass: --data-races;
* shade.cl alone, on the visibility buffers the raster job saved, and
  mathtest.cl: --data-races --uninitialized;
* raster.cl under --uninitialized too, where Oclgrind survives it (below).

Workarounds for Oclgrind 21.10 itself, each reproduced on a three-line kernel
while writing this test:

* programs are built with -cl-opt-disable: the optimiser's inlining emits
  ``llvm.experimental.noalias.scope.decl``, which Oclgrind 21.10 cannot run
  (every PARALLEL shade.cl build failed to create its kernel), and on
  optimised vector code the uninitialised-value plugin reports vectors
  assembled from scalars as uninitialised (Oclgrind issue #126);
* the driver keeps every buffer alive: when a released buffer's slot is
  reused by a larger buffer, the plugin keeps the old size's shadow and
  reports every write past it as uninitialised;
* the plugin segfaults inside Oclgrind on some of raster.cl's vector code
  (at optimisation in setup_triangles; since raster.cl's rewrite, at -O0 in
  transform_vertices): that test is an xfail naming the crash, never a pass,
  and raster.cl's accesses and races are still checked by the --data-races
  run.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve()
KERNELS = HERE.parent.parent / "kernels"
OCLGRIND = shutil.which("oclgrind")
# 8 x 8: still 8 shading work-groups (rows) at every lane width, lanes left idle at 16, and a partial
# GPU tile (16); one pixel per work-item simulates 4x fewer work-items than at 16 x 16
W = H = 8
SAMPLES = 4

# (name, render options): every mode and the footprint's open choices at the default lane width
# (Oclgrind's device has both the CPU and the GPU type bits: clrender gives it the CPU builds,
# 8 lanes), then one pixel per work-item (the GPU builds) and 16 lanes (AVX-512 builds).
SHADE_RUNS = [
    ("flat", {"mode": "flat"}),
    ("gouraud", {"mode": "gouraud"}),
    ("phong", {"mode": "phong"}),
    ("quadratic", {"mode": "quadratic"}),
    ("supersample", {"mode": "supersample", "samples": SAMPLES}),
    ("toksvig", {"mode": "toksvig", "samples": SAMPLES}),
    ("footprint-extend", {"mode": "footprint", "samples": SAMPLES, "field": "extend"}),
    ("footprint-hybrid", {"mode": "footprint", "samples": SAMPLES, "field": "hybrid"}),
    ("footprint-enlarged", {"mode": "footprint", "samples": SAMPLES, "field": "enlarged"}),
    ("footprint-clip", {"mode": "footprint", "samples": SAMPLES, "edges": "clip"}),
    ("footprint-sides", {"mode": "footprint", "samples": SAMPLES, "barycentric": "sides", "normals": "linear"}),
    ("footprint-kahan", {"mode": "footprint", "samples": SAMPLES, "barycentric": "kahan"}),
    ("footprint-ellipse", {"mode": "footprint", "samples": SAMPLES, "footprint": "ellipse"}),
    ("footprint-adaptive", {"mode": "footprint", "samples": SAMPLES, "adaptive": 0.01}),
    ("footprint-float64", {"mode": "footprint", "samples": SAMPLES, "precision": "float64"}),
    ("phong-specular-phong", {"mode": "phong", "specular": "phong"}),
    ("phong-generic", {"mode": "phong", "specialize": False}),
    ("footprint-lanes1", {"mode": "footprint", "samples": SAMPLES, "lanes": 1}),
    ("footprint-enlarged-lanes1", {"mode": "footprint", "samples": SAMPLES, "field": "enlarged", "lanes": 1}),
    ("supersample-lanes1", {"mode": "supersample", "samples": SAMPLES, "lanes": 1}),
    ("gouraud-lanes1", {"mode": "gouraud", "lanes": 1}),
    ("toksvig-lanes1", {"mode": "toksvig", "samples": SAMPLES, "lanes": 1}),
    ("footprint-float64-lanes1", {"mode": "footprint", "samples": SAMPLES, "precision": "float64", "lanes": 1}),
    ("footprint-adaptive-lanes1", {"mode": "footprint", "samples": SAMPLES, "adaptive": 0.01, "lanes": 1}),
    ("footprint-lanes16", {"mode": "footprint", "samples": SAMPLES, "lanes": 16}),
    ("supersample-lanes16", {"mode": "supersample", "samples": SAMPLES, "lanes": 16}),
    ("gouraud-lanes16", {"mode": "gouraud", "lanes": 16}),
    ("footprint-float64-lanes8", {"mode": "footprint", "samples": SAMPLES, "precision": "float64", "lanes": 8}),
    ("footprint-neighbours", {"mode": "footprint", "samples": SAMPLES, "edges": "neighbours"}),
]
PROJECTIONS = ("perspective", "parallel")
# parallel views change only the rays and the view vector: a few runs cover them
PARALLEL_RUNS = ("phong", "gouraud", "supersample", "toksvig", "footprint-extend", "footprint-ellipse",
                 "footprint-lanes1", "footprint-float64", "footprint-neighbours")


# one pixel per work-item is 8x the work-items to simulate: the slow uninitialised-value run
# takes two of those builds (a footprint and a classic mode cover the VW = 1 macros)
SLOW_UNDER_UNINITIALIZED = ("footprint-enlarged-lanes1", "supersample-lanes1", "toksvig-lanes1",
                            "footprint-float64-lanes1", "footprint-adaptive-lanes1")


def shade_runs(projection: str, uninitialized: bool = False) -> list:
    return [(n, o) for n, o in SHADE_RUNS if (projection == "perspective" or n in PARALLEL_RUNS)
            and not (uninitialized and n in SLOW_UNDER_UNINITIALIZED)]


def kernels_in(source: str) -> set:
    return set(re.findall(r"__kernel\s+void\s+(\w+)", (KERNELS / source).read_text()))


# ---------------------------------------------------------------- the driver (runs under oclgrind)

def _scene(projection: str):
    """A sphere over a plane, a directional and a point light: every triangle kind of the tiles."""
    from clrender import meshes
    from clrender.scene import Camera, Light, Material, Scene, SceneObject

    objects = [SceneObject(meshes.uv_sphere(0.7, 10, 6, center=(0.0, 0.0, 0.3))),
               SceneObject(meshes.wavy_plane(3.0, 4, 0.1, 2.0, center=(0.0, 0.0, -0.5)),
                           Material(color=(0.3, 0.7, 0.9), n=12.0))]
    lights = [Light("directional", direction=(-1.0, -1.0, -1.0)),
              Light("point", position=(2.0, 1.0, 3.0), intensity=0.5)]
    camera = Camera(position=(0.4, -2.5, 2.5), view_up=(0.0, 0.0, 1.0), projection=projection, parallel_scale=1.2)
    return Scene(objects=objects, lights=lights, camera=camera).with_size(W, H)


def _trace_kernels(ran: set):
    """Record every kernel enqueued through the one builder."""
    import clrender.programs as programs

    real = programs.get_kernel

    def traced(ctx, device, name, kernel, defines=None):
        ran.add(kernel)
        return real(ctx, device, name, kernel, defines)

    for module in ("clrender.programs", "clrender.raster", "clrender.shade", "clrender.adaptive",
                   "clrender.neighbours", "clrender.mathtest"):
        mod = sys.modules.get(module) or __import__(module, fromlist=["x"])
        if getattr(mod, "get_kernel", None) is real:
            mod.get_kernel = traced


def _job_raster(out_dir: Path) -> dict:
    """Renders through both rasterisers; saves each shade run's visibility buffer and inputs."""
    import numpy as np
    import pyopencl as cl

    from clrender.camera import ray_camera
    from clrender.patterns import sample_offsets
    from clrender.render import get_renderer

    ran: set = set()
    _trace_kernels(ran)
    renderer = get_renderer(0)
    saved = {}
    for per_pixel in (True, False):
        renderer.rasterizer.per_pixel = per_pixel
        for projection in PROJECTIONS:
            scene = _scene(projection)
            for S in (1, SAMPLES):
                prepared = renderer.prepare(scene, scene.shading)
                offsets = sample_offsets("stratified", S)
                vis_buf, _, _ = renderer.rasterizer.visibility(prepared, ray_camera(scene, W, H), W, H, offsets)
                vis = np.empty(W * H * S, np.int32)
                cl.enqueue_copy(renderer.queue, vis, vis_buf)
                key = f"{projection}-{S}"
                if per_pixel:
                    np.save(out_dir / f"vis-{key}.npy", vis)
                else:  # the two rasterisers agree
                    ref = np.load(out_dir / f"vis-{key}.npy")
                    saved[f"rasterizers-agree-{key}"] = bool(np.array_equal(ref, vis))
                saved[f"covered-{key}"] = int((vis >= 0).sum())
    return {"ran": sorted(ran), **saved}


def _job_shade(out_dir: Path) -> dict:
    """Every shading run on both projections, through the renderer (raster included)."""
    import numpy as np

    from clrender.render import get_renderer

    ran: set = set()
    _trace_kernels(ran)
    renderer = get_renderer(0)
    finite = {}
    for projection in PROJECTIONS:
        scene = _scene(projection)
        for name, opts in shade_runs(projection):
            res = renderer.render(scene, **opts)
            finite[f"{projection}-{name}"] = bool(np.isfinite(res.rgb).all())
    return {"ran": sorted(ran), "finite": finite}


def _job_shade_only(out_dir: Path) -> dict:
    """The shading kernels alone, on the visibility buffers the raster job saved (the
    uninitialised-value plugin cannot always run the raster kernels, see the module docstring)."""
    import numpy as np
    import pyopencl as cl

    from clrender.camera import ray_camera
    from clrender.effects import derive_effects
    from clrender.lights import pack_lights
    from clrender.patterns import sample_offsets
    from clrender.prepare import pack_materials
    from clrender.render import get_renderer
    from clrender.options import check_options, effective_samples
    from clrender.shade import lighting_defines

    ran: set = set()
    _trace_kernels(ran)
    renderer = get_renderer(0)
    finite = {}
    for projection in PROJECTIONS:
        scene = _scene(projection)
        raycam = ray_camera(scene, W, H)
        for name, opts in shade_runs(projection, uninitialized=True):
            opts = dict(opts)
            lanes = opts.pop("lanes", None)
            specialize = opts.pop("specialize", True)
            shading = scene.shading.with_(**{"samples": 1, **opts})
            check_options(shading)
            S = effective_samples(shading)
            offsets = sample_offsets(shading.pattern, S)
            vis = np.load(out_dir / f"vis-{projection}-{1 if shading.mode == 'footprint' else S}.npy")
            vis_buf = cl.Buffer(renderer.ctx, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=vis)
            defines = lighting_defines(scene)
            if specialize:  # the program Renderer.render would build
                defines = {**derive_effects(scene, shading).defines, **defines}
            args = (vis_buf, renderer.prepare(scene, shading), pack_materials(scene),
                    pack_lights(scene, raycam.f), scene.ambient, raycam, offsets, scene.render.background,
                    shading, W, H)
            if shading.edges == "neighbours":  # the whole image is its own halo
                from clrender.neighbours import halo_region, shade_neighbours

                img = shade_neighbours(renderer.shader, vis_buf, halo_region(None, W, H), *args[1:], lanes=lanes,
                                       extra_defines=defines)[0]
            elif shading.adaptive is not None:
                from clrender.adaptive import shade_adaptive

                img = shade_adaptive(renderer.shader, *args, lanes=lanes, extra_defines=defines)[0]
            else:
                img = renderer.shader.shade(*args, lanes=lanes, extra_defines=defines)[0]
            finite[f"{projection}-{name}"] = bool(np.isfinite(img).all())
    return {"ran": sorted(ran), "finite": finite}


def _job_math(out_dir: Path) -> dict:
    """Every mathtest.cl kernel in both precisions, a few rows each."""
    import numpy as np

    from clrender.camera import ray_camera
    from clrender.mathtest import MathKernels

    ran: set = set()
    _trace_kernels(ran)
    rng = np.random.default_rng(7)
    k = 8
    P, A, B, C = (rng.uniform(-1, 1, (k, 3)) for _ in range(4))
    N = rng.normal(size=(k, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    c = np.abs(rng.uniform(0, 1, (k, 3)))
    c /= c.sum(axis=1, keepdims=True)
    finite = {}
    for precision in ("float32", "float64"):
        mk = MathKernels(0, precision)
        outs = [mk.bary_signed(P, A, B, C), mk.bary_affine(P[::-1], P, A, B, C), mk.bary_affine_vertex(P, A, B, C),
                mk.bary_along_ray(P + [0.0, 0.0, 3.0], [0.0, 0.0, -1.0], A, B, C), mk.bary_enlarged(c),
                mk.bary_sides(P, A, B, C), mk.bary_sides(P, A, B, C, kahan=True),
                mk.inside_triangle(P, A, B, C), mk.inside_triangle(P, A, B, C, "sides"),
                mk.spherical_midpoint(N, N[::-1]), mk.normal_linear(c, N, N[::-1], A / 2),
                mk.normal_quadratic(c, N, N[::-1], N[::-1]), mk.extrapolate_normal(N, N[::-1])]
        mats = np.tile([0.9, 0.6, 0.3, 0.2, 0.7, 0.5, 40.0, 0.0], (k, 1))
        lights = np.zeros((2, 12))
        lights[0, :7] = [0, -0.5, -0.5, -0.7, 1, 1, 1]
        lights[1, :10] = [1, 2, 2, 2, 1, 1, 1, 1, 0, 0]
        outs.append(mk.shade_point(P, N, N, mats, lights, 0.2))
        outs += list(mk.ray_plane(P, N, A, N))
        scene = _scene("perspective")
        got = mk.footprint(ray_camera(scene, W, H), rng.uniform(0, W, (k, 2)), A, N, P)
        outs += list(got.values())
        outs.append(mk.concentric_disk(rng.uniform(0, 1, (k, 2))))
        uv = np.concatenate([rng.uniform(-3, 4, (k, 2)), [[0.0, 1.0], [1.0, 0.0], [-1e6 - 0.25, 1e6 + 0.5]]])
        outs += [mk.texture(rng.uniform(0, 1, (3, 5, 3)), uv, r, i) for r in (True, False) for i in (True, False)]
        ab = rng.uniform(-4, 4, (3, 8))  # t_builtins: finite inputs, one lane group each way
        outs += [v for name, v in mk.builtins(*ab).items() if name not in ("isfinite", "any", "all")]
        finite[precision] = bool(all(np.isfinite(np.asarray(o, float)).all() for o in outs))
    return {"ran": sorted(ran), "finite": finite}


def _job_neighbours(out_dir: Path) -> dict:
    """The neighbours policy (clrender/neighbours.py) alone: both projections, both footprints,
    both precisions and a region tile (its halo inside the image)."""
    import numpy as np

    from clrender.render import get_renderer

    ran: set = set()
    _trace_kernels(ran)
    renderer = get_renderer(0)
    finite = {}
    runs = [("quad", {}), ("ellipse", {"footprint": "ellipse"}), ("float64", {"precision": "float64"}),
            ("tile", {"region": (2, 2, 4, 3)})]
    for projection in PROJECTIONS:
        scene = _scene(projection)
        for name, opts in runs:
            res = renderer.render(scene, mode="footprint", samples=SAMPLES, edges="neighbours", **opts)
            finite[f"{projection}-{name}"] = bool(np.isfinite(res.rgb).all()) and res.info["neighbour_pixels"] > 0
    return {"ran": sorted(ran), "finite": finite}


JOBS = {"raster": _job_raster, "shade": _job_shade, "shade_only": _job_shade_only, "math": _job_math,
        "neighbours": _job_neighbours}


def _keep_buffers_alive() -> None:
    """No buffer is ever released (the second Oclgrind workaround of the module docstring)."""
    import pyopencl as cl

    alive, real = [], cl.Buffer

    def kept(*args, **kwargs):
        buf = real(*args, **kwargs)
        alive.append(buf)
        return buf

    cl.Buffer = kept


def _driver(job: str, out_dir: str) -> None:
    _keep_buffers_alive()
    result = JOBS[job](Path(out_dir))
    print("DRIVER-RESULT " + json.dumps(result), flush=True)


# ---------------------------------------------------------------- the tests (run normally)

pytestmark = pytest.mark.skipif(OCLGRIND is None, reason="oclgrind is not installed (Debian package oclgrind)")

_runs: dict = {}


RACES = ("--data-races", "--build-options", "-cl-opt-disable")
EVERY_CHECK = ("--data-races", "--uninitialized", "--build-options", "-cl-opt-disable")


class OclgrindCrashed(Exception):
    pass


def run_under_oclgrind(job: str, tmp_dir: Path, checks=RACES) -> tuple[dict, str]:
    """(the driver's result, Oclgrind's log) of one job, memoised per (job, checks)."""
    key = (job, checks)
    if key in _runs:
        return _runs[key]
    log = tmp_dir / f"oclgrind-{job}-{len(checks)}.log"
    env = {k: v for k, v in os.environ.items() if k != "CLRENDER_DEVICE"}
    env["PYOPENCL_NO_CACHE"] = "1"  # build every program with the options above, never a cached binary
    proc = subprocess.run([OCLGRIND, *checks, "--log", str(log), sys.executable, str(HERE), job, str(tmp_dir)],
                          capture_output=True, text=True, env=env, timeout=900)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("DRIVER-RESULT ")]
    if proc.returncode == -11 and not lines:
        raise OclgrindCrashed(f"oclgrind {' '.join(checks)} segfaulted running job {job}")
    assert proc.returncode == 0 and lines, (f"{job} under oclgrind {' '.join(checks)}: exit {proc.returncode}\n"
                                            f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    report = log.read_text() if log.exists() else ""
    _runs[key] = (json.loads(lines[-1][len("DRIVER-RESULT "):]), report)
    return _runs[key]


def assert_no_reports(report: str, what: str) -> None:
    blocks = [b.strip() for b in report.split("\n\n") if b.strip()]
    assert not blocks, f"{what}: {len(blocks)} Oclgrind report(s), the first:\n" + "\n\n".join(blocks[:3])


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("oclgrind")


def check_raster(result: dict) -> None:
    assert kernels_in("raster.cl") <= set(result["ran"]), kernels_in("raster.cl") - set(result["ran"])
    assert all(v for k, v in result.items() if k.startswith("rasterizers-agree")), result
    assert all(v > 0 for k, v in result.items() if k.startswith("covered")), result


def test_raster_kernels_clean_and_the_rasterisers_agree(work):
    result, report = run_under_oclgrind("raster", work)
    assert_no_reports(report, "raster.cl under --data-races")
    check_raster(result)


def test_raster_kernels_clean_of_uninitialised_values(tmp_path):
    try:
        result, report = run_under_oclgrind("raster", tmp_path, EVERY_CHECK)
    except OclgrindCrashed as crash:
        pytest.xfail(f"{crash} (Oclgrind 21.10's uninitialised-value plugin; see the module docstring)")
    assert_no_reports(report, "raster.cl under --data-races --uninitialized")
    check_raster(result)


def test_shade_kernels_clean_behind_the_raster_pass(work):
    result, report = run_under_oclgrind("shade", work)
    assert_no_reports(report, "shade.cl and raster.cl under --data-races")
    assert kernels_in("shade.cl") <= set(result["ran"]), kernels_in("shade.cl") - set(result["ran"])
    assert len(result["finite"]) == sum(len(shade_runs(p)) for p in PROJECTIONS) and all(result["finite"].values()), \
        result["finite"]


def test_shade_kernels_clean_of_uninitialised_values(work):
    run_under_oclgrind("raster", work)  # saves the visibility buffers
    result, report = run_under_oclgrind("shade_only", work, EVERY_CHECK)
    assert_no_reports(report, "shade.cl under --data-races --uninitialized")
    assert kernels_in("shade.cl") <= set(result["ran"]), kernels_in("shade.cl") - set(result["ran"])
    assert len(result["finite"]) == sum(len(shade_runs(p, uninitialized=True)) for p in PROJECTIONS) and all(result["finite"].values()), \
        result["finite"]


def test_math_kernels_clean(work):
    result, report = run_under_oclgrind("math", work, EVERY_CHECK)
    assert_no_reports(report, "mathtest.cl under --data-races --uninitialized")
    assert kernels_in("mathtest.cl") <= set(result["ran"]), kernels_in("mathtest.cl") - set(result["ran"])
    assert all(result["finite"].values()), result["finite"]


def _oclgrind_log(script) -> str:
    """Oclgrind's report of running ``script`` under every check (PyOpenCL's cache off, so
    the kernel is built, and so seen, under the tool)."""
    log = script.with_suffix(".log")
    env = {**os.environ, "PYOPENCL_NO_CACHE": "1"}
    subprocess.run([OCLGRIND, *EVERY_CHECK, "--log", str(log), sys.executable, str(script)], capture_output=True,
                   env=env, timeout=300)
    return log.read_text()


def test_oclgrind_reports_a_planted_out_of_bounds_read(tmp_path):
    """The harness can fail: a kernel reading one element past its buffer is reported."""
    script = tmp_path / "oob.py"
    script.write_text(
        "import numpy as np, pyopencl as cl\n"
        "ctx = cl.Context([cl.get_platforms()[0].get_devices()[0]]); q = cl.CommandQueue(ctx)\n"
        "prg = cl.Program(ctx, '__kernel void k(global const float *a, global float *o)"
        " { int i = get_global_id(0); o[i] = a[i + 1]; }').build()\n"
        "a = cl.Buffer(ctx, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=np.ones(4, np.float32))\n"
        "o = cl.Buffer(ctx, cl.mem_flags.WRITE_ONLY, 16)\n"
        "prg.k(q, (4,), None, a, o); q.finish()\n")
    assert "Invalid read" in _oclgrind_log(script)


def test_oclgrind_reports_a_planted_uninitialised_write(tmp_path):
    """... and a kernel copying a private array it never filled."""
    script = tmp_path / "uninit.py"
    script.write_text(
        "import numpy as np, pyopencl as cl\n"
        "ctx = cl.Context([cl.get_platforms()[0].get_devices()[0]]); q = cl.CommandQueue(ctx)\n"
        "prg = cl.Program(ctx, '__kernel void k(global float *o)"
        " { float a[4]; a[0] = 1.0f; o[get_global_id(0)] = a[get_global_id(0)]; }').build()\n"
        "o = cl.Buffer(ctx, cl.mem_flags.WRITE_ONLY, 16)\n"
        "prg.k(q, (4,), None, o); q.finish()\n")
    assert "Uninitialized value" in _oclgrind_log(script)


if __name__ == "__main__":
    _driver(sys.argv[1], sys.argv[2])
