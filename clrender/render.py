"""The frame: scene -> prepared mesh -> visibility -> shading -> RenderResult.

:class:`Renderer` keeps one device's context, programs and buffers; moving
the camera reuses everything (no rebuild, no re-upload).  :func:`render` is
the one-call API.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np

from clrender.camera import ray_camera
from clrender.digests import DigestCache, object_fingerprint
from clrender.devices import cl_device, context_and_queue, list_devices, select_device_index
from clrender.errors import SceneError
from clrender.lights import pack_lights
from clrender.patterns import sample_offsets
from clrender.prepare import pack_materials, prepare_scene, needs_subdivision
from clrender.raster import Rasterizer, resolve_timings
from clrender.adaptive import check_adaptive, shade_adaptive
from clrender.effects import derive_effects
from clrender.neighbours import check_neighbours, halo_region, shade_neighbours
from clrender.options import CLASSIC_MODES, ShadingOptions, check_options, check_size, effective_samples
from clrender.output import all_finite, check_finite_image, png_bytes, write_image
from clrender.scene import Scene, world_lights
from clrender.shade import Shader, lighting_defines
from clrender.validate import validate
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
        write_image(path, self.rgb)

    def _repr_png_(self) -> bytes:
        return png_bytes(self.rgb)

    def timing_line(self) -> str:
        t = self.timings
        msps = t.get("msamples_per_s", 0.0)
        return (f"{self.mode} x{self.samples} on {self.device}: prepare {t['prepare_ms']:.1f} ms, "
                f"raster {t['raster_ms'] + t['raster_setup_ms']:.1f} ms, shade {t['shade_ms']:.1f} ms "
                f"({msps:.1f} Msamples/s), total {t['total_ms']:.1f} ms")


# Largest shaded value and coordinate each precision takes.  The value limit is below float32's
# 3.4e38 in both precisions: a pixel sums a few terms, and the image is stored in float32 whatever
# the precision (a float64 render of 1e39 is inf in the .npy).  Coordinates: the kernels square
# coordinate differences.
VALUE_LIMITS = {"float32": (1e37, 1e18), "float64": (1e37, 1e150)}
REAL_TINY = {"float32": 1e-30, "float64": 1e-300}  # kernels/common.h: the attenuation's floor


def max_attenuation(light, lo, hi, precision: str) -> float:
    """The largest 1/(a0 + a1 d + a2 d^2) a point light reaches on the meshes: d is at least the
    light's distance to their bounding box (0 inside it), and the kernel floors the sum at REAL_TINY."""
    if light.type != "point":
        return 1.0
    a0, a1, a2 = (float(a) for a in light.attenuation)
    pos = np.asarray(light.position, float)
    d = float(np.linalg.norm(np.maximum(np.maximum(lo - pos, pos - hi), 0.0)))
    den = a0 + d * (a1 + d * a2)
    return 1.0 / max(den, REAL_TINY[precision]) if np.isfinite(den) else 0.0


