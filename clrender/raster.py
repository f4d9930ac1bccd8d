"""Visibility pass (host side of kernels/raster.cl).

transform -> triangle setup (edge functions relative to a pixel next to each
edge, each triangle's pixel box and depth bound) -> tile binning on the
device (a counting sort by tile and chunk of triangle ids: deterministic, no
atomics, no host sort; the host reads back one int, the pair count) -> per
tile, the front-most triangle id per sample.  CPUs run one work-item per tile
(32 x 32 pixels) that visits, per triangle, only the rows of its box, RVW pixels
at a time in SIMD lanes, front faces first so hidden back faces are skipped
(each pair's depth bound is in the bin lists, tile_zlo); GPUs (16 x 16) one
work-item per pixel (``RASTER_PER_PIXEL``), from the same source with the
same per-sample test, so both give the same ids.

Every buffer is kept between frames and only grown: a camera move uploads
the 4x4 matrix and nothing else (``allocations`` and ``uploads`` count).
"""
from __future__ import annotations

import numpy as np

from clrender.devices import default_lanes
from clrender.errors import SceneError
from clrender.options import check_region
from clrender.programs import event_ms, get_kernel

TILE = 16                     # GPUs: a TILE x TILE work-group per tile
CPU_TILE = 32                 # CPUs: fewer tile pairs per triangle (1.4 against 1.8 at 16, the bench sphere)
MAX_SAMPLES_PER_PASS = 16
LOCAL = 64                    # work-group size of the per-vertex / per-triangle / per-tile kernels
CPU_WORKERS_PER_UNIT = 16     # tile workers per compute unit: PoCL balances work-groups over its threads
CPU_TRIANGLES_PER_CHUNK = 2048
CPU_MAX_CHUNKS_PER_UNIT = 32  # binning chunks (their counters are chunks x tiles ints)
GPU_TRIANGLES_PER_CHUNK = 64
MAX_BIN_ENTRIES = 1 << 24


def _event_ms(events) -> float:
    return sum(event_ms(ev) for ev in events)


