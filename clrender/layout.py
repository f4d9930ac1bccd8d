"""Every device record's layout: offsets and strides, in one place.

The host packs these records (prepare.py: triangles and materials, lights.py: lights, camera.py:
the camera) and the kernels read them through ``#define``s in their headers (kernels/triangles.h,
kernels/lighting.h, kernels/footprint.h).  The two sides are written separately, so
tests/test_layout.py parses the headers' ``#define``s and compares them with :func:`defines`:
an offset changed on one side alone fails there, not as wrong pixels.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Record:
    """One device record: ``prefix`` names its ``#define``s (PREFIX_FIELD, PREFIX_<stride_name>),
    ``fields`` maps a field to its first real, ``widths`` gives each field's reals."""

    prefix: str
    stride: int
    fields: dict
    widths: dict
    header: str
    stride_name: str = "STRIDE"

    def __getattr__(self, name):
        fields = object.__getattribute__(self, "fields")
        if name in fields:
            return fields[name]
        raise AttributeError(name)

    def span(self, name: str) -> slice:
        """The reals of field ``name``: record[span] = value."""
        return slice(self.fields[name], self.fields[name] + self.widths[name])

    def columns(self, *names: str) -> np.ndarray:
        """The column indices of the given fields, in order."""
        return np.concatenate([np.arange(self.span(n).start, self.span(n).stop) for n in names])

    def defines(self) -> dict:
        out = {f"{self.prefix}_{self.stride_name}": self.stride}
        out.update({f"{self.prefix}_{name}": offset for name, offset in self.fields.items()})
        return out


def _record(prefix, stride, header, spec, stride_name="STRIDE") -> Record:
    """A record from (field, width) pairs laid out one after the other."""
    fields, widths, at = {}, {}, 0
    for name, width in spec:
        fields[name], widths[name] = at, width
        at += width
    if at > stride:
        raise ValueError(f"{prefix}: fields take {at} reals, more than the stride {stride}")
    return Record(prefix, stride, fields, widths, header, stride_name)


TRIANGLE = _record("TRI", 40, "triangles.h", [
    ("A", 3), ("B", 3), ("C", 3),            # the triangle's vertices
    ("NA", 3), ("NB", 3), ("NC", 3),         # its vertex normals
    ("NG", 3),                               # the geometric normal: reals 0..20 are what every mode reads
    ("EA", 3), ("EB", 3), ("EC", 3),         # eq. (4)'s enlarged triangle A' B' C'
    ("ENA", 3), ("ENB", 3), ("ENC", 3),      # eq. (5)'s extrapolated normals
])
"""Per triangle (float or double), prepare.py's pack_triangles."""
TRI_SPAN = TRIANGLE.NG + 3
"""The reals every mode reads, gathered as one span (kernels/triangles.h TRI_SPAN_MAX)."""

MATERIAL = _record("MAT", 22, "lighting.h", [
    ("COLOR", 3), ("KA", 1), ("KD", 1), ("KS", 1), ("N", 1),   # eq. (1)'s C, ka, kd, ks, n
    ("UNLIT", 1),                                            # 1: VTK's unlit actor (packed as ambient only)
    ("CA", 3), ("CS", 3),                                    # the ambient and specular colours
    ("COLOR_KIND", 1),                                       # COLOR_KINDS: where C comes from (kernels/colors.h)
    ("TABLE_FIRST", 1), ("TABLE_WIDTH", 1), ("TABLE_ROWS", 1),  # the colour table's texels
    ("BACK", 1),                                             # the record seen from the back (itself: none)
    ("CULL", 1),                                             # CULL_CODES (kernels/raster.cl)
    ("TEX_REPEAT", 1), ("TEX_INTERP", 1),                    # a texture's wrap (1 repeat, 0 clamp to edge)
                                                             # and filter (1 bilinear, 0 nearest): kernels/texture.h
])
"""Per material, prepare.py's pack_materials: one record per object, then its back-face materials."""
COLOR_KINDS = {None: 0, "rgb": 1, "table": 2, "texture": 3}
"""MATERIAL's COLOR_KIND: the material's colour, RGB per vertex, a colour table, a texture image
that multiplies the lit colour (kernels/colors.h, kernels/texture.h)."""
CULL_CODES = {"none": 0, "front": 1, "back": 2}
"""MATERIAL's CULL and the raster pass's per-triangle culling codes (kernels/raster.cl setup_triangles)."""

ATTRIBUTES = _record("ATTR", 9, "colors.h", [("XA", 3), ("XB", 3), ("XC", 3)])
"""Per triangle, the colour data at its corners A, B, C (prepare.py's triangle_attributes): RGB, or
texture coordinates (u, v, 0) for the kinds "table" and "texture"."""

LIGHT = _record("LIGHT", 12, "lighting.h", [
    ("TYPE", 1),        # one of LIGHT_KINDS
    ("VEC", 3),         # direction of travel (unit) or position
    ("COLOR", 3),       # colour x intensity
    ("ATTEN", 3),       # a0, a1, a2: 1 / (a0 + a1 d + a2 d^2)
    ("COS_CONE", 1),    # a spot light's cos(cone half-angle)
    ("SPOT_EXP", 1),    # a spot light's falloff exponent
])
"""Per light row, lights.py's pack_lights."""
LIGHT_KINDS = {"DIRECTIONAL": 0, "POINT": 1, "VTK_HEADLIGHT": 2, "SPOT_AXIS": 3, "VTK_EYE": 4}
"""The row kinds of LIGHT's TYPE field (kernels/lighting.h LIGHT_<kind>)."""
MAX_TYPED_LIGHTS = 8
"""Light rows whose type a specialised build fixes (kernels/lighting.h LIGHT0_TYPE .. LIGHT7_TYPE)."""

CAMERA = _record("CAM", 24, "footprint.h", [
    ("O0", 3), ("OX", 3), ("OY", 3),         # ray origin at window (0, 0) and its x, y derivatives
    ("D0", 3), ("DX", 3), ("DY", 3),         # ray direction, likewise
    ("EYE", 3), ("F", 3),                    # the eye and the unit forward axis
], stride_name="SIZE")
"""The camera, camera.py's RayCamera.packed."""

PROJECTION = _record("NBP", 16, "neighbours.h", [
    ("BOX", 4),         # the window-space bounding box: x min, x max, y min, y max
    ("EDGES", 9),       # per edge (opposite corner 0, 1, 2): unit inward normal x, y and offset d
    ("MAG", 1),         # the largest window coordinate magnitude of its corners
    ("VALID", 1),       # 1: every corner in front of the eye (else it may cover anything)
])
"""Per triangle and frame, the edges = "neighbours" policy's projection (kernels/shade.cl nb_project)."""

RECORDS = (TRIANGLE, MATERIAL, LIGHT, CAMERA, ATTRIBUTES, PROJECTION)

NB_MAX_CANDIDATES = 36
"""The neighbours policy's largest candidate set (9 ids and 3 edge neighbours each); pass 2a keeps
each hard pixel's covering candidates for pass 2b as a count and this many ids."""


def defines() -> dict:
    """Every layout ``#define`` the kernel headers must hold: name -> value, with its header."""
    out = {}
    for rec in RECORDS:
        out.update({name: (value, rec.header) for name, value in rec.defines().items()})
    out["TRI_SPAN_MAX"] = (TRI_SPAN, TRIANGLE.header)
    out["NB_MAX_CANDIDATES"] = (NB_MAX_CANDIDATES, PROJECTION.header)
    out.update({f"LIGHT_{kind}": (value, LIGHT.header) for kind, value in LIGHT_KINDS.items()})
    return out