def check_value_range(scene: Scene, precision: str, center, bounds=None, lights=None) -> None:
    """Refuse values that are finite in the scene (float64) but overflow the render precision.

    A scene file may hold ks = 1e39 or a camera 1e39 away: valid numbers, but inf in float32,
    and the image NaN (found by tests/test_fuzz.py).  The shading bound is eq. (1) with every
    dot product at 1 and each point light's attenuation at its largest on the meshes' box:
    Ia ka |Ca| + sum_l |Lc| att_l (kd |C| + ks |Cs|) (tests/test_fuzz_objects.py found that a
    tiny a0 overflows the kernel otherwise).  ``lights``: the scene's world_lights, where the
    frame has them.
    """
    value_limit, coord_limit = VALUE_LIMITS[precision]
    where = f"{scene.source}: " if scene.source is not None else ""
    hint = " or render with --precision float64" if precision == "float32" else ""
    big = max(abs(float(c)) for c in scene.render.background)
    if not big <= value_limit:  # the kernel writes it as it is: inf in float32
        raise SceneError(f"{where}[render] background: {big:.3g} is beyond "
                         f"{precision}'s range ({value_limit:g}); use smaller values{hint}")
    lo, hi = scene.bounds() if bounds is None else bounds
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if lights is None:
        lights = world_lights(scene)  # camera lights where the camera puts them
    for k, l in enumerate(lights, 1):
        light = max(l.color) * l.intensity * max_attenuation(l, lo, hi, precision)
        if not light <= value_limit:
            raise SceneError(f"{where}[[light]] #{k} (lights[{k - 1}]): colour x intensity / attenuation reaches "
                             f"{light:.3g} on the meshes, beyond {precision}'s range ({value_limit:g}); use a "
                             f"larger attenuation or a smaller intensity")
    light = sum(max(l.color) * l.intensity * max_attenuation(l, lo, hi, precision) for l in lights)
    for k, obj in enumerate(scene.objects, 1):
        for m in (obj.material, getattr(obj.material, "backface", None)):
            if m is None:
                continue
            c = max(m.color)
            ca = max(m.ambient_color) if m.ambient_color is not None else c
            cs = max(m.specular_color) if m.specular_color is not None else max(c, 1.0)
            bound = scene.ambient * m.ka * ca + light * (m.kd * c + m.ks * cs)
            if not bound <= value_limit:
                raise SceneError(f"{where}[[object]] #{k} material: the shading reaches {bound:.3g} with these "
                                 f"material and light values, beyond {precision}'s range ({value_limit:g}); "
                                 f"use smaller values{hint}")
    # the meshes first: a mesh too large is named as such, not the camera that is far from its centre
    points = [("the meshes' extent", lo), ("the meshes' extent", hi), ("[camera] position", scene.camera.position)]
    points += [(f"[[light]] #{i} position", l.position) for i, l in enumerate(lights, 1) if l.type == "point"]
    for what, xyz in points:
        far = float(np.max(np.abs(np.asarray(xyz, float) - center)))
        if not far <= coord_limit:
            raise SceneError(f"{where}{what}: {far:.3g} from the scene's centre, beyond what {precision} "
                             f"shading resolves ({coord_limit:g}){hint}")


_locks_lock = threading.Lock()
_device_locks: dict = {}


def device_lock(index: int) -> threading.RLock:
    """One lock per device: every Renderer of a device shares its context, queue and cl.Kernel
    objects (clrender/programs.py caches them per device), so frames on it run one at a time."""
    with _locks_lock:
        return _device_locks.setdefault(index, threading.RLock())


