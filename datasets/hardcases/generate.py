#!/usr/bin/env python3
"""Generate the hard-case scenes: numerically nasty inputs every mode must survive.

    python datasets/hardcases/generate.py            # writes *.toml, meshes/*.ply, README.md
    python datasets/hardcases/generate.py --check    # regenerates in memory, compares with the files

Each case is a scene file (and, where no built-in generator makes the
geometry, an ASCII PLY mesh with explicit vertex normals, written with
``repr`` floats so the values are exact).  tests/test_hardcases.py renders
every case in every mode on every OpenCL device and checks: no NaN or Inf;
float32 within the case's stated tolerance of float64; bitwise repeatable.
The tolerances live here, in :data:`CASES`, and README.md's table is
written from them, so the documentation and the test cannot disagree.

Some cases also carry a *raw* mesh (``raw_mesh(name)``): the same geometry
without :func:`clrender.meshio.clean_mesh`, i.e. with its zero-area
triangles and unnormalised or zero normals, handed to the renderer through
the Python API.  The kernels must stay finite on those too.

The output is deterministic (fixed formatting), so the files in the
repository can be checked against this script (``--check``).
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import numpy as np

HERE = Path(__file__).resolve().parent

#: The render variants every case runs: (name, ShadingOptions overrides).  The
#: sampled ones take the case's sample count.
VARIANTS = (
    ("flat", {"mode": "flat"}),
    ("gouraud", {"mode": "gouraud"}),
    ("phong", {"mode": "phong"}),
    ("quadratic", {"mode": "quadratic"}),
    ("supersample", {"mode": "supersample"}),
    ("toksvig", {"mode": "toksvig"}),
    ("footprint-extend", {"mode": "footprint", "field": "extend"}),
    ("footprint-hybrid", {"mode": "footprint", "field": "hybrid"}),
    ("footprint-enlarged", {"mode": "footprint", "field": "enlarged"}),
    ("footprint-sides", {"mode": "footprint", "barycentric": "sides", "normals": "linear"}),
    ("footprint-kahan", {"mode": "footprint", "barycentric": "kahan"}),
    ("footprint-ellipse-clip", {"mode": "footprint", "footprint": "ellipse", "edges": "clip"}),
)
CLASSIC = ("flat", "gouraud", "phong", "quadratic")
#: The paper's side-length barycentrics: in float32 their rejection test (3) misjudges points
#: up to a few percent of the triangle's height inside an edge (tests/test_properties.py).
SIDE_LENGTH = ("footprint-sides", "footprint-kahan")

# Every case has the same light types and (but for `exponents`) one specular
# exponent, so the cases share their specialised programs (clrender/effects.py):
# a directional light and an unattenuated point light, placed per case.
DIRECTIONAL = {"type": "directional", "direction": [-1.0, -1.0, -1.0], "color": [1.0, 1.0, 1.0],
               "intensity": 0.8}


def _lights(point) -> list:
    return [DIRECTIONAL, {"type": "point", "position": [float(x) for x in point], "color": [1.0, 0.9, 0.8],
                          "intensity": 0.5, "attenuation": [1.0, 0.0, 0.0]}]


MATERIAL = {"color": [0.9, 0.6, 0.3], "ka": 0.2, "kd": 0.7, "ks": 0.5, "n": 40.0}


@dataclass
class Case:
    """One hard case.

    tolerance : dict
        Largest |float32 - float64| (linear RGB, any pixel and channel) the
        test allows, per variant name or "side-length" / "classic" / "sampled" /
        "default": a float, or (tol, fraction, bound) where all but `fraction`
        of the pixels are within tol and every pixel within bound.
    samples : tuple of int
        Sample counts the sampled variants run with.
    variants : tuple of str or None
        Which VARIANTS to run (None: all).
    devices : "all" or "default"
    raw : whether test_hardcases also renders raw_mesh(name) uncleaned.
    raw_tolerance : the raw render's own exceptions (variant name -> tolerance).
    """

    name: str
    what: str
    scene: Callable[[], dict]
    tolerance: dict
    samples: tuple = (4,)
    variants: Optional[tuple] = None
    devices: str = "all"
    precisions: tuple = ("float32", "float64")
    raw: bool = False
    raw_tolerance: dict = field(default_factory=dict)  # the raw render's exceptions to `tolerance`

    def tol(self, variant: str, raw: bool = False):
        """The tolerance of a variant: a float, or (tol, fraction, bound)."""
        t = {**self.tolerance, **self.raw_tolerance} if raw else self.tolerance
        if variant in t:
            return t[variant]
        if variant in SIDE_LENGTH and "side-length" in t:
            return t["side-length"]
        group = "classic" if variant in CLASSIC else "sampled"
        return t.get(group, t["default"])


# --------------------------------------------------------------------------
# geometry helpers
# --------------------------------------------------------------------------

def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _tilt(phi_deg: float, axis: str = "y") -> list:
    """+z tilted by phi degrees about the x or y axis (exact 0 / 1 at multiples of 90)."""
    p = math.radians(phi_deg)
    s, c = math.sin(p), math.cos(p)
    if phi_deg % 90 == 0:  # keep antipodal pairs exact: sin(pi) is 1.2e-16, not 0
        q = int(phi_deg // 90) % 4
        s, c = (0.0, 1.0, 0.0, -1.0)[q], (1.0, 0.0, -1.0, 0.0)[q]
    return [s, 0.0, c] if axis == "y" else [0.0, -s, c]


def _scene(objects, camera, size=(24, 24), point=None, background=(0.1, 0.1, 0.15)) -> dict:
    """A scene document; the point light sits at ``point`` (default: above the camera)."""
    if point is None:
        point = np.asarray(camera["position"]) + np.array([0.5, 1.0, 0.5])
    return {
        "render": {"width": size[0], "height": size[1], "background": list(background)},
        "camera": camera,
        "ambient": {"intensity": 0.2},
        "light": _lights(point),
        "object": objects,
    }


def _obj(mesh, params=None, material=None, name=""):
    o = {"mesh": mesh}
    if params:
        o["params"] = params
    o["material"] = dict(MATERIAL, **(material or {}))
    if name:
        o["name"] = name
    return o


# --------------------------------------------------------------------------
# meshes written as PLY files
# --------------------------------------------------------------------------

def normals_spread_mesh():
    """Row 1: quads whose left and right vertex normals are 90..180 degrees apart
    (180: exactly antipodal, Ni.Nj = -1).  Row 2: triangles whose three normals
    cancel (a 120-degree tripod in the tangent plane, sum exactly 0 at the
    centroid), point against the face, or have one vertex reversed."""
    V, F, N = [], [], []

    def quad(x0, y0, normals):
        k = len(V)
        V.extend([[x0, y0, 0.0], [x0 + 1.0, y0, 0.0], [x0 + 1.0, y0 + 1.0, 0.0], [x0, y0 + 1.0, 0.0]])
        N.extend(normals)
        F.extend([[k, k + 1, k + 2], [k, k + 2, k + 3]])

    for i, spread in enumerate((90.0, 120.0, 150.0, 170.0, 179.0, 179.99, 180.0)):
        left, right = _tilt(-spread / 2), _tilt(spread / 2)
        quad(1.2 * i, 0.0, [left, right, right, left])
    r3 = math.sqrt(3.0) / 2.0
    tripod = [[1.0, 0.0, 0.0], [-0.5, r3, 0.0], [-0.5, -r3, 0.0]]
    rows = [
        tripod + [[-0.5, -r3, 0.0]],                                  # blend cancels exactly
        [[0.0, 0.0, -1.0]] * 4,                                       # against the face
        [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]],  # antipodal in y
        [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]],   # one reversed
        [_tilt(89.999), _tilt(-89.999, "x"), _tilt(-89.999), _tilt(89.999, "x")],  # grazing normals
    ]
    for i, normals in enumerate(rows):
        quad(1.2 * i + 0.6, 1.3, normals)
    return np.array(V), np.array(F), np.array(N)


def needles_mesh():
    """Needles (one edge 1e-6 long) and slivers (one angle near 180 degrees,
    height 1e-6 over a base of 1) fanned around two centres, with the sliver at
    angle 0 on the x axis (the zoomed case looks at it), over a backing quad."""
    V, F, N = [], [], []
    h = 1e-6
    for k in range(12):
        a = math.radians(15.0 * k)
        d, p = np.array([math.cos(a), math.sin(a), 0.0]), np.array([-math.sin(a), math.cos(a), 0.0])
        base = len(V)
        # sliver (cap): C just off the middle of AB
        V.extend([[0.0, 0.0, 0.0], list(d), list(0.5 * d + h * p)])
        # needle: C just off B (0.2 further along to keep the two apart)
        o = np.array([2.5, 0.0, 0.0])
        V.extend([list(o), list(o + d), list(o + d + h * p)])
        tilt = [_unit([0.3 * math.cos(a + j), 0.3 * math.sin(a + j), 1.0]).tolist() for j in range(3)]
        N.extend(tilt + tilt)
        F.extend([[base, base + 1, base + 2], [base + 3, base + 4, base + 5]])
    k = len(V)  # backing quad 0.01 behind
    V.extend([[-1.5, -1.5, -0.01], [4.0, -1.5, -0.01], [4.0, 1.5, -0.01], [-1.5, 1.5, -0.01]])
    N.extend([[0.0, 0.0, 1.0]] * 4)
    F.extend([[k, k + 1, k + 2], [k, k + 2, k + 3]])
    return np.array(V), np.array(F), np.array(N)


def degenerate_mesh():
    """A 4x4 quad grid plus faces that must be dropped or survive: collinear
    (zero area, distinct indices), a repeated index, two coincident vertices,
    and ultra-thin triangles just below and just above clean_mesh's
    zero-area tolerance (1e-14 x bbox diagonal squared)."""
    n = 4
    xs = np.linspace(-1.0, 1.0, n + 1)
    V = [[x, y, 0.25 * (1.0 - x * x)] for y in xs for x in xs]  # a bent sheet: normals vary
    N = [_unit([0.5 * x, 0.0, 1.0]).tolist() for y in xs for x in xs]
    F = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            F.extend([[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]])
    k = len(V)
    V.extend([[-0.5, 0.0, 0.5], [0.0, 0.0, 0.5], [0.5, 0.0, 0.5]])     # collinear, in front
    N.extend([[0.0, 0.0, 1.0]] * 3)
    F.extend([[k, k + 1, k + 2], [k, k, k + 1], [k + 1, k + 2, k + 2]])
    k = len(V)
    V.extend([[0.2, 0.2, 0.5], [0.2, 0.2, 0.5], [0.6, 0.6, 0.5]])      # two coincident vertices
    N.extend([[0.0, 0.0, 1.0]] * 3)
    F.append([k, k + 1, k + 2])
    diag2 = 2.0 ** 2 + 2.0 ** 2 + 0.5 ** 2  # bbox of the sheet and the extras: 2 x 2 x 0.5
    for factor in (0.1, 10.0):  # area = factor x tolerance: dropped, kept
        height = 2.0 * factor * 1e-14 * diag2 / 1.6  # base 1.6
        k = len(V)
        V.extend([[-0.8, -0.6, 0.4], [0.8, -0.6, 0.4], [0.0, -0.6 + height, 0.4]])
        N.extend([_unit([0.0, -0.3, 1.0]).tolist(), _unit([0.3, 0.0, 1.0]).tolist(), [0.0, 0.0, 1.0]])
        F.append([k, k + 1, k + 2])
    return np.array(V), np.array(F), np.array(N)


def bad_normals_mesh():
    """A bumpy 6x6 grid whose vertex normals are zero, tiny, huge, unnormalised
    or carry -0.0: clean_mesh recomputes or normalises them (the raw variant
    hands them to the kernels unchanged)."""
    n = 6
    xs = np.linspace(-1.0, 1.0, n + 1)
    V = [[x, y, 0.2 * math.cos(2 * x) * math.cos(2 * y)] for y in xs for x in xs]
    lengths = (0.0, 1e-20, 1e-6, 1e-3, 0.5, 1.0, 3.0, 1e3)
    N = []
    for i, (x, y, _) in enumerate(V):
        d = _unit([0.4 * math.sin(2 * x) * math.cos(2 * y), 0.4 * math.cos(2 * x) * math.sin(2 * y), 1.0])
        N.append((lengths[i % len(lengths)] * d).tolist())
    N[3] = [-0.0, -0.0, -0.0]
    F = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            F.extend([[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]])
    return np.array(V), np.array(F), np.array(N)


def write_ply(vertices, faces, normals) -> str:
    """ASCII PLY with double vertices and normals (repr: exact round trip)."""
    lines = ["ply", "format ascii 1.0", "comment generated by datasets/hardcases/generate.py",
             f"element vertex {len(vertices)}",
             "property double x", "property double y", "property double z",
             "property double nx", "property double ny", "property double nz",
             f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header"]
    for v, nrm in zip(vertices, normals):
        lines.append(" ".join(repr(float(x)) for x in (*v, *nrm)))
    for f in faces:
        lines.append("3 " + " ".join(str(int(i)) for i in f))
    return "\n".join(lines) + "\n"


MESHES = {
    "normals_spread.ply": normals_spread_mesh,
    "needles.ply": needles_mesh,
    "degenerate.ply": degenerate_mesh,
    "bad_normals.ply": bad_normals_mesh,
}


# --------------------------------------------------------------------------
# the scenes
# --------------------------------------------------------------------------

def _look(position, focal, up=(0.0, 1.0, 0.0), angle=40.0, **extra):
    cam = {"position": [float(x) for x in position], "focal_point": [float(x) for x in focal],
           "view_up": [float(x) for x in up], "view_angle": angle}
    cam.update(extra)
    return cam


def _grazing(theta):
    """A wavy plane whose normal is theta degrees from the central ray; the
    rows above the centre run on towards the horizon (90 degrees)."""
    e = math.radians(90.0 - theta)
    d = 5.0
    eye = (0.0, -d * math.cos(e), d * math.sin(e))
    plane = _obj("wavy_plane", {"size": 20000.0, "resolution": 16, "amplitude": 50.0,
                                "frequency": 0.00314})
    return _scene([plane], _look(eye, (0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0), angle=30.0,
                                 clipping_range=[1e-3, 3e4]))


def _sphere_scene(scale=1.0, offset=(0.0, 0.0, 0.0), size=(24, 24)):
    """The unit scene every scale/offset case must reproduce: a sphere and a torus."""
    o = np.asarray(offset, float)
    sphere = _obj("uv_sphere", {"radius": 1.0 * scale, "segments": 16, "rings": 8,
                                "center": (o + scale * np.array([-0.4, 0.0, 0.0])).tolist()})
    torus = _obj("torus", {"major_radius": 0.8 * scale, "minor_radius": 0.25 * scale, "segments": 16,
                           "rings": 8, "center": (o + scale * np.array([0.9, 0.3, 0.6])).tolist()},
                 material={"color": [0.3, 0.7, 0.9], "ks": 0.8})
    cam = _look(o + scale * np.array([0.5, -1.0, 4.0]), o + scale * np.array([0.2, 0.1, 0.0]))
    return _scene([sphere, torus], cam, size=size, point=o + scale * np.array([3.0, 4.0, 5.0]))


def _sphere_vertex(index: int) -> list:
    from clrender.meshes import uv_sphere

    return uv_sphere(1.0, 16, 8).vertices[index].tolist()


def _needles(zoom: bool):
    obj = _obj("meshes/needles.ply")
    if not zoom:
        return _scene([obj], _look((1.2, -0.3, 5.0), (1.2, 0.0, 0.0)), size=(32, 24))
    # parallel view 4e-6 high across the angle-0 sliver at x = 0.25 (its height there: 5e-7)
    cam = _look((0.25, 0.0, 3.0), (0.25, 0.0, 0.0), projection="parallel", parallel_scale=2e-6)
    return _scene([obj], cam)


def _inside():
    sphere = _obj("uv_sphere", {"radius": 1.0, "segments": 16, "rings": 8})
    return _scene([sphere], _look((0.0, 0.0, 0.0), (1.0, 0.2, 0.1), up=(0.0, 0.0, 1.0), angle=100.0))


def _on_vertex():
    sphere = _obj("uv_sphere", {"radius": 1.0, "segments": 16, "rings": 8})
    eye = _sphere_vertex(16 + 3 * 17 + 2)  # a vertex on ring 4 (the equator)
    return _scene([sphere], _look(eye, (0.0, 0.0, 0.0), up=(0.0, 0.0, 1.0), angle=90.0))


def _on_plane():
    plane = _obj("plane", {"size": 4.0, "resolution": 4})
    ball = _obj("uv_sphere", {"radius": 0.5, "segments": 12, "rings": 6, "center": [0.0, 1.5, 0.6]})
    # the eye lies in the plane z = 0, exactly at a grid vertex, looking along and down it
    return _scene([plane, ball], _look((0.0, -1.0, 0.0), (0.0, 1.5, -0.4), up=(0.0, 0.0, 1.0), angle=60.0))


def _near_plane():
    floor = _obj("wavy_plane", {"size": 40.0, "resolution": 8, "amplitude": 0.3, "frequency": 0.5})
    behind = _obj("uv_sphere", {"radius": 0.4, "segments": 12, "rings": 6, "center": [0.0, -5.0, 0.5]})
    cut = _obj("uv_sphere", {"radius": 0.3, "segments": 12, "rings": 6, "center": [0.15, -1.75, 0.5]},
               material={"color": [0.2, 0.8, 0.3]})
    cam = _look((0.0, -2.0, 0.5), (0.0, 2.0, 0.2), up=(0.0, 0.0, 1.0), angle=70.0, clipping_range=[0.3, 100.0])
    return _scene([floor, behind, cut], cam)


def _exponents():
    objs = [_obj("uv_sphere", {"radius": 0.6, "segments": 16, "rings": 8, "center": [x, 0.0, 0.0]},
                 material={"ks": 1.0, "n": n}) for x, n in ((-1.3, 0.0), (0.0, 1000.0), (1.3, 10000.0))]
    return _scene(objs, _look((0.0, 0.0, 5.0), (0.0, 0.0, 0.0), angle=35.0), size=(36, 16),
                  point=(0.0, 0.0, 5.0))


def _image_size(w, h):
    return lambda: _sphere_scene(size=(w, h))


# Tolerances: the largest |f32 - f64| measured on both PoCL devices is 7.8e-6 (every
# variant with the default signed barycentrics, every case); 2e-5 leaves headroom.
# Where float32 and float64 can take a different discrete decision for a sample
# (a sample on a triangle's edge, a vertex on the terminator), the tolerance is a
# triple (tol, fraction, bound): all but `fraction` of the pixels within tol, every
# pixel within bound.  The side-length barycentrics misjudge eq. (3) in float32 for
# points up to a few percent of a triangle's height inside an edge
# (tests/test_properties.py), so they get such a triple everywhere.
TOL = 2e-5
SIDE_LENGTH_TOL = (TOL, 0.02, 0.05)


def _tol(**special) -> dict:
    """The default tolerances, with the variants in ``special`` (names with _ for -) replaced."""
    out = {"default": TOL, "side-length": SIDE_LENGTH_TOL}
    out.update({k.replace("_", "-"): v for k, v in special.items()})
    return out


CASES = [
    Case("normals_spread", "vertex normals 90, 120, 150, 170, 179, 179.99 and 180 degrees apart "
         "(antipodal); a tripod of normals that cancels; normals against the face; grazing normals",
         lambda: _scene([_obj("meshes/normals_spread.ply")], _look((4.0, 1.1, 7.0), (4.0, 1.1, 0.0), angle=45.0),
                        size=(48, 24)),
         _tol(footprint_hybrid=(TOL, 0.01, 1e-3), toksvig=(TOL, 0.01, 5e-3))),
    Case("needles", "needle and sliver triangles of aspect 1e-6 fanned at 15-degree steps",
         lambda: _needles(False), _tol()),
    Case("needles_zoom", "a parallel view 4e-6 high across a sliver of height 5e-7 (pixels of 1.7e-7 "
         "units, about float32's spacing of the coordinates along the sliver)",
         lambda: _needles(True), _tol(side_length=(TOL, 0.25, 0.05))),
    Case("degenerate", "zero-area triangles (collinear, repeated index, coincident vertices) and "
         "triangles of 0.1x and 10x clean_mesh's zero-area tolerance over a bent sheet",
         lambda: _scene([_obj("meshes/degenerate.ply")], _look((0.3, -0.4, 3.0), (0.0, 0.0, 0.2))),
         _tol(), raw=True),
    Case("bad_normals", "vertex normals of length 0, 1e-20, 1e-6, 1e-3, 0.5, 3, 1e3 and -0.0 (raw: "
         "zero normals make the enlarged field's edge switch a jump)",
         lambda: _scene([_obj("meshes/bad_normals.ply")], _look((0.5, -1.5, 3.0), (0.0, 0.0, 0.0))),
         _tol(), raw=True,
         raw_tolerance={"footprint-hybrid": (TOL, 0.01, 5e-3), "footprint-enlarged": (TOL, 0.01, 5e-3)}),
    Case("grazing_80", "a wavy plane seen at 80 degrees at the centre (up to 90 at the horizon)",
         lambda: _grazing(80.0), _tol()),
    Case("grazing_89", "the same at 89 degrees", lambda: _grazing(89.0), _tol()),
    Case("grazing_89_9", "the same at 89.9 degrees", lambda: _grazing(89.9), _tol()),
    Case("grazing_89_99", "the same at 89.99 degrees", lambda: _grazing(89.99), _tol()),
    Case("inside", "the camera at the centre of a closed sphere (every face seen from behind)",
         _inside, _tol()),
    Case("on_vertex", "the camera exactly on a vertex of the sphere, looking through it",
         _on_vertex, _tol()),
    Case("on_plane", "the eye exactly on a grid vertex of a plane, looking along it", _on_plane,
         _tol()),
    Case("near_plane", "triangles crossing the near plane (0.3) and the eye plane, a sphere cut by the "
         "near plane, another behind the eye", _near_plane, _tol()),
    Case("unit", "the reference scene of the scale and offset cases: a sphere, a torus, a point light",
         lambda: _sphere_scene(), _tol()),
    Case("far_origin", "the unit scene moved 1e6 units from the origin (to (1e6, -1e6, 1e6))",
         lambda: _sphere_scene(offset=(1e6, -1e6, 1e6)), _tol()),
    Case("scale_small", "the unit scene scaled by 1e-6", lambda: _sphere_scene(scale=1e-6), _tol()),
    Case("scale_large", "the unit scene scaled by 1e6", lambda: _sphere_scene(scale=1e6), _tol()),
    Case("exponents", "specular exponents 0, 1000 and 10000, a point light at the eye; with n = 0 "
         "the specular term [N.L > 0] ks is a step and vertices lie on the terminator (gouraud), and "
         "the poles face the camera, so samples fall on edges (footprint)", _exponents,
         _tol(gouraud=(TOL, 0.03, 0.8), footprint_hybrid=(TOL, 0.05, 5e-3),
              footprint_ellipse_clip=(TOL, 0.03, 0.1))),
    Case("image_1x1", "a 1 x 1 image", _image_size(1, 1), _tol()),
    Case("samples_1_256", "1 and 256 samples per pixel (sampled modes only)", _image_size(16, 16),
         _tol(side_length=(TOL, 0.25, 0.05)), samples=(1, 256),
         variants=tuple(v for v, _ in VARIANTS if v not in CLASSIC)),
    Case("image_4096", "a 4096 x 4096 image, flat shading, float32, the default device only",
         _image_size(4096, 4096), {"default": 0.0}, samples=(1,), variants=("flat",), devices="default",
         precisions=("float32",)),
]
CASE_NAMES = [c.name for c in CASES]

#: Cases whose scenes only differ from "unit" by a similarity: their float64
#: images must match unit's (test_hardcases checks it).
SIMILAR_TO_UNIT = ("far_origin", "scale_small", "scale_large")


def case(name: str) -> Case:
    return CASES[CASE_NAMES.index(name)]


def raw_mesh(name: str):
    """The case's mesh as generated (vertices, faces, normals), before clean_mesh."""
    return MESHES[f"{name}.ply"]()


