"""Device record layouts: clrender/layout.py against the kernel headers, and the host packers
against clrender/layout.py.  An offset changed on either side alone fails here.

No OpenCL device is needed: the headers are parsed as text, the packers run on numpy.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from clrender import layout, meshes
from clrender.camera import ray_camera
from clrender.layout import CAMERA, LIGHT, LIGHT_KINDS, MATERIAL, TRIANGLE
from clrender.lights import pack_lights
from clrender.prepare import pack_materials, pack_triangles
from clrender.programs import kernel_dir
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

DEFINE = re.compile(r"^\s*#define\s+([A-Z][A-Z0-9_]*)\s+(\d+)\b", re.M)


def header_defines(name: str) -> dict:
    """Every integer ``#define NAME value`` of a kernel header (comments do not hide a define)."""
    return {k: int(v) for k, v in DEFINE.findall((kernel_dir() / name).read_text())}


@pytest.mark.parametrize("name", sorted(layout.defines()))
def test_every_layout_define_is_in_its_header_with_the_same_value(name):
    value, header = layout.defines()[name]
    found = header_defines(header)
    assert name in found, f"kernels/{header} has no #define {name} (clrender/layout.py says {value})"
    assert found[name] == value, f"kernels/{header}: #define {name} {found[name]}, clrender/layout.py: {value}"


@pytest.mark.parametrize("rec", layout.RECORDS, ids=lambda r: r.prefix)
def test_no_header_holds_a_record_offset_the_layout_does_not_know(rec):
    """A field added to a header by hand, not in clrender/layout.py, fails too."""
    known = set(layout.defines())
    prefix = rec.prefix + "_"
    for header in sorted({r.header for r in layout.RECORDS}):
        extra = {k for k in header_defines(header) if k.startswith(prefix) and k not in known}
        # LIGHT0_TYPE-style specialisation switches and TRI_* feature switches are not offsets
        extra = {k for k in extra if not re.fullmatch(r"LIGHT\d_TYPE|TRI_TRANSPOSE|TRI_SPAN_MAX", k)}
        assert not extra, f"kernels/{header}: {sorted(extra)} are not in clrender/layout.py {rec.prefix}"


def test_fields_do_not_overlap_and_fit_the_stride():
    for rec in layout.RECORDS:
        taken = np.zeros(rec.stride, int)
        for name in rec.fields:
            taken[rec.span(name)] += 1
        assert taken.max() == 1, f"{rec.prefix}: overlapping fields"


def test_the_light_type_ladder_has_one_rung_per_typed_light():
    text = (kernel_dir() / LIGHT.header).read_text()
    rungs = sorted(int(k) for k in re.findall(r"#ifdef LIGHT(\d+)_TYPE", text))
    assert rungs == list(range(layout.MAX_TYPED_LIGHTS)), rungs


def test_triangle_packer_writes_each_field_where_the_layout_says():
    rng = np.random.default_rng(3)
    vertices = rng.normal(size=(3, 3))
    normals = rng.normal(size=(3, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    data = pack_triangles(vertices, np.array([[0, 1, 2]]), normals)[0]
    A, B, C = vertices
    NA, NB, NC = normals
    np.testing.assert_array_equal(data[TRIANGLE.span("A")], A)
    np.testing.assert_array_equal(data[TRIANGLE.span("C")], C)
    np.testing.assert_array_equal(data[TRIANGLE.span("NB")], NB)
    np.testing.assert_allclose(data[TRIANGLE.span("EB")], 2 * B - A)          # eq. (4)
    np.testing.assert_allclose(data[TRIANGLE.span("ENB")], 2 * (NA @ NB) * NB - NA)  # eq. (5)
    ng = np.cross(B - A, C - A)
    np.testing.assert_allclose(data[TRIANGLE.span("NG")], ng / np.linalg.norm(ng))


def _scene(**kw) -> Scene:
    material = Material(color=(0.1, 0.2, 0.3), ka=0.4, kd=0.5, ks=0.6, n=7.0)
    return Scene(objects=[SceneObject(meshes.icosphere(1.0, 1), material)], render=RenderSettings(8, 6), **kw)


def test_material_and_light_packers_follow_the_layout():
    mats = pack_materials(_scene())[0]
    np.testing.assert_array_equal(mats[MATERIAL.span("COLOR")], [0.1, 0.2, 0.3])
    assert (mats[MATERIAL.KA], mats[MATERIAL.KD], mats[MATERIAL.KS], mats[MATERIAL.N]) == (0.4, 0.5, 0.6, 7.0)
    light = Light(type="point", position=(1.0, 2.0, 3.0), color=(0.5, 0.25, 1.0), intensity=2.0,
                  attenuation=(1.0, 0.5, 0.25))
    row = pack_lights(_scene(lights=[light]), np.array([0.0, 0.0, -1.0]))[0]
    assert row[LIGHT.TYPE] == LIGHT_KINDS["POINT"]
    np.testing.assert_array_equal(row[LIGHT.span("VEC")], [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(row[LIGHT.span("COLOR")], [1.0, 0.5, 2.0])
    np.testing.assert_array_equal(row[LIGHT.span("ATTEN")], [1.0, 0.5, 0.25])


def test_camera_packer_follows_the_layout():
    scene = _scene(camera=Camera(position=(0.0, 0.0, 5.0)))
    cam = ray_camera(scene)
    packed = cam.packed()
    assert packed.shape == (CAMERA.stride,)
    np.testing.assert_array_equal(packed[CAMERA.span("EYE")], cam.eye)
    np.testing.assert_array_equal(packed[CAMERA.span("F")], cam.f)
    np.testing.assert_array_equal(packed[CAMERA.span("DX")], cam.Dx)
    np.testing.assert_allclose(cam.eye, [0.0, 0.0, 5.0])
