"""Effect sets: which shading code paths a scene calls for, and the build that has only those.

A scene's *effect set* is what eq. (1) actually needs for it: how many lights
of which type, whether any material has an ambient, diffuse or specular term,
the specular model and (when every specular material shares one) an integer
exponent, parallel or perspective view vectors, the normal mode, whether the
footprint needs more than one sample, and two-sided lighting.  It becomes
``-D`` switches of kernels/lighting.h and kernels/shade.cl (:attr:`EffectSet.defines`),
built through the one memoised builder (clrender/programs.py): the
*specialised* program.  The *generic* program (every path present, the light
types, counts and material values read from buffers) stays available as
``Renderer.render(scene, specialize=False)``.

Only the scene's structure enters the effect set, never the camera's pose: a
headlight's direction, the eye and all values are buffer contents, so moving
the camera never rebuilds (tests/test_effects.py counts builds).

``clrender explain SCENE`` prints the effect set, the build options and why
each effect is on or off; ``python -m clrender.effects --bench`` measures
specialised against generic shading and adaptive against fixed sampling.
"""
from __future__ import annotations

import argparse
import math
import statistics
import sys
from dataclasses import dataclass, field

import numpy as np

from .scene import Scene, ShadingOptions

MAX_TYPED_LIGHTS = 8     # kernels/lighting.h has LIGHT0_TYPE .. LIGHT7_TYPE
MAX_INT_EXPONENT = 256   # repeated squaring: at most 8 squarings + 8 products
KERNEL_LIGHT_TYPE = {"directional": 0, "headlight": 0, "point": 1}  # clrender/lights.py's packing


@dataclass(frozen=True)
class Effect:
    """One effect: its state, the build switches it sets, and why."""

    name: str
    state: str
    defines: tuple = ()
    why: str = ""


@dataclass(frozen=True)
class EffectSet:
    """What a scene's shading needs (see the module docstring).

    ``defines`` are the specialised program's switches beyond the options'
    own (clrender/shade.py shading_defines); ``effects`` explain each one.
    """

    light_types: tuple          # the scene's light types, in order
    materials: int              # distinct materials
    ambient: bool
    diffuse: bool
    specular: bool
    specular_model: str
    exponent: int | None        # the shared integer exponent, or None (pow from the buffer)
    parallel: bool
    normals: str
    footprint: bool             # footprint sampling needs more than the centre sample
    two_sided: bool
    effects: tuple = field(default=(), compare=False)

    @property
    def lit(self) -> bool:
        """Whether any light term (diffuse or specular) can be non-zero."""
        return self.diffuse or self.specular

    @property
    def defines(self) -> dict:
        d: dict = {}
        for e in self.effects:
            d.update(dict(e.defines))
        return d

    def summary(self) -> dict:
        """A plain dict for RenderResult.info and reports."""
        return {"lights": list(self.light_types), "materials": self.materials, "ambient": self.ambient, "diffuse": self.diffuse,
                "specular": self.specular, "specular_model": self.specular_model,
                "exponent": self.exponent, "parallel": self.parallel, "normals": self.normals,
                "footprint": self.footprint, "two_sided": self.two_sided}


def _name(scene: Scene, k: int) -> str:
    obj = scene.objects[k]
    return f"object {k} ({obj.name})" if obj.name else f"object {k}"


def _materials_of(obj) -> list:
    """The object's material and its back-face material, if any."""
    back = getattr(obj.material, "backface", None)
    return [obj.material] + ([back] if back is not None else [])


def _materials_with(scene: Scene, test) -> list[str]:
    return [_name(scene, k) for k, o in enumerate(scene.objects) if any(test(m) for m in _materials_of(o))]


def _listing(names: list[str], limit: int = 3) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _vtk(scene: Scene) -> bool:
    return getattr(scene, "lighting_model", "clrender") == "vtk"