# --------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------

README_HEAD = """# Hard cases

Generated by `generate.py` (do not edit by hand: `python datasets/hardcases/generate.py`
rewrites this file, the scene files and `meshes/`; `--check` compares).  Each scene is
rendered by `tests/test_hardcases.py` in every variant below, on every OpenCL device,
in float32 and float64, and must be

* finite: no NaN or Inf anywhere in the image;
* accurate: float32 within the case's tolerance of float64 (largest absolute
  difference over every pixel and channel, linear RGB; the scenes' colours lie in
  about [0, 1.5]); both runs share one visibility pass, so this measures the shading;
* repeatable: two renders on one device are bitwise identical.

The float64 images of `far_origin`, `scale_small` and `scale_large` must also match
`unit`'s (each is the unit scene moved or scaled: directional and unattenuated point
lights make the images invariant).  `degenerate` and `bad_normals` are also rendered
raw, through the Python API without `clean_mesh`, so the kernels see zero-area
triangles and zero or unnormalised normals themselves.

Variants: flat, gouraud, phong, quadratic, supersample, toksvig, footprint-extend,
footprint-hybrid, footprint-enlarged (the three normal fields), footprint-sides and
footprint-kahan (the paper's side-length barycentrics, naive with linear normals and
Kahan's), footprint-ellipse-clip (the Jacobian's ellipse, truncated at the triangle).
Sampled variants take 4 samples unless the table says otherwise.

**The tolerance** (largest |float32 - float64| of any pixel and channel): 2e-5 for
every variant of every case (the largest measured on both PoCL devices is 7.8e-6),
with these exceptions, each a discrete decision that float32 and float64 may take
differently for a sample within rounding of its boundary, given as "all but F of
the pixels within 2e-5, every pixel within B":

* the side-length variants (footprint-sides, footprint-kahan): 2% of pixels up to
  0.05 in every case.  In float32 their rejection test (3) rejects a third of the
  points 0.1% of a triangle's height inside an edge and still 1-3% at 2%, where the
  default signed test decides every point as float64 does (tests/test_properties.py
  measures both);
* the table's own entries below (samples exactly on edges, vertices on the
  terminator, the hybrid field's switch at the triangle's edge).

"""


