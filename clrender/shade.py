"""Shading pass (host side of kernels/shade.cl): build options from the
scene's shading options, buffers, the kernel launch."""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from clrender.errors import DeviceError
from clrender.devices import default_lanes, work_group_shape
from clrender.layout import CAMERA, COLOR_KINDS, LIGHT, LIGHT_KINDS, MATERIAL, TRIANGLE
from clrender.programs import event_ms, get_kernel
from clrender.options import SAMPLE_SORT_MAX_TRIANGLES, ShadingOptions, check_region

# Positions are shaded relative to the prepared mesh's centre (the raster pass's
# origin too): float32 keeps about 7 digits of a coordinate, so a mesh 1e6 units
# from the origin was shaded on a 0.06-unit grid (hard case far_origin: errors of
# 0.5 in float32).  Shading is translation invariant, so float64 is unchanged.
TRI_POSITION_COLUMNS = TRIANGLE.columns("A", "B", "C", "EA", "EB", "EC")  # the vertices, original and enlarged
CAM_POSITION_COLUMNS = CAMERA.columns("O0", "EYE")                       # the ray origin and the eye
CAM_LENGTH_COLUMNS = CAMERA.columns("OX", "OY")                          # a parallel view's origin step per pixel
LIGHT_POSITION_TYPES = (LIGHT_KINDS["POINT"], LIGHT_KINDS["VTK_EYE"])    # rows whose VEC is a position


def length_exponent(prepared) -> int:
    """k with the scene's extent about 2^k: the shading pass sees lengths divided by 2^k.

    The kernels' guards are absolute (a view vector shorter than 1e-20 is "zero", REAL_TINY),
    so a scene of size 1e-22 in float64 or 1e-15 in float32 lost its shading (issue 18).  A
    power of two scales every product exactly: a scene of size about 1 shades bit for bit as
    before, and any uniform scale of it alike.  From the mesh only, so camera moves upload nothing."""
    lo, hi = prepared.bounds if prepared.bounds is not None else (prepared.vertices.min(0), prepared.vertices.max(0))
    extent = float(np.max(np.asarray(hi, np.float64) - np.asarray(lo, np.float64)))
    return int(np.frexp(extent)[1]) - 1 if np.isfinite(extent) and extent > 0 else 0


def centred_triangles(prepared) -> np.ndarray:
    """prepared.tri_data with the vertex positions relative to prepared.center, in units of 2^k."""
    data = np.array(prepared.tri_data, np.float64)
    data[:, TRI_POSITION_COLUMNS] -= np.tile(np.asarray(prepared.center, np.float64), 6)
    data[:, TRI_POSITION_COLUMNS] = np.ldexp(data[:, TRI_POSITION_COLUMNS], -length_exponent(prepared))
    return data


def centred_frame(prepared, lights, raycam):
    """(lights, packed camera) float64 with their positions relative to ``prepared.center``, in the
    units of :func:`centred_triangles` (2^k): positions, a parallel view's Ox, Oy, and a point light's
    attenuation a1, a2 (so a0 + a1 d + a2 d^2 keeps its value)."""
    center = np.asarray(prepared.center, np.float64)
    k = length_exponent(prepared)
    lights = np.array(lights, np.float64)
    moved = np.isin(lights[:, LIGHT.TYPE], LIGHT_POSITION_TYPES)
    vec = LIGHT.span("VEC")
    lights[moved, vec] = np.ldexp(lights[moved, vec] - center, -k)
    point = lights[:, LIGHT.TYPE] == LIGHT_KINDS["POINT"]
    a1, a2 = LIGHT.ATTEN + 1, LIGHT.ATTEN + 2
    lights[point, a1] = np.ldexp(lights[point, a1], k)
    lights[point, a2] = np.ldexp(lights[point, a2], 2 * k)
    cam = np.array(raycam.packed(), np.float64)
    cam[CAM_POSITION_COLUMNS] -= np.tile(center, 2)
    cam[CAM_POSITION_COLUMNS] = np.ldexp(cam[CAM_POSITION_COLUMNS], -k)
    cam[CAM_LENGTH_COLUMNS] = np.ldexp(cam[CAM_LENGTH_COLUMNS], -k)
    return lights, cam


def in_range(values, rt) -> np.ndarray:
    """values cast to rt, clipped to its finite range (an attenuation 2^2k times a2 may pass it)."""
    big = np.finfo(rt).max
    return np.clip(np.asarray(values, np.float64), -big, big).astype(rt)


def lighting_defines(scene) -> dict:
    """-D switches for the scene's lighting model: VTK_LIGHTING for ``lighting_model == "vtk"``
    (VTK's shading, kernels/lighting.h; scenes from a PyVista plotter)."""
    return {"VTK_LIGHTING": True} if getattr(scene, "lighting_model", "clrender") == "vtk" else {}


