"""Effect sets and scene-specialised programs (clrender/effects.py, kernels/lighting.h).

The specialised program must compute what the generic one does: both run on
every bench scene and on scenes built here that exercise each switch, on every
device.  Builds are counted: camera moves never rebuild, effect changes do.
"""
from __future__ import annotations

import glob
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from clrender import meshes, programs
from clrender.cli.explain import back_face_analysis, explain_text
from clrender.devices import build_quietly
from clrender.effects import build_defines, derive_effects
from clrender.mesh import closed_outward, winding_number
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

from conftest import assert_finite

ROOT = Path(__file__).resolve().parents[1]
BENCH_SCENES = sorted(glob.glob(str(ROOT / "datasets" / "*.toml")) +
                      glob.glob(str(ROOT / "datasets" / "bench" / "*.toml")))
AGREE = 1e-6  # specialised vs generic, float32: repeated squaring stays within 1.5 ulp of pow()


def sphere(**material) -> SceneObject:
    return SceneObject(meshes.uv_sphere(segments=12, rings=6), Material(**material), "sphere")


def small(scene: Scene, w: int = 40, h: int = 32) -> Scene:
    return scene.with_size(w, h)


def built_scenes() -> dict:
    """Scenes that exercise every specialisation switch (name -> (scene, mode, samples))."""
    many = [Light(direction=(-1, -1, -1)), Light(direction=(1, -0.5, -1), intensity=0.5),
            Light(type="point", position=(2, 3, 4), attenuation=(1.0, 0.1, 0.01)),
            Light(type="point", position=(-3, 1, 2)), Light(type="headlight", intensity=0.3)]
    wavy = SceneObject(meshes.wavy_plane(size=4, resolution=12, amplitude=0.1, frequency=4),
                       Material(color=(0.3, 0.5, 0.8), n=64), "wavy")
    tilted = Camera(position=(0, -3, 2.0), view_up=(0, 0, 1))
    par = replace(tilted, projection="parallel", parallel_scale=1.5)
    return {
        "lights-int-footprint": (Scene([sphere(n=40)], many), "footprint", 16),
        "lights-nonint-phong": (Scene([sphere(n=37.5)], many), "phong", 1),
        "two-exponents-supersample": (Scene([sphere(n=40), SceneObject(meshes.icosphere(0.5, 1,
                                                                                        (0.9, 0.6, 0.5)),
                                                                        Material(n=12))], many[:3]),
                                      "supersample", 4),
        "parallel-wavy-footprint": (Scene([wavy], many[:1], tilted), "footprint", 9),
        "parallel-proj-quadratic": (Scene([wavy], many[2:4], par), "quadratic", 1),
        "parallel-proj-footprint-ellipse": (Scene([wavy], many[:2], par).with_shading(footprint="ellipse"),
                                            "footprint", 16),
        "gouraud-256": (Scene([sphere(n=256)], many[:2]), "gouraud", 1),
        "flat-1": (Scene([sphere(n=1)], many[2:3]), "flat", 1),
        "phong-model": (Scene([sphere(n=200)], many[:2]).with_shading(specular="phong"), "phong", 1),
        "no-specular": (Scene([sphere(ks=0.0, n=33.3)], many[:2]), "footprint", 4),
        # VTK's lighting model (a plotter's scene) drops its specular chain too, headlight included
        "vtk-no-specular": (replace(Scene([sphere(ks=0.0, n=33.3)], many), lighting_model="vtk"), "footprint", 4),
        "vtk-lights-footprint": (replace(Scene([sphere(n=40)], many), lighting_model="vtk"), "footprint", 4),
        "no-diffuse": (Scene([sphere(kd=0.0)], many[:2]), "phong", 1),
        "ambient-only": (Scene([sphere(kd=0.0, ks=0.0)], many[:2]), "footprint", 16),
        "no-lights": (Scene([sphere()], []), "phong", 1),
        "no-ambient": (Scene([sphere(ka=0.0)], many[:1], ambient=0.0), "phong", 1),
    }


# ---- the effect set itself (no device) ----

def test_lights_become_count_and_types():
    fx = derive_effects(built_scenes()["lights-int-footprint"][0])
    d = fx.defines
    assert d["N_LIGHTS"] == 5
    assert [d[f"LIGHT{k}_TYPE"] for k in range(5)] == [0, 0, 1, 1, 0]  # a headlight is directional
    assert d["SPEC_EXPONENT_INT"] == 40
    assert fx.light_types == ("directional", "directional", "point", "point", "headlight")


def test_more_lights_than_typed_switches():
    scene = Scene([sphere()], [Light(type="point", position=(k, 1, 3)) for k in range(10)])
    d = derive_effects(scene).defines
    assert d["N_LIGHTS"] == 10 and "LIGHT7_TYPE" in d and "LIGHT8_TYPE" not in d