def _tol_text(key: str, value) -> str:
    if isinstance(value, tuple):
        tol, fraction, bound = value
        return f"{key}: {fraction:.0%} of pixels up to {bound:g}"
    return f"{key}: {value:g}"


def _readme() -> str:
    base = _tol()
    rows = ["| case | what it exercises | variants | samples | exceptions to the tolerance |",
            "|---|---|---|---|---|"]
    for c in CASES:
        variants = "all" if c.variants is None else ", ".join(c.variants)
        extra = [_tol_text(k, v) for k, v in c.tolerance.items() if base.get(k) != v]
        extra += ["raw " + _tol_text(k, v) for k, v in c.raw_tolerance.items()]
        tol = "; ".join(extra) or "none"
        if c.precisions == ("float32",):
            tol = "float32 only: finite, repeatable, tiles equal the whole image"
        rows.append(f"| `{c.name}` | {c.what} | {variants} | {', '.join(map(str, c.samples))} | {tol} |")
    return README_HEAD + "\n".join(rows) + "\n"


def outputs() -> dict:
    """Every generated file: relative path -> text."""
    from clrender.scenefile import scene_toml

    out = {}
    for fname, make in MESHES.items():
        out[f"meshes/{fname}"] = write_ply(*make())
    for c in CASES:
        text = scene_toml(c.scene())
        out[f"{c.name}.toml"] = text.replace("# clrender scene file",
                                             f"# hard case '{c.name}': {c.what}\n# clrender scene file", 1)
    out["README.md"] = _readme()
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare with the files instead of writing")
    args = parser.parse_args(argv)
    stale = []
    for rel, text in outputs().items():
        path = HERE / rel
        if args.check:
            if not path.is_file() or path.read_text() != text:
                stale.append(rel)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
    if stale:
        print(f"stale hard-case files (run {Path(__file__).name}): {', '.join(stale)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
