"""Issue 18: a fuzz pass over the Python objects (Scene, Mesh, Material, Light, Camera, the render
keyword options and the region) with absurd values.

The contract, for every example: ``render()`` of a tiny image either returns a finite image or
raises a ClrenderError subclass, one line, whose message names the field that was changed; never
another exception type, and nothing on stderr (no numpy RuntimeWarning; warnings are errors here).

Each example changes one field of a small valid scene (a directional, point or headlight lit
sphere, perspective or parallel, float32 or float64), so "names the field" is checkable: every
field has the spellings a message may use for it (the Python path ``objects[0].material.ks``, the
scene-file spelling ``[[object]] #1 material`` that the value-range check shares with scene files,
or the option's flag).  derandomize=True: the same examples run every time, in CI as here.
"""
from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings, strategies as st
from hypothesis.errors import InvalidArgument

from clrender import meshes
from clrender.errors import ClrenderError
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])

ABSURD = [float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 1e-320, -1e-320, 0.0, -0.0, -1.0,
          1e39, -1e39, 1e-39, 1e30, 1e-30, 1e15, 3.0, 0.5, 7]
WRONG = ["abc", "", True, False, None, [1.0, 2.0], [], {"a": 1}, np.float64("nan"), np.array([1.0, 2.0])]
scalars = st.one_of(st.sampled_from(ABSURD), st.floats(allow_nan=True, allow_infinity=True),
                    st.integers(-10**30, 10**30))
wrong = st.sampled_from(WRONG)
vectors3 = st.lists(st.one_of(st.sampled_from(ABSURD), st.floats()), min_size=3, max_size=3).map(tuple)
bad_vectors = st.one_of(wrong, st.lists(st.sampled_from(ABSURD), min_size=0, max_size=5), scalars,
                        st.just(np.zeros((3, 1))), st.just(["1", "2", "3"]))


def base_scene(light_type: str, projection: str) -> Scene:
    mesh = meshes.uv_sphere(radius=1.0, segments=6, rings=4)
    light = {"directional": Light(direction=(-1.0, -0.5, -1.0)),
             "point": Light(type="point", position=(1.5, 1.0, 2.0), attenuation=(1.0, 0.1, 0.05)),
             "headlight": Light(type="headlight")}[light_type]
    cam = Camera(position=(0.3, 0.4, 4.0), projection=projection, parallel_scale=1.2)
    return Scene(objects=[SceneObject(mesh, Material(color=(0.9, 0.6, 0.3)))], lights=[light], camera=cam,
                 render=RenderSettings(8, 6))


def _names(*spellings):
    return "|".join(re.escape(s) for s in spellings)


# field -> (how to set it, the spellings an error about it may use)
OBJ = ("objects[0]", "[[object]] #1", "object 0")
FIELDS = {
    "camera.position": ("camera", "position", _names("camera.position", "[camera] position", "focal_point")),
    "camera.focal_point": ("camera", "focal_point", _names("camera.focal_point", "camera.position")),
    "camera.view_up": ("camera", "view_up", _names("camera.view_up")),
    "camera.view_angle": ("camera", "view_angle", _names("camera.view_angle")),
    "camera.parallel_scale": ("camera", "parallel_scale", _names("camera.parallel_scale")),
    "camera.projection": ("camera", "projection", _names("camera.projection")),
    "camera.clipping_range": ("camera", "clipping_range", _names("camera.clipping_range")),
    "material.color": ("material", "color", _names("objects[0].material.color", "[[object]] #1 material")),
    "material.ka": ("material", "ka", _names("objects[0].material.ka", "[[object]] #1 material")),
    "material.kd": ("material", "kd", _names("objects[0].material.kd", "[[object]] #1 material")),
    "material.ks": ("material", "ks", _names("objects[0].material.ks", "[[object]] #1 material")),
    "material.n": ("material", "n", _names("objects[0].material.n")),
    "material.ambient_color": ("material", "ambient_color", _names("objects[0].material.ambient_color",
                                                                   "[[object]] #1 material")),
    "material.specular_color": ("material", "specular_color", _names("objects[0].material.specular_color",
                                                                     "[[object]] #1 material")),
    "material.lighting": ("material", "lighting", _names("objects[0].material.lighting")),
    "material.culling": ("material", "culling", _names("objects[0].material.culling")),
    "light.type": ("light", "type", _names("lights[0].type")),
    "light.direction": ("light", "direction", _names("lights[0].direction", "[[light]] #1")),
    "light.position": ("light", "position", _names("lights[0].position", "[[light]] #1")),
    "light.color": ("light", "color", _names("lights[0].color", "[[object]] #1 material", "[[light]] #1")),
    "light.intensity": ("light", "intensity", _names("lights[0].intensity", "[[object]] #1 material",
                                                     "[[light]] #1")),
    "light.attenuation": ("light", "attenuation", _names("lights[0].attenuation", "[[light]] #1")),
    "light.cone_angle": ("light", "cone_angle", _names("lights[0].cone_angle")),
    "light.spot_exponent": ("light", "spot_exponent", _names("lights[0].spot_exponent")),
    "scene.ambient": ("scene", "ambient", _names("ambient", "[[object]] #1 material")),
    "scene.lighting_model": ("scene", "lighting_model", _names("lighting_model")),
    "render.background": ("render", "background", _names("render.background", "[render] background")),
    "render.width": ("render", "width", _names("--size", "render.width")),
    "render.height": ("render", "height", _names("--size", "render.height")),
}
VECTOR_FIELDS = {"camera.position", "camera.focal_point", "camera.view_up", "material.color",
                 "material.ambient_color", "material.specular_color", "light.direction", "light.position",
                 "light.color", "light.attenuation", "render.background"}
