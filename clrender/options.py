"""The option vocabulary: every shading option, its allowed values and limits, in one place.

The scene file (scenefile.py), the Python API (render.py), the command line (cli/args.py, whose
help text is built from these tables), the GUI and the benchmark all read the values here, so a
new option value is one edit.  Nothing here imports another clrender module but errors.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional

import numpy as np

from clrender.errors import OptionError, show

# ---------------------------------------------------------------------------------------------
# Modes and mode groups
MODES = ("flat", "gouraud", "phong", "quadratic", "footprint", "supersample", "toksvig")
CLASSIC_MODES = ("flat", "gouraud", "phong", "quadratic")
"""Modes that shade one sample at the pixel centre."""
SAMPLED_MODES = ("footprint", "supersample")
"""Modes whose ``samples`` is the samples per pixel."""
NORMALS_OPTION_MODES = ("footprint", "supersample", "toksvig")
"""Modes whose normal interpolation is the ``normals`` option (the others fix their own)."""

# ---------------------------------------------------------------------------------------------
# The allowed values of every string field of ShadingOptions (the first is not the default:
# the defaults are ShadingOptions' own, chosen by the measurements docs/method.md cites).
CHOICES: dict[str, tuple[str, ...]] = {
    "mode": MODES,
    "pattern": ("stratified", "r2"),
    "footprint": ("quad", "ellipse"),
    "normals": ("linear", "quadratic"),
    "field": ("enlarged", "hybrid", "extend"),
    "edges": ("enlarged", "clip", "neighbours"),
    "barycentric": ("signed", "sides", "kahan"),
    "specular": ("blinn", "phong"),
    "precision": ("float32", "float64"),
}

LIGHT_TYPES = ("directional", "point", "headlight")
PROJECTIONS = ("perspective", "parallel")
CULLING = ("none", "front", "back")
"""Material.culling: which faces are not drawn (VTK's culling)."""
LIGHTING_MODELS = ("clrender", "vtk")
"""clrender: eq. (1) as docs/method.md states it; vtk: VTK's own lighting (R.V specular, its
single-headlight case, spot cones), what a scene taken from a PyVista plotter uses."""
SCALAR_PREFERENCES = ("point", "cell")
"""A scene object's ``preference``: which of a mesh file's arrays ``scalars`` names (add_mesh's)."""
COLOR_DATA_KINDS = ("rgb", "table")
"""A scene object's ``color_data``: the ColorData kind Scene.to_file stored in its mesh file."""
COMPARE_LIGHTING = "vtk"
"""The lighting model of clrender's panels in `clrender compare` and `clrender gui` (--lighting):
the model of the VTK panels beside them, so the panels compare like against like."""

# ---------------------------------------------------------------------------------------------
# Limits
MAX_SAMPLES = 256
"""Most samples per pixel."""
SAMPLE_SORT_MAX_TRIANGLES = 2 ** 27 - 2
"""Most triangles for supersample's samples in the order of their triangles (kernels/samples.h): the
largest sort key, (id + 1) * 16 + 15 = 16 m + 15 for m triangles, stays below the pads' INT_MAX."""
MAX_SIDE = 16384
"""Largest image width or height, pixels."""
MAX_PIXELS = 64 * 1024 * 1024
"""Largest image, width*height pixels (64 megapixels: 8192 x 8192)."""
MAX_SUBDIVIDE_DEPTH = 16
"""Most rounds of edge subdivision (each may quadruple the triangles)."""
MAX_WALK = 1024
"""Most edge crossings of an edges="neighbours" sample's walk across the mesh."""
MAX_N_COLORS = 65536
"""Most colours of a scene object's lookup table (``n_colors``)."""
MAX_TEXELS = 2 ** 24
"""Colour table and texture texels of a scene in all: the kernels index them through float32
material fields (kernels/texture.h), exact up to 2^24 (a 4096 x 4096 image)."""


@dataclass
class ShadingOptions:
    """Every open choice of the method as an option (defaults chosen by measurement, docs/method.md).

    mode : one of MODES
    samples : samples per pixel (footprint, supersample), 1..MAX_SAMPLES
    pattern : "stratified" (k x k, samples must be a square) or "r2" (low discrepancy)
    footprint : "quad" (rays through the pixel square) or "ellipse" (the paper's, Jacobian at the centre)
    normals : "linear" or "quadratic" (eq. (2))
    field : "enlarged" | "hybrid" | "extend" (which normal field the footprint samples)
    edges : "enlarged" (reject by eq. (3) against the enlarged triangle) | "clip" (original triangle)
        | "neighbours" (samples off the pixel's triangle shaded on the triangle they land on,
        clrender/neighbours.py)
    barycentric : "signed" | "sides" (paper's side-length form, naive Heron) | "kahan"
    max_anisotropy : clamp of the footprint's elongation at grazing angles
    specular : "blinn" (N.H, eq. (1)) or "phong" (R.V, VTK's)
    precision : "float32" or "float64"
    subdivide_angle : the 90-degree rule's threshold, degrees
    subdivide_depth : how many rounds of edge subdivision at most
    adaptive : footprint mode: the variation tolerance of the 3-point pilot (None: off)
    max_walk : edges "neighbours": most edge crossings of a sample's walk across the mesh
    """

    mode: str = "phong"
    samples: int = 1
    pattern: str = "stratified"
    footprint: str = "quad"
    normals: str = "quadratic"
    field: str = "extend"
    edges: str = "enlarged"
    barycentric: str = "signed"
    max_anisotropy: float = 16.0
    specular: str = "blinn"
    precision: str = "float32"
    subdivide_angle: float = 90.0
    subdivide_depth: int = 4
    adaptive: Optional[float] = None
    max_walk: int = 16  # edges "neighbours": most edge crossings of a sample's walk (MAX_WALK at most)

    def with_(self, **changes) -> "ShadingOptions":
        """A copy with ``changes`` applied (None values are ignored)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


def flag(name: str) -> str:
    """The command-line spelling of an option: max_anisotropy -> --max-anisotropy."""
    return "--" + name.replace("_", "-")


def check_options(opts: ShadingOptions) -> None:
    """Reject invalid options with one line naming the option."""
    for name, allowed in CHOICES.items():
        value = getattr(opts, name)
        if not isinstance(value, str) or value not in allowed:
            raise OptionError(f"{flag(name)} {show(value)}: expected one of {', '.join(allowed)}")
    check_samples(opts.samples)
    if opts.mode in CLASSIC_MODES and opts.samples != 1:
        raise OptionError(f"--samples {opts.samples}: mode {opts.mode} shades one sample per pixel "
                          f"(use --mode {' or '.join(SAMPLED_MODES)})")
    if not _real(opts.max_anisotropy) or not 1.0 <= opts.max_anisotropy < float("inf"):
        raise OptionError(f"--max-anisotropy {show(opts.max_anisotropy)}: must be a finite number >= 1")
    # checked whatever the mode, so a bad value is refused before it matters (not only when subdividing)
    if not _real(opts.subdivide_angle) or not 0.0 < opts.subdivide_angle <= 180.0:
        raise OptionError(f"--subdivide-angle {show(opts.subdivide_angle)}: must be a number of degrees in (0, 180]")
    depth = opts.subdivide_depth
    if isinstance(depth, bool) or not isinstance(depth, (int, np.integer)) or not 0 <= depth <= MAX_SUBDIVIDE_DEPTH:
        raise OptionError(f"--subdivide-depth {show(depth)}: must be an integer between 0 and {MAX_SUBDIVIDE_DEPTH}")


def _real(value) -> bool:
    """A real number, not a bool (True is an int to Python)."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def check_samples(samples, what: str = "--samples") -> None:
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not 1 <= samples <= MAX_SAMPLES:
        raise OptionError(f"{what} {show(samples)}: must be an integer between 1 and {MAX_SAMPLES}")


def effective_samples(opts: ShadingOptions) -> int:
    """Samples per pixel the mode really shades."""
    return 1 if opts.mode in CLASSIC_MODES else int(opts.samples)


def normal_model(opts: ShadingOptions) -> str:
    """The normal interpolation a mode uses: flat and Gouraud are compared with linear (Phong's)."""
    if opts.mode == "quadratic":
        return "quadratic"
    if opts.mode in NORMALS_OPTION_MODES:
        return opts.normals
    return "linear"


def check_size(W, H) -> None:
    """An image size within MAX_SIDE per side and MAX_PIXELS in all (one limit for every source)."""
    integers = all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in (W, H))
    if not integers or W < 1 or H < 1:
        raise OptionError(f"--size {W}x{H}: width and height must be positive integers")
    if W > MAX_SIDE or H > MAX_SIDE or W * H > MAX_PIXELS:
        raise OptionError(f"--size {W}x{H}: beyond the limit of {MAX_SIDE} pixels a side and {MAX_PIXELS} "
                          "pixels in all (64 Mpx)")


def check_region(region, W: int, H: int) -> tuple[int, int, int, int, int]:
    """(col0, row0, w, h, H_full) of a region of a W x H image, checked."""
    if region is None:
        return 0, 0, W, H, H
    try:
        values = tuple(region)
    except TypeError:
        raise OptionError(f"region {region!r}: expected (col, row, width, height)") from None
    if len(values) != 4 or not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in values):
        raise OptionError(f"region {region!r}: expected four integers (col, row, width, height)")
    col0, row0, w, h = (int(v) for v in values)
    if col0 < 0 or row0 < 0 or w < 1 or h < 1 or col0 + w > W or row0 + h > H:
        raise OptionError(f"region {region} is not inside the {W}x{H} image")
    return col0, row0, w, h, H


def check_lighting(value, what: str = "--lighting") -> str:
    """A lighting model named on the command line or in the GUI, checked."""
    if value not in LIGHTING_MODELS:
        raise OptionError(f"{what} {value!r}: expected one of {', '.join(LIGHTING_MODELS)}")
    return value


def choices_text(name: str) -> str:
    """A help text listing the allowed values of ``name``: "quad | ellipse"."""
    return " | ".join(CHOICES[name])
