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

``clrender explain SCENE`` (clrender/cli/explain.py) prints the effect set, the build options
and why each effect is on or off; ``clrender bench --effects`` (clrender/bench/effects.py)
measures specialised against generic shading and adaptive against fixed sampling.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from clrender.layout import LIGHT, MATERIAL, MAX_TYPED_LIGHTS
from clrender.lights import pack_lights
from clrender.options import NORMALS_OPTION_MODES, ShadingOptions
from clrender.prepare import pack_materials
from clrender.scene import Scene
from clrender.shade import lighting_defines, sample_order_defines, shading_defines

MAX_INT_EXPONENT = 256   # repeated squaring: at most 8 squarings + 8 products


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


def object_name(scene: Scene, k: int) -> str:
    obj = scene.objects[k]
    return f"object {k} ({obj.name})" if obj.name else f"object {k}"


def _materials_of(obj) -> list:
    """The object's material and its back-face material, if any."""
    back = getattr(obj.material, "backface", None)
    return [obj.material] + ([back] if back is not None else [])


def _materials_with(scene: Scene, test) -> list[str]:
    return [object_name(scene, k) for k, o in enumerate(scene.objects) if any(test(m) for m in _materials_of(o))]


def _listing(names: list[str], limit: int = 3) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _vtk(scene: Scene) -> bool:
    return getattr(scene, "lighting_model", "clrender") == "vtk"


def _light_effect(scene: Scene, lit: bool, rows=None) -> Effect:
    """N_LIGHTS and LIGHT<k>_TYPE: the rows clrender/lights.py packs (their types never depend
    on the camera, only their values do: ``rows`` may be a frame's own packed rows)."""

    types = [light.type for light in scene.lights]
    counts = {t: types.count(t) for t in dict.fromkeys(types)}
    text = ", ".join(f"{n} {t}" for t, n in counts.items()) or "no lights"
    if not lit and not _vtk(scene):
        why = (f"{text}; no material has a diffuse or specular term, so no light can add anything: "
               "the light loop is compiled out")
        return Effect("lights", "0 used", (("N_LIGHTS", 0),), why)
    if rows is None:
        rows = pack_lights(scene, np.array([0.0, 0.0, -1.0]))
    if not scene.lights and not _vtk(scene):
        rows = rows[:0]
    row_types = [int(t) for t in rows[:, LIGHT.TYPE]]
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


def _material_effect(scene: Scene, packed=None) -> Effect:
    """SINGLE_MATERIAL where every object has the same material: its values are read once per
    work-item instead of gathered per lane by each triangle's material index.  ``packed``: the
    frame's pack_materials rows, where the caller has them."""
    packed = pack_materials(scene) if packed is None else packed
    records = packed[:, :MATERIAL.BACK]  # MAT_BACK names each record's back material
    # one record (one object, no back material) needs no np.unique, whose row sort costs 0.1 ms
    rows = records if len(records) == 1 else np.unique(records, axis=0)
    if len(rows) == 1:
        return Effect("materials", "1", (("SINGLE_MATERIAL", True),),
                      "one material for every triangle: read once from the buffer, not gathered per pixel")
    return Effect("materials", str(len(rows)), (),
                  f"{len(rows)} different materials: each pixel gathers its triangle's")


def colour_defines(scene: Scene) -> dict:
    """The colour switches of kernels/colors.h the scene's data needs, from the scene alone (what
    clrender/shade.py color_defines reads from the prepared buffers): COLOR_DATA where an object
    has colour from data, COLOR_TEXTURE where one is a texture, BACK_MATERIAL where a material has
    a back-face material.  Both builds take them: without them the data would not show."""
    kinds = {o.colors.kind for o in scene.objects if getattr(o, "colors", None) is not None}
    d = {"COLOR_DATA": True} if kinds else {}
    if "texture" in kinds:
        d["COLOR_TEXTURE"] = True
    if any(m.backface is not None for m in (o.material for o in scene.objects)):
        d["BACK_MATERIAL"] = True
    return d


