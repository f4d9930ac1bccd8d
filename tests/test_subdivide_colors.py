"""Colour from data and the other per-triangle data through the 90-degree rule's subdivision
(fields "enlarged" and "hybrid"), every device: the kernel image against the float64 oracle
rendering the same subdivided triangles with the colour data carried by the oracle itself
(clrender/oracle/core.py surface_data: each face's data found on the original surface by
geometry, not by clrender/subdivide.py); the colour at each point unchanged by the subdivision
(unlit, one centre sample); back-face materials and culling carried through the material index.
The carry itself (numpy) is tested in tests/test_subdivide.py."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as ref
from clrender.errors import OptionError
from clrender.mesh import Mesh
from clrender.scene import (Camera, ColorData, Light, Material, RenderSettings, Scene, SceneObject,
                            ShadingOptions)
from conftest import assert_finite
from test_colors import BACKGROUND, _table, color_scene
from test_footprint import centre_faces


# --------------------------------------------------------------------------
# the kernels with colour data and a subdividing field, against the float64 oracle
# --------------------------------------------------------------------------
def cell_coloured(mesh, offset):
    """``mesh`` with a vertex of its own per face corner (how cell colours come from PyVista:
    clrender/plotter/colormap.py) and one RGB colour per face: the data jumps at every edge."""
    v = mesh.vertices[mesh.faces].reshape(-1, 3) + np.asarray(offset)
    nrm = mesh.normals[mesh.faces].reshape(-1, 3)
    split = Mesh(v, np.arange(v.shape[0], dtype=np.int32).reshape(-1, 3), nrm, name="cells")
    rng = np.random.default_rng(11)
    return split, np.repeat(rng.uniform(0.1, 0.9, size=(mesh.n_faces, 3)), 3, axis=0)


def subdivided_colour_scene(W=72, H=54):
    """test_colors.color_scene's per-vertex RGB sphere, colour-table sphere (NaN rows, end texels)
    and unlit sphere, plus a sphere of cell colours -- all coarse enough to break the rule."""
    scene = color_scene(W, H)
    cells, rgb = cell_coloured(meshes.uv_sphere(0.4, 8, 4), (0.1, -0.4, 0.95))
    obj = SceneObject(cells, Material((0.5, 0.5, 0.5), 0.25, 0.65, 0.5, 15.0), "cells", ColorData("rgb", rgb))
    return replace(scene, objects=scene.objects + [obj])


def object_meshes(prepared, n_objects):
    """The prepared (subdivided) triangles of each object, for the oracle's ``meshes``."""
    return [Mesh(prepared.vertices, prepared.faces[prepared.tri_material == k], prepared.normals)
            for k in range(n_objects)]


_colour_refs: dict = {}


@pytest.mark.parametrize("field", ["enlarged", "hybrid"])
def test_colour_data_through_the_subdivision_matches_the_oracle(renderer, field):
    """Colour from data (RGB per vertex, colour table, cell colours, unlit) with a subdividing field:
    the subdivision really happens (more triangles, none left breaking the rule), the image is
    finite, and it matches the oracle rendering the same triangles with the colour data carried
    by the oracle itself (clrender/oracle: the original faces' data at each corner, found by
    geometry, not by clrender's subdivision)."""
    scene = subdivided_colour_scene()
    kw = {"samples": 9, "field": field}
    opts = ShadingOptions(mode="footprint", **kw)
    res = renderer.render(scene, mode="footprint", **kw)
    assert_finite(res.rgb)
    prepared = renderer.prepare(scene, opts)
    n_in = sum(o.mesh.n_faces for o in scene.objects)
    assert res.info["triangles_in"] == n_in and res.info["rule_breakers_left"] == 0
    assert prepared.n_triangles == n_in + res.info["triangles_added"] > 1.5 * n_in
    assert prepared.tri_attr.shape == (prepared.n_triangles, 9) and np.isfinite(prepared.tri_attr).all()
    if field not in _colour_refs:
        _colour_refs[field] = ref.render_reference(scene, opts, meshes=object_meshes(prepared, len(scene.objects)))
    want = _colour_refs[field]
    agree = centre_faces(renderer, scene, opts) == want["face"]
    assert agree.mean() > 0.99, "the raster and the oracle see different triangles"
    interior = agree & (want["face"] >= 0)
    assert interior.sum() > 1000
    # every object is seen, the cell sphere included
    seen = prepared.tri_material[want["face"][interior]]
    assert set(np.unique(seen).tolist()) == {0, 1, 2, 3}
    err = np.abs(res.rgb - want["rgb"]).max(axis=-1)[interior]
    step = np.abs(np.diff(_table()[0], axis=0)).max()  # a texel boundary either side of a sample
    assert (err <= 1e-4).mean() >= 0.995, f"{(err > 1e-4).mean():.3%} off, max {err.max():.2e}"
    assert err.max() <= step + 1e-4, f"max error {err.max():.3f}"
    # and the colour data shows: the same render without it differs
    plain = replace(scene, objects=[SceneObject(o.mesh, o.material, o.name) for o in scene.objects])
    assert np.abs(renderer.render(plain, mode="footprint", **kw).rgb - res.rgb).max() > 0.3


