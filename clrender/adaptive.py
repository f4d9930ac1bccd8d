"""Adaptive footprint sampling (host side of kernels/shade.cl's shade_pilot / shade_refine).

Pass 1 (``shade_pilot``) shades every pixel's footprint at 3 points 120 degrees
apart about its centre, one on the footprint's minor axis, whose mean is exact
for quadratic shading; where the points' spread (the largest channel) reaches
the tolerance, or a bound cannot prove that eq. (3) accepts the whole
footprint, the pixel is appended to a list on the device.  Pass 2
(``shade_refine``) runs the full footprint average of the fixed-count kernel
over that list only, its SIMD lanes packed with listed pixels, and overwrites
them.  With tolerance 0 every covered pixel is refined: the image equals fixed
sampling exactly.  clrender.oracle.footprint_pilot is the float64 pilot.
"""
from __future__ import annotations

import math
import time

import numpy as np

from clrender.errors import OptionError
from clrender.programs import event_ms, get_kernel
from clrender.devices import default_lanes, work_group_shape
from clrender.options import check_region
from clrender.neighbours import adaptive_extras
from clrender.shade import color_defines, shading_defines

PILOT_SAMPLES = 3  # kernels/shade.cl footprint_pilot_points


def check_adaptive(opts) -> None:
    """Reject an adaptive tolerance the kernels cannot use (one line naming the option)."""
    tol = opts.adaptive
    if tol is None:
        return
    if isinstance(tol, bool) or not isinstance(tol, (int, float, np.floating, np.integer)) \
            or not math.isfinite(float(tol)) or tol < 0:
        raise OptionError(f"--adaptive {tol!r}: the tolerance must be a finite number >= 0")
    if opts.mode != "footprint":
        raise OptionError(f"--adaptive {tol:g}: adaptive sampling applies to --mode footprint, "
                          f"not {opts.mode}")


def launch_shape(device, gx: int, gy: int | None = None):
    """Global and local sizes (clrender/shade.py's work-group shape), the global size padded:
    the kernels skip the padding.  2-D for shade_pilot, 1-D (gy None) for shade_refine."""
    lx = work_group_shape(device)[0]
    if gy is None:
        return (-(-gx // lx) * lx,), (lx,)
    return (-(-gx // lx) * lx, gy), (lx, 1)


def shade_adaptive(shader, vis_buf, prepared, materials, lights, ambient, raycam, offsets, background, opts,
                   W, H, lanes=None, extra_defines=None, region=None, halo=None):
    """Adaptive footprint shading with tolerance ``opts.adaptive``.

    Same arguments as :meth:`clrender.shade.Shader.shade`; ``halo`` (edges "neighbours",
    clrender/neighbours.py): vis_buf has that one-pixel halo, and the pixels the pilot lists for
    the neighbours rule are shaded by it instead of the refine pass.

    Returns
    -------
    (rgb, ms, info)
        rgb (h, w, 3) in the precision's dtype; ms the device time of both passes;
        info: mean_samples (per covered pixel, pilot included), refined_fraction,
        covered_pixels, refined_mask ((h, w) bool: the refined pixels), pilot_ms /
        refine_ms (kernel events) and pilot_cpu_ms / refine_cpu_ms (this
        process's CPU time in each pass).
    """
    import pyopencl as cl


    col0, row0, w, h, H_full = check_region(region, W, H)
    rt = np.float64 if opts.precision == "float64" else np.float32
    lanes = lanes or default_lanes(shader.device, opts.precision, opts.mode)
    defines = shading_defines(opts, raycam.parallel, lanes)
    defines.update(color_defines(prepared, materials))
    defines.update(extra_defines or {})
    pilot = get_kernel(shader.ctx, shader.device, "shade.cl", "shade_pilot", defines)
    refine = get_kernel(shader.ctx, shader.device, "shade.cl", "shade_refine", defines)
    shader._upload(prepared, materials, opts.precision)
    q = shader.queue
    # the shader's kept buffers (grown, never reallocated for a camera move), as Shader.shade
    lights_buf, cam_buf, off_buf, n_lights = shader._constants(prepared, lights, raycam, offsets, rt)
    rgb = np.empty((h, w, 3), rt)
    out = shader._output_buffer(rgb)
    out_buf = out.buf
    list_buf = shader._frame_buffer("refine_list", nbytes=4 * w * h)
    counters = np.zeros(1, np.int32)
    count_buf = shader._frame_buffer("refine_count", counters)
    gsize, lsize = launch_shape(shader.device, -(-w // lanes), h)
    covered_counts = np.zeros(gsize[0] * gsize[1], np.int32)  # padding work-items write none: zeros
    covered_buf = shader._frame_buffer("covered_counts", covered_counts)
    common = (vis_buf, shader.tris_buf, shader.mat_buf, shader.mats_buf, shader.attr_buf, shader.table_buf,
              lights_buf, np.int32(n_lights),
              rt(ambient), cam_buf)
    frame = (rt(opts.max_anisotropy), np.int32(w), np.int32(h), np.int32(col0), np.int32(row0),
             np.int32(H_full))
    pilot_extra, nb_info = (), {}
    if halo is not None:
        pilot_extra, refine_vis, finish = adaptive_extras(shader, vis_buf, halo, prepared, opts, defines, w, h, cam_buf)
        common_refine = (refine_vis,) + common[1:]
    else:
        common_refine = common
    cpu0 = time.process_time()
    ev1 = pilot(q, gsize, lsize, *common, rt(opts.adaptive), *(rt(v) for v in background),
                *frame, out_buf, list_buf, count_buf, covered_buf, *pilot_extra)
    cl.enqueue_copy(q, counters, count_buf, wait_for=[ev1])
    cl.enqueue_copy(q, covered_counts, covered_buf, wait_for=[ev1])
    n_refine, covered = int(counters[0]), int(covered_counts.sum(dtype=np.int64))
    cpu1 = time.process_time()
    ms_pilot = event_ms(ev1)
    ms_refine = 0.0
    if n_refine:
        gsize, lsize = launch_shape(shader.device, -(-n_refine // lanes))
        ev2 = refine(q, gsize, lsize, *common_refine, off_buf, np.int32(offsets.shape[0]), *frame,
                     list_buf, np.int32(n_refine), out_buf)
        ev2.wait()
        ms_refine = event_ms(ev2)
    if halo is not None:  # the neighbours rule's pixels, after the refine pass
        ms_nb, nb_info = finish(lights_buf, n_lights, ambient, cam_buf, off_buf, int(offsets.shape[0]),
                                background, frame[1:], out_buf)
        ms_refine += ms_nb
    cpu2 = time.process_time()
    shader._read_output(out, rgb)
    refined = np.zeros(h * w, bool)
    if n_refine:
        listed = np.empty(n_refine, np.int32)
        cl.enqueue_copy(q, listed, list_buf)
        refined[listed] = True
    S = int(offsets.shape[0])
    info = {"mean_samples": (PILOT_SAMPLES * covered + S * n_refine) / covered if covered else 0.0,
            "refined_fraction": n_refine / covered if covered else 0.0, "covered_pixels": covered,
            "refined_mask": refined.reshape(h, w),
            "pilot_ms": ms_pilot, "refine_ms": ms_refine,
            "pilot_cpu_ms": (cpu1 - cpu0) * 1e3, "refine_cpu_ms": (cpu2 - cpu1) * 1e3, **nb_info}
    return rgb, ms_pilot + ms_refine, info
