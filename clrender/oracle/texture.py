"""Texture sampling in float64 (the oracle of kernels/texture.h), written from OpenGL's rules.

OpenGL 4.6 section 8.14: a texture coordinate u on an axis of n texels is the texel space
coordinate s = u n.  GL_NEAREST takes texel floor(s); GL_LINEAR the two texels floor(s - 1/2)
and the next, weighted by the fraction of s - 1/2.  The wrap mode maps each texel index i:
GL_REPEAT to i mod n, GL_CLAMP_TO_EDGE (u clamped to [1/2n, 1 - 1/2n]) to the nearest
index in [0, n - 1].  VTK uploads its image with row 0 at t = 0 (vtkOpenGLTexture), so the
image's row j is at v in [j / rows, (j + 1) / rows).

GL wraps the integer index; the fraction of s - 1/2 is taken from u - floor(u) for repeat,
which is the same number for exact arithmetic and keeps the fraction of a huge u exact in
floating point (kernels/texture.h does the same, so the two agree to rounding for any u).
"""
from __future__ import annotations

import numpy as np


def _coordinate(u: np.ndarray, n: int, repeat: bool) -> np.ndarray:
    """u reduced as the wrap mode reduces it: its fraction (repeat) or clamped to [0, 1]."""
    return np.mod(u, 1.0) if repeat else np.clip(u, 0.0, 1.0)


def _wrap(i: np.ndarray, n: int, repeat: bool) -> np.ndarray:
    return np.mod(i, n) if repeat else np.clip(i, 0, n - 1)


def sample_texture(image, u, v, repeat: bool, interpolate: bool) -> np.ndarray:
    """The RGB of ``image`` (rows, width, 3), row 0 at v = 0, at texture coordinates (u, v).

    Parameters
    ----------
    image : array_like (rows, width, 3)
    u, v : array_like (...)
    repeat : bool
        GL_REPEAT; else GL_CLAMP_TO_EDGE.
    interpolate : bool
        GL_LINEAR (bilinear); else GL_NEAREST.

    Returns
    -------
    np.ndarray (..., 3) float64
    """
    img = np.asarray(image, np.float64)
    rows, width = img.shape[:2]
    u = _coordinate(np.asarray(u, np.float64), width, repeat) * width
    v = _coordinate(np.asarray(v, np.float64), rows, repeat) * rows
    if not interpolate:
        col = _wrap(np.floor(u).astype(np.int64), width, repeat)
        row = _wrap(np.floor(v).astype(np.int64), rows, repeat)
        return img[row, col]
    su, sv = u - 0.5, v - 0.5
    i0, j0 = np.floor(su), np.floor(sv)
    a, b = (su - i0)[..., None], (sv - j0)[..., None]
    i0, j0 = i0.astype(np.int64), j0.astype(np.int64)
    out = np.zeros(np.shape(u) + (3,))
    for di, wi in ((0, 1.0 - a), (1, a)):
        for dj, wj in ((0, 1.0 - b), (1, b)):
            out += wi * wj * img[_wrap(j0 + dj, rows, repeat), _wrap(i0 + di, width, repeat)]
    return out