STRING_FIELDS = {"camera.projection", "material.culling", "light.type", "scene.lighting_model"}


def _target(scene, owner):
    return {"camera": scene.camera, "material": scene.objects[0].material, "light": scene.lights[0],
            "scene": scene, "render": scene.render}[owner]


def value_for(name: str):
    if name in VECTOR_FIELDS:
        return st.one_of(vectors3, bad_vectors)
    if name in STRING_FIELDS:
        return st.one_of(wrong, scalars, st.sampled_from(["spot", "fisheye", "PHONG", "point ", "vtk", "none",
                                                          "front", "back", "clrender", "parallel"]))
    if name == "camera.clipping_range":
        return st.one_of(st.lists(st.sampled_from(ABSURD), min_size=2, max_size=2).map(tuple), bad_vectors)
    if name in ("render.width", "render.height"):
        return st.one_of(st.integers(-5, 20), st.sampled_from([0, 10**6, 2**31, 2**63, 10**400 if False else 10**40]),
                         wrong, scalars)
    if name == "material.lighting":
        return st.one_of(wrong, scalars, st.booleans())
    return st.one_of(scalars, wrong)


def _event(name: str) -> None:
    try:
        event(name)
    except InvalidArgument:  # outside a hypothesis test (the parametrised ones)
        pass


def check_contract(renderer, scene, capfd, names: str, **kw):
    """A finite image, or a one-line ClrenderError naming the field; nothing on stderr."""
    capfd.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            res = renderer.render(scene, **kw)
            _event("rendered")  # --hypothesis-show-statistics: how many examples reach the kernels
        except ClrenderError as err:
            _event(type(err).__name__)
            msg = str(err)
            assert "\n" not in msg, msg
            assert re.search(names, msg), f"{type(err).__name__} does not name the field ({names}): {msg}"
            res = None
    err_text = capfd.readouterr().err
    assert err_text == "", err_text[-2000:]
    if res is not None:
        region = kw.get("region")
        h, w = (scene.render.height, scene.render.width) if region is None else (int(region[3]), int(region[2]))
        assert res.rgb.shape == (h, w, 3)
        assert np.isfinite(res.rgb).all()
        if res.rgb_native is not None:
            assert np.isfinite(res.rgb_native).all()
    return res


bases = st.tuples(st.sampled_from(["directional", "point", "headlight"]), st.sampled_from(["perspective", "parallel"]),
                  st.sampled_from(["float32", "float64"]))


@st.composite
def field_changes(draw):
    name = draw(st.sampled_from(sorted(FIELDS)))
    return name, draw(value_for(name))


@settings(max_examples=400, **SETTINGS)
@given(base=bases, change=field_changes(), mode=st.sampled_from(["phong", "flat", "footprint"]))
def test_scene_objects_fuzz(default_renderer, capfd, base, change, mode):
    light_type, projection, precision = base
    scene = base_scene(light_type, projection)
    name, value = change
    owner, attr, pattern = FIELDS[name]
    setattr(_target(scene, owner), attr, value)
    kw = {"samples": 4} if mode == "footprint" else {}
    check_contract(default_renderer, scene, capfd, pattern, mode=mode, precision=precision, **kw)


# ---- meshes: wrong shapes, dtypes, out-of-range indices, empty and degenerate meshes ----

MESH = _names("objects[0].mesh", "the meshes' extent", "[[object]] #1", "object 0")


