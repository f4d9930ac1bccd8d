"""Run the shared device-math functions on arrays (host side of kernels/mathtest.cl).

Each function here calls one thin kernel of kernels/mathtest.cl, which calls
the header function the renderer itself uses (kernels/*.h), on every row of
its array arguments, and returns float64 numpy arrays.  Tests compare them
with clrender/oracle/; the benchmark can use them to show the
barycentric forms' precision.

Examples
--------
>>> from clrender.mathtest import MathKernels
>>> mk = MathKernels(0, "float32")
>>> mk.spherical_midpoint([[1, 0, 0]], [[0, 1, 0]])      # doctest: +SKIP
array([[0.70710677, 0.70710677, 0.        ]])
"""
from __future__ import annotations

import numpy as np

from clrender.devices import cl_device, context_and_queue
from clrender.errors import DeviceError
from clrender.layout import LIGHT, MATERIAL
from clrender.programs import get_kernel

PRECISIONS = ("float32", "float64")


class MathKernels:
    """The math kernels of one device in one precision.

    Parameters
    ----------
    device_index : int
    precision : {"float32", "float64"}
    """

    def __init__(self, device_index: int, precision: str = "float32", inline_builtins=None):
        if precision not in PRECISIONS:
            raise ValueError(f"precision {precision!r}: expected one of {PRECISIONS}")
        self.device = cl_device(device_index)
        if precision == "float64" and "cl_khr_fp64" not in self.device.extensions:
            raise DeviceError(f"device {self.device.name.strip()} has no fp64 support")
        self.ctx, self.queue = context_and_queue(device_index)
        self.precision = precision
        self.dtype = np.float64 if precision == "float64" else np.float32
        # None: the device's choice (clrender/programs.py); True / False: kernels/builtins.h's
        # inline versions or the device's own builtins
        self.inline_builtins = inline_builtins

    # ---- plumbing -------------------------------------------------------
    def _defines(self, extra=None) -> dict:
        d = {"VW": 1}
        if self.inline_builtins is not None:
            d["CLR_INLINE_BUILTINS"] = bool(self.inline_builtins)
        if self.precision == "float64":
            d["REAL_DOUBLE"] = True
        d.update(extra or {})
        return d

    def _in(self, a, width: int):
        import pyopencl as cl

        arr = np.ascontiguousarray(np.asarray(a, np.float64).reshape(-1, width), self.dtype)
        buf = cl.Buffer(self.ctx, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                        hostbuf=arr if arr.size else np.zeros(width, self.dtype))
        return buf, arr.shape[0]

    def _out(self, n: int, width: int, dtype=None):
        import pyopencl as cl

        dtype = dtype or self.dtype
        host = np.empty((max(n, 1), width), dtype)
        return cl.Buffer(self.ctx, cl.mem_flags.WRITE_ONLY, host.nbytes), host

    def _run(self, name, n, args, outs, defines=None):
        import pyopencl as cl

        kernel = get_kernel(self.ctx, self.device, "mathtest.cl", name, self._defines(defines))
        ev = kernel(self.queue, (max(n, 1),), None, *args)
        results = []
        for buf, host in outs:
            cl.enqueue_copy(self.queue, host, buf, wait_for=[ev])
            results.append(host[:n].astype(np.float64) if host.dtype != np.int32 else host[:n, 0].copy())
        return results

    def _vec_fn(self, name, inputs, defines=None, width_out=3, widths=None):
        widths = widths or [3] * len(inputs)
        bufs = [self._in(a, w) for a, w in zip(inputs, widths)]
        n = bufs[0][1]
        if any(b[1] != n for b in bufs):
            raise ValueError(f"{name}: inputs must have the same number of rows")
        out = self._out(n, width_out)
        (res,) = self._run(name, n, [b for b, _ in bufs] + [np.int32(n), out[0]], [out], defines)
        return res

    # ---- the functions ----------------------------------------------------
    def bary_signed(self, P, A, B, C, Ng=None):
        """Signed barycentrics; Ng defaults to the unit (B-A)x(C-A) in float64 (as prepare packs it)."""
        if Ng is None:
            A_, B_, C_ = (np.asarray(x, float).reshape(-1, 3) for x in (A, B, C))
            Ng = np.cross(B_ - A_, C_ - A_)
            Ng = Ng / np.maximum(np.linalg.norm(Ng, axis=1, keepdims=True), 1e-300)
        P, A, B, C, Ng = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (P, A, B, C, Ng)))
        return self._vec_fn("t_bary_signed", [P, A, B, C, Ng])

    def bary_affine(self, P0, P, A, B, C, Ng=None):
        """Signed barycentrics of P from their affine form set up at P0 (the footprint's centre)."""
        if Ng is None:
            A_, B_, C_ = (np.asarray(x, float).reshape(-1, 3) for x in (A, B, C))
            Ng = np.cross(B_ - A_, C_ - A_)
            Ng = Ng / np.maximum(np.linalg.norm(Ng, axis=1, keepdims=True), 1e-300)
        args = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (P0, P, A, B, C, Ng)))
        return self._vec_fn("t_bary_affine", list(args))

    def bary_affine_vertex(self, P, A, B, C, Ng=None):
        """Signed barycentrics of P from their affine form about vertex A (supersample's)."""
        if Ng is None:
            A_, B_, C_ = (np.asarray(x, float).reshape(-1, 3) for x in (A, B, C))
            Ng = np.cross(B_ - A_, C_ - A_)
            Ng = Ng / np.maximum(np.linalg.norm(Ng, axis=1, keepdims=True), 1e-300)
        args = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (P, A, B, C, Ng)))
        return self._vec_fn("t_bary_affine_vertex", list(args))

    def bary_along_ray(self, O, D, A, B, C, Ng=None):
        """Supersample's sample in perspective: (c1, c2, c3, t) of the ray O + t D's point on the
        plane of (A, B, C), t from ray_plane_t (0 where the ray misses it in front) and c from
        bary_along_ray (kernels/barycentric.h)."""
        if Ng is None:
            A_, B_, C_ = (np.asarray(x, float).reshape(-1, 3) for x in (A, B, C))
            Ng = np.cross(B_ - A_, C_ - A_)
            Ng = Ng / np.maximum(np.linalg.norm(Ng, axis=1, keepdims=True), 1e-300)
        args = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (O, D, A, B, C, Ng)))
        return self._vec_fn("t_bary_along_ray", list(args), width_out=4)

    def bary_enlarged(self, c):
        """Barycentrics w.r.t. eq. (4)'s enlarged triangle from those w.r.t. the original."""
        return self._vec_fn("t_bary_enlarged", [np.asarray(c, float).reshape(-1, 3)])

    def bary_sides(self, P, A, B, C, kahan: bool = False):
        """The paper's side-length (unsigned) barycentrics, naive Heron or Kahan's."""
        P, A, B, C = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (P, A, B, C)))
        return self._vec_fn("t_bary_sides", [P, A, B, C], {"BARY_KAHAN": True} if kahan else None)

    def inside_triangle(self, P, A, B, C, kind: str = "signed"):
        """inside_triangle() as bool per row; kind "signed" | "sides" | "kahan"."""
        defines = {"signed": None, "sides": {"BARY_SIDES": True}, "kahan": {"BARY_KAHAN": True}}[kind]
        A_, B_, C_ = (np.asarray(x, float).reshape(-1, 3) for x in (A, B, C))
        Ng = np.cross(B_ - A_, C_ - A_)
        Ng = Ng / np.maximum(np.linalg.norm(Ng, axis=1, keepdims=True), 1e-300)
        P, A, B, C, Ng = np.broadcast_arrays(np.asarray(P, float).reshape(-1, 3), A_, B_, C_, Ng)
        bufs = [self._in(a, 3) for a in (P, A, B, C, Ng)]
        n = bufs[0][1]
        out = self._out(n, 1, np.int32)
        (res,) = self._run("t_inside_triangle", n, [b for b, _ in bufs] + [np.int32(n), out[0]], [out], defines)
        return res.astype(bool)

    def spherical_midpoint(self, Ni, Nj):
        Ni, Nj = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (Ni, Nj)))
        return self._vec_fn("t_spherical_midpoint", [Ni, Nj])

    def normal_linear(self, c, N1, N2, N3):
        args = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (c, N1, N2, N3)))
        return self._vec_fn("t_normal_linear", list(args))

    def normal_quadratic(self, c, N1, N2, N3):
        args = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (c, N1, N2, N3)))
        return self._vec_fn("t_normal_quadratic", list(args))

    def extrapolate_normal(self, NA, NB):
        """Eq. (5): N_B' = 2(N_A.N_B) N_B - N_A."""
        NA, NB = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (NA, NB)))
        return self._vec_fn("t_extrapolate_normal", [NA, NB])

    def shade_point(self, P, N, V, materials, lights, ambient, defines=None):
        """Eq. (1).  ``materials`` (k, 8) rows of (colour, ka, kd, ks, n, 0) per point;
        ``lights`` the (L, 12) rows of clrender.lights.pack_lights."""
        P, N, V = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (P, N, V)))
        given = np.asarray(materials, float)
        given = given.reshape(-1, given.shape[-1]) if given.ndim else given.reshape(1, 1)
        mats = np.zeros((given.shape[0], MATERIAL.stride))  # the fields eq. (1) reads; the rest zero
        mats[:, :min(given.shape[1], MATERIAL.stride)] = given[:, :MATERIAL.stride]
        mats = np.broadcast_to(mats, (P.shape[0], MATERIAL.stride))
        bufs = [self._in(a, w) for a, w in ((P, 3), (N, 3), (V, 3), (mats, MATERIAL.stride))]
        lights = np.asarray(lights, float).reshape(-1, LIGHT.stride)
        lbuf, nl = self._in(lights, LIGHT.stride)
        n = P.shape[0]
        out = self._out(n, 3)
        args = [b for b, _ in bufs] + [lbuf, np.int32(nl), self.dtype(ambient), np.int32(n), out[0]]
        (res,) = self._run("t_shade_point", n, args, [out], defines)
        return res

    def ray_plane(self, O, D, A, Ng):
        """(P, ok, t) of ray_plane()."""
        args = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (O, D, A, Ng)))
        bufs = [self._in(a, 3) for a in args]
        n = args[0].shape[0]
        outs = [self._out(n, 3), self._out(n, 1, np.int32), self._out(n, 1)]
        P, ok, t = self._run("t_ray_plane", n, [b for b, _ in bufs] + [np.int32(n)] + [o[0] for o in outs], outs)
        return P, ok.astype(bool), t[:, 0]

    def footprint(self, raycam, xy, A, Ng, P, max_aniso: float = 16.0):
        """The footprint set-up at window points ``xy`` (k, 2) on planes (A, Ng), clamping points P.

        Returns dict of Pc, Jx, Jy, u1 (k, 3), k (k,), P_clamped (k, 3)."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        A, Ng, P = np.broadcast_arrays(*(np.asarray(x, float).reshape(-1, 3) for x in (A, Ng, P)))
        cam = self._in(raycam.packed(), 24)[0]
        bufs = [self._in(xy, 2)] + [self._in(a, 3) for a in (A, Ng, P)]
        n = xy.shape[0]
        outs = [self._out(n, 3) for _ in range(4)] + [self._out(n, 1), self._out(n, 3)]
        args = [cam] + [b for b, _ in bufs] + [self.dtype(max_aniso), np.int32(n)] + [o[0] for o in outs]
        res = self._run("t_footprint", n, args, outs, {"PARALLEL": True} if raycam.parallel else None)
        Pc, Jx, Jy, u1, k, Pcl = res
        return {"Pc": Pc, "Jx": Jx, "Jy": Jy, "u1": u1, "k": k[:, 0], "P_clamped": Pcl}

    def texture(self, image, uv, repeat: bool, interpolate: bool):
        """kernels/texture.h texture_sample: ``image`` (rows, width, 3) sampled at ``uv`` (k, 2)."""
        image = np.asarray(image, float)
        rows, width = image.shape[:2]
        table = np.concatenate([np.zeros((1, 3)), image.reshape(-1, 3)])  # texel 0 unused, as prepare packs
        uv = np.asarray(uv, float).reshape(-1, 2)
        prm = np.tile([1.0, width, rows, float(repeat), float(interpolate)], (uv.shape[0], 1))
        bufs = [self._in(table, 3), self._in(prm, 5), self._in(uv, 2)]
        n = uv.shape[0]
        out = self._out(n, 3)
        (res,) = self._run("t_texture", n, [b for b, _ in bufs] + [np.int32(n), out[0]], [out])
        return res

    def concentric_disk(self, offsets):
        """The concentric map to the disk of one pixel's area (radius 1/sqrt(pi))."""
        return self._vec_fn("t_concentric_disk", [np.asarray(offsets, float).reshape(-1, 2)], width_out=2,
                            widths=[2])

    def builtins(self, a, b, c):
        """kernels/mathtest.cl t_builtins on rows a, b, c (length a multiple of 8): a dict of the
        real results sqrt(|a|), fma, fmax, fmin, floor, clamp(a, -1, 1), select(a, b, a < b),
        (real)(int)clamp(a, +-1e6), and isfinite(a) (first 4 of each lane group), any / all(a < b)
        per group (lane groups of 8 in float32, 4 in float64)."""
        import pyopencl as cl

        bw = 4 if self.precision == "float64" else 8
        bufs = [self._in(np.asarray(v, np.float64).reshape(-1, bw), bw) for v in (a, b, c)]
        groups = bufs[0][1]
        n = groups * bw
        out = self._out(groups * 8, bw)
        iout = self._out(groups, bw + 2, np.int32)
        kernel = get_kernel(self.ctx, self.device, "mathtest.cl", "t_builtins", self._defines())
        ev = kernel(self.queue, (max(groups, 1),), None, *[b for b, _ in bufs], np.int32(n), out[0], iout[0])
        cl.enqueue_copy(self.queue, out[1], out[0], wait_for=[ev])
        cl.enqueue_copy(self.queue, iout[1], iout[0], wait_for=[ev])
        r = out[1][:groups * 8].reshape(groups, 8, bw).astype(np.float64)
        names = ("sqrt", "fma", "fmax", "fmin", "floor", "clamp", "select", "convert")
        res = {k: r[:, j].reshape(-1) for j, k in enumerate(names)}
        ints = iout[1][:groups]
        res["isfinite"], res["any"], res["all"] = ints[:, :4], ints[:, bw], ints[:, bw + 1]
        return res