class Renderer:
    """Renders scenes on one OpenCL device.

    Safe to share between threads: each frame (upload, enqueue, readback) holds the device's
    lock, so threads take turns and every image is the one a serial render gives.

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
        self._digests = DigestCache()  # the meshes' digests: a camera move compares bytes, hashes none
        self.prepare_count = 0  # real preparations (tests: an unchanged mesh adds none)
        self._lock = device_lock(self.device_index)

    def prepare(self, scene: Scene, opts: ShadingOptions, fingerprints=None):
        """The prepared mesh, cached per object content (:func:`object_fingerprint`) and subdivision settings."""
        sub = (opts.subdivide_angle, opts.subdivide_depth) if needs_subdivision(opts) else None
        # colour data and culling are per-triangle data of the prepared mesh too: part of the key
        with self._lock:
            if fingerprints is None:
                fingerprints = tuple(object_fingerprint(o, self._digests.digest) for o in scene.objects)
            key = (fingerprints, sub)
            hit = self._prepared.get(key)
            if hit is None:
                hit = prepare_scene(scene, opts)
                self.prepare_count += 1
                while len(self._prepared) >= PREPARED_CACHE_SIZE:  # long-lived workers see many scenes
                    self._prepared.pop(next(iter(self._prepared)))
                self._prepared[key] = hit
            return hit

    def _fingerprints(self, scene):
        """The meshes' digests, or None where an object is no well-formed mesh (validate says why)."""
        try:
            if not all(isinstance(a, np.ndarray) for o in scene.objects
                       for a in (o.mesh.vertices, o.mesh.faces, o.mesh.normals)):
                return None
            with self._lock:
                return tuple(object_fingerprint(o, self._digests.digest) for o in scene.objects)
        except (AttributeError, TypeError, ValueError):
            return None

    def _seen(self, fingerprints) -> bool:
        """Whether meshes of this content were validated and prepared (are in the cache)."""
        with self._lock:
            return any(key[0] == fingerprints for key in self._prepared)

    def render(self, scene: Scene, mode=None, samples=None, lanes=None, extra_defines=None, region=None,
               specialize: bool = True, **options) -> RenderResult:
        """Render ``scene``; keyword options override ``scene.shading`` (see ShadingOptions).

        ``region`` (col0, row0, w, h) renders only that part of the image, bit-identical to
        the same pixels of the whole render (for tiled rendering).  ``specialize`` builds the
        shading program for the scene's effect set (clrender/effects.py); False runs the generic
        program (every path present, light types and materials from buffers), for comparison.
        """
        # the lock: the device's context, queue and kernels serve one frame at a time; errstate: host
        # arithmetic on user values (a mesh at 1e200) warns on no stderr, the checks say what is wrong
        with self._lock, np.errstate(all="ignore"):
            return self._render(scene, mode, samples, lanes, extra_defines, region, specialize, options)

    def _render(self, scene, mode, samples, lanes, extra_defines, region, specialize, options) -> RenderResult:
        """The frame: prepare -> raster -> shade, under the device's lock."""
        opts = frame_options(scene, mode, samples, options)
        t0 = time.perf_counter()
        fingerprints = self._fingerprints(scene)
        # clrender/validate.py: Python-built scenes meet the file's rules; meshes whose content was
        # validated and prepared before (a camera move) are not scanned again
        validate(scene, opts, region, meshes=fingerprints is None or not self._seen(fingerprints))
        W, H = scene.render.width, scene.render.height
        prepared = self.prepare(scene, opts, fingerprints)
        lights = world_lights(scene)  # once a frame: the range check and the packed rows read them
        check_value_range(scene, opts.precision, prepared.center, prepared.bounds, lights)
        t_prep = time.perf_counter()
        frame = self._frame(scene, opts, prepared, W, H, extra_defines, specialize, lights)
        timings = {"raster_setup_ms": 0.0, "raster_ms": 0.0, "shade_ms": 0.0, "shade_cpu_ms": 0.0}
        acc, adaptive_info = None, {}
        # edges "neighbours" (clrender/neighbours.py) reads the 3 x 3 neighbourhood: a one-pixel halo
        halo = halo_region(region, W, H) if frame.neighbours else None
        for vis_off, shade_off in frame.chunks:
            # shading is enqueued behind the raster pass on the in-order queue, no wait between them;
            # its inputs are written first (Shader.stage: a write would wait for the raster kernels)
            self.shader.stage(prepared, frame.materials, frame.lights, frame.raycam, shade_off, opts.precision)
            vis_buf, pending = self._raster(prepared, frame.raycam, W, H, vis_off, halo[0] if halo else region)
            img, adaptive_info = self._shade(vis_buf, prepared, scene, frame, shade_off, opts, W, H,
                                             lanes, region, halo, timings)
            self._raster_timings(pending, timings)
            acc = accumulate(acc, img, shade_off.shape[0] / frame.S, len(frame.chunks))
        timings["prepare_ms"] = (t_prep - t0) * 1e3
        timings["total_ms"] = (time.perf_counter() - t0) * 1e3
        rw, rh = (W, H) if region is None else (int(region[2]), int(region[3]))
        timings["msamples_per_s"] = rw * rh * frame.S / max(timings["shade_ms"], 1e-9) / 1e3
        check_finite(acc, opts.mode)
        with np.errstate(over="ignore"):
            rgb = np.ascontiguousarray(acc, np.float32)
        if rgb is not acc:  # after the cast: 1e39 is inf in float32 (a float32 image was checked above)
            check_finite_image(rgb, f"the {opts.precision} image")
        info = {**prepared.info, "specialized": bool(specialize), "effects": frame.effects.summary(),
                "mean_samples": float(frame.offsets.shape[0]), **adaptive_info,
                "ignored": list(getattr(scene, "ignored", []))}
        return RenderResult(rgb, timings, opts.mode, frame.S,
                            self.device_label, opts, info, rgb_native=acc if acc.dtype == np.float64 else None)

    def _frame(self, scene, opts, prepared, W, H, extra_defines, specialize, lights=None) -> "_Frame":
        """Everything a frame's passes share: camera, lights, materials, build options, samples."""
        raycam = ray_camera(scene, W, H, prepared.bounds)
        light_rows, materials = pack_lights(scene, raycam.f, lights), pack_materials(scene)
        effects = derive_effects(scene, opts, light_rows=light_rows, materials=materials)
        defines = {**lighting_defines(scene), **(extra_defines or {})}
        if specialize:  # only the scene's code paths; values stay in buffers, so camera moves reuse it
            defines = {**effects.defines, **defines}
        S = effective_samples(opts)
        offsets = sample_offsets(opts.pattern, S)
        neighbours = opts.mode == "footprint" and opts.edges == "neighbours"
        if specialize and opts.mode == "footprint" and not effects.footprint and not neighbours:
            offsets = PIXEL_CENTRE  # unlit (ambient-only) shading is the same over the footprint
        return _Frame(raycam, light_rows, materials, effects, defines, S, offsets,
                      visibility_chunks(opts.mode, offsets, S, W, H), neighbours)

    def _raster(self, prepared, raycam, W, H, vis_off, region):
        """The visibility pass for one chunk of samples, enqueued: (its buffer, its pending timings)."""
        vis_buf, _, pending = self.rasterizer.visibility(prepared, raycam, W, H, vis_off, region=region, wait=False)
        return vis_buf, pending

    @staticmethod
    def _raster_timings(pending, timings) -> None:
        """A visibility pass's kernel times (its events, done by now) added to the frame's."""
        rt = resolve_timings(pending)
        timings["raster_setup_ms"] += rt["raster_setup_ms"]
        timings["raster_ms"] += rt["raster_ms"]
        for name, ms in {**rt["raster_stages_ms"], "rasterize": rt["raster_ms"]}.items():  # per kernel, summed
            key = f"raster_stage_{name}_ms"
            timings[key] = timings.get(key, 0.0) + ms

    def _shade(self, vis_buf, prepared, scene, frame, shade_off, opts, W, H, lanes, region, halo, timings):
        """The shading pass for one chunk of samples: adaptive where asked (clrender/adaptive.py),
        the neighbours rule for edges "neighbours" (clrender/neighbours.py)."""
        cpu0 = time.process_time()
        args = (vis_buf, prepared, frame.materials, frame.lights, scene.ambient, frame.raycam, shade_off,
                scene.render.background, opts, W, H)
        info = {}
        kw = {"lanes": lanes, "extra_defines": frame.defines, "region": region}
        if opts.adaptive is not None and shade_off.shape[0] > 1:
            img, ms, info = shade_adaptive(self.shader, *args, halo=halo, **kw)
        elif halo is not None:
            img, ms, info = shade_neighbours(self.shader, vis_buf, halo, *args[1:], **kw)
        else:
            img, ms = self.shader.shade(*args, lanes=lanes, extra_defines=frame.defines, region=region)
        timings["shade_ms"] += ms
        # shade_cpu_ms: this process's CPU time (every PoCL thread) during shading: on a CPU
        # device it is the work done, whatever load other processes put on the machine
        timings["shade_cpu_ms"] += (time.process_time() - cpu0) * 1e3
        return img, info


