"""Reading mesh files and cleaning every mesh before it is rendered.

:func:`load_mesh` reads OBJ, PLY, STL, OFF and glTF/GLB through trimesh,
*without* trimesh's merging and processing, so the vertices keep the file's
order and the file's vertex normals are the vertex normals.  Only normals the
file lacks (or gives as zero or non-finite) are computed, angle-weighted
(:func:`angle_weighted_normals`).

:func:`clean_mesh` is the last step for every mesh, generated or loaded: it
rejects what cannot be rendered (no faces, non-finite vertices, face indices
out of range), drops zero-area triangles, repairs normals and counts what it
did in ``mesh.info``.  It never reorders vertices, so ``uv`` and ``surface``
stay aligned.

Every error is a :class:`clrender.errors.MeshError` whose one-line message
names the file (or mesh) and the element at fault.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

from clrender.errors import MeshError
from clrender.mesh import Mesh

FORMATS = {".obj": "obj", ".ply": "ply", ".stl": "stl", ".off": "off",
           ".gltf": "gltf", ".glb": "glb", ".vtk": "vtk", ".vtp": "vtp", ".vtu": "vtu", ".vtm": "vtm"}
VTK_FORMATS = ("vtk", "vtp", "vtu", "vtm")
AREA_TOLERANCE = 1e-14   # a triangle is zero-area below this times the bbox diagonal squared
NORMAL_TOLERANCE = 1e-12  # a normal shorter than this has no direction


# --------------------------------------------------------------------------
# Normals
# --------------------------------------------------------------------------

def _unit_rows(x: np.ndarray) -> np.ndarray:
    """Rows divided by their length; rows of length 0 stay 0."""
    length = np.linalg.norm(x, axis=-1, keepdims=True)
    return np.divide(x, length, out=np.zeros_like(x), where=length > 0)


def _corner_angles(corners: np.ndarray) -> np.ndarray:
    """(m, 3) interior angles of triangles given as (m, 3, 3) corner positions."""
    to_next = np.roll(corners, -1, axis=1) - corners
    to_prev = np.roll(corners, 1, axis=1) - corners
    # atan2(|a x b|, a . b) stays accurate for angles near 0 and pi, unlike acos
    sine = np.linalg.norm(np.cross(to_next, to_prev), axis=-1)
    cosine = np.einsum("mkc,mkc->mk", to_next, to_prev)
    return np.arctan2(sine, cosine)


def _position_groups(vertices: np.ndarray) -> np.ndarray:
    """Index of each vertex's group of bit-identical positions."""
    # + 0.0 turns -0.0 into 0.0 so both land in one group
    _, group = np.unique(vertices + 0.0, axis=0, return_inverse=True)
    return group.reshape(-1)


def angle_weighted_normals(vertices: np.ndarray, faces: np.ndarray,
                           weld: bool = False) -> np.ndarray:
    """Vertex normals as the angle-weighted sum of the incident faces' unit normals.

    Thürmer and Wüthrich's weighting: each face contributes its unit normal
    times its interior angle at the vertex, so the result does not depend on
    how a surface region happens to be triangulated.

    Parameters
    ----------
    vertices : (n, 3) float
    faces : (m, 3) int
        Counter-clockwise seen from the side the normals should point to.
    weld : bool, default False
        Sum over all faces touching a vertex's *position* (bit-identical
        coordinates), not only its index: seam duplicates and the corner-per-face
        vertices of STL files then get one smooth normal.

    Returns
    -------
    (n, 3) float64
        Unit normals; vertices without a face of non-zero area get (0, 0, 0).

    Examples
    --------
    >>> v = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    >>> angle_weighted_normals(v, [[0, 1, 2]])[0].tolist()
    [0.0, 0.0, 1.0]
    """
    vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    corners = vertices[faces]
    edge1, edge2 = corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]
    face_normal = _unit_rows(np.cross(edge1, edge2))
    weighted = _corner_angles(corners)[:, :, None] * face_normal[:, None, :]  # (m, 3, 3)

    group = _position_groups(vertices) if weld else np.arange(len(vertices))
    target = group[faces].ravel()
    n_groups = int(group.max()) + 1 if len(group) else 0
    summed = np.stack([np.bincount(target, weights=weighted[:, :, c].ravel(), minlength=n_groups)
                       for c in range(3)], axis=-1)
    return _unit_rows(summed[group])


