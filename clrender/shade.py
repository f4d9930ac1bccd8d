"""Shading pass (host side of kernels/shade.cl): build options from the
scene's shading options, buffers, the kernel launch."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import DeviceError, OptionError
from .programs import get_kernel
from .scene import MODES, ShadingOptions

CHOICES = {
    "mode": MODES,
    "pattern": ("stratified", "r2"),
    "footprint": ("quad", "ellipse"),
    "normals": ("linear", "quadratic"),
    "field": ("enlarged", "hybrid", "extend"),
    "edges": ("enlarged", "clip"),
    "barycentric": ("signed", "sides", "kahan"),
    "specular": ("blinn", "phong"),
    "precision": ("float32", "float64"),
}
CLASSIC_MODES = ("flat", "gouraud", "phong", "quadratic")


def check_options(opts: ShadingOptions) -> None:
    """Reject invalid options with one line naming the option."""
    for name, allowed in CHOICES.items():
        value = getattr(opts, name)
        if value not in allowed:
            raise OptionError(f"--{name.replace('_', '-')} {value!r}: expected one of {', '.join(allowed)}")
    if not isinstance(opts.samples, (int, np.integer)) or not 1 <= opts.samples <= 256:
        raise OptionError(f"--samples {opts.samples!r}: must be an integer between 1 and 256")
    if opts.mode in CLASSIC_MODES and opts.samples != 1:
        raise OptionError(f"--samples {opts.samples}: mode {opts.mode} shades one sample per pixel "
                          "(use --mode supersample or footprint)")
    if not opts.max_anisotropy >= 1.0:
        raise OptionError(f"--max-anisotropy {opts.max_anisotropy}: must be >= 1")


# Positions are shaded relative to the prepared mesh's centre (the raster pass's
# origin too): float32 keeps about 7 digits of a coordinate, so a mesh 1e6 units
# from the origin was shaded on a 0.06-unit grid (hard case far_origin: errors of
# 0.5 in float32).  Shading is translation invariant, so float64 is unchanged.
TRI_POSITION_COLUMNS = np.r_[0:9, 21:30]  # A B C and the enlarged A' B' C' (kernels/triangles.h)
CAM_POSITION_COLUMNS = np.r_[0:3, 18:21]  # O0 and the eye (kernels/footprint.h CAM_O0, CAM_EYE)
LIGHT_POSITION_TYPES = (1, 4)             # LIGHT_POINT and LIGHT_VTK_EYE rows hold a position at 1..3


def centred_triangles(prepared) -> np.ndarray:
    """prepared.tri_data with the vertex positions relative to prepared.center."""
    data = np.array(prepared.tri_data, np.float64)
    data[:, TRI_POSITION_COLUMNS] -= np.tile(np.asarray(prepared.center, np.float64), 6)
    return data


def centred_frame(center, lights, raycam):
    """(lights, packed camera) float64 with their positions relative to ``center``."""
    center = np.asarray(center, np.float64)
    lights = np.array(lights, np.float64)
    moved = np.isin(lights[:, 0], LIGHT_POSITION_TYPES)
    lights[moved, 1:4] -= center
    cam = np.array(raycam.packed(), np.float64)
    cam[CAM_POSITION_COLUMNS] -= np.tile(center, 2)
    return lights, cam


def effective_samples(opts: ShadingOptions) -> int:
    return 1 if opts.mode in CLASSIC_MODES else int(opts.samples)


# LLVM CPU names (PoCL's "HSTR: ...-<cpu>" target) that have 512-bit vectors
_AVX512_TARGETS = ("avx512", "cascadelake", "cooperlake", "cannonlake", "icelake", "tigerlake", "rocketlake",
                   "sapphirerapids", "graniterapids", "emeraldrapids", "znver4", "znver5", "knl", "knm")


def default_lanes(device, precision: str) -> int:
    """SIMD lanes per work-item: one 512-bit (AVX-512 targets) or 256-bit vector of pixels on CPUs,
    one pixel per work-item elsewhere.  The wheel's PoCL 3.0 targets znver3 (AVX2) on this
    machine: 512-bit lanes there take minutes to compile, can crash LLVM, and a program loaded
    back from PoCL's cache then has no kernels (clCreateKernel: INVALID_KERNEL_NAME)."""
    import pyopencl as cl

    if device.type & cl.device_type.CPU:
        target = (device.name + " " + device.version).lower()
        bits = 512 if any(cpu in target for cpu in _AVX512_TARGETS) else 256
        return bits // (64 if precision == "float64" else 32)
    return 1


