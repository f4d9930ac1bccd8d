"""Visibility pass (host side of kernels/raster.cl).

transform -> triangle setup -> tile binning (count on the device, prefix sum
and a stable sort by tile on the host: deterministic, no atomics) -> one
work-group per tile writing the front-most triangle id per sample.
"""
from __future__ import annotations

import numpy as np

from .programs import get_kernel

TILE = 16
MAX_SAMPLES_PER_PASS = 16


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


class Rasterizer:
    """Visibility buffers for one device; geometry buffers stay on the device across frames."""

    def __init__(self, ctx, queue, device):
        self.ctx, self.queue, self.device = ctx, queue, device
        self._geometry_key = None
        self.uploads = 0

    def _upload_geometry(self, prepared):
        import pyopencl as cl

        key = id(prepared)
        if self._geometry_key == key:
            return
        mf = cl.mem_flags
        rel = (prepared.vertices - prepared.center).astype(np.float32)
        self.n_vertices = rel.shape[0]
        self.n_tri = prepared.n_triangles
        self.verts_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=rel)
        self.faces_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR,
                                   hostbuf=np.ascontiguousarray(prepared.faces, np.int32))
        self.hom_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 16 * max(self.n_vertices, 1))
        self.edges_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 48 * max(self.n_tri, 1))
        self.rect_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 16 * max(self.n_tri, 1))
        self.count_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 4 * max(self.n_tri, 1))
        self._geometry_key = key
        self._prepared = prepared
        self.uploads += 1

    def visibility(self, prepared, raycam, W, H, offsets, count_coverage=False, region=None):
        """Triangle id per (pixel, sample), image rows downwards: (h*w*S,) int32 device buffer.

        W, H is the full image; ``region`` (col0, row0, w, h) a part of it (default: all),
        computed exactly as in the whole image.  Returns (vis_buf, coverage or None, timings dict).
        """
        col0, row0, W, H, H_full = _region(region, W, H)
        wx0, wy0 = col0, H_full - row0 - H  # the region's lower-left corner in window coordinates
        import pyopencl as cl

        self._upload_geometry(prepared)
        mf = cl.mem_flags
        q = self.queue
        kern = lambda name, defs={"TILE": TILE}: get_kernel(self.ctx, self.device, "raster.cl", name, defs)
        n_tx, n_ty = -(-W // TILE), -(-H // TILE)
        M = raycam.homogeneous_matrix(prepared.center).astype(np.float32)
        M_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=M)
        near = np.float32(raycam.near)
        events = [kern("transform_vertices")(q, (max(self.n_vertices, 1),), None, self.verts_buf,
                                         np.int32(self.n_vertices), M_buf, self.hom_buf)]
        events.append(kern("setup_triangles")(q, (max(self.n_tri, 1),), None, self.hom_buf, self.faces_buf,
                                          np.int32(self.n_tri), np.int32(n_tx), np.int32(n_ty), near,
                                          np.float32(wx0), np.float32(wy0), self.edges_buf, self.rect_buf, self.count_buf))
        counts = np.empty(self.n_tri, np.int32)
        cl.enqueue_copy(q, counts, self.count_buf, wait_for=events[-1:])
        first = np.zeros(self.n_tri + 1, np.int64)
        np.cumsum(counts, out=first[1:])
        n_pairs = int(first[-1])
        tile_first = np.zeros(n_tx * n_ty + 1, np.int32)
        tile_tris_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 4 * max(n_pairs, 1))
        if n_pairs:
            first_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=first[:-1].astype(np.int32))
            pt_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 4 * n_pairs)
            ptri_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 4 * n_pairs)
            events.append(kern("scatter_tiles")(q, (self.n_tri,), None, self.rect_buf, first_buf,
                                            np.int32(self.n_tri), np.int32(n_tx), pt_buf, ptri_buf))
            pair_tile = np.empty(n_pairs, np.int32)
            pair_tri = np.empty(n_pairs, np.int32)
            cl.enqueue_copy(q, pair_tile, pt_buf, wait_for=events[-1:])
            cl.enqueue_copy(q, pair_tri, ptri_buf)
            order = np.argsort(pair_tile, kind="stable")  # by tile, triangles in id order
            np.cumsum(np.bincount(pair_tile, minlength=n_tx * n_ty), out=tile_first[1:])
            cl.enqueue_copy(q, tile_tris_buf, np.ascontiguousarray(pair_tri[order]))
        tile_first_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=tile_first)
        S = int(offsets.shape[0])
        offsets_buf = cl.Buffer(self.ctx, mf.READ_ONLY | mf.COPY_HOST_PTR,
                                hostbuf=np.ascontiguousarray(offsets, np.float32))
        vis_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 4 * W * H * S)
        cov_buf = cl.Buffer(self.ctx, mf.READ_WRITE, 4 * W * H * S) if count_coverage else None
        raster_events = []
        for base in range(0, S, MAX_SAMPLES_PER_PASS):
            n = min(MAX_SAMPLES_PER_PASS, S - base)
            defines = {"TILE": TILE, "RASTER_SAMPLES": n, "COUNT_COVERAGE": bool(count_coverage)}
            args = [tile_first_buf, tile_tris_buf, self.edges_buf, offsets_buf, np.int32(base), np.int32(S),
                    near, np.int32(W), np.int32(H), np.int32(wx0), np.int32(wy0), vis_buf]
            if count_coverage:
                args.append(cov_buf)
            raster_events.append(kern("rasterize", defines)(q, (n_tx * TILE, n_ty * TILE), (TILE, TILE), *args))
        timings = {"raster_setup_ms": _event_ms(events), "raster_ms": _event_ms(raster_events),
                   "tile_pairs": n_pairs}
        coverage = None
        if count_coverage:
            coverage = np.empty(W * H * S, np.int32)
            cl.enqueue_copy(q, coverage, cov_buf)
            coverage = coverage.reshape(H, W, S)
        return vis_buf, coverage, timings