@st.composite
def mesh_changes(draw):
    mesh = meshes.uv_sphere(radius=1.0, segments=6, rings=4)
    v, f, n = mesh.vertices.copy(), mesh.faces.copy(), mesh.normals.copy()
    kind = draw(st.sampled_from(["scale", "vertex", "normal", "face", "shape", "dtype", "empty", "degenerate",
                                 "zero_normals", "wrong_type"]))
    if kind == "scale":
        v = v * draw(st.sampled_from([1e-320, 1e-200, 1e-30, 1e-15, 1e15, 1e30, 1e200, 1e308, 0.0, -1.0]))
    elif kind == "vertex":
        v[draw(st.integers(0, len(v) - 1)), draw(st.integers(0, 2))] = draw(st.sampled_from(ABSURD))
    elif kind == "normal":
        n[draw(st.integers(0, len(n) - 1)), draw(st.integers(0, 2))] = draw(st.sampled_from(ABSURD))
    elif kind == "face":
        f[draw(st.integers(0, len(f) - 1)), draw(st.integers(0, 2))] = draw(
            st.sampled_from([-1, -len(v), len(v), len(v) + 1, 2**31 - 1, -2**31]))
    elif kind == "shape":
        which = draw(st.sampled_from(["v", "f", "n"]))
        shape = draw(st.sampled_from(["flat", "cols2", "cols4", "3d", "short"]))
        a = {"v": v, "f": f, "n": n}[which]
        a = {"flat": a.reshape(-1), "cols2": a[:, :2], "cols4": np.hstack([a, a[:, :1]]),
             "3d": a[None], "short": a[:-1]}[shape]
        v, f, n = (a if which == "v" else v), (a if which == "f" else f), (a if which == "n" else n)
    elif kind == "dtype":
        which = draw(st.sampled_from(["f_float", "f_bool", "f_uint", "f_int8", "v_str", "v_obj", "v_complex",
                                      "v_f16", "n_bool"]))
        if which == "f_float":
            f = f.astype(np.float64)
        elif which == "f_bool":
            f = f.astype(bool)
        elif which == "f_uint":
            f = f.astype(np.uint64)
        elif which == "f_int8":
            f = f.astype(np.int8)
        elif which == "v_str":
            v = v.astype(str)
        elif which == "v_obj":
            v = v.astype(object)
        elif which == "v_complex":
            v = v.astype(complex)
        elif which == "v_f16":
            v = v.astype(np.float16)
        else:
            n = n.astype(bool)
    elif kind == "empty":
        which = draw(st.sampled_from(["faces", "all"]))
        f = f[:0]
        if which == "all":
            v, n = v[:0], n[:0]
    elif kind == "degenerate":
        which = draw(st.sampled_from(["point", "line", "repeat"]))
        if which == "point":
            v = np.zeros_like(v)
        elif which == "line":
            v[:, 1:] = 0.0
        else:
            f[:] = f[:, :1]
    elif kind == "zero_normals":
        n = np.zeros_like(n)
    else:
        which = draw(st.sampled_from(["v", "f", "n"]))
        bad = draw(st.sampled_from(["abc", None, [[0, 1, 2]], 3.0]))
        v, f, n = (bad if which == "v" else v), (bad if which == "f" else f), (bad if which == "n" else n)
    mesh.vertices, mesh.faces, mesh.normals = v, f, n
    return kind, mesh


@settings(max_examples=150, **SETTINGS)
@given(base=bases, change=mesh_changes(), mode=st.sampled_from(["phong", "gouraud", "footprint", "quadratic"]))
def test_meshes_fuzz(default_renderer, capfd, base, change, mode):
    light_type, projection, precision = base
    scene = base_scene(light_type, projection)
    scene.objects[0].mesh = change[1]
    kw = {"samples": 4} if mode == "footprint" else {}
    check_contract(default_renderer, scene, capfd, MESH, mode=mode, precision=precision, **kw)


# ---- render keyword options (ShadingOptions fields) and the region ----