def work_group_shape(device) -> tuple:
    """An explicit local size: left to itself PoCL picks work-groups of thousands of
    work-items whose private lane structs overflow a worker thread's stack."""
    import pyopencl as cl

    return (8, 1) if device.type & cl.device_type.CPU else (64, 1)


def lighting_defines(scene) -> dict:
    """-D switches for the scene's lighting model: VTK_LIGHTING for ``lighting_model == "vtk"``
    (VTK's shading, kernels/lighting.h; scenes from a PyVista plotter)."""
    return {"VTK_LIGHTING": True} if getattr(scene, "lighting_model", "clrender") == "vtk" else {}


def color_defines(prepared, materials=None) -> dict:
    """COLOR_DATA where the scene has colour from data, BACK_MATERIAL where a material has a
    back-face material (a record whose MAT_BACK slot names another; kernels/colors.h)."""
    d = {"COLOR_DATA": True} if getattr(prepared, "tri_attr", None) is not None else {}
    if materials is not None and np.any(materials[:, 18] != np.arange(materials.shape[0])):
        d["BACK_MATERIAL"] = True
    return d


def shading_defines(opts: ShadingOptions, parallel: bool, lanes: int) -> dict:
    """-D switches for kernels/shade.cl: the mode and METHOD.md's open choices."""
    d: dict = {"VW": lanes}
    if opts.precision == "float64":
        d["REAL_DOUBLE"] = True
    if parallel:
        d["PARALLEL"] = True
    if opts.specular == "phong":
        d["SPECULAR_PHONG"] = True
    mode = opts.mode
    if mode == "flat":
        d["MODE_FLAT"] = True
    elif mode == "gouraud":
        d["MODE_GOURAUD"] = True
    elif mode == "quadratic" or (mode in ("footprint", "supersample", "toksvig") and opts.normals == "quadratic"):
        d["NORMALS_QUADRATIC"] = True
    if mode == "toksvig":
        d["MODE_TOKSVIG"] = True
    if mode == "footprint":
        d["MODE_FOOTPRINT"] = True
        d["FIELD_" + opts.field.upper()] = True
        if opts.edges == "clip":
            d["EDGES_CLIP"] = True
        if opts.edges == "enlarged" or opts.field != "extend":
            d["NEED_ENLARGED"] = True
        if opts.barycentric == "sides":
            d["BARY_SIDES"] = True
        elif opts.barycentric == "kahan":
            d["BARY_KAHAN"] = True
        if opts.footprint == "ellipse":
            d["FOOTPRINT_ELLIPSE"] = True
    return d


@dataclass
class _Output:
    buf: object
    hostbuf_shared: bool


