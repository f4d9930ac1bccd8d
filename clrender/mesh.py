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