@pytest.mark.parametrize("exponents, expected", [
    ((40, 40), 40), ((40, 41), None), ((37.5,), None), ((256,), 256), ((257,), None), ((0,), 0),
])
def test_exponent_only_when_shared_integer(exponents, expected):
    objs = [sphere(n=n) for n in exponents]
    assert derive_effects(Scene(objs)).exponent == expected
    assert derive_effects(Scene(objs)).defines.get("SPEC_EXPONENT_INT") == expected


def test_materials_without_specular_do_not_block_the_exponent():
    scene = Scene([sphere(n=40), sphere(ks=0.0, n=3.7)])
    assert derive_effects(scene).defines["SPEC_EXPONENT_INT"] == 40


def test_terms_switch_off_only_when_every_material_lacks_them():
    d = derive_effects(Scene([sphere(ks=0.0), sphere(ks=0.5)])).defines
    assert "NO_SPECULAR" not in d and "NO_DIFFUSE" not in d and "NO_AMBIENT" not in d
    d = derive_effects(Scene([sphere(ks=0.0), sphere(ks=0.0, kd=0.3)])).defines
    assert d["NO_SPECULAR"] and "SPEC_EXPONENT_INT" not in d
    assert derive_effects(Scene([sphere(kd=0.0)])).defines["NO_DIFFUSE"]
    assert derive_effects(Scene([sphere()], ambient=0.0)).defines["NO_AMBIENT"]
    assert derive_effects(Scene([sphere(ka=0.0)])).defines["NO_AMBIENT"]


def test_unlit_scene_compiles_the_light_loop_out_and_skips_the_footprint():
    scene, mode, samples = built_scenes()["ambient-only"]
    fx = derive_effects(scene, scene.shading.with_(mode=mode, samples=samples))
    assert fx.defines["N_LIGHTS"] == 0 and not fx.footprint
    assert derive_effects(Scene([sphere()], [])).defines["N_LIGHTS"] == 0
    lit = derive_effects(Scene([sphere()]), Scene([sphere()]).shading.with_(mode="footprint", samples=16))
    assert lit.footprint


def test_single_material_only_when_all_equal():
    assert derive_effects(Scene([sphere(), sphere()])).defines["SINGLE_MATERIAL"]
    two = derive_effects(Scene([sphere(), sphere(kd=0.5)]))
    assert "SINGLE_MATERIAL" not in two.defines and two.materials == 2


def test_effect_set_ignores_the_camera_pose():
    a = Scene([sphere()], [Light(type="headlight"), Light(type="point")])
    b = replace(a, camera=Camera(position=(3, -2, 1), focal_point=(0.1, 0, 0), view_angle=50))
    assert derive_effects(a).defines == derive_effects(b).defines


# ---- back faces (explain's reason for two-sided lighting) ----

def test_closed_meshes_are_recognised():
    assert closed_outward(*_vf(meshes.uv_sphere()))[0]
    assert closed_outward(*_vf(meshes.icosphere()))[0]
    assert closed_outward(*_vf(meshes.torus()))[0]
    assert not closed_outward(*_vf(meshes.plane()))[0]
    v, f = _vf(meshes.icosphere())
    assert not closed_outward(v, f[:, ::-1])[0]  # inside out
    assert not closed_outward(v, f[1:])[0]       # a hole


def _vf(mesh):
    return mesh.vertices, mesh.faces


def test_winding_number_inside_and_outside():
    v, f = _vf(meshes.icosphere(radius=1.0, subdivisions=2))
    assert winding_number(np.zeros(3), v, f) == pytest.approx(1.0, abs=1e-9)
    assert winding_number(np.array([0.0, 0.0, 3.0]), v, f) == pytest.approx(0.0, abs=1e-9)


def test_back_face_analysis():
    outside = Scene([sphere()])
    assert back_face_analysis(outside)[0] is False
    inside = replace(outside, camera=Camera(position=(0, 0, 0.2), focal_point=(0, 0, -1),
                                            clipping_range=(0.01, 10.0)))
    visible, why = back_face_analysis(inside)
    assert visible and ("inside" in why or "near plane" in why)
    assert back_face_analysis(Scene([SceneObject(meshes.plane())]))[0] is True


# ---- programs: specialised equals generic ----

def _agree(renderer, scene, mode, samples):
    spec = renderer.render(scene, mode=mode, samples=samples)
    gen = renderer.render(scene, mode=mode, samples=samples, specialize=False)
    assert_finite(spec.rgb, "specialised")
    assert_finite(gen.rgb, "generic")
    assert spec.info["specialized"] and not gen.info["specialized"]
    diff = float(np.abs(spec.rgb.astype(np.float64) - gen.rgb).max())
    assert diff <= AGREE, f"specialised and generic differ by {diff:.2e}"
    assert gen.rgb.max() > 0.01  # not a comparison of two black images
    return spec, gen


