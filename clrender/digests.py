"""Content digests of a scene's meshes: what the renderer's prepared-mesh cache is keyed by.

A digest is the SHA-1 of an array's dtype, shape and bytes, so a mesh changed in place
(``vertices *= 0.5``), given new arrays or fewer faces gets a new one.  SHA-1 hashes about
1.7 GB/s here: 2.2 ms a frame for a 100k-triangle mesh (3.6 MB), the largest host cost of a
camera move.  :class:`DigestCache` keeps a copy of each array it hashed and, for the same
array object seen again, compares its bytes with the copy (about 20 GB/s as 64-bit words,
0.2 ms there): equal bytes, dtype and shape have the digest they had, so the answer is
exact, never a guess from identity.
"""
from __future__ import annotations

import hashlib
from collections import OrderedDict

import numpy as np

MAX_COPY_BYTES = 1 << 30  # copies kept per cache; an array larger than this is hashed every time
MAX_ENTRIES = 64


def array_digest(a) -> bytes:
    """SHA-1 of (dtype, shape, bytes) of ``a`` as a C-contiguous array."""
    a = np.ascontiguousarray(a)
    h = hashlib.sha1(f"{a.dtype.str}{a.shape}".encode())
    h.update(memoryview(a).cast("B") if a.size else b"")
    return h.digest()


def _words(a: np.ndarray) -> np.ndarray:
    """A C-contiguous array's bytes as a flat array, 64-bit words where they divide evenly."""
    flat = a.reshape(-1).view(np.uint8)
    return flat.view(np.uint64) if flat.size % 8 == 0 else flat


def same_bytes(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two C-contiguous arrays have the same dtype, shape and bytes (bit for bit: a NaN
    equals the same NaN, -0.0 differs from 0.0)."""
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(_words(a), _words(b))


class DigestCache:
    """:func:`array_digest` with memory: per array object (its id), a copy of the bytes it had and
    their digest.  An id Python reuses for another array only costs a comparison that fails.
    Not thread safe by itself: the renderer calls it under its device lock."""

    def __init__(self, max_bytes: int = MAX_COPY_BYTES, max_entries: int = MAX_ENTRIES):
        self.max_bytes, self.max_entries = int(max_bytes), int(max_entries)
        self._entries: OrderedDict = OrderedDict()  # id -> (copy, digest)
        self._bytes = 0
        self.hashed = 0  # arrays hashed (tests: a camera move hashes none)

    def digest(self, a) -> bytes:
        if not isinstance(a, np.ndarray):
            return array_digest(a)
        c = np.ascontiguousarray(a)
        hit = self._entries.get(id(a))
        if hit is not None and same_bytes(c, hit[0]):
            self._entries.move_to_end(id(a))
            return hit[1]
        self.hashed += 1
        d = array_digest(c)
        self._drop(id(a))
        if c.nbytes <= self.max_bytes:
            self._entries[id(a)] = (c.copy(), d)
            self._bytes += c.nbytes
            while self._entries and (self._bytes > self.max_bytes or len(self._entries) > self.max_entries):
                self._drop(next(iter(self._entries)))
        return d

    def _drop(self, key) -> None:
        old = self._entries.pop(key, None)
        if old is not None:
            self._bytes -= old[0].nbytes


def mesh_fingerprint(mesh, digest=array_digest) -> bytes:
    """A digest of what a prepared mesh is made of: vertices, faces and normals (bytes, dtype, shape)."""
    h = hashlib.sha1()
    for a in (mesh.vertices, mesh.faces, mesh.normals):
        h.update(digest(a))
    return h.digest()


def object_fingerprint(obj, digest=array_digest) -> bytes:
    """What an object contributes to its prepared mesh: the mesh, its colour data, its culling."""
    h = hashlib.sha1(mesh_fingerprint(obj.mesh, digest))
    colors = getattr(obj, "colors", None)
    if colors is not None:
        h.update(str(colors.kind).encode())
        for a in (colors.values, colors.table):
            h.update(b"-" if a is None else digest(a if isinstance(a, np.ndarray) else np.asarray(a, np.float64)))
    h.update(str(getattr(obj.material, "culling", "none")).encode())
    return h.digest()