def _light_effect(scene: Scene, lit: bool) -> Effect:
    """N_LIGHTS and LIGHT<k>_TYPE: the rows clrender/lights.py packs (their types never depend
    on the camera, only their values do)."""
    from .lights import pack_lights

    types = [light.type for light in scene.lights]
    counts = {t: types.count(t) for t in dict.fromkeys(types)}
    text = ", ".join(f"{n} {t}" for t, n in counts.items()) or "no lights"
    if not lit and not _vtk(scene):
        why = (f"{text}; no material has a diffuse or specular term, so no light can add anything: "
               "the light loop is compiled out")
        return Effect("lights", "0 used", (("N_LIGHTS", 0),), why)
    rows = pack_lights(scene, np.array([0.0, 0.0, -1.0]))
    if not scene.lights and not _vtk(scene):
        rows = rows[:0]
    row_types = [int(t) for t in rows[:, 0]]
    defs = [("N_LIGHTS", len(row_types))]
    defs += [(f"LIGHT{k}_TYPE", t) for k, t in enumerate(row_types[:MAX_TYPED_LIGHTS])]
    why = (f"the scene has {text}: the count and each light's type are fixed at build time, so the "
           "loop unrolls and the point/directional branch disappears")
    if "headlight" in counts:
        why += "; a headlight is a directional light along the view, its direction a buffer value"
    if _vtk(scene):
        why += f"; VTK lighting model: {len(row_types)} packed rows (spot axes and the eye row included)"
    if len(row_types) > MAX_TYPED_LIGHTS:
        why += f"; rows beyond the first {MAX_TYPED_LIGHTS} read their type from the buffer"
    return Effect("lights", str(len(types)), tuple(defs), why)


def _term_effects(scene: Scene) -> tuple[Effect, Effect, Effect, bool, bool, bool]:
    """Ambient, diffuse and specular: on where any material's term can be non-zero."""
    has_lights = bool(scene.lights)
    data = any(getattr(o, "colors", None) is not None for o in scene.objects)  # colour from data
    colored = lambda m: data or any(c != 0 for c in (*m.color, *(m.ambient_color or ())))
    lit = lambda m: getattr(m, "lighting", True)
    unlit = _materials_with(scene, lambda m: not lit(m) and m.ka + m.kd != 0)  # ambient intensity 1
    amb = (_materials_with(scene, lambda m: lit(m) and m.ka != 0 and colored(m)) if scene.ambient != 0 else []) + unlit
    dif = _materials_with(scene, lambda m: lit(m) and m.kd != 0 and colored(m))
    spe = _materials_with(scene, lambda m: lit(m) and m.ks != 0)
    if scene.ambient == 0 and not unlit:
        e_amb = Effect("ambient", "off", (("NO_AMBIENT", True),), "the ambient intensity Ia is 0")
    elif not amb:
        e_amb = Effect("ambient", "off", (("NO_AMBIENT", True),), "every material has ka = 0 (or colour 0)")
    else:
        e_amb = Effect("ambient", "on", (), f"Ia = {scene.ambient:g} and {_listing(amb)} has ka > 0")
    ambient = bool(amb)
    diffuse, specular = has_lights and bool(dif), has_lights and bool(spe)
    no_light = "the scene has no lights"
    e_dif = (Effect("diffuse", "on", (), f"{_listing(dif)} has kd > 0") if diffuse else
             Effect("diffuse", "off", (("NO_DIFFUSE", True),),
                    no_light if not has_lights else "every material has kd = 0 (or colour 0)"))
    e_spe = (Effect("specular", "on", (), f"{_listing(spe)} has ks > 0") if specular else
             Effect("specular", "off", (("NO_SPECULAR", True),),
                    no_light if not has_lights else "every material has ks = 0"))
    return e_amb, e_dif, e_spe, ambient, diffuse, specular