OPTION_VALUES = {
    "samples": st.one_of(st.integers(-3, 300), wrong, scalars),
    "max_anisotropy": st.one_of(scalars, wrong),
    "subdivide_angle": st.one_of(scalars, wrong),
    "subdivide_depth": st.one_of(st.integers(-3, 40), wrong, scalars),
    "adaptive": st.one_of(scalars, wrong),
    "max_walk": st.one_of(st.integers(-3, 5000), wrong, scalars),
    "precision": st.one_of(wrong, st.sampled_from(["float16", "double", "FLOAT32"])),
    "pattern": st.one_of(wrong, st.sampled_from(["stratified", "r2", "halton"])),
    "footprint": st.one_of(wrong, st.sampled_from(["quad", "ellipse", "circle"])),
    "normals": st.one_of(wrong, st.sampled_from(["linear", "quadratic", "cubic"])),
    "field": st.one_of(wrong, st.sampled_from(["enlarged", "hybrid", "extend", "x"])),
    "edges": st.one_of(wrong, st.sampled_from(["enlarged", "clip", "neighbours", "x"])),
    "barycentric": st.one_of(wrong, st.sampled_from(["signed", "sides", "kahan", "x"])),
    "specular": st.one_of(wrong, st.sampled_from(["blinn", "phong", "x"])),
}


@settings(max_examples=150, **SETTINGS)
@given(mode=st.sampled_from(["footprint", "supersample", "phong", "toksvig"]),
       change=st.sampled_from(sorted(OPTION_VALUES)).flatmap(lambda k: st.tuples(st.just(k), OPTION_VALUES[k])))
def test_render_options_fuzz(default_renderer, capfd, mode, change):
    name, value = change
    scene = base_scene("directional", "perspective")
    kw = {"samples": 4} if mode in ("footprint", "supersample") else {}
    kw[name] = value
    flag = "--" + name.replace("_", "-")
    pattern = _names(flag, "subdivide", "--mode", "--edges", "--adaptive") if name != "samples" else _names(flag)
    check_contract(default_renderer, scene, capfd, pattern, mode=mode, **kw)


regions = st.one_of(wrong, scalars, st.lists(st.one_of(st.integers(-3, 12), st.sampled_from(ABSURD), wrong),
                                              min_size=0, max_size=6), st.just((0, 0, 8, 6)),
                    st.tuples(st.integers(-1, 9), st.integers(-1, 7), st.integers(-1, 9), st.integers(-1, 7)))


@settings(max_examples=80, **SETTINGS)
@given(region=regions, mode=st.sampled_from(["phong", "footprint"]))
def test_region_fuzz(default_renderer, capfd, region, mode):
    scene = base_scene("directional", "perspective")
    kw = {"samples": 4} if mode == "footprint" else {}
    check_contract(default_renderer, scene, capfd, _names("region"), mode=mode, region=region, **kw)


@pytest.mark.parametrize("a0", [1e-320, 1e-30, 1e-12])
@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_tiny_attenuation_near_the_surface(default_renderer, capfd, a0, precision):
    """1/a0 multiplies the light: a tiny a0 with the light on the surface and a bright light overflows
    the kernel unless the value-range check counts 1/attenuation (found by this fuzz pass)."""
    scene = base_scene("point", "perspective")
    light = scene.lights[0]
    light.position, light.attenuation, light.intensity = (0.0, 0.0, 1.0), (a0, 0.0, 0.0), 1e10
    check_contract(default_renderer, scene, capfd, _names("lights[0]", "[[light]] #1", "[[object]] #1 material"),
                   mode="phong", precision=precision)


def test_a_bright_light_far_from_the_surface_is_not_refused(default_renderer, capfd):
    """The attenuation bound uses the light's distance to the meshes' box: a0 = 1e-40 with a2 = 1
    and the light 2 units from the unit sphere's box attenuates by at most 1/4 (by hand), so
    intensity 1e30 renders, finite, no brighter than 1e30 (kd C + ks) / 4."""
    scene = base_scene("point", "perspective")
    light = scene.lights[0]
    light.position, light.attenuation, light.intensity = (0.0, 0.0, 3.0), (1e-40, 0.0, 1.0), 1e30
    res = check_contract(default_renderer, scene, capfd, "no error expected", mode="phong")
    m = scene.objects[0].material
    assert res is not None
    assert 0.0 < res.rgb.max() <= 1e30 * (m.kd * 0.9 + m.ks) / 4.0 * 1.001


def test_a_black_glossy_material_counts_its_white_highlight(default_renderer, capfd):
    """Colour 0, ks = 1e10 and a light of 1e30: the white highlight reaches 1e40, beyond float32 (the
    clrender model's specular colour is white, not the colour): refused, naming the material."""
    scene = base_scene("directional", "perspective")
    m = scene.objects[0].material
    m.color, m.ks, m.kd = (0.0, 0.0, 0.0), 1e10, 0.0
    scene.lights[0].intensity = 1e30
    with pytest.raises(ClrenderError, match=re.escape("[[object]] #1 material")):
        default_renderer.render(scene, mode="phong")
    assert capfd.readouterr().err == ""