def _repair_normals(vertices: np.ndarray, faces: np.ndarray, normals):
    """Normalise ``normals``; recompute the missing, zero or non-finite ones (angle-weighted).

    Returns the new normals and how many were computed.  Vertices that no
    face of non-zero area touches get +z: they are never rendered, but every
    normal stays a unit vector.
    """
    n = len(vertices)
    if normals is None:
        normals = np.zeros((n, 3))
    normals = np.array(normals, dtype=np.float64)
    length = np.linalg.norm(normals, axis=-1)
    bad = ~np.isfinite(normals).all(axis=-1) | ~(length > NORMAL_TOLERANCE)
    # normals unit to rounding stay bit-exact (a generator's exact normals are references)
    rescale = ~bad & (np.abs(length - 1.0) > 4e-16)
    normals[rescale] /= length[rescale, None]
    if bad.any():
        computed = angle_weighted_normals(vertices, faces, weld=True)[bad]
        computed[~(np.linalg.norm(computed, axis=-1) > 0)] = (0.0, 0.0, 1.0)
        normals[bad] = computed
    return normals, int(bad.sum())


# --------------------------------------------------------------------------
# Validation shared by load_mesh and clean_mesh
# --------------------------------------------------------------------------

def _checked_vertices(vertices, label: str) -> np.ndarray:
    vertices = np.asarray(vertices)
    if vertices.ndim != 2 or vertices.shape[1] != 3:
        raise MeshError(f"{label}: vertices must have shape (n, 3), got {vertices.shape}")
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    if len(vertices) == 0:
        raise MeshError(f"{label}: the mesh has no vertices")
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1))
    if len(bad):
        x, y, z = vertices[bad[0]]
        raise MeshError(f"{label}: vertex {bad[0]} has a non-finite coordinate ({x}, {y}, {z})"
                        + (f" ({len(bad)} such vertices)" if len(bad) > 1 else ""))
    return vertices


def _checked_faces(faces, n_vertices: int, label: str) -> np.ndarray:
    faces = np.asarray(faces)
    if faces.size == 0:
        raise MeshError(f"{label}: the mesh has no faces")
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise MeshError(f"{label}: faces must have shape (m, 3), got {faces.shape}")
    if not np.issubdtype(faces.dtype, np.integer):
        raise MeshError(f"{label}: face indices must be integers, got {faces.dtype}")
    bad = np.flatnonzero(((faces < 0) | (faces >= n_vertices)).any(axis=1))
    if len(bad):
        k = bad[0]
        index = faces[k][(faces[k] < 0) | (faces[k] >= n_vertices)][0]
        raise MeshError(f"{label}: face {k} uses vertex index {index}, out of range "
                        f"for {n_vertices} vertices")
    return faces.astype(np.int32)


