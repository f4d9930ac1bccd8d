"""Mesh preparation (host, vectorised numpy, cached per scene geometry).

Concatenates the scene's objects into one triangle list with a material index
per triangle, applies the 90-degree rule's conforming edge subdivision where
the chosen normal field needs it (clrender/subdivide.py), builds the enlarged
triangles (docs/method.md eq. (4)) and their extrapolated vertex normals (eq. (5)),
and packs everything in the TRI_STRIDE layout of kernels/triangles.h.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from clrender.layout import MATERIAL, TRIANGLE
from clrender.scene import Scene
from clrender.subdivide import extrapolate_normals, subdivide_for_enlarged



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
    """The TRI_STRIDE record per triangle (kernels/triangles.h)."""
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


def pack_materials(scene: Scene) -> np.ndarray:
    out = np.zeros((len(scene.objects), MATERIAL.stride))
    for k, obj in enumerate(scene.objects):
        m = obj.material
        # x^n for n >= 1e30 is 0 or 1 in any precision; n = 1e39 is inf in float32, and inf * log2(1) NaN
        out[k, MATERIAL.span("COLOR")] = m.color
        out[k, [MATERIAL.KA, MATERIAL.KD, MATERIAL.KS, MATERIAL.N]] = m.ka, m.kd, m.ks, min(m.n, 1e30)
    return out


def needs_subdivision(options) -> bool:
    """The 90-degree rule applies where the enlarged triangle's field is sampled."""
    return options.mode == "footprint" and options.field in ("enlarged", "hybrid")


def prepare_scene(scene: Scene, options) -> PreparedMesh:
    """Flatten, subdivide if the options' field needs it, pack."""
    vertices, faces, normals, tri_mat = flatten_scene(scene)
    info = {"triangles_in": int(faces.shape[0])}
    if needs_subdivision(options):
        vertices, faces, normals, tri_mat, sub_info = subdivide_for_enlarged(
            vertices, faces, normals, tri_mat, options.subdivide_angle, options.subdivide_depth)
        info.update(sub_info)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    return PreparedMesh(vertices, faces, normals, tri_mat, pack_triangles(vertices, faces, normals),
                        0.5 * (lo + hi), info, (lo, hi))