@pytest.mark.parametrize("name", list(built_scenes()))
def test_specialised_matches_generic_built(renderer, name):
    scene, mode, samples = built_scenes()[name]
    _agree(renderer, small(scene), mode, samples)


@pytest.mark.parametrize("path", BENCH_SCENES, ids=[Path(p).stem for p in BENCH_SCENES])
def test_specialised_matches_generic_bench(renderer, path):
    scene = Scene.from_file(path)
    mode = scene.shading.mode
    samples = scene.shading.samples if mode in ("footprint", "supersample") else 1
    _agree(renderer, small(scene, 48, 40), mode, min(samples, 16) if mode != "supersample" else 4)


def test_specialised_matches_generic_float64(default_renderer):
    scene, mode, samples = built_scenes()["lights-int-footprint"]
    scene = small(scene).with_shading(precision="float64")
    spec = default_renderer.render(scene, mode=mode, samples=samples)
    gen = default_renderer.render(scene, mode=mode, samples=samples, specialize=False)
    assert np.abs(spec.rgb_native - gen.rgb_native).max() <= 1e-12


def test_spec_pow_matches_pow_and_float64(device_index):
    """The build-time exponent's repeated squaring against pow() and float64 x**n."""
    import pyopencl as cl

    from clrender.devices import context_and_queue

    ctx, q = context_and_queue(device_index)
    src = ('#include "lighting.h"\n__kernel void f(global const float *x, float n, global float *y)'
           '{ int i = get_global_id(0); y[i] = spec_pow(x[i], n); }')
    x = np.concatenate([np.linspace(0, 1, 4001), 1 - np.logspace(-8, -1, 200), [1 + 2 ** -23]]).astype(np.float32)
    mf = cl.mem_flags
    xb = cl.Buffer(ctx, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=x)
    yb = cl.Buffer(ctx, mf.WRITE_ONLY, x.nbytes)
    for n in (1, 2, 3, 40, 100, 255, 256):
        out = {}
        for label, opts in (("int", [f"-DSPEC_EXPONENT_INT={n}"]), ("pow", [])):
            prg = build_quietly(cl.Program(ctx, src), options=opts + [f"-I{programs.kernel_dir()}"])
            prg.f(q, x.shape, None, xb, np.float32(n), yb)
            out[label] = np.empty_like(x)
            cl.enqueue_copy(q, out[label], yb)
        exact = x.astype(np.float64) ** n
        assert np.abs(out["int"] - exact).max() <= 2.5e-7, n
        assert np.abs(out["int"] - out["pow"]).max() <= 4e-7, n


# ---- the builder: camera moves reuse, effect changes rebuild ----

def test_camera_move_never_rebuilds(default_renderer):
    scene = small(Scene([sphere(n=40)], [Light(type="headlight"), Light(type="point", position=(1, 2, 3))]))
    for specialize in (True, False):
        default_renderer.render(scene, mode="footprint", samples=4, specialize=specialize)
        before = programs.build_count
        for k in range(3):
            moved = replace(scene, camera=Camera(position=(0.5 * k, -1.0 - k, 4.0 - 0.3 * k),
                                                 focal_point=(0.1 * k, 0, 0), view_angle=30 + 5 * k))
            res = default_renderer.render(moved, mode="footprint", samples=4, specialize=specialize)
            assert_finite(res.rgb)
        assert programs.build_count == before, "a camera move rebuilt the shading program"


def test_effect_change_rebuilds_specialised_only(default_renderer):
    base = small(Scene([sphere(n=40)]))
    for scene in (base, replace(base, objects=[sphere(n=41)])):
        default_renderer.render(scene, mode="phong", specialize=False)
    before = programs.build_count
    default_renderer.render(replace(base, objects=[sphere(n=17)]), mode="phong", specialize=False)
    assert programs.build_count == before, "the generic program reads the exponent from a buffer"
    default_renderer.render(replace(base, objects=[sphere(n=43)]), mode="phong")
    assert programs.build_count == before + 1, "a new exponent is a new effect set"
    default_renderer.render(replace(base, objects=[sphere(n=43)]), mode="phong")
    assert programs.build_count == before + 1, "the same effect set is memoised"
    default_renderer.render(replace(base, lights=[Light(), Light(type="point")], objects=[sphere(n=43)]),
                            mode="phong")
    assert programs.build_count == before + 2, "another light is a new effect set"


# ---- explain ----

EFFECT_NAMES = ("lights", "materials", "ambient", "diffuse", "specular", "specular model", "exponent", "view vectors",
                "normals", "footprint", "two-sided", "colour", "back material")