class Shader:
    """Runs the shading kernel; triangle and material buffers stay on the device."""

    def __init__(self, ctx, queue, device):
        self.ctx, self.queue, self.device = ctx, queue, device
        self._key = None
        self.uploads = 0
        self.allocations = 0  # per-frame buffers are kept and grown, never reallocated for a camera move
        self._frame_bufs: dict = {}

    def _frame_buffer(self, name, host=None, nbytes=0):
        """The kept buffer ``name`` (at least ``nbytes`` or host's size), ``host`` copied in."""
        import pyopencl as cl

        nbytes = max(int(host.nbytes if host is not None else nbytes), 4)
        buf = self._frame_bufs.get(name)
        if buf is None or buf.size < nbytes:
            buf = self._frame_bufs[name] = cl.Buffer(self.ctx, cl.mem_flags.READ_WRITE, nbytes)
            self.allocations += 1
        if host is not None:
            cl.enqueue_copy(self.queue, buf, np.ascontiguousarray(host))
        return buf

    def _output_buffer(self, rgb):
        """Where the kernel writes the image: on a device that shares host memory (PoCL on the
        CPU) ``rgb`` itself (CL_MEM_USE_HOST_PTR: no device buffer, no copy back, and the page
        faults of the fresh image taken by the kernel's threads); elsewhere the kept "out"
        buffer, copied back."""
        import pyopencl as cl

        if self.device.host_unified_memory:
            buf = cl.Buffer(self.ctx, cl.mem_flags.WRITE_ONLY | cl.mem_flags.USE_HOST_PTR, hostbuf=rgb)
            return _Output(buf, True)
        return _Output(self._frame_buffer("out", nbytes=rgb.nbytes), False)

    def _read_output(self, out, rgb, wait_for=None) -> None:
        """The image the kernels wrote to ``out`` (an _output_buffer) in ``rgb``."""
        import pyopencl as cl

        if out.hostbuf_shared:  # the kernel wrote into rgb itself; map/unmap makes that visible
            mapped, _ = cl.enqueue_map_buffer(self.queue, out.buf, cl.map_flags.READ, 0, rgb.shape, rgb.dtype,
                                              wait_for=wait_for, is_blocking=True)
            mapped.base.release(self.queue)
        else:
            cl.enqueue_copy(self.queue, rgb, out.buf, wait_for=wait_for)

    def device_bytes(self) -> int:
        """Bytes of device memory held: geometry, materials and the per-frame buffers."""
        held = [getattr(self, n, None) for n in ("tris_buf", "mat_buf", "mats_buf", "attr_buf", "table_buf")] + list(self._frame_bufs.values())
        return int(sum(b.size for b in held if b is not None))

    def _upload(self, prepared, materials, precision):
        import pyopencl as cl

        key = (id(prepared), precision, materials.tobytes())
        if key == self._key:
            return
        mf = cl.mem_flags
        rt = np.float64 if precision == "float64" else np.float32
        self.tris_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR,
                                  hostbuf=np.ascontiguousarray(centred_triangles(prepared), rt))
        self.mat_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR,
                                 hostbuf=np.ascontiguousarray(prepared.tri_material, np.int32))
        self.mats_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=materials.astype(rt))
        # colour data (kernels/colors.h); one unused real each without it
        attr = prepared.tri_attr if prepared.tri_attr is not None else np.zeros(1)
        table = prepared.color_table if prepared.color_table is not None else np.zeros(3)
        self.attr_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=np.ascontiguousarray(attr, rt))
        self.table_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR,
                                   hostbuf=np.ascontiguousarray(table, rt))
        self._key = key
        self.uploads += 1

    def shade(self, vis_buf, prepared, materials, lights, ambient, raycam, offsets, background, opts,
              W, H, lanes=None, extra_defines=None, region=None):
        """Run the kernel; returns ((h, w, 3) array in the precision's dtype, device ms).

        W, H is the full image, ``region`` (col0, row0, w, h) the part to shade.
        """
        import pyopencl as cl

        from .raster import _region

        col0, row0, W, H, H_full = _region(region, W, H)
        precision = opts.precision
        if precision == "float64" and "cl_khr_fp64" not in self.device.extensions:
            raise DeviceError(f"--precision float64: device {self.device.name.strip()} has no fp64 support")
        rt = np.float64 if precision == "float64" else np.float32
        lanes = lanes or default_lanes(self.device, precision)
        defines = shading_defines(opts, raycam.parallel, lanes)
        defines.update(color_defines(prepared, materials))
        defines.update(extra_defines or {})
        kernel = get_kernel(self.ctx, self.device, "shade.cl", "shade", defines)
        self._upload(prepared, materials, precision)
        lights, cam = centred_frame(prepared.center, lights, raycam)
        lights_buf = self._frame_buffer("lights", lights.astype(rt))
        cam_buf = self._frame_buffer("camera", cam.astype(rt))
        off_buf = self._frame_buffer("offsets", np.asarray(offsets, np.float32))
        rgb = np.empty((H, W, 3), rt)  # the kernel writes it interleaved
        out_buf = self._output_buffer(rgb)
        bg = [rt(v) for v in background]
        local = work_group_shape(self.device)
        groups_x = -(-(-(-W // lanes)) // local[0])
        ev = kernel(self.queue, (groups_x * local[0], H), local, vis_buf, self.tris_buf, self.mat_buf,
                       self.mats_buf, self.attr_buf, self.table_buf, lights_buf, np.int32(lights.shape[0]), rt(ambient), cam_buf, off_buf,
                       np.int32(offsets.shape[0]), bg[0], bg[1], bg[2], rt(opts.max_anisotropy),
                       np.int32(W), np.int32(H), np.int32(col0), np.int32(row0), np.int32(H_full), out_buf.buf)
        self._read_output(out_buf, rgb, [ev])
        ev.wait()
        ms = (ev.profile.end - ev.profile.start) * 1e-6
        return rgb, ms
