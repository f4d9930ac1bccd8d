"""Mesh preparation (host, vectorised numpy, cached per scene geometry).

Concatenates the scene's objects into one triangle list with a material index
per triangle, applies the 90-degree rule's conforming edge subdivision where
the chosen normal field needs it (clrender/subdivide.py), builds the enlarged
triangles (docs/method.md eq. (4)) and their extrapolated vertex normals (eq. (5)),
and packs everything in the records of clrender/layout.py.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clrender.errors import SceneError
from clrender.layout import ATTRIBUTES, COLOR_KINDS, CULL_CODES, MATERIAL, TRIANGLE
from clrender.options import MAX_TEXELS
from clrender.scene import Scene
from clrender.subdivide import extrapolate_normals, subdivide_with_corners



def enlarge_triangles(A, B, C):
    """Eq. (4): every side extended to twice its length going round A->B->C."""
    return 2.0 * A - C, 2.0 * B - A, 2.0 * C - B


def face_normals(A, B, C):
    n = np.cross(B - A, C - A)
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


@dataclass
class PreparedMesh:
    """The scene's triangles as the kernels see them."""

    vertices: np.ndarray          # (n, 3) float64
    faces: np.ndarray             # (m, 3) int32
    normals: np.ndarray           # (n, 3) float64 unit
    tri_material: np.ndarray      # (m,) int32
    tri_data: np.ndarray          # (m, TRIANGLE.stride) float64, clrender/layout.py
    center: np.ndarray            # vertices are uploaded relative to this (float32 precision)
    info: dict = field(default_factory=dict)
    bounds: tuple | None = None   # (lo, hi) of the vertices: the scene's bounding box, computed once
    tri_attr: np.ndarray | None = None     # (m, ATTRIBUTES.stride) colour attributes, None: no colour data
    color_table: np.ndarray | None = None  # (k, 3) every object's colour table texels
    tri_cull: np.ndarray | None = None     # (m,) int32 CULL_CODES per triangle, None: no culling
    front_probes: tuple | None = None      # clrender/raster.py orientation_probes, made on first use

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])


def unit_normals(normals) -> np.ndarray:
    """Vertex normals scaled to unit length (zero ones stay zero: the kernels' guards take them).

    Meshes built in Python need not come through clean_mesh, and the Gouraud path and eq. (5)
    use vertex normals as they are: a normal of length 1e3 overflowed float32 at n = 40 (NaN,
    hard case bad_normals rendered raw).  Normals already unit to rounding stay bit-exact."""
    n = np.array(normals, np.float64)
    length = np.linalg.norm(n, axis=-1)
    rescale = (length > 0) & (np.abs(length - 1.0) > 4e-16)
    n[rescale] /= length[rescale, None]
    return n


def flatten_scene(scene: Scene):
    """All objects' vertices, faces (offset), normals and the material index per face."""
    verts, faces, normals, mats = [], [], [], []
    offset = 0
    for k, obj in enumerate(scene.objects):
        m = obj.mesh
        verts.append(np.asarray(m.vertices, float))
        normals.append(unit_normals(m.normals))
        faces.append(np.asarray(m.faces, np.int64) + offset)
        mats.append(np.full(m.n_faces, k, np.int32))
        offset += m.n_vertices
    return (np.concatenate(verts), np.concatenate(faces).astype(np.int32), np.concatenate(normals),
            np.concatenate(mats))


def pack_triangles(vertices, faces, normals) -> np.ndarray:
    """The TRIANGLE record per triangle (clrender/layout.py, kernels/triangles.h)."""
    A, B, C = (vertices[faces[:, i]] for i in range(3))
    NA, NB, NC = (normals[faces[:, i]] for i in range(3))
    EA, EB, EC = enlarge_triangles(A, B, C)
    ENA, ENB, ENC = extrapolate_normals(NA, NB, NC)
    data = np.zeros((faces.shape[0], TRIANGLE.stride))
    fields = {"A": A, "B": B, "C": C, "NA": NA, "NB": NB, "NC": NC, "NG": face_normals(A, B, C),
              "EA": EA, "EB": EB, "EC": EC, "ENA": ENA, "ENB": ENB, "ENC": ENC}
    for name, value in fields.items():
        data[:, TRIANGLE.span(name)] = value
    return data


