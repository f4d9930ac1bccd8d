"""The triangle mesh model shared by every stage.

A :class:`Mesh` holds float64 vertices, int32 faces and unit float64 vertex
normals.  Generator meshes also keep their analytic surface (``surface`` and
per-vertex parametric coordinates ``uv``) so the accuracy references can
evaluate exact normals inside a triangle.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Protocol

import numpy as np


class AnalyticSurface(Protocol):
    """A parametric surface: positions and exact unit normals at parameters ``uv`` (k, 2) or (k, 3)."""

    def point(self, uv: np.ndarray) -> np.ndarray: ...

    def normal(self, uv: np.ndarray) -> np.ndarray: ...


@dataclass
class Mesh:
    """A triangle mesh with vertex normals.

    Parameters
    ----------
    vertices : (n, 3) float64
    faces : (m, 3) int32, counter-clockwise seen from the side the normals point to
    normals : (n, 3) float64 unit vertex normals
    name : str, for messages ("uv_sphere", a file name)
    surface : AnalyticSurface or None, the exact surface of a generator mesh
    uv : (n, 2) or (n, 3) float64 or None, each vertex's parametric coordinates on ``surface``
        ((n, 3) for surfaces parametrised by 3D points or patch ids, see clrender.meshes)
    info : dict, counts reported by loading and cleaning (dropped faces, computed normals)
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    name: str = "mesh"
    surface: Optional[AnalyticSurface] = None
    uv: Optional[np.ndarray] = None
    info: dict = field(default_factory=dict)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(axis=0), self.vertices.max(axis=0)


# ---- topology: is a mesh closed and outward-facing, is a point inside it ----

def weld(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(faces, positions) with vertices merged where they coincide to 1e-9 of the mesh size (seams,
    poles) and the triangles that collapse dropped."""
    span = float(np.ptp(vertices, axis=0).max()) or 1.0
    keys = np.round(vertices / (1e-9 * span)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    welded = inverse.reshape(-1)[faces]
    keep = (welded[:, 0] != welded[:, 1]) & (welded[:, 1] != welded[:, 2]) & (welded[:, 2] != welded[:, 0])
    return welded[keep], vertices[first]


def components(faces: np.ndarray, n: int) -> np.ndarray:
    """Connected-component label per face (label propagation, numpy only)."""
    label = np.arange(n)
    while True:
        m = label[faces].min(axis=1)
        new = label.copy()
        for k in range(3):
            np.minimum.at(new, faces[:, k], m)
        new = new[new]
        if np.array_equal(new, label):
            return label[faces[:, 0]]
        label = new


def closed_outward(vertices: np.ndarray, faces: np.ndarray) -> tuple[bool, str]:
    """Whether the mesh is closed, consistently oriented and every part faces outwards."""
    f, pos = weld(np.asarray(vertices, float), np.asarray(faces, np.int64))
    if f.shape[0] == 0:
        return False, "it has no triangles of non-zero size"
    n = int(f.max()) + 1
    a, b = f.reshape(-1), np.roll(f, -1, axis=1).reshape(-1)
    key, rev = a * n + b, b * n + a
    uniq, counts = np.unique(key, return_counts=True)
    if counts.max() > 1 or not np.array_equal(uniq, np.unique(rev)):
        return False, "it is open or not consistently oriented (an edge lacks its opposite)"
    A, B, C = pos[f[:, 0]], pos[f[:, 1]], pos[f[:, 2]]
    vol = np.einsum("ij,ij->i", A, np.cross(B, C)) / 6.0
    labels = components(f, n)
    part = np.bincount(np.unique(labels, return_inverse=True)[1], weights=vol)
    if (part <= 0).any():
        return False, "a closed part faces inwards (negative volume)"
    return True, "closed and outward-facing"


def winding_number(point: np.ndarray, vertices: np.ndarray, faces: np.ndarray) -> float:
    """Generalised winding number (van Oosterom-Strackee solid angles / 4 pi): ~1 inside, ~0 outside."""
    a, b, c = (np.asarray(vertices, float)[np.asarray(faces)[:, k]] - point for k in range(3))
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    num = np.einsum("ij,ij->i", a, np.cross(b, c))
    den = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", a, c) * lb
           + np.einsum("ij,ij->i", b, c) * la)
    return float(np.sum(2.0 * np.arctan2(num, den)) / (4.0 * np.pi))