def _exponent_effect(scene: Scene, specular: bool, mode: str) -> tuple[Effect, int | None]:
    if not specular:
        return Effect("exponent", "unused", (), "no specular term"), None
    if mode == "toksvig":
        return Effect("exponent", "per pixel", (), "Toksvig lowers the exponent per pixel: pow()"), None
    values = sorted({float(m.n) for o in scene.objects for m in _materials_of(o) if m.ks != 0})
    if len(values) > 1:
        shown = ", ".join(f"{v:g}" for v in values[:4])
        return Effect("exponent", "per material", (),
                      f"the specular materials use different exponents ({shown}): pow() with n from "
                      "the material buffer"), None
    n = values[0]
    if n != math.floor(n) or not 0 <= n <= MAX_INT_EXPONENT:
        return Effect("exponent", f"{n:g}", (),
                      f"n = {n:g} is not an integer in 0..{MAX_INT_EXPONENT}: pow() (exp2(n log2 x))"), None
    return Effect("exponent", f"{int(n)}", (("SPEC_EXPONENT_INT", int(n)),),
                  f"every specular material has n = {int(n)}, an integer <= {MAX_INT_EXPONENT}: repeated "
                  "squaring fixed at build time instead of exp2(n log2 x)"), int(n)


def _material_effect(scene: Scene) -> Effect:
    """SINGLE_MATERIAL where every object has the same material: its values are read once per
    work-item instead of gathered per lane by each triangle's material index."""
    from .prepare import pack_materials

    rows = np.unique(pack_materials(scene)[:, :18], axis=0)  # slot 18 names each record's back material
    if len(rows) == 1:
        return Effect("materials", "1", (("SINGLE_MATERIAL", True),),
                      "one material for every triangle: read once from the buffer, not gathered per pixel")
    return Effect("materials", str(len(rows)), (),
                  f"{len(rows)} different materials: each pixel gathers its triangle's")


def _normals_name(opts: ShadingOptions) -> str:
    if opts.mode == "flat":
        return "flat (geometric normal)"
    if opts.mode == "gouraud":
        return "gouraud (lit vertices, interpolated colours)"
    if opts.mode == "quadratic" or (opts.mode in ("footprint", "supersample", "toksvig")
                                    and opts.normals == "quadratic"):
        return "quadratic (eq. 2)"
    return "linear (Phong)"


def derive_effects(scene: Scene, opts: ShadingOptions | None = None, back_faces: str | None = None) -> EffectSet:
    """The effect set of ``scene`` rendered with ``opts`` (default: ``scene.shading``).

    Parameters
    ----------
    scene : Scene
    opts : ShadingOptions, optional
    back_faces : str, optional
        a sentence from :func:`back_face_analysis` for the two-sided effect's reason
        (explain computes it; rendering does not, it depends on the camera).

    Returns
    -------
    EffectSet

    Examples
    --------
    >>> from clrender import Scene, SceneObject, meshes
    >>> fx = derive_effects(Scene(objects=[SceneObject(meshes.uv_sphere())]))
    >>> fx.defines["SPEC_EXPONENT_INT"], fx.defines["N_LIGHTS"]
    (40, 1)
    """
    opts = opts or scene.shading
    e_amb, e_dif, e_spe, ambient, diffuse, specular = _term_effects(scene)
    lit = diffuse or specular
    e_light = _light_effect(scene, lit)
    e_exp, exponent = _exponent_effect(scene, specular, opts.mode)
    parallel = scene.camera.projection == "parallel"
    e_model = Effect("specular model", opts.specular if specular else "unused", (),
                     ("--specular phong: R.V (VTK's), SPECULAR_PHONG" if opts.specular == "phong"
                      else "--specular blinn: N.H, eq. (1)") if specular else "no specular term")
    e_proj = Effect("view vectors", "parallel" if parallel else "perspective", (),
                    "parallel projection: V is the constant -f (PARALLEL)" if parallel else
                    "perspective projection: V = normalize(eye - P) per point, the paper's observer")
    normals = _normals_name(opts)
    sampled = opts.mode in ("footprint", "supersample", "toksvig")
    e_norm = Effect("normals", normals, (), f"--mode {opts.mode}" + (f" --normals {opts.normals}" if sampled else ""))
    data = any(getattr(o, "colors", None) is not None for o in scene.objects)  # varies over the footprint
    footprint, e_fp = _footprint_effect(opts, lit or data)
    e_two = Effect("two-sided", "on", (),
                   "kept on in every build: turning it off is only right while the eye is outside every "
                   "closed, outward-facing mesh and the near plane cuts none, which depends on the camera, "
                   "and camera moves must never rebuild (the flip costs a dot product and a select per "
                   "sample)" + (f"; from this camera: {back_faces}" if back_faces else ""))
    effects = (e_light, _material_effect(scene), e_amb, e_dif, e_spe, e_model, e_exp, e_proj, e_norm, e_fp,
               e_two)
    n_materials = int(effects[1].state)
    return EffectSet(tuple(light.type for light in scene.lights), n_materials, ambient, diffuse, specular,
                     opts.specular, exponent, parallel, normals, footprint, True, effects)