def _padded(n: int) -> tuple:
    """A global size: n rounded up to LOCAL (an explicit local size, as PoCL compiles each new one)."""
    return (-(-max(int(n), 1) // LOCAL) * LOCAL,)


def _ints(*values) -> list:
    return [np.int32(v) for v in values]


def is_cpu(device) -> bool:
    import pyopencl as cl

    return bool(device.type & cl.device_type.CPU)


def raster_lanes(device) -> int:
    """Pixels (and set-up triangles) per SIMD step of the CPU raster kernels: a 256-bit vector, 8,
    also on AVX-512, where 16 measured slower (clrender/devices.py NARROW_LANE_WORK);
    kernels/raster.cl needs TILE to be a multiple."""
    return max(1, min(CPU_TILE, default_lanes(device, "float32", "raster"))) if is_cpu(device) else 1


# |h| past which a triangle's edge functions (products of two h components) leave float32
MAX_WINDOW_COORDINATE = 1e18


def window_matrix(raycam, center, bounds=None) -> tuple:
    """The raster's 4x4 matrix and near depth as float32, divided by the power of two nearest the
    far depth first: h = (x w, y w, w) and the depth may be scaled by any positive factor (x = xw / w,
    depth order kept), and a power of two scales every product exactly, so a scene gives the same
    ids at any uniform scale, where unscaled edge functions (|h|^2) and depths over/underflow float32
    beyond about 1e12 and below 1e-12 (issue 18).  A parallel view's w is 1 already: its depth only."""
    M = raycam.homogeneous_matrix(center)
    far = abs(float(raycam.far))
    k = np.frexp(far)[1] if np.isfinite(far) and far > 0 else 0
    rows = slice(3, 4) if raycam.parallel else slice(0, 4)
    M[rows] = np.ldexp(M[rows], -k)
    if bounds is not None:
        check_window_extent(M, center, bounds, raycam.parallel)
    return (np.ascontiguousarray(M, np.float32),
            np.float32(np.ldexp(float(raycam.near), -k)))


def check_window_extent(M, center, bounds, parallel: bool = False) -> None:
    """Refuse a view so narrow that the scene spans more than MAX_WINDOW_COORDINATE pixels
    (view_angle or parallel_scale 1e-20): its float32 edge functions overflow, and the image would
    be background only.  h is affine in v, so the bounding box's corners bound it."""

    lo, hi = (np.asarray(b, np.float64) for b in bounds)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    with np.errstate(over="ignore", invalid="ignore"):
        h = (corners - np.asarray(center, np.float64)) @ M[:3, :3].T + M[:3, 3]
        reach = float(np.max(np.abs(h)))
    if not reach <= MAX_WINDOW_COORDINATE:
        spans = f"{reach:.3g} pixels" if np.isfinite(reach) else "more pixels than any float holds"
        what = "camera.parallel_scale" if parallel else "camera.view_angle"
        raise SceneError(f"{what} ([camera] view_angle / parallel_scale in a scene file): the view is so "
                         f"narrow that the scene spans {spans}, beyond what the float32 visibility pass resolves "
                         f"({MAX_WINDOW_COORDINATE:g}); widen the view or move the camera")


def orientation_probes(prepared, n_probe: int = 256) -> tuple | None:
    """A few evenly spaced triangles of the prepared mesh, as front_orientation reads them: (their
    corners relative to the centre (n, 3, 3), their vertex normals' sums (n, 3), their centroids
    (n, 3)), float64; camera-independent, so made once per prepared mesh and kept on it (0.19 of
    front_orientation's 0.25 ms a frame at 256 probes went to the gather and sums)."""
    faces = prepared.faces
    if len(faces) == 0 or prepared.normals is None:
        return None
    if prepared.front_probes is None or prepared.front_probes[0] != n_probe:
        pick = faces[np.linspace(0, len(faces) - 1, min(n_probe, len(faces))).astype(np.int64)]
        v = prepared.vertices[pick]                                   # (n, 3 corners, xyz)
        prepared.front_probes = (n_probe, v - prepared.center, prepared.normals[pick].sum(axis=1), v.mean(axis=1))
    return prepared.front_probes[1:]


def front_orientation(prepared, raycam, M, n_probe: int = 256) -> float:
    """The window orientation (+1 / -1, the sign setup_triangles orients edges by) of most
    of a few evenly spaced triangles whose vertex normals face the eye, in float64.  Only
    the order of the tile kernel's two passes depends on it: its speed, never its result."""
    probes = orientation_probes(prepared, n_probe)
    if probes is None:
        return 1.0
    corners, normal, centroid = probes
    M = np.asarray(M, np.float64)
    h = corners @ M[:3, :3].T + M[:3, 3]                          # (x w, y w, w) per corner
    orient = np.sign(np.einsum("ni,ni->n", h[:, 0], np.cross(h[:, 1], h[:, 2])))
    view = -np.asarray(raycam.f, np.float64) if raycam.parallel else np.asarray(raycam.eye) - centroid
    facing = np.einsum("ni,ni->n", normal, np.broadcast_to(view, normal.shape)) > 0
    votes = orient[facing & (orient != 0)]
    return -1.0 if votes.size and votes.sum() < 0 else 1.0


class Rasterizer:
    """Visibility buffers for one device; geometry and work buffers stay on the device across frames.

    Attributes
    ----------
    uploads : int
        geometry uploads (a new prepared mesh); a camera move adds none
    allocations : int
        device buffers created; a camera move (same mesh, image size and samples) adds none
    per_pixel : bool
        the GPU variant (one work-item per pixel) instead of one work-item per tile
    """

    def __init__(self, ctx, queue, device, per_pixel=None):
        self.ctx, self.queue, self.device = ctx, queue, device
        self.per_pixel = (not is_cpu(device)) if per_pixel is None else bool(per_pixel)
        self.lanes = raster_lanes(device)
        self.tile = TILE if self.per_pixel else CPU_TILE
        # setup_triangles_lanes (CPUs): PoCL leaves the one-triangle kernel scalar; False runs that one
        self.lanes_setup = not self.per_pixel
        self._bufs: dict = {}
        self._views: dict = {}
        self._kernels: dict = {}
        self._geometry_key = None
        self._offsets_bytes = None
        self.uploads = 0
        self.allocations = 0
        self.n_vertices = self.n_tri = 0

    # -- buffers ------------------------------------------------------------------
    def _buffer(self, name: str, nbytes: int, spare: float = 0.0):
        """The buffer ``name`` with at least ``nbytes``: made ``spare`` (a fraction) larger, and
        grown by at least 1/4 when too small."""
        import pyopencl as cl

        nbytes = max(int(nbytes), 4)
        buf = self._bufs.get(name)
        if buf is None or buf.size < nbytes:
            size = max(int(nbytes * (1.0 + spare)), nbytes if buf is None else buf.size + buf.size // 4)
            buf = cl.Buffer(self.ctx, cl.mem_flags.READ_WRITE, size)
            self._bufs[name] = buf
            self.allocations += 1
        return buf

    def _exact(self, name: str, nbytes: int):
        """``name`` as exactly ``nbytes``: the buffer, or a sub-buffer of it (no allocation)."""
        import pyopencl as cl

        buf = self._buffer(name, nbytes)
        if buf.size == nbytes:
            return buf
        view = self._views.get(name)
        if view is None or view[0] is not buf or view[1] != nbytes:
            view = (buf, nbytes, buf.get_sub_region(0, nbytes, cl.mem_flags.READ_WRITE))
            self._views[name] = view
        return view[2]

    def device_bytes(self) -> int:
        """Bytes of device memory held (geometry and work buffers; sub-buffers add none)."""
        return int(sum(b.size for b in self._bufs.values()))

    def buffers(self) -> dict:
        """name -> cl.Buffer of everything held (for tests: the same objects across camera moves)."""
        return dict(self._bufs)

    def _upload_geometry(self, prepared) -> None:
        import pyopencl as cl

        if self._geometry_key == id(prepared):
            return
        rel = np.ascontiguousarray((prepared.vertices - prepared.center).astype(np.float32))
        faces = np.ascontiguousarray(prepared.faces, np.int32)
        self.n_vertices, self.n_tri = rel.shape[0], prepared.n_triangles
        cull = getattr(prepared, "tri_cull", None)
        cull = np.ascontiguousarray(np.zeros(max(self.n_tri, 1), np.int32) if cull is None else cull, np.int32)
        for name, host in (("verts", rel), ("faces", faces), ("cull", cull)):
            cl.enqueue_copy(self.queue, self._buffer(name, host.nbytes), host)
        for name, per in (("hom", 16), ("vpos", 16)):
            self._buffer(name, per * self.n_vertices)
        for name, per in (("edges", 48), ("aux", 32), ("rect", 16)):
            self._buffer(name, per * self.n_tri)
        self._geometry_key = id(prepared)
        self._prepared = prepared  # keeps id(prepared) unique while it is the key
        self.uploads += 1

    def _upload_offsets(self, offsets) -> None:
        import pyopencl as cl

        host = np.ascontiguousarray(offsets, np.float32)
        if self._offsets_bytes != host.tobytes():
            cl.enqueue_copy(self.queue, self._buffer("offsets", host.nbytes), host)
            self._offsets_bytes = host.tobytes()

    def _kernel(self, name, **defines):
        """The kernel, memoised here too: get_kernel re-reads and hashes the sources on every
        call (so that an edited header rebuilds), about 0.6 ms, eight times a frame."""
        defines = {"TILE": self.tile, **defines}
        if self.per_pixel:
            defines["RASTER_PER_PIXEL"] = True
        else:
            defines["RVW"] = self.lanes
        key = (name, tuple(sorted(defines.items())))
        kern = self._kernels.get(key)
        if kern is None:
            kern = self._kernels[key] = get_kernel(self.ctx, self.device, "raster.cl", name, defines)
        return kern

    def _chunks(self, n_bins: int) -> tuple:
        """(triangles per chunk, chunks) of the binning kernels; the lists do not depend on it."""
        cpu = is_cpu(self.device)
        per = CPU_TRIANGLES_PER_CHUNK if cpu else GPU_TRIANGLES_PER_CHUNK
        most = CPU_MAX_CHUNKS_PER_UNIT * self.device.max_compute_units if cpu else MAX_BIN_ENTRIES
        n_chunks = max(1, min(-(-self.n_tri // per), most, MAX_BIN_ENTRIES // max(n_bins, 1)))
        return -(-max(self.n_tri, 1) // n_chunks), n_chunks

    # -- the stages -----------------------------------------------------------------
    def _setup(self, M, near, wx0, wy0, W, H) -> list:
        """transform_vertices, setup_triangles: events."""
        import pyopencl as cl

        q, b = self.queue, self._bufs
        cl.enqueue_copy(q, self._buffer("M", M.nbytes), M)
        ev = [self._kernel("transform_vertices")(q, _padded(self.n_vertices), (LOCAL,), b["verts"],
                                                 np.int32(self.n_vertices), b["M"], b["hom"], b["vpos"])]
        if self.lanes_setup and not self.per_pixel:  # CPUs: RVW triangles per work-item in SIMD lanes, the same buffers bit for bit
            name, items = "setup_triangles_lanes", -(-self.n_tri // self.lanes)
        else:
            name, items = "setup_triangles", self.n_tri
        ev.append(self._kernel(name)(q, _padded(items), (LOCAL,), b["hom"], b["vpos"], b["faces"],
                                     b["cull"], np.int32(self.n_tri), near, *_ints(wx0, wy0, W, H),
                                     b["edges"], b["aux"], b["rect"]))
        return ev

    def _bin(self, n_tx, n_tiles, wx0, wy0) -> tuple:
        """Per tile, its triangles in id order, in two bins by orientation (kernels/raster.cl
        count_bins; bin 2 tile + 0 holds orientation +1, 2 tile + 1 the others): (tile_first,
        (tile_tris, tile_zlo), pairs, events), tile_first with 2 n_tiles + 1 entries, tile_zlo each
        pair's depth bound."""
        import pyopencl as cl

        q, rect, aux = self.queue, self._bufs["rect"], self._bufs["aux"]
        n_bins = 2 * n_tiles
        chunk, n_chunks = self._chunks(n_bins)
        n16 = -(-n_bins // 16) * 16  # the kernels read and write 16 bins at a time
        cnt = self._buffer("bin_counts", 4 * n16 * n_chunks)
        tile_first = self._buffer("tile_first", 4 * (n16 + 1))
        per_chunk = _ints(self.n_tri, chunk, n_tx, n16, n_chunks, wx0, wy0)
        ev = [self._kernel("count_bins")(q, (n_chunks,), (1,), rect, aux, *per_chunk, cnt)]
        ev.append(self._kernel("bin_totals")(q, _padded(n16 // 16), (LOCAL,), cnt, *_ints(n_bins, n16, n_chunks),
                                             tile_first))
        ev.append(self._kernel("scan_bins")(q, (1,), (1,), tile_first, np.int32(n_bins)))
        ev.append(self._kernel("bin_offsets")(q, _padded(n16 // 16), (LOCAL,), cnt, tile_first,
                                              *_ints(n_bins, n16, n_chunks)))
        total = np.zeros(1, np.int32)
        cl.enqueue_copy(q, total, tile_first, src_offset=4 * n_bins, wait_for=ev[-1:])
        n_pairs = int(total[0])
        tile_tris = self._buffer("tile_tris", 4 * n_pairs, spare=0.5)  # another view bins other counts
        tile_zlo = self._buffer("tile_zlo", 4 * n_pairs, spare=0.5)    # each pair's depth bound
        ev.append(self._kernel("scatter_bins")(q, (n_chunks,), (1,), rect, aux, *per_chunk, cnt, tile_tris,
                                               tile_zlo))
        return tile_first, (tile_tris, tile_zlo), n_pairs, ev

    def _rasterize(self, bins, n_tx, n_ty, S, near, front, wx0, wy0, W, H, vis, cov) -> list:
        """The tile (CPU) or pixel (GPU) kernel, MAX_SAMPLES_PER_PASS samples a pass: events."""
        tile_first, (tile_tris, tile_zlo) = bins
        b, q, n_tiles = self._bufs, self.queue, n_tx * n_ty
        events = []
        for base in range(0, S, MAX_SAMPLES_PER_PASS):
            n = min(MAX_SAMPLES_PER_PASS, S - base)
            name = "rasterize_pixels" if self.per_pixel else "rasterize_tiles"
            kern = self._kernel(name, RASTER_SAMPLES=n, COUNT_COVERAGE=cov is not None)
            lists = [tile_tris] if self.per_pixel else [tile_tris, tile_zlo]
            args = [tile_first, *lists, b["edges"], b["aux"], b["rect"], b["offsets"], *_ints(base, S), near,
                    *_ints(W, H, wx0, wy0, n_tx, n_tiles), front]
            if self.per_pixel:
                args += [vis] + ([cov] if cov is not None else [])
                events.append(kern(q, (n_tx * self.tile, n_ty * self.tile), (self.tile, self.tile), *args))
            else:
                workers = min(n_tiles, CPU_WORKERS_PER_UNIT * self.device.max_compute_units)
                cell = 4 * self.tile * self.tile * n * workers  # each worker's depth / id / hit planes
                args += [self._buffer("zscratch", cell), self._buffer("iscratch", cell), vis]
                if cov is not None:
                    args += [self._buffer("hscratch", cell), cov]
                events.append(kern(q, (workers,), (1,), *args))
        return events

    # -- the pass -----------------------------------------------------------------
    def visibility(self, prepared, raycam, W, H, offsets, count_coverage=False, region=None, wait=True):
        """Triangle id per (pixel, sample), image rows downwards: (h*w*S,) int32 device buffer.

        W, H is the full image; ``region`` (col0, row0, w, h) a part of it (default: all),
        computed exactly as in the whole image.  Returns (vis_buf, coverage or None, timings dict).
        The buffer is the rasterizer's own, valid until its next call.  ``wait`` False returns as
        soon as the kernels are enqueued (the caller enqueues shading behind them on the same
        in-order queue); its timings then hold the events until :func:`resolve_timings`.
        """
        import pyopencl as cl

        col0, row0, W, H, H_full = check_region(region, W, H)
        wx0, wy0 = col0, H_full - row0 - H  # the region's lower-left corner in window coordinates
        self._upload_geometry(prepared)
        n_tx, n_ty = -(-W // self.tile), -(-H // self.tile)
        M, near = window_matrix(raycam, prepared.center, prepared.bounds)
        S = int(offsets.shape[0])
        # host work before the first kernel: none is left between them but the pair count's readback
        front = np.float32(front_orientation(prepared, raycam, M))
        self._upload_offsets(offsets)
        vis_buf = self._exact("vis", 4 * W * H * S)
        cov_buf = self._exact("coverage", 4 * W * H * S) if count_coverage else None
        setup_events = self._setup(M, near, wx0, wy0, W, H)
        tile_first, lists, n_pairs, bin_events = self._bin(n_tx, n_tx * n_ty, wx0, wy0)
        raster_events = self._rasterize((tile_first, lists), n_tx, n_ty, S, near, front, wx0, wy0, W, H,
                                        vis_buf, cov_buf)
        timings = {"tile_pairs": n_pairs, "events": (setup_events + bin_events, raster_events)}
        coverage = None
        if count_coverage:
            coverage = np.empty(W * H * S, np.int32)
            cl.enqueue_copy(self.queue, coverage, cov_buf)
            coverage = coverage.reshape(H, W, S)
        return vis_buf, coverage, resolve_timings(timings) if wait else timings


STAGE_NAMES = ("transform", "setup", "count_bins", "bin_totals", "scan_bins", "bin_offsets", "scatter_bins")


def resolve_timings(timings: dict) -> dict:
    """A visibility pass's timings from its events (waits for them): raster_setup_ms (every kernel
    before the tile kernel), raster_ms (the tile kernel), raster_stages_ms per kernel, tile_pairs."""
    if "events" not in timings:
        return timings
    setup_events, raster_events = timings["events"]
    stages = {n: _event_ms([e]) for n, e in zip(STAGE_NAMES, setup_events)}
    return {"raster_setup_ms": sum(stages.values()), "raster_ms": _event_ms(raster_events),
            "tile_pairs": timings["tile_pairs"], "raster_stages_ms": stages}