def test_explain_text_names_every_effect_and_reason():
    scene = built_scenes()["lights-int-footprint"][0].with_shading(mode="footprint", samples=16)
    text = explain_text(scene, lanes=16)
    for name in EFFECT_NAMES:
        assert f"  {name} " in text, name
    assert text.count("why:") == len(EFFECT_NAMES)
    spec = next(ln for ln in text.splitlines() if ln.strip().startswith("specialised:"))
    gen = next(ln for ln in text.splitlines() if ln.strip().startswith("generic:"))
    assert "-DSPEC_EXPONENT_INT=40" in spec and "-DN_LIGHTS=5" in spec and "-DLIGHT2_TYPE=1" in spec
    assert "SPEC_EXPONENT_INT" not in gen and "N_LIGHTS" not in gen and "-DMODE_FOOTPRINT" in gen


def test_explain_reasons_follow_the_scene():
    text = explain_text(small(Scene([sphere(ks=0.0, kd=0.0)], [])))
    assert "NO_SPECULAR" in text and "the scene has no lights" in text and "-DN_LIGHTS=0" in text
    assert "not an integer" in explain_text(Scene([sphere(n=12.5)]))


def test_explain_names_the_colour_switches_the_renderer_builds(default_renderer):
    """explain's colour effects (clrender/effects.py colour_defines, from the scene) are the switches
    the renderer builds from the prepared buffers (clrender/shade.py color_defines), in both builds:
    a plain scene, per-vertex RGB, a texture, a back-face material."""
    from dataclasses import replace

    from clrender.effects import build_defines, colour_defines
    from clrender.prepare import pack_materials
    from clrender.scene import ColorData, Material
    from clrender.shade import color_defines

    base = small(Scene([sphere()]))
    obj = base.objects[0]
    n = obj.mesh.n_vertices
    uv = np.c_[np.linspace(0.0, 1.0, n), np.linspace(1.0, 0.0, n), np.zeros(n)]
    scenes = {
        "plain": (base, set()),
        "rgb": (replace(base, objects=[replace(obj, colors=ColorData("rgb", np.full((n, 3), 0.5)))]), {"COLOR_DATA"}),
        "texture": (replace(base, objects=[replace(obj, colors=ColorData("texture", uv, np.full((2, 2, 3), 0.5)))]),
                    {"COLOR_DATA", "COLOR_TEXTURE"}),
        "back": (replace(base, objects=[replace(obj, material=replace(obj.material, backface=Material((0.2, 0.9, 0.2))))]),
                 {"BACK_MATERIAL"}),
    }
    for name, (scene, want) in scenes.items():
        built = color_defines(default_renderer.prepare(scene, scene.shading), pack_materials(scene))
        assert set(built) == want == set(colour_defines(scene)), name
        for specialize in (True, False):
            assert want <= set(build_defines(scene, scene.shading, 8, specialize)), (name, specialize)
        text = explain_text(scene)
        assert all(f"-D{k}" in text for k in want) and (want or "-DCOLOR_DATA" not in text), name


def test_explain_names_the_sample_order_of_supersample():
    """SAMPLE_SORT (clrender/shade.py sample_order_defines), which the renderer builds supersample
    with, is in explain's build options for supersample and in no other mode's."""
    scene = small(Scene([sphere()]))
    for mode, want in (("supersample", True), ("footprint", False), ("phong", False)):
        shaded = scene.with_shading(mode=mode, samples=4 if mode != "phong" else 1)
        for specialize in (True, False):
            assert ("SAMPLE_SORT" in build_defines(shaded, shaded.shading, 8, specialize)) == want, mode
        assert ("-DSAMPLE_SORT" in explain_text(shaded)) == want, mode


SCENE_TOML = """
[render]
width = 32
height = 24
[camera]
position = [0.0, 0.0, 4.0]
[[light]]
type = "point"
position = [2.0, 2.0, 3.0]
[[light]]
type = "headlight"
[[object]]
mesh = "uv_sphere"
params = { radius = 1.0, segments = 12, rings = 6 }
material = { color = [1.0, 0.6, 0.2], ka = 0.2, kd = 0.7, ks = 0.5, n = 64 }
"""


def test_explain_cli(tmp_path, capsys):
    from clrender.cli.main import main

    path = tmp_path / "s.toml"
    path.write_text(SCENE_TOML)
    assert main(["explain", str(path), "--mode", "footprint", "--samples", "16"]) == 0
    out = capsys.readouterr().out
    for name in EFFECT_NAMES:
        assert f"  {name} " in out
    assert "-DSPEC_EXPONENT_INT=64" in out and "-DLIGHT0_TYPE=1" in out and "-DLIGHT1_TYPE=0" in out


def test_explain_cli_missing_scene_is_one_line(tmp_path, capsys):
    from clrender.cli.main import main

    assert main(["explain", str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope.toml" in err[0]