def _footprint_effect(opts: ShadingOptions, lit: bool) -> tuple[bool, Effect]:
    if opts.mode != "footprint":
        return False, Effect("footprint", "off", (), f"--mode {opts.mode} shades the visible sample points")
    if opts.samples <= 1:
        return False, Effect("footprint", "off", (), "one sample: the footprint is its centre")
    if not lit:
        return False, Effect("footprint", "off (centre only)", (),
                             "the shading is ambient only, the same at every point of a material: the "
                             f"average of {opts.samples} samples is the centre's value, so one is shaded")
    return True, Effect("footprint", f"on ({opts.samples} samples)", (),
                        f"--mode footprint with {opts.samples} samples and lit materials"
                        + (f"; adaptive, tolerance {opts.adaptive:g}" if opts.adaptive is not None else ""))


# ---- back faces: can the camera see one? (for explain; the build never depends on it) ----

def _weld(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(faces, positions) with vertices merged where they coincide to 1e-9 of the mesh size (seams,
    poles) and the triangles that collapse dropped."""
    span = float(np.ptp(vertices, axis=0).max()) or 1.0
    keys = np.round(vertices / (1e-9 * span)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    welded = inverse.reshape(-1)[faces]
    keep = (welded[:, 0] != welded[:, 1]) & (welded[:, 1] != welded[:, 2]) & (welded[:, 2] != welded[:, 0])
    return welded[keep], vertices[first]


def _components(faces: np.ndarray, n: int) -> np.ndarray:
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
    f, pos = _weld(np.asarray(vertices, float), np.asarray(faces, np.int64))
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
    labels = _components(f, n)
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


def back_face_analysis(scene: Scene) -> tuple[bool, str]:
    """(visible, why): whether any back face can be seen from the scene's camera."""
    from .camera import ray_camera

    cam = ray_camera(scene)
    for k, obj in enumerate(scene.objects):
        ok, why = closed_outward(obj.mesh.vertices, obj.mesh.faces)
        if not ok:
            return True, f"back faces can show: {_name(scene, k)}: {why}"
        depth = (np.asarray(obj.mesh.vertices, float) - cam.eye) @ cam.f
        if depth.min() <= cam.near:
            return True, f"back faces can show: the near plane cuts {_name(scene, k)}"
        if not cam.parallel and abs(winding_number(cam.eye, obj.mesh.vertices, obj.mesh.faces)) > 0.5:
            return True, f"back faces can show: the eye is inside {_name(scene, k)}"
    return False, ("no back face is visible (every mesh closed and outward-facing, the eye outside them, "
                   "the near plane clear), so ONE_SIDED would give the same image")


# ---- build options ----

def build_defines(scene: Scene, opts: ShadingOptions, lanes: int, specialize: bool = True) -> dict:
    """Every -D switch of the shading program for ``scene`` (specialised or generic)."""
    from .shade import lighting_defines, shading_defines

    d = shading_defines(opts, scene.camera.projection == "parallel", lanes)
    d.update(lighting_defines(scene))
    if specialize:
        d.update(derive_effects(scene, opts).defines)
    return d


# ---- clrender explain ----

def configure_explain(p: argparse.ArgumentParser) -> None:
    from .cli_render import add_device_arguments, add_shading_arguments

    p.add_argument("scene", help="scene file (.toml)")
    add_shading_arguments(p)
    add_device_arguments(p)


def _lanes_for(device_spec, precision: str) -> tuple[int | None, str]:
    try:
        from .devices import cl_device, list_devices, select_device_index
        from .shade import default_lanes

        i = select_device_index(device_spec)
        return default_lanes(cl_device(i), precision), list_devices()[i].label
    except Exception as err:  # explain also works without OpenCL: lanes are then unknown
        from .errors import ClrenderError

        if isinstance(err, ClrenderError) and device_spec is not None:
            raise
        return None, "no OpenCL device (VW shown as 1)"


def explain_text(scene: Scene, lanes: int | None = None, device_label: str = "") -> str:
    """The effect set, both programs' build options and each effect's reason, as text."""
    from .programs import build_options_text

    opts = scene.shading
    visible, why = back_face_analysis(scene)
    fx = derive_effects(scene, opts, back_faces=why)
    W, H = scene.render.width, scene.render.height
    lines = [f"scene: {scene.source or '(in memory)'}  {W}x{H}, --mode {opts.mode}, "
             f"{opts.samples} sample(s)" + (f", device {device_label}" if device_label else ""), "",
             "effect set:"]
    width = max(len(e.name) for e in fx.effects)
    for e in fx.effects:
        switches = " ".join(f"-D{k}" if v is True else f"-D{k}={v}" for k, v in e.defines)
        lines.append(f"  {e.name:<{width}}  {e.state}" + (f"   [{switches}]" if switches else ""))
        lines.append(f"  {'':<{width}}    why: {e.why}")
    vw = lanes or 1
    lines += ["", "build options:",
              "  specialised: " + build_options_text(build_defines(scene, opts, vw, True)),
              "  generic:     " + build_options_text(build_defines(scene, opts, vw, False))]
    if lanes is None:
        lines.append("  (no OpenCL device: VW, the SIMD lane count, depends on the device)")
    return "\n".join(lines)


def run_explain(args) -> int:
    from .cli_render import load_scene_with_overrides

    scene = load_scene_with_overrides(args)
    lanes, label = _lanes_for(args.device, scene.shading.precision)
    print(explain_text(scene, lanes, label))
    return 0


# ---- benchmark: specialised vs generic, adaptive vs fixed ----

def _timed(renderer, scenes_kw: dict, repeats: int) -> tuple[dict, dict]:
    """Median shading times of several render calls, interleaved so they share the machine's load.

    ``scenes_kw`` maps a label to (scene, render keywords).  Returns per label
    {"device_ms", "cpu_ms", "device_min_ms"} and the last RenderResult.
    shade_ms is the kernels' event time; shade_cpu_ms this process's CPU time
    while shading, which on a CPU device counts the work whatever else runs.
    """
    for scene, kw in scenes_kw.values():
        renderer.render(scene, **kw)  # warm: build, upload, first-enqueue compile
    dev: dict = {k: [] for k in scenes_kw}
    cpu: dict = {k: [] for k in scenes_kw}
    last: dict = {}
    for _ in range(repeats):
        for k, (scene, kw) in scenes_kw.items():
            last[k] = renderer.render(scene, **kw)
            dev[k].append(last[k].timings["shade_ms"])
            cpu[k].append(last[k].timings["shade_cpu_ms"])
    return ({k: {"device_ms": statistics.median(dev[k]), "device_min_ms": min(dev[k]),
                 "cpu_ms": statistics.median(cpu[k])} for k in scenes_kw}, last)


def bench_specialisation(renderer, scene, repeats: int = 5, **kw) -> dict:
    """Specialised against generic program: median shading times, speedups, largest difference."""
    t, res = _timed(renderer, {"specialised": (scene, dict(kw, specialize=True)),
                               "generic": (scene, dict(kw, specialize=False))}, repeats)
    s, g = t["specialised"], t["generic"]
    return {"specialised": s, "generic": g,
            "speedup_device": g["device_ms"] / max(s["device_ms"], 1e-9),
            "speedup_cpu": g["cpu_ms"] / max(s["cpu_ms"], 1e-9),
            "max_abs_diff": float(np.abs(res["specialised"].rgb - res["generic"].rgb).max()),
            "effects": res["specialised"].info.get("effects", {})}


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)))