def _colour_effects(scene: Scene) -> tuple[Effect, Effect]:
    """The colour's source and the back-face material, each built in only where the scene has it."""
    d = colour_defines(scene)
    data = [object_name(scene, k) for k, o in enumerate(scene.objects) if getattr(o, "colors", None) is not None]
    kinds = sorted({o.colors.kind for o in scene.objects if getattr(o, "colors", None) is not None})
    if data:
        colour = Effect("colour", "from data (" + ", ".join(kinds) + ")",
                        tuple((k, True) for k in ("COLOR_DATA", "COLOR_TEXTURE") if k in d),
                        f"{_listing(data)} takes its colour from data, looked up at every shading sample"
                        + ("; the texture sampling (kernels/texture.h) is built in" if "COLOR_TEXTURE" in d else ""))
    else:
        colour = Effect("colour", "material", (), "every object has its material's colour: no per-sample lookup")
    backs = [object_name(scene, k) for k, o in enumerate(scene.objects) if o.material.backface is not None]
    back = (Effect("back material", "on", (("BACK_MATERIAL", True),), f"{_listing(backs)} has a back-face material")
            if backs else Effect("back material", "off", (), "no material has a back-face material"))
    return colour, back


def _normals_name(opts: ShadingOptions) -> str:
    if opts.mode == "flat":
        return "flat (geometric normal)"
    if opts.mode == "gouraud":
        return "gouraud (lit vertices, interpolated colours)"
    if opts.mode == "quadratic" or (opts.mode in NORMALS_OPTION_MODES
                                    and opts.normals == "quadratic"):
        return "quadratic (eq. 2)"
    return "linear (Phong)"


def derive_effects(scene: Scene, opts: ShadingOptions | None = None, back_faces: str | None = None,
                   light_rows=None, materials=None) -> EffectSet:
    """The effect set of ``scene`` rendered with ``opts`` (default: ``scene.shading``).

    Parameters
    ----------
    scene : Scene
    opts : ShadingOptions, optional
    back_faces : str, optional
        a sentence from :func:`back_face_analysis` for the two-sided effect's reason
        (explain computes it; rendering does not, it depends on the camera).
    light_rows, materials : np.ndarray, optional
        the frame's :func:`clrender.lights.pack_lights` and :func:`clrender.prepare.pack_materials`
        rows, where a renderer has them already (not packed a second time).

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
    e_light = _light_effect(scene, lit, light_rows)
    e_exp, exponent = _exponent_effect(scene, specular, opts.mode)
    parallel = scene.camera.projection == "parallel"
    e_model = Effect("specular model", opts.specular if specular else "unused", (),
                     ("--specular phong: R.V (VTK's), SPECULAR_PHONG" if opts.specular == "phong"
                      else "--specular blinn: N.H, eq. (1)") if specular else "no specular term")
    e_proj = Effect("view vectors", "parallel" if parallel else "perspective", (),
                    "parallel projection: V is the constant -f (PARALLEL)" if parallel else
                    "perspective projection: V = normalize(eye - P) per point, the paper's observer")
    normals = _normals_name(opts)
    sampled = opts.mode in NORMALS_OPTION_MODES
    e_norm = Effect("normals", normals, (), f"--mode {opts.mode}" + (f" --normals {opts.normals}" if sampled else ""))
    data = any(getattr(o, "colors", None) is not None for o in scene.objects)  # varies over the footprint
    footprint, e_fp = _footprint_effect(opts, lit or data)
    e_two = Effect("two-sided", "on", (),
                   "kept on in every build: turning it off is only right while the eye is outside every "
                   "closed, outward-facing mesh and the near plane cuts none, which depends on the camera, "
                   "and camera moves must never rebuild (the flip costs a dot product and a select per "
                   "sample)" + (f"; from this camera: {back_faces}" if back_faces else ""))
    effects = (e_light, _material_effect(scene, materials), e_amb, e_dif, e_spe, e_model, e_exp, e_proj, e_norm, e_fp,
               e_two, *_colour_effects(scene))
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


# ---- build options ----

def build_defines(scene: Scene, opts: ShadingOptions, lanes: int, specialize: bool = True) -> dict:
    """Every -D switch of the shading program for ``scene`` (specialised or generic)."""
    d = shading_defines(opts, scene.camera.projection == "parallel", lanes)
    # the scene's triangles before the 90-degree subdivision, which only adds: SAMPLE_SORT's bound
    # (2^27) lies far past the scene files' triangle limit either way
    d.update(sample_order_defines(opts.mode, sum(int(o.mesh.faces.shape[0]) for o in scene.objects)))
    d.update(lighting_defines(scene))
    d.update(colour_defines(scene))
    if specialize:
        d.update(derive_effects(scene, opts).defines)
    return d
