"""Accuracy references for the benchmark: what a pixel *should* show.

Two references, both box-filtered over the pixel with 16 x 16 stratified
samples (every sample its own visibility against the whole mesh):

* **model reference**: the mesh as the user gave it, with the same normal
  model (linear or quadratic, eq. (2)) as the method it is compared with.
  It is the renderer's own supersample mode at 256 samples in float64 where
  the device has it: the error of a method against it is what the method's
  sampling (aliasing, footprint approximations, subdivision) costs.
* **surface reference** (meshes from a generator with an analytic surface):
  each sample's normal is the exact surface normal at the parametric
  coordinates interpolated across the triangle it hits, so the normal
  interpolation error of linear versus quadratic counts too.  It is a
  float64 numpy evaluation on top of the raster pass's per-sample
  visibility: the visibility is the same as the model reference's (one
  rasterizer, no second geometry code), and the shading is an independent
  float64 implementation (``clrender.oracle.shade``) that needs no new
  kernel path, keeps the analytic surfaces in Python where they are defined,
  and doubles as a cross-check of the kernels (the same pass with mesh
  normals must reproduce the model reference; tests/test_references.py).

The same pass finds the pixels on silhouettes (partial coverage, or two
samples of one pixel on triangles that share no vertex: an occluding edge),
which the metrics report apart.

References are expensive, so they are cached on disk (default
``~/.cache/clrender/refs``, or ``$CLRENDER_CACHE``), keyed by a hash of the
scene (``scene_to_dict`` plus every mesh's arrays), the settings, the device
and the kernel sources.
"""
from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import asdict, dataclass, field, is_dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from clrender.options import ShadingOptions, normal_model
from clrender.scene import Scene, world_lights
from clrender.errors import SceneError
from clrender.scenefile import scene_to_dict
from clrender.programs import kernel_dir
from clrender.camera import camera_frame, ray_camera
from clrender.patterns import sample_offsets
from clrender import oracle as ref

REFERENCE_SAMPLES = 256
"""Samples per pixel of every reference: a 16 x 16 stratified grid."""

REFERENCE_VERSION = 1
"""Part of every cache key: bump when the way references are computed changes."""

CHUNK_ENTRIES = 4 * 1024 * 1024
"""Per-sample visibility entries brought to the host at once (bounds memory)."""

NORMAL_MODELS = ("linear", "quadratic")