def bench_adaptive(renderer, scene, samples: int = 16, reference_samples: int = 256, repeats: int = 5,
                   fixed_counts=(1, 4, 9, 16, 25), refine_counts=(9, 16, 25),
                   tolerances=(0.004, 0.016, 0.064, 0.25, 1e9)) -> dict:
    """Fixed footprint sampling against adaptive at the error of fixed ``samples``.

    The error is the RMSE against footprint sampling with ``reference_samples``
    (the converged footprint average of the same method).  Adaptive runs refine
    with each of ``refine_counts`` at each tolerance (1e9: only where the pilot
    is rejected).  "At equal error" is the cheapest run (by CPU time) of each
    kind whose error does not exceed fixed ``samples``'s; its time is compared
    with that fixed run's.
    """
    ref = renderer.render(scene, mode="footprint", samples=reference_samples).rgb
    runs = {("fixed", n, None): (scene, {"mode": "footprint", "samples": n}) for n in fixed_counts}
    runs.update({("adaptive", n, tol): (scene, {"mode": "footprint", "samples": n, "adaptive": tol})
                 for n in refine_counts for tol in tolerances})
    t, res = _timed(renderer, runs, repeats)
    rows = [dict(kind=k[0], samples=k[1], tol=k[2], rmse=rmse(res[k].rgb, ref),
                 mean_samples=res[k].info["mean_samples"], refined=res[k].info.get("refined_fraction"), **t[k])
            for k in runs]
    fixed = next(r for r in rows if r["kind"] == "fixed" and r["samples"] == samples)
    best = {}
    for kind in ("adaptive", "fixed"):
        equal = [r for r in rows if r["kind"] == kind and r["rmse"] <= fixed["rmse"]]
        best[kind] = min(equal, key=lambda r: r["cpu_ms"]) if equal else None
    a = best["adaptive"]
    return {"rows": rows, "fixed": fixed, "at_equal_error": a, "fixed_at_equal_error": best["fixed"],
            "ratio_cpu": a["cpu_ms"] / fixed["cpu_ms"] if a else None,
            "ratio_device": a["device_ms"] / fixed["device_ms"] if a else None}


