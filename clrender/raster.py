"""Visibility pass (host side of kernels/raster.cl).

transform -> triangle setup (edge functions, each triangle's pixel box) ->
tile binning on the device (a counting sort by tile and chunk of triangle
ids: deterministic, no atomics, no host sort) -> per tile, the front-most
triangle id per sample.  CPUs run one work-item per tile that visits, per
triangle, only the pixels of its box; GPUs one work-item per pixel
(``RASTER_PER_PIXEL``), from the same source and the same per-sample test.

Every buffer is kept between frames and only grown: a camera move re-uploads
the 4x4 matrix and nothing else (``allocations`` and ``uploads`` count).
"""
from __future__ import annotations

import numpy as np

from .programs import get_kernel

TILE = 16
MAX_SAMPLES_PER_PASS = 16
CPU_WORKERS_PER_UNIT = 16   # tile workers per compute unit: PoCL balances work-groups across threads
CPU_TRIANGLES_PER_CHUNK = 2048
GPU_TRIANGLES_PER_CHUNK = 64
MAX_BIN_ENTRIES = 1 << 24   # chunks x tiles counters
CPU_MAX_CHUNKS_PER_UNIT = 32
LOCAL = 64                  # work-group size of the per-vertex / per-triangle / per-tile kernels


def _padded(n: int) -> tuple:
    """A global size: n rounded up to LOCAL (an explicit local size: PoCL compiles each new one)."""
    return (-(-max(int(n), 1) // LOCAL) * LOCAL,)


def front_orientation(prepared, raycam, M, n_probe: int = 256) -> float:
    """The window orientation (+1 / -1, the sign setup_triangles orients edges by) of most
    triangles that face the eye, from a few evenly spaced triangles in float64.  Only the
    order of the tile kernel's two passes depends on it (its speed, never its result)."""
    faces = prepared.faces
    if len(faces) == 0:
        return 1.0
    pick = faces[np.linspace(0, len(faces) - 1, min(n_probe, len(faces))).astype(np.int64)]
    v = prepared.vertices[pick] - prepared.center                     # (n, 3, 3)
    h = np.einsum("ij,nkj->nki", np.asarray(M, np.float64)[:3, :3], v) + np.asarray(M, np.float64)[:3, 3]
    orient = np.sign(np.einsum("ni,ni->n", h[:, 0], np.cross(h[:, 1], h[:, 2])))
    normal = prepared.normals[pick].sum(axis=1)
    if raycam.parallel:
        facing = normal @ -np.asarray(raycam.f, np.float64) > 0
    else:
        facing = np.einsum("ni,ni->n", normal, np.asarray(raycam.eye) - prepared.vertices[pick].mean(axis=1)) > 0
    votes = orient[facing & (orient != 0)]
    return -1.0 if votes.size and votes.sum() < 0 else 1.0


def _event_ms(events) -> float:
    total = 0.0
    for ev in events:
        ev.wait()
        total += (ev.profile.end - ev.profile.start) * 1e-6
    return total


def _region(region, W, H):
    """(col0, row0, w, h, H_full) of a region of a W x H image, checked."""
    if region is None:
        return 0, 0, W, H, H
    col0, row0, w, h = (int(v) for v in region)
    if col0 < 0 or row0 < 0 or w < 1 or h < 1 or col0 + w > W or row0 + h > H:
        raise ValueError(f"region {region} is not inside the {W}x{H} image")
    return col0, row0, w, h, H


def is_cpu(device) -> bool:
    import pyopencl as cl

    return bool(device.type & cl.device_type.CPU)


def raster_lanes(device) -> int:
    """Pixels per SIMD step of the CPU kernel: the shading kernel's float32 lanes (16 on AVX-512, 8 on AVX2)."""
    from .shade import default_lanes

    return max(1, min(TILE, default_lanes(device, "float32"))) if is_cpu(device) else 1


class Rasterizer:
    """Visibility buffers for one device; geometry and work buffers stay on the device across frames.

    Attributes
    ----------
    uploads : int
        geometry uploads (a new prepared mesh); a camera move adds none
    allocations : int
        device buffers created; a camera move (same image size, samples and mesh) adds none
    per_pixel : bool
        the GPU variant (one work-item per pixel) instead of one work-item per tile
    """

    def __init__(self, ctx, queue, device, per_pixel=None):
        self.ctx, self.queue, self.device = ctx, queue, device
        self.per_pixel = (not is_cpu(device)) if per_pixel is None else bool(per_pixel)
        self.lanes = raster_lanes(device)
        self._geometry_key = None
        self._bufs: dict = {}
        self._views: dict = {}
        self._offsets_bytes = None
        self.uploads = 0
        self.allocations = 0
        self.n_vertices = self.n_tri = 0

    # -- buffers ------------------------------------------------------------------
    def _buffer(self, name: str, nbytes: int):
        """The work buffer ``name`` with at least ``nbytes`` (grown by 1/4 when too small)."""
        import pyopencl as cl

        nbytes = max(int(nbytes), 4)
        buf = self._bufs.get(name)
        if buf is None or buf.size < nbytes:
            size = nbytes if buf is None else max(nbytes, buf.size + buf.size // 4)
            buf = cl.Buffer(self.ctx, cl.mem_flags.READ_WRITE, size)
            self._bufs[name] = buf
            self.allocations += 1
        return buf

    def _exact(self, name: str, nbytes: int):
        """``name`` viewed as exactly ``nbytes`` (a sub-buffer when the buffer is larger)."""
        import pyopencl as cl

        buf = self._buffer(name, nbytes)
        if buf.size == nbytes:
            return buf
        key = (name, nbytes)
        view = self._views.get(key)
        if view is None or view[0] is not buf:
            view = (buf, buf.get_sub_region(0, nbytes, cl.mem_flags.READ_WRITE))
            self._views[key] = view
        return view[1]

    def device_bytes(self) -> int:
        """Bytes of device memory this rasterizer holds (geometry and work buffers)."""
        return int(sum(b.size for b in self._bufs.values()))

    def _upload_geometry(self, prepared):
        import pyopencl as cl

        key = id(prepared)
        if self._geometry_key == key:
            return
        rel = np.ascontiguousarray((prepared.vertices - prepared.center).astype(np.float32))
        faces = np.ascontiguousarray(prepared.faces, np.int32)
        self.n_vertices = rel.shape[0]
        self.n_tri = prepared.n_triangles
        for name, host in (("verts", rel), ("faces", faces)):
            cl.enqueue_copy(self.queue, self._buffer(name, host.nbytes), host)
        self._buffer("hom", 16 * self.n_vertices)
        self._buffer("vpos", 16 * self.n_vertices)
        self._buffer("edges", 48 * self.n_tri)
        self._buffer("aux", 32 * self.n_tri)
        self._buffer("rect", 16 * self.n_tri)
        self._geometry_key = key
        self._prepared = prepared  # keeps id(prepared) unique while it is the key
        self.uploads += 1

    def _upload_offsets(self, offsets) -> None:
        import pyopencl as cl

        host = np.ascontiguousarray(offsets, np.float32)
        if self._offsets_bytes != host.tobytes():
            cl.enqueue_copy(self.queue, self._buffer("offsets", host.nbytes), host)
            self._offsets_bytes = host.tobytes()

    def _kernel(self, name, **defines):
        defines = {"TILE": TILE, **defines}
        if self.per_pixel:
            defines["RASTER_PER_PIXEL"] = True
        else:
            defines["RVW"] = self.lanes
        return get_kernel(self.ctx, self.device, "raster.cl", name, defines)

    def _chunks(self, n_tiles: int) -> tuple:
        """(triangles per chunk, chunks) for the binning kernels: the result does not depend on it."""
        cpu = is_cpu(self.device)
        per = CPU_TRIANGLES_PER_CHUNK if cpu else GPU_TRIANGLES_PER_CHUNK
        most = CPU_MAX_CHUNKS_PER_UNIT * self.device.max_compute_units if cpu else MAX_BIN_ENTRIES
        n_chunks = max(1, min(-(-self.n_tri // per), most, MAX_BIN_ENTRIES // max(n_tiles, 1)))
        return -(-max(self.n_tri, 1) // n_chunks), n_chunks

    # -- the pass -----------------------------------------------------------------
    def visibility(self, prepared, raycam, W, H, offsets, count_coverage=False, region=None):
        """Triangle id per (pixel, sample), image rows downwards: (h*w*S,) int32 device buffer.

        W, H is the full image; ``region`` (col0, row0, w, h) a part of it (default: all),
        computed exactly as in the whole image.  Returns (vis_buf, coverage or None, timings dict).
        The buffer is the rasterizer's own: valid until its next call.
        """
        import pyopencl as cl

        col0, row0, W, H, H_full = _region(region, W, H)
        wx0, wy0 = col0, H_full - row0 - H  # the region's lower-left corner in window coordinates
        self._upload_geometry(prepared)
        q = self.queue
        n_tx, n_ty = -(-W // TILE), -(-H // TILE)
        n_tiles = n_tx * n_ty
        M = np.ascontiguousarray(raycam.homogeneous_matrix(prepared.center), np.float32)
        M_buf = self._buffer("M", M.nbytes)
        cl.enqueue_copy(q, M_buf, M)
        near = np.float32(raycam.near)
        nv, nt = max(self.n_vertices, 1), max(self.n_tri, 1)
        b = self._bufs
        hom, vpos, edges, aux, rect = b["hom"], b["vpos"], b["edges"], b["aux"], b["rect"]
        events = [self._kernel("transform_vertices")(q, _padded(nv), (LOCAL,), b["verts"],
                                                     np.int32(self.n_vertices), M_buf, hom, vpos)]
        events.append(self._kernel("setup_triangles")(
            q, _padded(nt), (LOCAL,), hom, vpos, b["faces"], np.int32(self.n_tri), near, np.int32(wx0),
            np.int32(wy0), np.int32(W), np.int32(H), edges, aux, rect))
        # binning: counts per (tile, chunk), their prefix sum, the scatter (kernels/raster.cl)
        chunk, n_chunks = self._chunks(n_tiles)
        n16 = -(-n_tiles // 16) * 16  # the kernels read and write 16 tiles at a time
        cnt = self._buffer("bin_counts", 4 * n16 * n_chunks)
        tile_first = self._buffer("tile_first", 4 * (n16 + 1))
        ints = lambda *v: [np.int32(x) for x in v]
        region_args = ints(wx0, wy0)
        events.append(self._kernel("count_bins")(q, (n_chunks,), (1,), rect, *ints(self.n_tri, chunk, n_tx, n16,
                                                                                    n_chunks), *region_args, cnt))
        events.append(self._kernel("bin_totals")(q, _padded(n16 // 16), (LOCAL,), cnt, *ints(n_tiles, n16, n_chunks),
                                                 tile_first))
        events.append(self._kernel("scan_bins")(q, (1,), (1,), tile_first, np.int32(n_tiles)))
        events.append(self._kernel("bin_offsets")(q, _padded(n16 // 16), (LOCAL,), cnt, tile_first,
                                                  *ints(n_tiles, n16, n_chunks)))
        total = np.zeros(1, np.int32)
        cl.enqueue_copy(q, total, tile_first, src_offset=4 * n_tiles, wait_for=events[-1:])
        n_pairs = int(total[0])
        tile_tris = self._buffer("tile_tris", 4 * n_pairs)
        events.append(self._kernel("scatter_bins")(q, (n_chunks,), (1,), rect, *ints(self.n_tri, chunk, n_tx, n16,
                                                                                      n_chunks), *region_args,
                                                   cnt, tile_tris))
        S = int(offsets.shape[0])
        self._upload_offsets(offsets)
        front = np.float32(front_orientation(prepared, raycam, M))
        vis_buf = self._exact("vis", 4 * W * H * S)
        cov_buf = self._exact("coverage", 4 * W * H * S) if count_coverage else None
        raster_events = []
        for base in range(0, S, MAX_SAMPLES_PER_PASS):
            n = min(MAX_SAMPLES_PER_PASS, S - base)
            kern = self._kernel("rasterize_pixels" if self.per_pixel else "rasterize_tiles",
                                RASTER_SAMPLES=n, COUNT_COVERAGE=bool(count_coverage))
            args = [tile_first, tile_tris, edges, aux, rect, self._bufs["offsets"], np.int32(base), np.int32(S), near,
                    np.int32(W), np.int32(H), np.int32(wx0), np.int32(wy0), np.int32(n_tx), np.int32(n_tiles),
                    front]
            if self.per_pixel:
                args.append(vis_buf)  # front: unused (no passes)
                if count_coverage:
                    args.append(cov_buf)
                raster_events.append(kern(q, (n_tx * TILE, n_ty * TILE), (TILE, TILE), *args))
            else:
                workers = min(n_tiles, CPU_WORKERS_PER_UNIT * self.device.max_compute_units)
                cell = 4 * TILE * TILE * n * workers
                args += [self._buffer("zscratch", cell), self._buffer("iscratch", cell), vis_buf]
                if count_coverage:
                    args += [self._buffer("hscratch", cell), cov_buf]
                raster_events.append(kern(q, (workers,), (1,), *args))
        timings = {"raster_setup_ms": _event_ms(events), "raster_ms": _event_ms(raster_events),
                   "tile_pairs": n_pairs, "stage_ms": [round(_event_ms([e]), 2) for e in events]}
        coverage = None
        if count_coverage:
            coverage = np.empty(W * H * S, np.int32)
            cl.enqueue_copy(q, coverage, cov_buf)
            coverage = coverage.reshape(H, W, S)
        return vis_buf, coverage, timings