def color_defines(prepared, materials=None) -> dict:
    """COLOR_DATA where the scene has colour from data (COLOR_TEXTURE too where it has a texture),
    BACK_MATERIAL where a material has a
    back-face material (a record whose MAT_BACK slot names another; kernels/colors.h)."""
    d = {"COLOR_DATA": True} if getattr(prepared, "tri_attr", None) is not None else {}
    if d and materials is not None and np.any(materials[:, MATERIAL.COLOR_KIND] == COLOR_KINDS["texture"]):
        d["COLOR_TEXTURE"] = True  # the texture sampling (kernels/texture.h) only where a texture is shown
    if materials is not None and np.any(materials[:, MATERIAL.BACK] != np.arange(materials.shape[0])):
        d["BACK_MATERIAL"] = True
    return d


def sample_order_defines(mode: str, n_triangles: int) -> dict:
    """SAMPLE_SORT (kernels/samples.h: each pixel's samples shaded in the order of their triangles)
    for supersample, where every id fits the sort key (SAMPLE_SORT_MAX_TRIANGLES)."""
    return {"SAMPLE_SORT": True} if mode == "supersample" and n_triangles <= SAMPLE_SORT_MAX_TRIANGLES else {}


def shading_defines(opts: ShadingOptions, parallel: bool, lanes: int) -> dict:
    """-D switches for kernels/shade.cl: the mode and docs/method.md's open choices."""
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
    if mode == "supersample":
        d["MODE_SUPERSAMPLE"] = True
    if mode == "footprint":
        d["MODE_FOOTPRINT"] = True
        d["FIELD_" + opts.field.upper()] = True
        if opts.edges == "clip":
            d["EDGES_CLIP"] = True
        if opts.edges == "neighbours":  # clrender/neighbours.py; its fallback tests the enlarged triangle
            d["EDGES_NEIGHBOURS"] = True
        if opts.edges in ("enlarged", "neighbours") or opts.field != "extend":
            d["NEED_ENLARGED"] = True
        if opts.barycentric == "sides":
            d["BARY_SIDES"] = True
        elif opts.barycentric == "kahan":
            d["BARY_KAHAN"] = True
        if opts.footprint == "ellipse":
            d["FOOTPRINT_ELLIPSE"] = True
    return d


CONSTANT_BUFFERS = ("lights", "camera", "offsets")  # per-frame inputs no kernel writes


@dataclass
class _Output:
    buf: object
    hostbuf_shared: bool


# Shading buffers of prepared meshes other than the current one that stay on the device, at most
# KEPT_MESHES of them and KEPT_BYTES in all: a renderer that alternates scenes (several plotters,
# a batch, the bench's methods) re-uploads nothing.  Building a 100k-triangle mesh's records took
# 43 to 78 ms at every switch (docs/profile.md, "Eighth step").
KEPT_MESHES = 3
KEPT_BYTES = 256 * 1024 * 1024


@dataclass
class _MeshBuffers:
    """One prepared mesh's shading buffers: records, material ids, materials, colour data."""
    tris: object
    mat: object
    mats: object
    attr: object
    table: object
    prepared: object  # held, so that id(prepared) in the cache key stays its own

    def nbytes(self) -> int:
        return int(sum(b.size for b in (self.tris, self.mat, self.mats, self.attr, self.table)))