def wavy_plane_scene(size: int = 256) -> Scene:
    """The adaptive target's scene: datasets/bench/wavy_plane.toml where present, else a built-in
    wavy plane seen obliquely with its highlight in view."""
    from pathlib import Path

    from . import meshes
    from .scene import Camera, Light, Material, RenderSettings, SceneObject

    path = Path("datasets/bench/wavy_plane.toml")
    if path.is_file():
        return Scene.from_file(path).with_size(size, size).with_shading(mode="footprint", samples=16)
    mesh = meshes.wavy_plane(size=8.0, resolution=128, amplitude=0.05, frequency=8.0)
    return Scene(objects=[SceneObject(mesh, Material(color=(0.8, 0.5, 0.3), ka=0.2, kd=0.6, ks=0.6, n=80),
                                      "wavy")],
                 lights=[Light(direction=(0.0, -1.0, -0.6))],
                 camera=Camera(position=(0.0, -4.5, 1.6), focal_point=(0.0, 0.5, 0.0), view_up=(0, 0, 1),
                               view_angle=45.0),
                 render=RenderSettings(size, size)).with_shading(mode="footprint", samples=16)


EFFECTS_SIZE = 1024  # the benchmark's image side


def _bench_scenes(paths: list[str]) -> list[tuple[str, Scene]]:
    import glob

    paths = paths or sorted(glob.glob("datasets/*.toml") + glob.glob("datasets/bench/*.toml"))
    return [(p, Scene.from_file(p)) for p in paths]


def _bench_mode(scene: Scene) -> Scene:
    """The scene's own footprint or supersample settings, else the paper's footprint x16."""
    if scene.shading.mode in ("footprint", "supersample"):
        return scene
    return scene.with_shading(mode="footprint", samples=16)