@dataclass
class _Frame:
    raycam: object
    lights: np.ndarray
    materials: np.ndarray
    effects: object
    defines: dict
    S: int
    offsets: np.ndarray
    chunks: list
    neighbours: bool


PIXEL_CENTRE = np.array([[0.5, 0.5]], np.float32)


def frame_options(scene: Scene, mode, samples, options: dict) -> ShadingOptions:
    """The frame's options: the scene's, overridden by the call's, checked."""
    if not scene.objects:
        raise SceneError("the scene has no objects")
    opts = scene.shading.with_(mode=mode, samples=samples, **options)
    if opts.mode in CLASSIC_MODES and samples is None:
        opts = opts.with_(samples=1)
    check_options(opts)
    check_adaptive(opts)
    check_neighbours(opts)
    check_size(scene.render.width, scene.render.height)
    return opts


def visibility_chunks(mode: str, offsets: np.ndarray, S: int, W: int, H: int) -> list:
    """(visibility offsets, shading offsets) per pass.  Footprint mode sees the pixel centre only;
    supersample's per-sample visibility is split into chunks that bound the visibility buffer."""
    if mode == "footprint" or S == 1:
        return [(PIXEL_CENTRE if mode == "footprint" else offsets, offsets)]
    per = max(1, min(S, MAX_VIS_ENTRIES // (W * H)))  # by the whole image: tiles chunk alike
    return [(offsets[i:i + per], offsets[i:i + per]) for i in range(0, S, per)]


def accumulate(acc, img, weight: float, n_chunks: int):
    """The chunks' images weighted by their share of the samples (one chunk: the image itself)."""
    if n_chunks == 1:
        return img
    return img * weight if acc is None else acc + img * weight


def check_finite(acc: np.ndarray, mode: str) -> None:
    """Every value the kernels produced is finite (clrender/output.py all_finite; the count only
    when one is not)."""
    if not all_finite(acc):
        bad = int(np.count_nonzero(~np.isfinite(acc)))
        raise RuntimeError(f"internal error: the {mode} kernel produced {bad} non-finite values")


_renderers: dict = {}
_renderers_lock = threading.Lock()


def get_renderer(device=None) -> Renderer:
    """A shared Renderer per device (keeps compiled programs and buffers)."""
    index = select_device_index(device)
    with _renderers_lock:  # two threads asking at once get the same one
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