# --------------------------------------------------------------------------
# the disk cache
# --------------------------------------------------------------------------
def default_cache_dir() -> Path:
    """``$CLRENDER_CACHE``, else ``$XDG_CACHE_HOME/clrender/refs``, else ``~/.cache/clrender/refs``."""
    if os.environ.get("CLRENDER_CACHE"):
        return Path(os.environ["CLRENDER_CACHE"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "clrender" / "refs"


def _plain(value):
    """Dataclasses and numpy values as JSON-able plain data (a fallback for scenes without a spec)."""
    if is_dataclass(value):
        return _plain(asdict(value))
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value if isinstance(value, (int, float, str, bool, type(None))) else repr(value)


def _scene_document(scene: Scene) -> dict:
    """What the image depends on, as plain data: the scene file's document where there is one."""

    try:
        doc = scene_to_dict(scene)
    except SceneError:  # a scene built in Python: meshes without a spec
        doc = {"render": _plain(scene.render), "camera": _plain(scene.camera), "ambient": scene.ambient,
               "light": _plain(scene.lights),
               "object": [{"name": o.name, "material": _plain(o.material)} for o in scene.objects]}
    doc.pop("shading", None)  # the reference's own settings are keyed separately
    for obj in doc.get("object", []):
        obj.pop("path", None)
    return doc


def _mesh_digest(h, mesh) -> None:
    for name in ("vertices", "faces", "normals", "uv"):
        a = getattr(mesh, name, None)
        if a is not None:
            a = np.ascontiguousarray(a)
            h.update(f"{name}{a.dtype}{a.shape}".encode())
            h.update(a.tobytes())
    h.update(repr(getattr(mesh, "surface", None)).encode())


def _colors_digest(h, colors) -> None:
    """Colour data (a texture's image and coordinates): the files named in the document may change."""
    if colors is None:
        return
    h.update(f"{colors.kind}{getattr(colors, 'repeat', '')}{getattr(colors, 'interpolate', '')}".encode())
    for a in (colors.values, colors.table):
        if a is not None:
            h.update(np.ascontiguousarray(a, np.float64).tobytes())


def _kernel_digest() -> str:
    """The kernel sources: a change to them (a fix) must not reuse an old reference."""

    h = hashlib.sha256()
    folder = Path(kernel_dir())
    for p in sorted(folder.glob("*.cl")) + sorted(folder.glob("*.h")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def reference_key(scene: Scene, settings: dict) -> str:
    """Hex digest of the scene (document and mesh arrays) and the reference's settings."""
    h = hashlib.sha256()
    h.update(json.dumps(_scene_document(scene), sort_keys=True, default=repr).encode())
    for obj in scene.objects:
        _mesh_digest(h, obj.mesh)
        _colors_digest(h, getattr(obj, "colors", None))
    h.update(json.dumps(settings, sort_keys=True, default=repr).encode())
    h.update(str(REFERENCE_VERSION).encode())
    h.update(_kernel_digest().encode())
    return h.hexdigest()[:32]


class ReferenceCache:
    """A folder of ``KEY.npz`` files; ``folder=None`` disables caching.

    Parameters
    ----------
    folder : path or None, default: :func:`default_cache_dir`
        Where references live.  None: compute every time, store nothing.

    Examples
    --------
    >>> cache = ReferenceCache("/tmp/refs")
    >>> cache.load("0" * 32) is None
    True
    """

    def __init__(self, folder=...):
        if folder is ...:
            folder = default_cache_dir()
        self.folder = Path(folder).expanduser() if folder is not None else None
        self.hits = 0
        self.misses = 0

    def path(self, key: str) -> Optional[Path]:
        return None if self.folder is None else self.folder / f"{key}.npz"

    def load(self, key: str) -> Optional[dict]:
        """The stored arrays (and ``meta`` dict), or None."""
        p = self.path(key)
        if p is None or not p.is_file():
            self.misses += 1
            return None
        try:
            with np.load(p, allow_pickle=False) as data:
                out = {k: data[k] for k in data.files}
        except (OSError, ValueError, EOFError):  # a damaged entry is recomputed, not trusted
            self.misses += 1
            return None
        out["meta"] = json.loads(str(out.pop("meta_json", "{}")))
        self.hits += 1
        return out

    def store(self, key: str, arrays: dict, meta: dict) -> None:
        """Write atomically (temporary name, then rename): never a half-written entry."""
        p = self.path(key)
        if p is None:
            return
        p.parent.mkdir(parents=True, exist_ok=True)
        tmp = p.with_name(f".{p.stem}.{os.getpid()}.part.npz")
        try:
            np.savez_compressed(tmp, meta_json=np.array(json.dumps(meta)), **arrays)
            os.replace(tmp, p)
        finally:
            if tmp.exists():
                tmp.unlink()


# --------------------------------------------------------------------------
# the references
# --------------------------------------------------------------------------
@dataclass
class References:
    """One scene's references and pixel classes, all (H, W[, 3]) float64 / bool, row 0 at the top.

    model : normal model ("linear", "quadratic") -> the model reference
    surface : the surface reference, or None where some object has no analytic surface
    coverage : fraction of each pixel's samples that see a surface
    silhouette : pixels on (or next to) a silhouette, reported apart by the metrics
    """

    model: dict
    surface: Optional[np.ndarray]
    coverage: np.ndarray
    silhouette: np.ndarray
    samples: int
    precision: str
    info: dict = field(default_factory=dict)

    def for_options(self, opts: ShadingOptions) -> np.ndarray:
        """The model reference of a method's normal model (see :func:`normal_model`)."""
        return self.model[normal_model(opts)]


def reference_precision(renderer) -> str:
    """float64 where the device has it."""
    return "float64" if "cl_khr_fp64" in renderer.device.extensions else "float32"


def _base_options(scene: Scene, normals: str, precision: str) -> ShadingOptions:
    return ShadingOptions(mode="supersample", samples=REFERENCE_SAMPLES, pattern="stratified", normals=normals,
                          specular=scene.shading.specular, precision=precision)


def model_reference(renderer, scene: Scene, normals: str = "quadratic", cache: Optional[ReferenceCache] = None):
    """The model reference: supersample at 256 stratified samples, float64 where available.

    Parameters
    ----------
    renderer : clrender.render.Renderer
    scene : Scene
    normals : {"linear", "quadratic"}
    cache : ReferenceCache, optional

    Returns
    -------
    (ndarray (H, W, 3) float64, dict)
        The image and info (``cached``, ``ms``, ``key``).
    """
    precision = reference_precision(renderer)
    opts = _base_options(scene, normals, precision)
    settings = {"kind": "model", "normals": normals, "samples": REFERENCE_SAMPLES, "specular": opts.specular,
                "precision": precision, "device": renderer.device_label}
    key = reference_key(scene, settings)
    hit = cache.load(key) if cache else None
    if hit is not None:
        return hit["rgb"], {"cached": True, "ms": hit["meta"].get("ms"), "key": key}
    t0 = time.perf_counter()
    res = renderer.render(scene, mode="supersample", samples=REFERENCE_SAMPLES, pattern="stratified",
                          normals=normals, precision=precision, specular=opts.specular)
    rgb = np.asarray(res.rgb_native if res.rgb_native is not None else res.rgb, np.float64)
    ms = (time.perf_counter() - t0) * 1e3
    if cache:
        cache.store(key, {"rgb": rgb}, {**settings, "ms": ms})
    return rgb, {"cached": False, "ms": ms, "key": key}


def has_surface(scene: Scene) -> bool:
    """Every object's mesh keeps its analytic surface and parameters, and the scene uses eq. (1) as
    docs/design.md states it (the host shading of :func:`clrender.oracle.shade`; VTK's lighting model
    is the kernels' alone) with material colours only (colour data and textures: the model reference alone)."""
    return (getattr(scene, "lighting_model", "clrender") == "clrender"
            and all(getattr(o.mesh, "surface", None) is not None and getattr(o.mesh, "uv", None) is not None
                    and getattr(o, "colors", None) is None  # the host shading takes the material colour only
                    for o in scene.objects))


def sample_pass(renderer, scene: Scene, kinds=("surface",), cache: Optional[ReferenceCache] = None):
    """Per-sample visibility at 256 samples, shaded in float64 numpy, plus the pixel classes.

    Parameters
    ----------
    renderer : clrender.render.Renderer
    scene : Scene
    kinds : sequence of {"surface", "linear", "quadratic"}
        The sample normals: the analytic surface's, or the mesh's vertex normals
        interpolated linearly or by eq. (2) (these two reproduce the model
        references independently of the shading kernel).
    cache : ReferenceCache, optional

    Returns
    -------
    dict
        ``kind -> (H, W, 3)`` float64 images, ``"coverage"`` (H, W) float64,
        ``"silhouette"`` (H, W) bool, ``"info"`` dict.
    """
    kinds = tuple(kinds)
    if "surface" in kinds and not has_surface(scene):
        raise ValueError("surface reference: an object's mesh has no analytic surface, or the scene "
                         "uses VTK's lighting model")
    if kinds and getattr(scene, "lighting_model", "clrender") != "clrender":
        raise ValueError("the host shading of the sample pass implements eq. (1) only, not VTK's lighting")
    settings = {"kind": "pass", "kinds": list(kinds), "samples": REFERENCE_SAMPLES,
                "specular": scene.shading.specular, "device": renderer.device_label}
    key = reference_key(scene, settings)
    hit = cache.load(key) if cache else None
    if hit is not None:
        out = {k: hit[k] for k in kinds}
        out.update(coverage=hit["coverage"], silhouette=hit["silhouette"].astype(bool),
                   info={"cached": True, "ms": hit["meta"].get("ms"), "key": key})
        return out
    t0 = time.perf_counter()
    out = _SamplePass(renderer, scene, kinds).run()
    ms = (time.perf_counter() - t0) * 1e3
    if cache:
        cache.store(key, {**{k: out[k] for k in kinds}, "coverage": out["coverage"],
                          "silhouette": out["silhouette"]}, {**settings, "ms": ms})
    out["info"] = {"cached": False, "ms": ms, "key": key}
    return out


def compute_references(renderer, scene: Scene, normals=NORMAL_MODELS, cache: Optional[ReferenceCache] = None,
                       surface: Optional[bool] = None) -> References:
    """Every reference a benchmark of ``scene`` needs.

    Parameters
    ----------
    renderer : clrender.render.Renderer
    scene : Scene
    normals : normal models whose model reference is needed
    cache : ReferenceCache, optional
    surface : bool, optional
        Compute the surface reference (default: where the scene has analytic surfaces).

    Examples
    --------
    >>> from clrender import Scene
    >>> from clrender.render import get_renderer
    >>> scene = Scene.from_file("datasets/bench/coarse_sphere.toml").with_size(32, 32)
    >>> refs = compute_references(get_renderer(), scene, cache=ReferenceCache(None))
    >>> sorted(refs.model), refs.surface.shape
    (['linear', 'quadratic'], (32, 32, 3))
    """
    surface = has_surface(scene) if surface is None else surface
    info = {}
    model = {}
    for n in normals:
        model[n], info[f"model_{n}"] = model_reference(renderer, scene, n, cache)
    passed = sample_pass(renderer, scene, ("surface",) if surface else (), cache)
    info["pass"] = passed["info"]
    return References(model, passed.get("surface"), passed["coverage"], passed["silhouette"],
                      REFERENCE_SAMPLES, reference_precision(renderer), info)


# --------------------------------------------------------------------------
# the sample pass
# --------------------------------------------------------------------------
def _dilate(mask: np.ndarray) -> np.ndarray:
    """3 x 3 dilation: a pixel next to a silhouette pixel counts as one too."""
    padded = np.pad(mask, 1)
    out = np.zeros_like(mask)
    H, W = mask.shape
    for dy in range(3):
        for dx in range(3):
            out |= padded[dy:dy + H, dx:dx + W]
    return out


class _SamplePass:
    """Visibility chunk by chunk (rows of the 16 x 16 grid), shaded and classified on the host."""

    def __init__(self, renderer, scene: Scene, kinds):
        self.renderer, self.scene, self.kinds = renderer, scene, kinds
        self.opts = _base_options(scene, "linear", "float64")
        self.prepared = renderer.prepare(scene, self.opts)
        self.W, self.H = scene.render.width, scene.render.height
        self.raycam = ray_camera(scene, self.W, self.H)
        self.view_dir = camera_frame(scene.camera).f
        self.offsets = sample_offsets("stratified", REFERENCE_SAMPLES)
        self.k = int(round(np.sqrt(REFERENCE_SAMPLES)))
        self._triangles()

    def _triangles(self):
        """Per flattened triangle: vertices, normals, its object and its vertices' welded ids."""
        p = self.prepared
        f = p.faces
        self.A, self.B, self.C = (p.vertices[f[:, i]] for i in range(3))
        self.NA, self.NB, self.NC = (p.normals[f[:, i]] for i in range(3))
        n = np.cross(self.B - self.A, self.C - self.A)
        self.Ng = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        self.obj = p.tri_material.astype(np.int64)
        # seams duplicate vertices: weld by position so neighbours across a seam share a vertex
        _, welded = np.unique(np.round(p.vertices, 9), axis=0, return_inverse=True)
        self.welded = welded.reshape(-1)[f]
        self.vertex_base = np.cumsum([0] + [o.mesh.n_vertices for o in self.scene.objects])[:-1]

    def run(self) -> dict:
        import pyopencl as cl

        W, H, S, k = self.W, self.H, REFERENCE_SAMPLES, self.k
        rows_per_chunk = max(1, min(k, CHUNK_ENTRIES // max(W * H * k, 1)))
        sums = {kind: np.zeros((H, W, 3)) for kind in self.kinds}
        covered = np.zeros((H, W))
        edge = np.zeros((H, W), bool)
        prev_row = None
        for r0 in range(0, k, rows_per_chunk):
            r1 = min(k, r0 + rows_per_chunk)
            offs = self.offsets[r0 * k:r1 * k]
            vis_buf, _, _ = self.renderer.rasterizer.visibility(self.prepared, self.raycam, W, H, offs)
            ids = np.empty(W * H * offs.shape[0], np.int32)
            cl.enqueue_copy(self.renderer.queue, ids, vis_buf)
            ids = ids.reshape(H, W, r1 - r0, k)  # (row, col, grid row j, grid column i)
            covered += np.count_nonzero(ids >= 0, axis=(2, 3))
            edge |= self._discontinuous(ids[..., :, 1:], ids[..., :, :-1]).any(axis=(2, 3))
            edge |= self._discontinuous(ids[..., 1:, :], ids[..., :-1, :]).any(axis=(2, 3))
            if prev_row is not None:
                edge |= self._discontinuous(ids[..., 0, :], prev_row).any(axis=2)
            prev_row = ids[..., -1, :]
            for kind in self.kinds:
                sums[kind] += self._shade(kind, ids.reshape(H, W, -1), offs).sum(axis=2)
        coverage = covered / S
        silhouette = _dilate(edge | ((coverage > 0) & (coverage < 1)))
        out = {kind: sums[kind] / S for kind in self.kinds}
        out.update(coverage=coverage, silhouette=silhouette)
        return out

    def _discontinuous(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Neighbouring samples on different surfaces: one misses, or their triangles share no vertex."""
        diff = a != b
        out = diff & ((a < 0) | (b < 0))
        both = diff & (a >= 0) & (b >= 0)
        if both.any():
            wa, wb = self.welded[a[both]], self.welded[b[both]]
            share = (wa[:, :, None] == wb[:, None, :]).any(axis=(1, 2))
            out[both] = ~share
        return out

    def _shade(self, kind: str, ids: np.ndarray, offs: np.ndarray) -> np.ndarray:
        """(H, W, s, 3) float64 colours of the samples (background where nothing is hit)."""

        H, W, s = ids.shape
        out = np.empty((H, W, s, 3))
        out[...] = np.asarray(self.scene.render.background, float)
        hit = ids >= 0
        if not hit.any():
            return out
        row, col, si = np.nonzero(hit)
        tri = ids[hit].astype(np.int64)
        x = col + offs[si, 0].astype(np.float64)
        y = (H - 1 - row) + offs[si, 1].astype(np.float64)
        O, D = self.raycam.rays(x, y)
        Ng, A = self.Ng[tri], self.A[tri]
        t = np.einsum("ij,ij->i", Ng, A - O) / np.einsum("ij,ij->i", Ng, D)
        P = O + t[:, None] * D
        c = ref.signed_barycentrics(P, A, self.B[tri], self.C[tri])
        N = self._normals(kind, tri, c)
        V = np.broadcast_to(-self.view_dir, P.shape) if self.raycam.parallel else ref._normalize(self.raycam.eye - P)
        N = np.where((np.einsum("ij,ij->i", Ng, V) < 0.0)[:, None], -N, N)  # two-sided, as the kernels
        colours = np.empty_like(P)
        for k, obj in enumerate(self.scene.objects):
            sel = self.obj[tri] == k
            if not sel.any():
                continue
            m = obj.material
            colours[sel] = ref.shade(P[sel], N[sel], V[sel], m.color, m.ka, m.kd, m.ks, m.n, world_lights(self.scene),
                                     self.scene.ambient, specular=self.scene.shading.specular,
                                     view_dir=self.view_dir)
        out[hit] = colours
        return out

    def _normals(self, kind: str, tri: np.ndarray, c: np.ndarray) -> np.ndarray:
        if kind == "linear":
            return ref.linear_normal(c, self.NA[tri], self.NB[tri], self.NC[tri])
        if kind == "quadratic":
            return ref.quadratic_normal(c, self.NA[tri], self.NB[tri], self.NC[tri])
        N = np.empty((tri.shape[0], 3))
        for k, obj in enumerate(self.scene.objects):
            sel = self.obj[tri] == k
            if not sel.any():
                continue
            corners = self.prepared.faces[tri[sel]] - self.vertex_base[k]  # the object's own vertex ids
            uv = np.einsum("ij,ijk->ik", c[sel], np.asarray(obj.mesh.uv, float)[corners])
            N[sel] = obj.mesh.surface.normal(uv)
        return N