def run_bench(paths: list[str], devices: list, size: int, repeats: int, out=sys.stdout) -> dict:
    """Print and return both measurements per scene and device."""
    import os

    from .render import get_renderer

    report: dict = {}
    p = lambda *a: print(*a, file=out, flush=True)
    for dev in devices:
        r = get_renderer(dev)
        rep = report.setdefault(r.device_label, {})
        p(f"device {r.device_label}  ({size}x{size}, median of {repeats}; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)")
        p("  specialised vs generic shading (ms: kernel event time, cpu: this process's CPU time)")
        p(f"  {'scene':<32} {'mode':<14} {'generic':>8} {'special':>8} {'x':>5}   {'gen cpu':>8} "
          f"{'spec cpu':>8} {'x':>5}  {'max diff':>8}  exponent")
        for name, scene in _bench_scenes(paths):
            scene = _bench_mode(scene.with_size(size, size))
            row = bench_specialisation(r, scene, repeats)
            rep[name] = {"specialisation": row}
            g, s = row["generic"], row["specialised"]
            mode = f"{scene.shading.mode} x{scene.shading.samples}"
            p(f"  {_tail(name):<32} {mode:<14} {g['device_ms']:>8.2f} {s['device_ms']:>8.2f} "
              f"{row['speedup_device']:>5.2f}   {g['cpu_ms']:>8.2f} {s['cpu_ms']:>8.2f} {row['speedup_cpu']:>5.2f}"
              f"  {row['max_abs_diff']:>8.1e}  {row['effects'].get('exponent')}")
        wavy = wavy_plane_scene(size)
        a = bench_adaptive(r, wavy, repeats=repeats)
        rep["adaptive"] = a
        p(f"  adaptive vs fixed footprint sampling on the wavy plane ({size}x{size}); "
          "error = RMSE against footprint x256")
        for row in a["rows"]:
            what = (f"fixed x{row['samples']}" if row["kind"] == "fixed" else
                    f"adaptive x{row['samples']} tol {row['tol']:g}")
            extra = "" if row["refined"] is None else f", {100 * row['refined']:.1f}% refined"
            mark = "  <- cheapest at equal error" if row is a["at_equal_error"] or row is a["fixed_at_equal_error"] \
                else ""
            p(f"    {what:<26} {row['device_ms']:>8.2f} ms {row['cpu_ms']:>8.2f} cpu ms  rmse {row['rmse']:.4e}  "
              f"{row['mean_samples']:.2f} samples/px{extra}{mark}")
        f, best, fbest = a["fixed"], a["at_equal_error"], a["fixed_at_equal_error"]
        if best is not None:
            p(f"    at fixed x16's error ({f['rmse']:.4e}): adaptive x{best['samples']} tol {best['tol']:g} takes "
              f"{a['ratio_cpu']:.2f} of its CPU time ({a['ratio_device']:.2f} of its kernel time); the cheapest "
              f"fixed count there, x{fbest['samples']}, {fbest['cpu_ms'] / f['cpu_ms']:.2f}")
        else:
            p("    no adaptive run reached fixed x16's error")
    return report


def _tail(name: str, width: int = 32) -> str:
    return name if len(name) <= width else "..." + name[-(width - 3):]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m clrender.effects", description=__doc__.splitlines()[0])
    p.add_argument("--bench", action="store_true", help="specialised vs generic, adaptive vs fixed")
    p.add_argument("scenes", nargs="*", help="scene files (default: datasets/*.toml and datasets/bench/*.toml)")
    p.add_argument("--size", type=int, default=EFFECTS_SIZE,
                   help=f"image side (default {EFFECTS_SIZE}: at small sizes a frame's fixed costs hide the "
                        "shading's)")
    p.add_argument("--repeats", type=int, default=5, help="timed runs per case (the median is reported)")
    p.add_argument("--device", action="append", default=None, help="device index or name (repeatable; "
                   "default: every device)")
    args = p.parse_args(argv)
    if not args.bench:
        p.print_help()
        return 2
    from .devices import list_devices

    devices = args.device or [d.index for d in list_devices()]
    run_bench(args.scenes, devices, args.size, args.repeats)
    return 0


if __name__ == "__main__":
    sys.exit(main())


