"""The ``edges = "neighbours"`` policy: footprint samples shaded on the triangle they land on
(host side of kernels/shade.cl's shade with EDGES_NEIGHBOURS, shade_neighbours and
shade_neighbours_hard).

Pass 1 (``shade``, the SIMD kernel) shades every pixel as today's footprint loop does and lists
the pixels that need the rule: those whose 3 x 3 neighbourhood in the one-sample visibility
buffer holds more than one id (background counts as one), or whose footprint a bound cannot
keep inside the original triangle.  Pass 2a (``shade_neighbours``, in pass 1's SIMD lanes, one
listed pixel per work-item, its samples in the lanes) shades the samples a projection test
resolves (today's sample where the pixel is alone; else the ray's point on the one candidate
whose projection holds the sample's window point while every other's provably does not), ray-tests
the others in the lanes against the covering candidates near them (where the lanes' rays share
their dominant axis) and marks what no candidate holds; pass 2b (``shade_neighbours_hard``, scalar, VW = 1) resolves those by the rule
of kernels/neighbours.h (ray tests, the walk) and finishes their pixels.  The visibility buffer
has a one-pixel halo around the region, computed as in the whole image, so region= tiles are
bit-identical to the whole.  clrender.reference.render_neighbours
is the float64 reference.
"""
from __future__ import annotations

import numpy as np

from clrender.adjacency import edge_adjacency
from clrender.devices import default_lanes, work_group_shape
from clrender.errors import OptionError
from clrender.hostmath import column_totals
from clrender.layout import NB_MAX_CANDIDATES, PROJECTION
from clrender.options import MAX_WALK, check_region
from clrender.programs import event_ms, get_kernel
from clrender.shade import color_defines, shading_defines

STAT_NAMES = ("tested", "off_centre", "walked", "background", "fallback")  # kernels/neighbours.h NB_STAT_*


def check_neighbours(opts) -> None:
    """Reject what the policy cannot run, one line naming the option."""
    if opts.edges != "neighbours":
        return
    if opts.mode != "footprint":
        raise OptionError(f"--edges neighbours applies to --mode footprint, not {opts.mode}")
    steps = opts.max_walk
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not 0 <= steps <= MAX_WALK:
        raise OptionError(f"--max-walk {steps!r}: must be an integer between 0 and {MAX_WALK}")


def prepared_adjacency(prepared) -> np.ndarray:
    """The edge adjacency of the prepared (subdivided) mesh, built once and kept on it."""
    adj = getattr(prepared, "adjacency", None)
    if adj is None:
        adj = prepared.adjacency = edge_adjacency(prepared.vertices, prepared.faces)
    return adj


def halo_region(region, W: int, H: int) -> tuple:
    """(halo region (col0, row0, w, h), h_col, h_row): ``region`` (None: the image) grown by one
    pixel on every side inside the image, and where the region starts in it."""
    c0, r0, w, h = (0, 0, W, H) if region is None else (int(v) for v in region)
    hc0, hr0 = max(c0 - 1, 0), max(r0 - 1, 0)
    hc1, hr1 = min(c0 + w + 1, W), min(r0 + h + 1, H)
    return (hc0, hr0, hc1 - hc0, hr1 - hr0), c0 - hc0, r0 - hr0


class _AdjacencyBuffer:
    """The adjacency's device buffer, kept per shader and prepared mesh."""

    @staticmethod
    def get(shader, prepared):
        import pyopencl as cl

        key = id(prepared)
        kept = getattr(shader, "_nb_adjacency", None)
        if kept is None or kept[0] != key:
            adj = np.ascontiguousarray(prepared_adjacency(prepared), np.int32)
            buf = cl.Buffer(shader.ctx, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=adj)
            kept = shader._nb_adjacency = (key, buf, prepared)
        return kept[1]