def _zero_area(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Mask of triangles with repeated indices or area <= AREA_TOLERANCE * bbox diagonal^2."""
    used = vertices[faces]
    diagonal2 = float(np.sum((used.reshape(-1, 3).max(0) - used.reshape(-1, 3).min(0)) ** 2))
    edge1, edge2 = used[:, 1] - used[:, 0], used[:, 2] - used[:, 0]
    area = 0.5 * np.linalg.norm(np.cross(edge1, edge2), axis=-1)
    repeated = ((faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2])
                | (faces[:, 2] == faces[:, 0]))
    return repeated | (area <= AREA_TOLERANCE * diagonal2)


def kept_faces(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Indices of the faces :func:`clean_mesh` keeps (it drops only zero-area ones, in order), so
    that per-face data of a file can follow its faces."""
    return np.flatnonzero(~_zero_area(np.asarray(vertices, np.float64), np.asarray(faces, np.int64)))


def clean_mesh(mesh: Mesh, where: str = "") -> Mesh:
    """Make a mesh safe to render; done to every mesh before rendering.

    Rejects a mesh without vertices or faces, with a non-finite vertex or a
    face index out of range; drops zero-area triangles (repeated indices, or
    area <= 1e-14 times the squared diagonal of the used vertices' bounding
    box); recomputes zero-length and non-finite normals (angle-weighted) and
    normalises the rest.  Vertices are never moved or reordered, so ``uv``
    and ``surface`` stay valid.

    Parameters
    ----------
    mesh : Mesh
    where : str, default ""
        Names the mesh in messages (the scene file and object); ``mesh.name`` if empty.

    Returns
    -------
    Mesh
        A new mesh; ``info['dropped_faces']`` and ``info['normals_computed']``
        are increased by what this call did (they count from the file or generator on).

    Raises
    ------
    MeshError
        One line naming the mesh and the vertex or face at fault.

    Examples
    --------
    >>> from clrender.meshes import plane
    >>> m = plane()
    >>> m.faces = np.vstack([m.faces, [[0, 0, 1]]])
    >>> clean_mesh(m).info['dropped_faces']
    1
    """
    label = where or mesh.name
    vertices = _checked_vertices(mesh.vertices, label)
    faces = _checked_faces(mesh.faces, len(vertices), label)
    normals = mesh.normals
    if normals is not None and np.size(normals) and np.shape(normals) != vertices.shape:
        raise MeshError(f"{label}: normals have shape {np.shape(normals)}, "
                        f"expected {vertices.shape} (one per vertex)")
    if mesh.uv is not None and len(mesh.uv) != len(vertices):
        raise MeshError(f"{label}: uv has {len(mesh.uv)} rows for {len(vertices)} vertices")

    zero = _zero_area(vertices, faces)
    if zero.all():
        raise MeshError(f"{label}: all {len(faces)} faces have zero area")
    faces = faces[~zero]
    normals, computed = _repair_normals(vertices, faces, normals if np.size(normals) else None)
    info = dict(mesh.info)
    info["dropped_faces"] = info.get("dropped_faces", 0) + int(zero.sum())
    info["normals_computed"] = info.get("normals_computed", 0) + computed
    return replace(mesh, vertices=vertices, faces=np.ascontiguousarray(faces),
                   normals=normals, info=info)


# --------------------------------------------------------------------------
# Reading files
# --------------------------------------------------------------------------

def _file_normals(geometry) -> np.ndarray | None:
    """The vertex normals the file gave, or None.

    trimesh computes ``vertex_normals`` lazily on access, so the property
    cannot tell loaded normals from computed ones; the loaders store file
    normals in the geometry's cache, which is checked (not accessed) here.
    """
    cache = getattr(geometry, "_cache", None)
    try:
        if cache is None or "vertex_normals" not in cache:
            return None
        normals = np.asarray(cache["vertex_normals"], dtype=np.float64)
    except Exception:  # a trimesh without this cache: treat normals as absent
        return None
    return normals if normals.shape == np.shape(geometry.vertices) else None


def _transformed(vertices, faces, normals, matrix):
    """Apply a scene node's 4x4 transform; normals by the inverse transpose."""
    matrix = np.asarray(matrix, dtype=np.float64)
    if np.array_equal(matrix, np.eye(4)):  # keep the file's values bit-exact
        return vertices, faces, normals
    linear = matrix[:3, :3]
    vertices = vertices @ linear.T + matrix[:3, 3]
    if normals is not None:
        normals = normals @ np.linalg.inv(linear)
    if np.linalg.det(linear) < 0:  # a mirror turns counter-clockwise into clockwise
        faces = faces[:, ::-1]
    return vertices, faces, normals


def _outer_surface(ds):
    """VTK's dataset surface filter (the algorithm named: newer PyVista warns of a changing default)."""
    try:
        return ds.extract_surface(algorithm="dataset_surface")
    except TypeError:  # a PyVista without the keyword: the same filter is its only one
        return ds.extract_surface()


def read_vtk_surface(path: Path):
    """A VTK-format file through pyvista.read as the triangulated pyvista.PolyData clrender renders:
    blocks combined, the outer surface extracted, point and cell data kept (clrender.datacolors
    maps them)."""
    import pyvista as pv

    ds = pv.read(str(path))
    if isinstance(ds, pv.MultiBlock):
        ds = ds.combine()
    # the outer surface of a volume mesh (.vtu), as VTK's own geometry filter gives it
    return (ds if isinstance(ds, pv.PolyData) else _outer_surface(ds)).triangulate()


def _read_vtk_parts(path: Path) -> list:
    """VTK's formats through pyvista.read (:func:`read_vtk_surface`), its point normals if it has them."""
    surface = read_vtk_surface(path)
    if surface.GetNumberOfPolys() == 0:
        return []
    faces = surface.regular_faces
    normals = surface.point_data.get("Normals")
    return [(np.asarray(surface.points, np.float64), np.asarray(faces, np.int64),
             None if normals is None else np.asarray(normals, np.float64))]


_OBJ_NEGATIVE = re.compile(rb"^f[ \t][^\n]*-\d", re.M)


def obj_absolute_indices(data: bytes, label: str) -> bytes:
    """OBJ face lines with negative (relative) indices made absolute, as the OBJ rules say:
    -1 is the last vertex (texture coordinate, normal) read *so far*.  trimesh counts them from
    the end of the file, which differs where more ``v`` lines follow (issue 18)."""
    counts = {"v": 0, "vt": 0, "vn": 0}
    out = []
    for number, line in enumerate(data.split(b"\n"), 1):
        tokens = line.split()
        head = tokens[0].decode(errors="replace") if tokens else ""
        if head in counts:
            counts[head] += 1
        elif head == "f" and b"-" in line:
            fixed = [b"f"]
            for token in tokens[1:]:
                parts = token.split(b"/")
                for j, (kind, part) in enumerate(zip(("v", "vt", "vn"), parts)):
                    if part.startswith(b"-"):
                        k = counts[kind] + 1 + int(part)
                        if k < 1:
                            raise MeshError(f"{label}: line {number}: relative index {part.decode()} reaches "
                                            f"before the first {kind} ({counts[kind]} read so far)")
                        parts[j] = str(k).encode()
                fixed.append(b"/".join(parts))
            line = b" ".join(fixed)
        out.append(line)
    return b"\n".join(out)


def _read_parts(path: Path, fmt: str, label: str = "") -> list:
    """(vertices, faces, normals or None) of every triangle mesh instance in the file."""
    if fmt in VTK_FORMATS:
        return _read_vtk_parts(path)
    parts = []
    for geometry, matrix in _trimesh_geometries(path, fmt, label):
        normals = _file_normals(geometry)
        vertices = np.asarray(geometry.vertices, dtype=np.float64)
        faces = np.asarray(geometry.faces, dtype=np.int64).reshape(-1, 3)
        parts.append(_transformed(vertices, faces, normals, matrix))
    return parts


def texture_coordinates(path, where: str = "") -> np.ndarray | None:
    """The file's texture coordinates (n, 2), one per vertex of :func:`load_mesh`'s mesh (the same
    reading, the same order), or None where the file has none (or some part lacks them): VTK's
    formats' active texture coordinates, OBJ ``vt`` and glTF ``TEXCOORD_0`` through trimesh."""
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    label = f"{where}: {path}" if where else str(path)
    if fmt in VTK_FORMATS:
        t = read_vtk_surface(path).active_texture_coordinates
        return None if t is None else np.asarray(t, np.float64).reshape(-1, 2)
    if fmt is None:
        return None
    out = []
    for geometry, _ in _trimesh_geometries(path, fmt, label):
        uv = getattr(getattr(geometry, "visual", None), "uv", None)
        if uv is None or len(uv) != len(geometry.vertices):
            return None
        out.append(np.asarray(uv, np.float64)[:, :2])
    return np.concatenate(out) if out else None


def _trimesh_geometries(path: Path, fmt: str, label: str) -> list:
    """(geometry, node matrix) of every triangle mesh instance trimesh reads, in order."""
    import io

    import trimesh

    options = {"process": False}
    source = str(path)
    if fmt == "obj":
        options["skip_materials"] = True  # a missing .mtl must not stop the geometry
        data = path.read_bytes()
        if _OBJ_NEGATIVE.search(data):
            source = io.BytesIO(obj_absolute_indices(data, label or str(path)))
    # a file's huge or malformed numbers overflow in trimesh's casts: the values are checked
    # afterwards (finite, in range) with a message naming the file, so its warnings are noise
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        scene = trimesh.load_scene(source, file_type=fmt, **options)
    out = []
    for node in scene.graph.nodes_geometry:
        matrix, name = scene.graph[node]
        geometry = scene.geometry[name]
        if hasattr(geometry, "faces"):  # point clouds and paths have no triangles
            out.append((geometry, matrix))
    return out


def _concatenate(parts: list):
    """One vertex list for all parts, in order; normals None where a part had none."""
    offsets = np.cumsum([0] + [len(v) for v, _, _ in parts])
    vertices = np.concatenate([v for v, _, _ in parts])
    faces = np.concatenate([f + o for (_, f, _), o in zip(parts, offsets)])
    normals = np.concatenate([np.full((len(v), 3), np.nan) if n is None else n
                              for v, _, n in parts])
    return vertices, faces, normals


_OBJ_ZERO_INDEX = re.compile(rb"^f(?:[ \t]+\S+)*?[ \t]+-?0+(?=[/ \t\r]|$)", re.M)
"""A face line with a vertex index of 0 (or -0)."""


def _obj_bad_face(text: str) -> str | None:
    """The first OBJ face line that uses a vertex the file does not have."""
    n_total = sum(1 for line in text.splitlines() if line.split()[:1] == ["v"])
    n_seen, face = 0, 0
    for number, line in enumerate(text.splitlines(), 1):
        tokens = line.split()
        if tokens[:1] == ["v"]:
            n_seen += 1
        elif tokens[:1] == ["f"]:
            for token in tokens[1:]:
                k = int(token.split("/")[0])
                index = n_seen + k if k < 0 else k - 1  # negative indices count back
                if not 0 <= index < n_total:
                    return (f"face {face} (line {number}) uses vertex {k}, out of range "
                            f"for {n_total} vertices")
            face += 1
    return None


def _off_bad_face(text: str) -> str | None:
    """The first OFF face that uses a vertex the file does not have."""
    rows = [(number, line.split("#")[0].split())
            for number, line in enumerate(text.splitlines(), 1)]
    rows = [(number, tokens) for number, tokens in rows if tokens]
    header = rows[0][1]
    counts, body = (header[1:], rows[1:]) if len(header) > 1 else (rows[1][1], rows[2:])
    n_vertices, n_faces = int(counts[0]), int(counts[1])
    for face, (number, tokens) in enumerate(body[n_vertices:n_vertices + n_faces]):
        for token in tokens[1:1 + int(tokens[0])]:
            if not 0 <= int(token) < n_vertices:
                return (f"face {face} (line {number}) uses vertex {token}, out of range "
                        f"for {n_vertices} vertices")
    return None


def _declared_counts(path: Path, fmt: str) -> tuple[int, int] | None:
    """(vertices, faces) a PLY or OFF header declares, or None where unknown."""
    try:
        if fmt == "ply":
            with open(path, "rb") as stream:
                header = stream.read(65536).split(b"end_header")[0].decode("ascii", "replace")
            counts = {t[1]: int(t[2]) for t in (line.split() for line in header.splitlines())
                      if len(t) == 3 and t[0] == "element"}
            return counts.get("vertex", 0), counts.get("face", 0)
        if fmt == "off":
            with open(path, errors="replace") as stream:
                rows = [line.split("#")[0].split() for _, line in zip(range(3), stream)]
            rows = [r for r in rows if r]
            counts = rows[0][1:] if len(rows[0]) > 1 else rows[1]
            return int(counts[0]), int(counts[1])
    except Exception:  # an unreadable header was reported by trimesh already
        return None
    return None


def _check_complete(path: Path, fmt: str, label: str, n_vertices: int, n_triangles: int) -> None:
    """Raise if the file holds fewer vertices or faces than its header declares.

    trimesh reads a cut-off ASCII PLY or OFF without complaint, returning the
    faces before the cut.  Polygons become several triangles, so only fewer
    triangles than declared faces proves a loss.
    """
    declared = _declared_counts(path, fmt)
    if declared is None:
        return
    if n_vertices < declared[0] or n_triangles < declared[1]:
        raise MeshError(f"{label}: truncated {fmt.upper()} file: the header declares "
                        f"{declared[0]} vertices and {declared[1]} faces, the file holds "
                        f"{n_vertices} vertices and {n_triangles} triangles")


def _read_error(path: Path, fmt: str, label: str, err: Exception) -> MeshError:
    """A one-line MeshError for an exception raised while trimesh read the file."""
    if fmt in ("obj", "off"):
        # trimesh stops at a bad face index without saying which face: find it
        try:
            text = path.read_text(errors="replace")
            found = _obj_bad_face(text) if fmt == "obj" else _off_bad_face(text)
        except Exception:
            found = None
        if found:
            return MeshError(f"{label}: {found}")
    detail = (str(err).strip().splitlines() or [""])[0][:160]
    detail = f"{type(err).__name__}: {detail}" if detail else type(err).__name__
    return MeshError(f"{label}: cannot read this {fmt.upper()} file (unreadable, truncated "
                     f"or not {fmt.upper()}; {detail})")


def path_problem(path) -> str | None:
    """Why ``path`` cannot be read as a file, in words (None: it can be opened).  Every OS error
    (a symlink loop, a name too long, a NUL byte) and a folder, FIFO or device become one reason."""
    import os
    import stat

    text = str(path)
    if "\0" in text:
        return "the path contains a NUL byte"
    try:
        st = os.stat(text)
    except FileNotFoundError:
        return "mesh file not found"
    except OSError as err:
        return f"cannot read: {err.strerror or err}"
    if stat.S_ISDIR(st.st_mode):
        return "is a folder, not a mesh file"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file (a FIFO, socket or device)"
    if not os.access(text, os.R_OK):
        return "cannot read: permission denied"
    return None


def load_mesh(path, where: str = "") -> Mesh:
    """Read a triangle mesh file (OBJ, PLY, STL, OFF, glTF, GLB) as it is.

    The vertices keep the file's order (trimesh's OBJ reader drops vertices no
    face uses and splits a vertex that faces pair with different normals; STL
    has one vertex per face corner).  glTF scenes are concatenated with their
    node transforms applied.  Vertex normals the file gives are used as they
    are, only normalised; the missing, zero-length or non-finite ones are
    computed angle-weighted over all faces sharing the vertex's position.
    Zero-area faces are kept: :func:`clean_mesh` drops them.

    Parameters
    ----------
    path : str or Path
    where : str, default ""
        Prefix for messages (the scene file and object).

    Returns
    -------
    Mesh
        ``name`` the file name; ``info`` holds ``source``, ``format`` and
        ``normals_computed`` (how many vertex normals the file did not give).

    Raises
    ------
    MeshError
        File missing, unsupported, unreadable or truncated; no faces; a
        non-finite vertex (its index) or a face index out of range (the face).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "tri.obj")
    >>> _ = open(p, "w").write("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n")
    >>> m = load_mesh(p)
    >>> m.normals[0].tolist(), m.info["normals_computed"]
    ([0.0, 0.0, 1.0], 3)
    """
    path = Path(path)
    label = f"{where}: {path}" if where else str(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise MeshError(f"{label}: unsupported mesh format {path.suffix!r} "
                        f"(supported: {', '.join(FORMATS)})")
    problem = path_problem(path)
    if problem:
        raise MeshError(f"{label}: {problem}")
    if fmt == "obj" and _OBJ_ZERO_INDEX.search(path.read_bytes()):
        # OBJ counts from 1; trimesh reads a 0 as -1, the last vertex, without a word
        try:
            found = _obj_bad_face(path.read_text(errors="replace"))
        except ValueError:  # another malformed token: the generic message below
            found = None
        raise MeshError(f"{label}: {found or 'a face uses vertex 0'} (OBJ vertex indices start at 1)")
    try:
        parts = _read_parts(path, fmt, label)
    except MeshError:
        raise
    except Exception as err:  # trimesh raises anything from ValueError to struct.error
        raise _read_error(path, fmt, label, err) from None
    _check_complete(path, fmt, label, sum(len(v) for v, _, _ in parts),
                    sum(len(f) for _, f, _ in parts))
    if not parts or sum(len(f) for _, f, _ in parts) == 0:
        raise MeshError(f"{label}: no triangles in the file (empty, only points, "
                        f"or not a valid {fmt.upper()} file)")

    vertices, faces, normals = _concatenate(parts)
    vertices = _checked_vertices(vertices, label)
    faces = _checked_faces(faces, len(vertices), label)
    normals, computed = _repair_normals(vertices, faces, normals)
    return Mesh(vertices=vertices, faces=faces, normals=normals, name=path.name,
                info={"source": str(path), "format": fmt, "normals_computed": computed})