def has_color_data(scene: Scene) -> bool:
    return any(getattr(o, "colors", None) is not None for o in scene.objects)


def color_tables(scene: Scene):
    """(every table texel (k, 3), each object's first texel index or -1)."""
    texels, first, at = [np.zeros((1, 3))], [], 1  # texel 0: a black one, the non-table lanes' index
    for obj in scene.objects:
        c = getattr(obj, "colors", None)
        if c is not None and c.kind in ("table", "texture"):
            t = np.asarray(c.table, np.float64)
            first.append(at)
            texels.append(t.reshape(-1, 3))
            at += t.shape[0] * t.shape[1]
            if at > MAX_TEXELS:
                raise SceneError(f"object {obj.name or len(first) - 1!r}: the scene's colour tables and textures "
                                 f"hold {at} texels, more than {MAX_TEXELS} (a 4096 x 4096 image)")
        else:
            first.append(-1)
    return np.concatenate(texels), first


def triangle_attributes(scene: Scene) -> np.ndarray:
    """(m, ATTRIBUTES.stride): each triangle's corner colour attributes (zeros without data)."""
    rows = []
    for obj in scene.objects:
        f = np.asarray(obj.mesh.faces, np.int64)
        c = getattr(obj, "colors", None)
        values = np.zeros((obj.mesh.n_vertices, 3)) if c is None else np.asarray(c.values, np.float64)
        rows.append(values[f].reshape(-1, ATTRIBUTES.stride))
    return np.concatenate(rows)


CORNER_FIELDS = ("XA", "XB", "XC")
"""The ATTRIBUTES fields given per corner A, B, C (interpolated linearly over the triangle)."""


def attribute_corners(attr: np.ndarray) -> np.ndarray:
    """(m, ATTRIBUTES.stride) records -> (m, 3, d): per corner its field's reals, then the record's
    other reals (per-triangle constants, none today) repeated, so that the subdivision's linear
    carry (clrender/subdivide.py) treats every real of the record, whatever the colour kind."""
    rest = np.setdiff1d(np.arange(ATTRIBUTES.stride), ATTRIBUTES.columns(*CORNER_FIELDS))
    return np.stack([np.concatenate([attr[:, ATTRIBUTES.span(f)], attr[:, rest]], axis=1)
                     for f in CORNER_FIELDS], axis=1)


def attribute_records(corners: np.ndarray) -> np.ndarray:
    """:func:`attribute_corners`'s inverse (the constants read from corner A)."""
    rest = np.setdiff1d(np.arange(ATTRIBUTES.stride), ATTRIBUTES.columns(*CORNER_FIELDS))
    attr = np.zeros((corners.shape[0], ATTRIBUTES.stride))
    for k, f in enumerate(CORNER_FIELDS):
        width = ATTRIBUTES.widths[f]
        attr[:, ATTRIBUTES.span(f)] = corners[:, k, :width]
    attr[:, rest] = corners[:, 0, corners.shape[2] - rest.size:]
    return attr


def _material_row(m, vtk_model: bool, unlit_ambient: float) -> np.ndarray:
    """One MATERIAL record's lighting fields.  An unlit material (VTK's ka Ca + kd C, no light) is packed as
    ambient only: ka' = ka + kd, Ca' = (ka Ca + kd C) / ka', kd' = ks' = 0, and the kernel's
    ambient intensity 1 for it (slot 7)."""
    color = np.asarray(m.color, float)
    ca = np.asarray(m.ambient_color if m.ambient_color is not None else m.color, float)
    cs = np.asarray(m.specular_color if m.specular_color is not None else (m.color if vtk_model else (1, 1, 1)), float)
    ka, kd, ks = m.ka, m.kd, m.ks
    unlit = not getattr(m, "lighting", True)
    if unlit:
        total = ka + kd
        ca = (ka * ca + kd * color) / total if total > 0 else ca
        ka, kd, ks = total, 0.0, 0.0
    row = np.zeros(MATERIAL.COLOR_KIND)  # the fields before the colour data's
    row[MATERIAL.span("COLOR")], row[MATERIAL.span("CA")], row[MATERIAL.span("CS")] = color, ca, cs
    # x^n for n >= 1e30 is 0 or 1 in any precision; n = 1e39 is inf in float32, and inf * log2(1) NaN
    row[[MATERIAL.KA, MATERIAL.KD, MATERIAL.KS, MATERIAL.N]] = ka, kd, ks, min(m.n, 1e30)
    row[MATERIAL.UNLIT] = 1.0 if unlit else 0.0
    return row