class EffectsSection:
    """`clrender bench --effects`: per bench scene, the specialised against the generic shading
    program, and adaptive against fixed footprint sampling at equal error on the wavy plane."""

    name = "effects"

    def configure(self, parser) -> None:
        parser.add_argument("--effects", action="store_true",
                            help="also measure specialised vs generic programs and adaptive vs fixed sampling")
        parser.add_argument("--effects-size", type=int, default=None, metavar="N",
                            help=f"with --effects: render N x N (default {EFFECTS_SIZE}, --quick 64): at "
                                 "small sizes a frame's fixed costs hide the shading's")

    def enabled(self, args) -> bool:
        return bool(getattr(args, "effects", False))

    def check(self, args) -> None:
        from .errors import OptionError

        n = getattr(args, "effects_size", None)
        if n is not None and not 1 <= n <= 4096:
            raise OptionError(f"--effects-size {n}: expected 1 .. 4096")

    def steps(self, ctx) -> int:
        return len(ctx.scenes) + 1

    def _size(self, ctx) -> int:
        return ctx.args.effects_size or (64 if ctx.quick else EFFECTS_SIZE)

    def run(self, ctx):
        from .bench import SectionReport, bench_scene

        records, lines = [], ["## Specialised against generic programs", "",
                              "| scene | mode | generic ms | specialised ms | speedup (device) | speedup (CPU) | max diff |",
                              "|---|---|---:|---:|---:|---:|---:|"]
        wavy, size = None, self._size(ctx)
        lines[0] += f" ({size}x{size})"
        for bs in ctx.scenes:
            scene = _bench_mode(bench_scene(bs.scene).with_size(size, size))
            row = bench_specialisation(ctx.renderer, scene, repeats=ctx.runs)
            g, s = row["generic"], row["specialised"]
            records.append({"scene": bs.name, "method": "specialised/generic", "samples": scene.shading.samples,
                            "generic_ms": g["device_ms"], "specialised_ms": s["device_ms"],
                            "speedup_device": row["speedup_device"], "speedup_cpu": row["speedup_cpu"],
                            "max_abs_diff": row["max_abs_diff"]})
            lines.append(f"| {bs.name} | {scene.shading.mode} x{scene.shading.samples} | {g['device_ms']:.2f} | "
                         f"{s['device_ms']:.2f} | {row['speedup_device']:.2f} | {row['speedup_cpu']:.2f} | "
                         f"{row['max_abs_diff']:.1e} |")
            if "wavy" in bs.name:
                wavy = bench_scene(bs.scene).with_size(size, size).with_shading(mode="footprint", samples=16)
            ctx.step(bs.name)
        a = bench_adaptive(ctx.renderer, wavy if wavy is not None else wavy_plane_scene(size), repeats=ctx.runs)
        ctx.step("adaptive")
        lines += ["", f"## Adaptive against fixed footprint sampling (wavy plane, {size}x{size}, error against "
                  "footprint x256)", "",
                  "| run | device ms | CPU ms | RMSE | samples/px |", "|---|---:|---:|---:|---:|"]
        for row in a["rows"]:
            what = f"fixed x{row['samples']}" if row["kind"] == "fixed" else \
                f"adaptive x{row['samples']} tol {row['tol']:g}"
            lines.append(f"| {what} | {row['device_ms']:.2f} | {row['cpu_ms']:.2f} | {row['rmse']:.3e} | "
                         f"{row['mean_samples']:.2f} |")
            records.append({"scene": "wavy_plane", "method": what, "samples": row["samples"],
                            "rmse": row["rmse"], "time_ms": row["device_ms"], "cpu_ms": row["cpu_ms"],
                            "mean_samples": row["mean_samples"]})
        ratio = a["ratio_cpu"]
        lines.append("")
        lines.append(f"At fixed x16's error, the cheapest adaptive run takes {ratio:.2f} of its CPU time "
                     f"({a['ratio_device']:.2f} of its kernel time)."
                     if ratio is not None else "No adaptive run reached fixed x16's error.")
        return SectionReport("effects", "\n".join(lines) + "\n", records=records,
                             data={"adaptive_ratio_cpu": ratio, "adaptive_ratio_device": a["ratio_device"],
                                   "size": size})