def test_colour_unchanged_by_the_subdivision_in_the_kernel(renderer):
    """Unlit (the pixel is (ka + kd) x the data colour, no normal involved) with one footprint sample
    at the centre: field enlarged (subdivided) and extend (not) give the same image -- the colour
    at each visible point is unchanged by the subdivision.  Texel-boundary flips allowed on 0.5%."""
    scene = subdivided_colour_scene()
    unlit = replace(scene, objects=[replace(o, material=replace(o.material, lighting=False))
                                    for o in scene.objects])
    a = renderer.render(unlit, mode="footprint", samples=1, field="enlarged")
    b = renderer.render(unlit, mode="footprint", samples=1, field="extend")
    assert a.info["triangles_added"] > 0 and "triangles_added" not in b.info
    assert_finite(a.rgb)
    err = np.abs(a.rgb - b.rgb).max(axis=-1)
    assert (err <= 1e-5).mean() >= 0.995 and np.count_nonzero(err > 0) < err.size
    assert err.max() <= np.abs(np.diff(_table()[0], axis=0)).max() + 1e-5


@pytest.mark.parametrize("field", ["enlarged", "hybrid"])
def test_back_face_and_culling_through_the_subdivision(renderer, field):
    """The material index rides through the subdivision, and with it the back-face material and
    the culling code: a coarse wavy plate seen from below (back-face material) against the oracle
    on the subdivided triangles, and culling its back leaves exactly the background."""
    back = Material((0.9, 0.2, 0.1), 0.3, 0.5, 0.8, 6.0)
    plate = meshes.uv_sphere(0.8, 10, 5)
    keep = plate.vertices[plate.faces].mean(axis=1)[:, 2] < 0.0          # the lower half: an open bowl
    bowl = Mesh(plate.vertices, plate.faces[keep], plate.normals)
    obj = SceneObject(bowl, Material((0.2, 0.5, 0.9), 0.2, 0.7, 0.3, 30.0, backface=back), "bowl")
    scene = Scene(objects=[obj], lights=[Light("directional", direction=(0.3, -0.2, -1.0))],
                  camera=Camera(position=(0.4, -2.6, 1.2), focal_point=(0, 0, -0.35), view_up=(0, 0, 1)),
                  ambient=0.3, render=RenderSettings(64, 48, BACKGROUND))
    kw = {"samples": 9, "field": field}
    opts = ShadingOptions(mode="footprint", **kw)
    res = renderer.render(scene, mode="footprint", **kw)
    assert_finite(res.rgb)
    prepared = renderer.prepare(scene, opts)
    assert res.info["triangles_added"] > 0
    want = ref.render_reference(scene, opts, meshes=object_meshes(prepared, 1))
    agree = centre_faces(renderer, scene, opts) == want["face"]
    assert agree.mean() > 0.99
    interior = agree & (want["face"] >= 0)
    assert interior.sum() > 600
    assert np.abs(res.rgb - want["rgb"]).max(axis=-1)[interior].max() < 1e-4
    # which pixels see a triangle's back: its geometric normal away from the eye
    A, B, C = (prepared.vertices[prepared.faces[:, k]] for k in range(3))
    ng = np.cross(B - A, C - A)
    eye = np.array(scene.camera.position)
    facing = np.einsum("ij,ij->i", ng, eye - (A + B + C) / 3.0)
    back_px = interior & (facing[np.maximum(want["face"], 0)] < 0)
    front_px = interior & (facing[np.maximum(want["face"], 0)] > 0)
    assert back_px.sum() > 200 and front_px.sum() > 100
    one = replace(scene, objects=[replace(obj, material=replace(obj.material, backface=None))])
    diff = np.abs(renderer.render(one, mode="footprint", **kw).rgb - res.rgb).max(axis=-1)
    assert diff[back_px].min() > 0.05 and diff[front_px].max() < 1e-6, "the back-face material shows, only there"
    # culling the back: the background exactly where the back was seen, the front kept
    culled = replace(scene, objects=[replace(obj, material=replace(obj.material, culling="back"))])
    img = renderer.render(culled, mode="footprint", **kw).rgb
    assert_finite(img)
    bg = np.all(np.abs(img - np.array(BACKGROUND)) < 1e-6, axis=-1)
    assert bg[back_px].all() and not bg[front_px].any()


def test_oracle_surface_data():
    """The oracle's carry: its own faces map to themselves (data unchanged), points of a face's
    interior to that face, and a mesh off the surface is refused with one line."""
    mesh = meshes.uv_sphere(0.7, 10, 6)
    vals = np.random.default_rng(2).normal(size=(mesh.n_vertices, 3))
    corners = mesh.vertices[mesh.faces]
    np.testing.assert_array_equal(ref.containing_faces(mesh, corners.mean(axis=1)), np.arange(mesh.n_faces))
    np.testing.assert_allclose(ref.surface_data(mesh, vals, corners), vals[mesh.faces], atol=1e-12)
    with pytest.raises(OptionError, match="lies on no face"):
        ref.surface_data(mesh, vals, 1.1 * corners)
