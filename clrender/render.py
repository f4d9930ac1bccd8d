"""The frame: scene -> prepared mesh -> visibility -> shading -> RenderResult.

:class:`Renderer` keeps one device's context, programs and buffers; moving
the camera reuses everything (no rebuild, no re-upload).  :func:`render` is
the one-call API.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .camera import ray_camera
from .devices import cl_device, context_and_queue, list_devices, select_device_index
from .errors import OptionError, SceneError
from .lights import pack_lights
from .patterns import sample_offsets
from .prepare import pack_materials, prepare_scene, needs_subdivision
from .raster import Rasterizer
from .scene import Scene, ShadingOptions
from .shade import Shader, check_options, effective_samples, lighting_defines
from .adaptive import check_adaptive, shade_adaptive

MAX_PIXELS = 64 * 1024 * 1024          # refuse larger images before allocating
PREPARED_CACHE_SIZE = 8               # prepared meshes kept per renderer
MAX_VIS_ENTRIES = 64 * 1024 * 1024     # supersample visibility is done in sample chunks below this


@dataclass
class RenderResult:
    """A rendered frame: ``rgb`` (H, W, 3) float32 linear RGB, row 0 at the top."""

    rgb: np.ndarray
    timings: dict
    mode: str
    samples: int
    device: str
    options: ShadingOptions
    info: dict = field(default_factory=dict)
    rgb_native: np.ndarray | None = None  # float64 when rendered in float64

    def save(self, path) -> None:
        from .output import write_image

        write_image(path, self.rgb)

    def _repr_png_(self) -> bytes:
        from .output import png_bytes

        return png_bytes(self.rgb)

    def timing_line(self) -> str:
        t = self.timings
        msps = t.get("msamples_per_s", 0.0)
        return (f"{self.mode} x{self.samples} on {self.device}: prepare {t['prepare_ms']:.1f} ms, "
                f"raster {t['raster_ms'] + t['raster_setup_ms']:.1f} ms, shade {t['shade_ms']:.1f} ms "
                f"({msps:.1f} Msamples/s), total {t['total_ms']:.1f} ms")


def _check_size(W: int, H: int) -> None:
    if not (isinstance(W, (int, np.integer)) and isinstance(H, (int, np.integer))) or W < 1 or H < 1:
        raise OptionError(f"--size {W}x{H}: width and height must be positive integers")
    if W * H > MAX_PIXELS:
        raise OptionError(f"--size {W}x{H}: {W * H} pixels exceeds the limit of {MAX_PIXELS} (64 Mpx)")


# Largest shaded value and coordinate each precision takes (below float32's 3.4e38: a pixel
# sums a few terms, and the kernels square coordinate differences).
VALUE_LIMITS = {"float32": (1e37, 1e18), "float64": (1e300, 1e150)}


def check_value_range(scene: Scene, precision: str, center, bounds=None) -> None:
    """Refuse values that are finite in the scene (float64) but overflow the render precision.

    A scene file may hold ks = 1e39 or a camera 1e39 away: valid numbers, but inf in float32,
    and the image NaN (found by tests/test_fuzz.py).  The shading bound is eq. (1) with every
    dot product and attenuation at 1: Ia ka C + sum_l |Lc| (kd C + ks).
    """
    value_limit, coord_limit = VALUE_LIMITS[precision]
    where = f"{scene.source}: " if scene.source is not None else ""
    hint = " or render with --precision float64" if precision == "float32" else ""
    light = sum(max(l.color) * l.intensity for l in scene.lights)
    for k, obj in enumerate(scene.objects, 1):
        m = obj.material
        c = max(m.color)
        bound = scene.ambient * m.ka * c + light * (m.kd * c + m.ks)
        if not bound <= value_limit:
            raise SceneError(f"{where}[[object]] #{k} material: the shading reaches {bound:.3g} with these "
                             f"material and light values, beyond {precision}'s range ({value_limit:g}); "
                             f"use smaller values{hint}")
    points = [("[camera] position", scene.camera.position)]
    points += [(f"[[light]] #{i} position", l.position) for i, l in enumerate(scene.lights, 1) if l.type == "point"]
    lo, hi = scene.bounds() if bounds is None else bounds
    points += [("the meshes' extent", lo), ("the meshes' extent", hi)]
    for what, xyz in points:
        far = float(np.max(np.abs(np.asarray(xyz, float) - center)))
        if not far <= coord_limit:
            raise SceneError(f"{where}{what}: {far:.3g} from the scene's centre, beyond what {precision} "
                             f"shading resolves ({coord_limit:g}){hint}")


class Renderer:
    """Renders scenes on one OpenCL device.

    Examples
    --------
    >>> from clrender import Renderer, Scene
    >>> r = Renderer()                       # the default device
    >>> res = r.render(Scene.from_file("datasets/sphere.toml"), mode="footprint", samples=16)
    """

    def __init__(self, device=None):
        self.device_index = select_device_index(device)
        self.device = cl_device(self.device_index)
        self.device_label = list_devices()[self.device_index].label
        self.ctx, self.queue = context_and_queue(self.device_index)
        self.rasterizer = Rasterizer(self.ctx, self.queue, self.device)
        self.shader = Shader(self.ctx, self.queue, self.device)
        self._prepared: dict = {}

    def prepare(self, scene: Scene, opts: ShadingOptions):
        """The prepared mesh, cached per scene geometry and subdivision settings."""
        sub = (opts.subdivide_angle, opts.subdivide_depth) if needs_subdivision(opts) else None
        # colour data is geometry too (per-triangle attributes): part of the key
        meshes = [o.mesh for o in scene.objects] + [getattr(o, "colors", None) for o in scene.objects]
        culling = tuple(getattr(o.material, "culling", "none") for o in scene.objects)  # per triangle too
        key = (tuple(id(m) for m in meshes), sub, culling)
        hit = self._prepared.get(key)
        if hit is None or not all(a is b for a, b in zip(hit[0], meshes)):
            prepared = prepare_scene(scene, opts)
            # keep the meshes alive so their ids stay unique while cached
            while len(self._prepared) >= PREPARED_CACHE_SIZE:  # long-lived workers see many scenes
                self._prepared.pop(next(iter(self._prepared)))
            self._prepared[key] = hit = (meshes, prepared)
        return hit[1]

    def render(self, scene: Scene, mode=None, samples=None, lanes=None, extra_defines=None, region=None,
               specialize: bool = True, **options) -> RenderResult:
        """Render ``scene``; keyword options override ``scene.shading`` (see ShadingOptions).

        ``region`` (col0, row0, w, h) renders only that part of the image, bit-identical to
        the same pixels of the whole render (for tiled rendering).  ``specialize`` builds the
        shading program for the scene's effect set (clrender/effects.py); False runs the generic
        program (every path present, light types and materials from buffers), for comparison.
        """
        if not scene.objects:
            raise SceneError("the scene has no objects")
        opts = scene.shading.with_(mode=mode, samples=samples, **options)
        if opts.mode in ("phong", "quadratic", "flat", "gouraud") and samples is None:
            opts = opts.with_(samples=1)
        check_options(opts)
        check_adaptive(opts)
        W, H = scene.render.width, scene.render.height
        _check_size(W, H)
        rw, rh = (W, H) if region is None else (int(region[2]), int(region[3]))
        t0 = time.perf_counter()
        prepared = self.prepare(scene, opts)
        check_value_range(scene, opts.precision, prepared.center, prepared.bounds)
        t_prep = time.perf_counter()
        raycam = ray_camera(scene, W, H, prepared.bounds)
        lights = pack_lights(scene, raycam.f)
        materials = pack_materials(scene)
        extra_defines = {**lighting_defines(scene), **(extra_defines or {})}
        from .effects import derive_effects  # here, so `python -m clrender.effects` runs it once

        effects = derive_effects(scene, opts)
        if specialize:  # only the scene's code paths; values stay in buffers, so camera moves reuse it
            extra_defines = {**effects.defines, **extra_defines}
        S = effective_samples(opts)
        offsets = sample_offsets(opts.pattern, S)
        centre = np.array([[0.5, 0.5]], np.float32)
        if specialize and opts.mode == "footprint" and not effects.footprint:
            offsets = centre  # unlit (ambient-only) shading is the same over the footprint
        adaptive_info = {}
        # shade_cpu_ms: this process's CPU time (every PoCL thread) during shading: on a CPU
        # device it is the work done, whatever load other processes put on the machine
        timings = {"raster_setup_ms": 0.0, "raster_ms": 0.0, "shade_ms": 0.0, "shade_cpu_ms": 0.0}
        if opts.mode == "footprint" or S == 1:
            vis_offsets = centre if opts.mode == "footprint" else offsets
            chunks = [(vis_offsets, offsets)]
        else:  # per-sample visibility, in chunks that bound the visibility buffer
            per = max(1, min(S, MAX_VIS_ENTRIES // (W * H)))  # by the whole image: tiles chunk alike
            chunks = [(offsets[i:i + per], offsets[i:i + per]) for i in range(0, S, per)]
        acc = None
        for vis_off, shade_off in chunks:
            vis_buf, _, rt = self.rasterizer.visibility(prepared, raycam, W, H, vis_off, region=region)
            timings["raster_setup_ms"] += rt["raster_setup_ms"]
            timings["raster_ms"] += rt["raster_ms"]
            cpu0 = time.process_time()
            shade_args = (vis_buf, prepared, materials, lights, scene.ambient, raycam, shade_off,
                          scene.render.background, opts, W, H)
            if opts.adaptive is not None and shade_off.shape[0] > 1:  # clrender/adaptive.py
                img, ms, adaptive_info = shade_adaptive(self.shader, *shade_args, lanes=lanes,
                                                        extra_defines=extra_defines, region=region)
            else:
                img, ms = self.shader.shade(*shade_args, lanes=lanes, extra_defines=extra_defines, region=region)
            timings["shade_ms"] += ms
            timings["shade_cpu_ms"] += (time.process_time() - cpu0) * 1e3
            if len(chunks) == 1:  # the image itself: no scaled copy
                acc = img
            else:
                weight = shade_off.shape[0] / S
                acc = img * weight if acc is None else acc + img * weight
        t_end = time.perf_counter()
        timings["prepare_ms"] = (t_prep - t0) * 1e3
        timings["total_ms"] = (t_end - t0) * 1e3
        timings["msamples_per_s"] = rw * rh * S / max(timings["shade_ms"], 1e-9) / 1e3
        rgb = np.ascontiguousarray(acc, np.float32)
        if not np.all(np.isfinite(acc)):
            bad = int(np.count_nonzero(~np.isfinite(acc)))
            raise RuntimeError(f"internal error: the {opts.mode} kernel produced {bad} non-finite values")
        info = {**prepared.info, "specialized": bool(specialize), "effects": effects.summary(),
                "mean_samples": float(offsets.shape[0]), **adaptive_info,
                "ignored": list(getattr(scene, "ignored", []))}
        return RenderResult(rgb, timings, opts.mode, S, self.device_label, opts, info,
                            rgb_native=acc if acc.dtype == np.float64 else None)


_renderers: dict = {}


def get_renderer(device=None) -> Renderer:
    """A shared Renderer per device (keeps compiled programs and buffers)."""
    index = select_device_index(device)
    if index not in _renderers:
        _renderers[index] = Renderer(index)
    return _renderers[index]


def render(scene: Scene, mode=None, samples=None, device=None, **options) -> RenderResult:
    """Render ``scene`` with the given mode and options.

    Parameters
    ----------
    scene : Scene
    mode : str, optional
        "flat", "gouraud", "phong", "quadratic", "footprint", "supersample" (default: scene.shading.mode)
    samples : int, optional
        samples per pixel for footprint and supersample (1..256)
    device : int or str, optional
        device index or name substring (default: CLRENDER_DEVICE or the best device)
    **options
        any other ShadingOptions field (normals, field, edges, pattern, precision, ...)

    Returns
    -------
    RenderResult
        ``.rgb`` float32 (H, W, 3), ``.timings`` ms per stage.

    Examples
    --------
    >>> import clrender
    >>> scene = clrender.Scene.from_file("datasets/sphere.toml")
    >>> res = clrender.render(scene, mode="footprint", samples=16)
    >>> res.rgb.shape
    (512, 512, 3)
    """
    return get_renderer(device).render(scene, mode=mode, samples=samples, **options)