class Shader:
    """Runs the shading kernel; triangle and material buffers stay on the device."""

    def __init__(self, ctx, queue, device):
        self.ctx, self.queue, self.device = ctx, queue, device
        self._key = None
        self._current: _MeshBuffers | None = None  # the buffers of self._key
        self._kept: OrderedDict = OrderedDict()  # key -> _MeshBuffers, least recently shaded first
        self.uploads = 0
        self.allocations = 0  # per-frame buffers are kept and grown, never reallocated for a camera move
        self._frame_bufs: dict = {}
        self._written: dict = {}  # CONSTANT_BUFFERS: (buffer, the bytes last written to it)
        self.constant_writes = 0  # writes to CONSTANT_BUFFERS (tests: an unchanged input is not written again)

    def _frame_buffer(self, name, host=None, nbytes=0):
        """The kept buffer ``name`` (at least ``nbytes`` or host's size), ``host`` copied in."""
        import pyopencl as cl

        nbytes = max(int(host.nbytes if host is not None else nbytes), 4)
        buf = self._frame_bufs.get(name)
        if buf is None or buf.size < nbytes:
            buf = self._frame_bufs[name] = cl.Buffer(self.ctx, cl.mem_flags.READ_WRITE, nbytes)
            self.allocations += 1
        if host is not None:
            host = np.ascontiguousarray(host)
            if name in CONSTANT_BUFFERS:  # the kernels only read these: unchanged bytes are not written again
                data, last = host.tobytes(), self._written.get(name)
                if last is not None and last[0] is buf and last[1] == data:
                    return buf
                self._written[name] = (buf, data)
                self.constant_writes += 1
            cl.enqueue_copy(self.queue, buf, host)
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

    # the current mesh's buffers, as the kernels' callers (clrender/adaptive.py, neighbours.py) pass them
    tris_buf = property(lambda self: self._current and self._current.tris)
    mat_buf = property(lambda self: self._current and self._current.mat)
    mats_buf = property(lambda self: self._current and self._current.mats)
    attr_buf = property(lambda self: self._current and self._current.attr)
    table_buf = property(lambda self: self._current and self._current.table)

    def device_bytes(self) -> int:
        """Bytes of device memory held: the current and the kept meshes' buffers, the per-frame buffers."""
        meshes = ([self._current] if self._current else []) + list(self._kept.values())
        return sum(m.nbytes() for m in meshes) + int(sum(b.size for b in self._frame_bufs.values()))

    def _upload(self, prepared, materials, precision):
        key = (id(prepared), precision, materials.tobytes())
        if key == self._key:
            return
        bufs = self._kept.pop(key, None)
        if bufs is None:
            bufs = self._mesh_buffers(prepared, materials, precision)
            self.uploads += 1
        if self._key is not None:
            self._kept[self._key] = self._current
            while self._kept and (len(self._kept) > KEPT_MESHES
                                  or sum(k.nbytes() for k in self._kept.values()) > KEPT_BYTES):
                self._kept.popitem(last=False)
        self._key, self._current = key, bufs

    def _mesh_buffers(self, prepared, materials, precision) -> _MeshBuffers:
        import pyopencl as cl

        mf = cl.mem_flags
        rt = np.float64 if precision == "float64" else np.float32

        def buf(host):
            return cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=host)
        # colour data (kernels/colors.h); one unused real each without it
        attr = prepared.tri_attr if prepared.tri_attr is not None else np.zeros(1)
        table = prepared.color_table if prepared.color_table is not None else np.zeros(3)
        return _MeshBuffers(buf(np.ascontiguousarray(centred_triangles(prepared), rt)),
                            buf(np.ascontiguousarray(prepared.tri_material, np.int32)), buf(materials.astype(rt)),
                            buf(np.ascontiguousarray(attr, rt)), buf(np.ascontiguousarray(table, rt)), prepared)

    def _constants(self, prepared, lights, raycam, offsets, rt):
        """The frame's lights, camera and sample offsets in their kept buffers: (3 buffers, lights)."""
        lights, cam = centred_frame(prepared, lights, raycam)
        return (self._frame_buffer("lights", in_range(lights, rt)), self._frame_buffer("camera", cam.astype(rt)),
                self._frame_buffer("offsets", np.ascontiguousarray(offsets, np.float32)), lights.shape[0])

    def stage(self, prepared, materials, lights, raycam, offsets, precision) -> None:
        """Upload what a shading pass of these inputs reads, ahead of it: before the raster pass is
        enqueued.  A host-to-device write returns only when the queue's running kernel ends, even
        one not blocking (both PoCL builds: after 1.2 s of a 1.2 s kernel, docs/profile.md), so a
        write between the passes would hold the host until rasterising ends; the pass then finds
        its bytes written."""
        rt = np.float64 if precision == "float64" else np.float32
        self._upload(prepared, materials, precision)
        self._constants(prepared, lights, raycam, offsets, rt)

    def shade(self, vis_buf, prepared, materials, lights, ambient, raycam, offsets, background, opts,
              W, H, lanes=None, extra_defines=None, region=None):
        """Run the kernel; returns ((h, w, 3) array in the precision's dtype, device ms).

        W, H is the full image, ``region`` (col0, row0, w, h) the part to shade.
        """
        import pyopencl as cl


        col0, row0, W, H, H_full = check_region(region, W, H)
        precision = opts.precision
        if precision == "float64" and "cl_khr_fp64" not in self.device.extensions:
            raise DeviceError(f"--precision float64: device {self.device.name.strip()} has no fp64 support")
        rt = np.float64 if precision == "float64" else np.float32
        lanes = lanes or default_lanes(self.device, precision, opts.mode)
        defines = shading_defines(opts, raycam.parallel, lanes)
        defines.update(color_defines(prepared, materials))
        defines.update(sample_order_defines(opts.mode, prepared.n_triangles))
        defines.update(extra_defines or {})
        kernel = get_kernel(self.ctx, self.device, "shade.cl", "shade", defines)
        self._upload(prepared, materials, precision)
        lights_buf, cam_buf, off_buf, n_lights = self._constants(prepared, lights, raycam, offsets, rt)
        rgb = np.empty((H, W, 3), rt)  # the kernel writes it interleaved
        out_buf = self._output_buffer(rgb)
        bg = [rt(v) for v in background]
        local = work_group_shape(self.device)
        groups_x = -(-(-(-W // lanes)) // local[0])
        ev = kernel(self.queue, (groups_x * local[0], H), local, vis_buf, self.tris_buf, self.mat_buf,
                       self.mats_buf, self.attr_buf, self.table_buf, lights_buf, np.int32(n_lights), rt(ambient), cam_buf, off_buf,
                       np.int32(offsets.shape[0]), bg[0], bg[1], bg[2], rt(opts.max_anisotropy),
                       np.int32(W), np.int32(H), np.int32(col0), np.int32(row0), np.int32(H_full), out_buf.buf)
        self._read_output(out_buf, rgb, [ev])
        return rgb, event_ms(ev)