def projections(shader, prepared, cam_buf, precision, scalar_defines):
    """The per-frame projection records of every triangle (kernels/shade.cl nb_project, built with the
    VW = 1 defines of pass 2), on the device: (buffer, event), enqueued without a wait (the passes
    that read it follow on the in-order queue)."""
    n = int(prepared.n_triangles)
    item = 8 if precision == "float64" else 4
    buf = shader._frame_buffer("nb_proj", nbytes=item * PROJECTION.stride * max(n, 1))
    kern = get_kernel(shader.ctx, shader.device, "shade.cl", "nb_project", scalar_defines)
    # the device's work-group width: on PoCL 3.1 (Zen 5) the 100k-triangle sphere's records took
    # 3.8 ms of device time in groups of 8 against 6.8 ms in groups of 64 (docs/profile.md)
    lx = work_group_shape(shader.device)[0]
    ev = kern(shader.queue, (-(-n // lx) * lx,), (lx,), shader.tris_buf, cam_buf, np.int32(n), buf)
    return buf, ev


def shade_neighbours(shader, vis_buf, halo, prepared, materials, lights, ambient, raycam, offsets, background,
                     opts, W, H, lanes=None, extra_defines=None, region=None):
    """Footprint shading under the neighbours rule.  ``vis_buf``: the one-sample visibility of
    ``halo`` (halo_region's triple); the other arguments as :meth:`clrender.shade.Shader.shade`.

    Returns (rgb (h, w, 3) in the precision's dtype, device ms of both passes, info): info holds
    ``neighbour_pixels`` (listed pixels) and ``neighbour_samples`` (STAT_NAMES -> samples).
    """
    import pyopencl as cl


    (hc0, hr0, hW, hH), h_col, h_row = halo
    col0, row0, w, h, H_full = check_region(region, W, H)
    rt = np.float64 if opts.precision == "float64" else np.float32
    lanes = lanes or default_lanes(shader.device, opts.precision, opts.mode)
    defines = shading_defines(opts, raycam.parallel, lanes)
    defines.update(color_defines(prepared, materials))
    defines.update(extra_defines or {})
    S = int(offsets.shape[0])
    centre_only = centre_sample_only(offsets)
    if centre_only:
        defines["NB_CENTRE_ONLY"] = True
    scalar = {**defines, "VW": 1}
    pass1 = get_kernel(shader.ctx, shader.device, "shade.cl", "shade", defines)
    shader._upload(prepared, materials, opts.precision)
    q = shader.queue
    lights_buf, cam_buf, off_buf, n_lights = shader._constants(prepared, lights, raycam, offsets, rt)
    if centre_only:  # pass 1 lists nothing: no adjacency, projections or pass 2
        adj_buf = proj_buf = shader._frame_buffer("nb_unused", nbytes=4)
        proj_ev = None
    else:
        adj_buf = _AdjacencyBuffer.get(shader, prepared)
        proj_buf, proj_ev = projections(shader, prepared, cam_buf, opts.precision, scalar)
    rgb = np.empty((h, w, 3), rt)
    out = shader._output_buffer(rgb)
    list_buf = shader._frame_buffer("nb_list", nbytes=4 * w * h)
    counter = np.zeros(1, np.int32)
    count_buf = shader._frame_buffer("nb_count", counter)
    bg = [rt(v) for v in background]
    local = work_group_shape(shader.device)
    groups_x = -(-(-(-w // lanes)) // local[0])
    frame = (np.int32(w), np.int32(h), np.int32(col0), np.int32(row0), np.int32(H_full))
    halo_args = (np.int32(hW), np.int32(hH), np.int32(h_col), np.int32(h_row))
    ev1 = pass1(q, (groups_x * local[0], h), local, vis_buf, shader.tris_buf, shader.mat_buf, shader.mats_buf,
                shader.attr_buf, shader.table_buf, lights_buf, np.int32(n_lights), rt(ambient), cam_buf, off_buf, np.int32(S), *bg,
                rt(opts.max_anisotropy), *frame, out.buf, *halo_args, list_buf, count_buf, adj_buf, proj_buf)
    cl.enqueue_copy(q, counter, count_buf, wait_for=[ev1])
    ms = event_ms(ev1)
    # done before pass 1 (in order): its device time is the shading's too
    proj_ms = event_ms(proj_ev) if proj_ev is not None else 0.0
    pass2 = None if centre_only else pass2_kernels(shader, {**defines, "VW": sample_lanes(lanes, S)}, scalar)
    ms2, info = run_listed(shader, pass2, vis_buf, adj_buf, lights_buf, n_lights, ambient, cam_buf, off_buf,
                           S, background, opts, frame, halo_args, list_buf, int(counter[0]), out.buf, proj_buf)
    shader._read_output(out, rgb)
    info["neighbour_pass_ms"] = (ms, ms2)
    info["neighbour_projection_ms"] = proj_ms
    return rgb, proj_ms + ms + ms2, info


def centre_sample_only(offsets) -> bool:
    """One sample, at the pixel's centre (both patterns at one sample): its ray is the one-sample
    visibility's, so the triangle it lands on is the pixel's own (or none) by definition, and the
    rule is today's footprint x1; pass 1 then lists nothing (kernels/shade.cl NB_CENTRE_ONLY)."""
    off = np.asarray(offsets, np.float64)
    return off.shape[0] == 1 and bool(np.all(off == 0.5))


def sample_lanes(lanes: int, S: int) -> int:
    """Pass 2a's lanes for S samples a pixel: the device's, halved while S fills half of them (at
    least 4): the lanes hold one pixel's samples, and each lane's gathers cost whether it is live."""
    while lanes > 4 and lanes // 2 >= S:
        lanes //= 2
    return lanes


def pass2_kernels(shader, defines, scalar) -> tuple:
    """Pass 2's kernels: shade_neighbours in the lanes of ``defines``, shade_neighbours_hard scalar."""
    return (get_kernel(shader.ctx, shader.device, "shade.cl", "shade_neighbours", defines),
            get_kernel(shader.ctx, shader.device, "shade.cl", "shade_neighbours_hard", scalar))


def run_listed(shader, pass2, vis_buf, adj_buf, lights_buf, n_lights, ambient, cam_buf, off_buf, S, background,
               opts, frame, halo_args, list_buf, n_list, out_buf, proj_buf):
    """Pass 2 over the n_list pixels of list_buf (``pass2``: pass2_kernels' pair): 2a shades
    every listed pixel's samples that a projection test resolves, in SIMD lanes, and lists the
    pixels with samples left; 2b, scalar, adds those by ray tests and walks.  (device ms, info)."""
    import pyopencl as cl

    rt = np.float64 if opts.precision == "float64" else np.float32
    stats = np.zeros((max(n_list, 1), len(STAT_NAMES)), np.int32)
    ms, ms_hard, n_hard = 0.0, 0.0, 0
    if n_list:
        q = shader.queue
        words = -(-S // 32)
        stats_buf = shader._frame_buffer("nb_stats", nbytes=stats.nbytes)
        acc_buf = shader._frame_buffer("nb_acc", nbytes=4 * np.dtype(rt).itemsize * n_list)
        bits_buf = shader._frame_buffer("nb_hard_bits", nbytes=4 * words * n_list)
        hard_buf = shader._frame_buffer("nb_hard_list", nbytes=4 * n_list)
        hard_count = np.zeros(1, np.int32)
        hard_count_buf = shader._frame_buffer("nb_hard_count", hard_count)
        # pass 2a's covering candidates of each hard pixel (count, then NB_MAX_CANDIDATES ids)
        cover_buf = shader._frame_buffer("nb_hard_cover", nbytes=4 * (NB_MAX_CANDIDATES + 1) * n_list)
        # one work-item per group on a CPU: the listed pixels diverge (candidates, walks), and PoCL's
        # loops over a group's work-items only add overhead (Debian's PoCL 3.1, 1024 x 1024 sphere,
        # the scalar pass: 1403 ms at 1, 1856 ms at 8)
        lx = 64 if not (shader.device.type & cl.device_type.CPU) else 1
        common = (vis_buf, shader.tris_buf, shader.mat_buf, shader.mats_buf, shader.attr_buf, shader.table_buf,
                  adj_buf, lights_buf, np.int32(n_lights),
                  rt(ambient), cam_buf, off_buf, np.int32(S), *(rt(v) for v in background), rt(opts.max_anisotropy))
        ev = pass2[0](q, (-(-n_list // lx) * lx,), (lx,), *common, *frame, *halo_args, list_buf, np.int32(n_list),
                      out_buf, stats_buf, proj_buf, acc_buf, bits_buf, hard_buf, hard_count_buf, cover_buf)
        cl.enqueue_copy(q, hard_count, hard_count_buf, wait_for=[ev])
        ms = event_ms(ev)
        n_hard = int(hard_count[0])
        if n_hard:
            ev = pass2[1](q, (-(-n_hard // lx) * lx,), (lx,), *common, np.int32(opts.max_walk), *frame, *halo_args,
                          list_buf, out_buf, stats_buf, proj_buf, acc_buf, bits_buf, hard_buf, np.int32(n_hard),
                          cover_buf)
            ev.wait()
            ms_hard = event_ms(ev)
        cl.enqueue_copy(q, stats, stats_buf)
    totals = column_totals(stats[:n_list])
    return ms + ms_hard, {"neighbour_pixels": n_list, "neighbour_hard_pixels": n_hard,
                          "neighbour_pass2_ms": (ms, ms_hard),
                "neighbour_samples": {name: int(v) for name, v in zip(STAT_NAMES, totals)}}


def adaptive_extras(shader, vis_buf, halo, prepared, opts, defines, w, h, cam_buf):
    """For clrender/adaptive.py: (the pilot's extra arguments, the refine pass's visibility
    without the halo, a function running the rule over the pilot's list)."""
    import pyopencl as cl

    (_, _, hW, hH), h_col, h_row = halo
    halo_args = (np.int32(hW), np.int32(hH), np.int32(h_col), np.int32(h_row))
    list_buf = shader._frame_buffer("nb_list", nbytes=4 * w * h)
    counter = np.zeros(1, np.int32)
    count_buf = shader._frame_buffer("nb_count", counter)
    full = np.empty(hW * hH, np.int32)
    cl.enqueue_copy(shader.queue, full, vis_buf)
    inner = np.ascontiguousarray(full.reshape(hH, hW)[h_row:h_row + h, h_col:h_col + w])
    inner_buf = shader._frame_buffer("nb_inner_vis", inner)
    pass2 = pass2_kernels(shader, defines, {**defines, "VW": 1})
    proj_buf, _ = projections(shader, prepared, cam_buf, opts.precision, {**defines, "VW": 1})
    adj_buf = _AdjacencyBuffer.get(shader, prepared)

    def finish(lights_buf, n_lights, ambient, cam_buf, off_buf, S, background, frame, out_buf):
        cl.enqueue_copy(shader.queue, counter, count_buf)
        return run_listed(shader, pass2, vis_buf, adj_buf, lights_buf, n_lights,
                          ambient, cam_buf, off_buf, S, background, opts, frame, halo_args, list_buf,
                          int(counter[0]), out_buf, proj_buf)

    return (*halo_args, list_buf, count_buf, adj_buf, proj_buf), inner_buf, finish