def pack_materials(scene: Scene) -> np.ndarray:
    """One record per object, then one per back-face material (its MATERIAL.BACK: the record seen
    from the back, kernels/colors.h BACK_MATERIAL)."""
    backs = [k for k, o in enumerate(scene.objects) if getattr(o.material, "backface", None) is not None]
    n = len(scene.objects)
    out = np.zeros((n + len(backs), MATERIAL.stride))
    vtk_model = getattr(scene, "lighting_model", "clrender") == "vtk"
    _, first = color_tables(scene)
    for k, obj in enumerate(scene.objects):
        out[k, :MATERIAL.COLOR_KIND] = _material_row(obj.material, vtk_model, scene.ambient)
        c = getattr(obj, "colors", None)
        kind = COLOR_KINDS[None if c is None else c.kind]
        rows, width = (np.asarray(c.table).shape[:2] if first[k] >= 0 else (1, 1))
        out[k, MATERIAL.COLOR_KIND] = kind
        out[k, [MATERIAL.TABLE_FIRST, MATERIAL.TABLE_WIDTH, MATERIAL.TABLE_ROWS]] = max(first[k], 0), width, rows
        textured = kind == COLOR_KINDS["texture"]
        out[k, MATERIAL.TEX_REPEAT] = 1.0 if textured and c.repeat else 0.0
        out[k, MATERIAL.TEX_INTERP] = 1.0 if textured and c.interpolate else 0.0
        out[k, MATERIAL.BACK] = k
        out[k, MATERIAL.CULL] = CULL_CODES[getattr(obj.material, "culling", "none")]
    for j, k in enumerate(backs):
        out[n + j] = out[k]
        out[n + j, :MATERIAL.COLOR_KIND] = _material_row(scene.objects[k].material.backface, vtk_model, scene.ambient)
        out[k, MATERIAL.BACK] = n + j
    return out


def has_texture(scene: Scene) -> bool:
    """Some object has a texture (kernels/texture.h is built in: COLOR_TEXTURE)."""
    return any(getattr(getattr(o, "colors", None), "kind", None) == "texture" for o in scene.objects)


def has_back_materials(scene: Scene) -> bool:
    return any(getattr(o.material, "backface", None) is not None for o in scene.objects)


def needs_subdivision(options) -> bool:
    """The 90-degree rule applies where the enlarged triangle's field is sampled."""
    return options.mode == "footprint" and options.field in ("enlarged", "hybrid")


def prepare_scene(scene: Scene, options) -> PreparedMesh:
    """Flatten, subdivide if the options' field needs it, pack.

    Everything per triangle rides through the subdivision: the material index (so the back-face
    material and the culling code, both read through it) and the colour attributes (every real
    of the ATTRIBUTES record, as data per corner interpolated linearly: the colour at each
    surface point is the unsubdivided triangle's)."""
    vertices, faces, normals, tri_mat = flatten_scene(scene)
    info = {"triangles_in": int(faces.shape[0])}
    colored = has_color_data(scene)
    attr = triangle_attributes(scene) if colored else None
    if needs_subdivision(options):
        corners = None if attr is None else attribute_corners(attr)
        vertices, faces, normals, tri_mat, corners, sub_info = subdivide_with_corners(
            vertices, faces, normals, tri_mat, corners, options.subdivide_angle, options.subdivide_depth)
        attr = None if corners is None else attribute_records(corners)
        info.update(sub_info)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    table = color_tables(scene)[0] if colored else None
    codes = np.array([CULL_CODES[getattr(o.material, "culling", "none")] for o in scene.objects], np.int32)
    cull = codes[tri_mat] if codes.any() else None
    return PreparedMesh(vertices, faces, normals, tri_mat, pack_triangles(vertices, faces, normals),
                        0.5 * (lo + hi), info, (lo, hi), attr, table, cull)
