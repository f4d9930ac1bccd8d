"""clrender's phong render of a PyVista scene equals VTK's own render of it.

VTK renders offscreen (EGL, Mesa llvmpipe) with MSAA off; clrender renders
``Scene.from_plotter(plotter)`` on every OpenCL device.  Compared are the
pixels more than 2 px from a silhouette (coverage edges and object
boundaries): mean |difference| below 0.5/255 and at least 99.9% of them within
1/255, for perspective and parallel cameras, the light kit, a positional spot
light, VTK's lone-headlight shader, back faces, quads, strips, an actor
transform and flat interpolation, textures (a plane and a globe, repeat and clamp,
nearest and linear).  Also: the genuine VTK Gouraud
(clrender/plotter/gouraud.py) against clrender's gouraud mode, and the round trip
scene -> plotter -> scene.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from conftest import assert_finite

pv = pytest.importorskip("pyvista")

from clrender import Material, SceneObject  # noqa: E402
from clrender.output import to_uint8  # noqa: E402
from clrender.plotter.convert import from_plotter, to_plotter  # noqa: E402

SIZE = 96
MARGIN = 2  # px kept away from silhouettes


def _vtk_works() -> bool:
    try:
        p = pv.Plotter(off_screen=True, window_size=(16, 16))
        p.add_mesh(pv.Sphere())
        img = p.screenshot(return_img=True)
        p.close()
        return img is not None and img.shape[:2] == (16, 16)
    except Exception:  # no OpenGL context at all (no EGL, no display)
        return False


pytestmark = pytest.mark.skipif(not _vtk_works(), reason="VTK cannot render offscreen here")


def dilate(mask: np.ndarray, r: int) -> np.ndarray:
    """Binary dilation by a (2r+1)^2 square."""
    p = np.pad(mask, r)
    out = np.zeros_like(mask)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            out |= p[dy:dy + mask.shape[0], dx:dx + mask.shape[1]]
    return out


def object_ids(renderer, scene) -> np.ndarray:
    """Which object each pixel shows (0 = background), from clrender renders with flat id colours."""
    objs = [SceneObject(o.mesh, Material(color=((k + 1) / 255.0, 0.0, 0.0), ka=1.0, kd=0.0, ks=0.0, n=1.0), o.name)
            for k, o in enumerate(scene.objects)]
    flat = replace(scene, objects=objs, lights=[], ambient=1.0,
                   render=replace(scene.render, background=(0.0, 0.0, 0.0)))
    return to_uint8(renderer.render(flat, mode="phong").rgb)[..., 0].astype(int)


def compared_pixels(ids: np.ndarray, vtk_img: np.ndarray, background) -> np.ndarray:
    """Pixels more than MARGIN px from any silhouette of clrender's or VTK's coverage."""
    bg = np.all(vtk_img == to_uint8(np.asarray(background)), axis=2)
    edges = np.zeros_like(bg)
    for labels in (ids, np.where(bg, 0, 1)):
        for k in np.unique(labels):
            m = labels == k
            edges |= dilate(m, MARGIN) & dilate(~m, MARGIN)
    return ~edges & (ids > 0)


def _plotter(parallel=False, lighting="light kit"):
    p = pv.Plotter(off_screen=True, window_size=(SIZE, SIZE), lighting=lighting)
    p.disable_anti_aliasing()
    p.set_background((0.2, 0.4, 0.6))  # exact in uint8
    if parallel:
        p.enable_parallel_projection()
    return p


def _wavy_quads():
    """A non-planar quad surface (VTK draws each quad as a fan from its first vertex)."""
    n = 9
    x, y = np.meshgrid(np.linspace(-1.5, 1.5, n), np.linspace(-1.5, 1.5, n))
    z = 0.12 * np.sin(2.0 * x) * np.cos(1.5 * y) - 0.6
    idx = np.arange(n * n).reshape(n, n)
    quads = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], axis=-1).reshape(-1, 4)
    faces = np.hstack([np.full((quads.shape[0], 1), 4), quads]).ravel()
    surface = pv.PolyData(np.column_stack([x.ravel(), y.ravel(), z.ravel()]), faces)
    return surface.compute_normals(cell_normals=False, split_vertices=False, auto_orient_normals=False)


def case_sphere_kit(parallel):
    p = _plotter(parallel)
    p.add_mesh(pv.Sphere(radius=0.8, theta_resolution=24, phi_resolution=16), color=(0.9, 0.6, 0.3),
               smooth_shading=True, ambient=0.1, diffuse=0.8, specular=0.6, specular_power=20)
    p.camera_position = [(1.6, 1.1, 2.4), (0, 0, 0), (0, 1, 0)]
    if parallel:
        p.camera.parallel_scale = 1.1
    return p


def case_spot_ground(parallel):
    p = _plotter(parallel, lighting="none")
    p.add_mesh(pv.Sphere(radius=0.5, theta_resolution=20, phi_resolution=14), color=(0.4, 0.8, 0.5),
               smooth_shading=True, ambient=0.15, diffuse=0.75, specular=0.5, specular_power=12)
    p.add_mesh(_wavy_quads(), color=(0.8, 0.8, 0.9), smooth_shading=True, ambient=0.1, diffuse=0.9,
               specular=0.3, specular_power=8)
    p.add_light(pv.Light(position=(1.0, -1.2, 1.6), focal_point=(-0.1, 0.3, -0.6), positional=True,
                         cone_angle=28.0, exponent=2.0, intensity=1.3, attenuation_values=(0.6, 0.2, 0.05)))
    p.add_light(pv.Light(position=(-1, 1, 0.5), focal_point=(0, 0, 0), light_type="scene light", intensity=0.3,
                         color=(1.0, 0.9, 0.8)))
    p.camera_position = [(0.5, -2.6, 1.6), (0, 0, -0.2), (0, 0, 1)]
    if parallel:
        p.camera.parallel_scale = 1.4
    return p


def case_headlight_backfaces():
    """VTK's lone-headlight shader; the inside of an open, rotated hemisphere."""
    p = _plotter(lighting="none")
    hemi = pv.Sphere(radius=1.0, theta_resolution=24, phi_resolution=16, start_phi=0, end_phi=100)
    actor = p.add_mesh(hemi, color=(0.3, 0.7, 0.9), smooth_shading=True, ambient=0.1, specular=0.5,
                       specular_power=15)
    actor.orientation = (20.0, 0.0, 10.0)
    actor.position = (0.1, 0.0, 0.0)
    p.add_light(pv.Light(light_type="headlight"))
    p.camera_position = [(1.2, -1.0, -3.6), (0, 0, 0.2), (0, 1, 0)]
    return p


def case_flat_strips():
    """Flat interpolation (VTK's derivative face normals) of a triangle-strip mesh."""
    p = _plotter()
    p.add_mesh(pv.Sphere(radius=0.8, theta_resolution=12, phi_resolution=8).strip(), color=(0.9, 0.5, 0.6),
               ambient=0.1, specular=0.4, specular_power=10)
    p.camera_position = [(1.6, 1.1, 2.4), (0, 0, 0), (0, 1, 0)]
    return p


def case_smooth_strips():
    """Phong interpolation of a triangle-strip mesh: each strip's alternating winding decides which
    side of its triangles faces the light (a strip read without alternation is lit from behind)."""
    p = _plotter()
    strips = pv.Sphere(radius=0.8, theta_resolution=14, phi_resolution=10).strip()
    assert strips.n_strips > 0 and strips.GetPolys().GetNumberOfCells() == 0
    p.add_mesh(strips, color=(0.5, 0.8, 0.6), smooth_shading=True, ambient=0.1, specular=0.5,
               specular_power=12)
    p.camera_position = [(1.4, -1.2, 2.2), (0, 0, 0), (0, 1, 0)]
    return p


def case_nonuniform_scale():
    """An actor scaled (3, 0.5, 1) and rotated: normals move by the inverse transpose of its matrix."""
    p = _plotter(lighting="none")
    actor = p.add_mesh(pv.Sphere(radius=0.5, theta_resolution=28, phi_resolution=20), color=(0.85, 0.7, 0.4),
                       smooth_shading=True, ambient=0.1, diffuse=0.8, specular=0.6, specular_power=18)
    actor.scale = (2.4, 0.6, 1.0)
    actor.orientation = (25.0, 10.0, 30.0)
    p.add_light(pv.Light(position=(1.5, 2.0, 3.0), focal_point=(0, 0, 0), light_type="scene light"))
    p.camera_position = [(0.4, -0.3, 3.6), (0, 0, 0), (0, 1, 0)]
    return p


def case_horizontal_view_angle(window=(SIZE + 40, SIZE - 24)):
    """A non-square window whose camera's view angle is horizontal (UseHorizontalViewAngle)."""
    p = _plotter()
    p.window_size = window
    p.add_mesh(pv.Sphere(radius=0.8, theta_resolution=24, phi_resolution=16), color=(0.9, 0.6, 0.3),
               smooth_shading=True, ambient=0.1, diffuse=0.8, specular=0.6, specular_power=20)
    p.add_mesh(pv.Cube(center=(1.3, 0.0, -0.4), x_length=0.5, y_length=0.9, z_length=0.5),
               color=(0.4, 0.5, 0.9), ambient=0.1)
    p.camera_position = [(0.3, 0.4, 4.0), (0.2, 0, 0), (0, 1, 0)]
    p.camera.SetUseHorizontalViewAngle(True)
    p.camera.view_angle = 50.0
    return p


def case_tall_window():
    """A window taller than wide, vertical view angle."""
    p = case_horizontal_view_angle(window=(SIZE - 30, SIZE + 20))
    p.camera.SetUseHorizontalViewAngle(False)
    return p


def checker_image(n=8, m=8):
    """A uint8 checkerboard (rows top first, as numpy images and pv.Texture take them), its
    top-left texel red to show the orientation."""
    j, i = np.mgrid[0:m, 0:n]
    img = np.where(((i + j) % 2 == 0)[..., None], [235, 225, 200], [40, 60, 120]).astype(np.uint8)
    img[0, 0] = (250, 30, 20)
    return img


def smooth_image(w=64, h=32):
    """A smooth globe-like uint8 image (periodic in x)."""
    y, x = np.mgrid[0:h, 0:w]
    a, b = 2.0 * np.pi * x / w, np.pi * (y + 0.5) / h
    img = np.stack([0.55 + 0.35 * np.sin(a) * np.sin(b), 0.5 + 0.3 * np.cos(2 * a + b), 0.45 + 0.35 * np.cos(3 * b)], -1)
    return np.round(img * 255).astype(np.uint8)


def _texture(img, repeat, interpolate):
    tex = pv.Texture(img)
    tex.repeat, tex.interpolate = repeat, interpolate
    return tex


def case_textured_plane(repeat, interpolate, img=None):
    """A plane seen at a slant, texture coordinates in [-0.75, 1.75]: repeats or clamps to the edge."""
    p = _plotter()
    plane = pv.Plane(i_size=3, j_size=3, i_resolution=6, j_resolution=6).texture_map_to_plane()
    plane.active_texture_coordinates = plane.active_texture_coordinates * 2.5 - 0.75
    img = checker_image() if img is None else img
    p.add_mesh(plane, texture=_texture(img, repeat, interpolate), smooth_shading=True, specular=0.4,
               specular_power=15)
    p.camera_position = [(0.6, -3.2, 1.6), (0, 0.2, 0), (0, 0, 1)]
    return p


def case_textured_globe(repeat, interpolate, img=None):
    """A globe-like sphere (texture_map_to_sphere); clamped, its coordinates widened past [0, 1]."""
    p = _plotter()
    s = pv.Sphere(radius=0.8, theta_resolution=32, phi_resolution=24).texture_map_to_sphere(prevent_seam=False)
    if not repeat:
        s.active_texture_coordinates = s.active_texture_coordinates * 1.4 - 0.2
    img = smooth_image() if img is None else img
    p.add_mesh(s, texture=_texture(img, repeat, interpolate), smooth_shading=True, specular=0.5, specular_power=20)
    p.camera_position = [(1.6, 1.1, 2.4), (0, 0, 0), (0, 1, 0)]
    return p


def case_earth_globe():
    """PyVista's bundled globe and its 2048 x 1024 earth texture (the issue's textured globe)."""
    from pyvista import examples

    p = _plotter()
    p.add_mesh(examples.load_globe(), texture=pv.read_texture(examples.mapfile), smooth_shading=True)
    p.camera_position = [(2.6e10, -1.9e10, 1.1e10), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    return p


TEXTURE_CASES = {
    "texture-earth-globe-repeat-nearest": case_earth_globe,
    "texture-plane-repeat-nearest": lambda: case_textured_plane(True, False),
    "texture-plane-clamp-nearest": lambda: case_textured_plane(False, False),
    "texture-plane-repeat-linear": lambda: case_textured_plane(True, True),
    "texture-plane-clamp-linear": lambda: case_textured_plane(False, True, smooth_image(16, 16)),
    "texture-globe-repeat-linear": lambda: case_textured_globe(True, True),
    "texture-globe-clamp-nearest": lambda: case_textured_globe(False, False, smooth_image(16, 8)),
    "texture-globe-repeat-nearest-checker": lambda: case_textured_globe(True, False, checker_image(16, 8)),
}
"""Textures (clrender/plotter/texture.py, kernels/texture.h): the texel multiplies VTK's whole lit
colour.  llvmpipe filters GL_LINEAR in 8-bit fixed point (u snapped to 1/256 texel, each lerp
rounded): measured to the bit in this session's probe, so linear cases differ by 1/255 here and
there (mean 0.13 to 0.24/255); nearest ones are exact."""

CASES = {
    "sphere-lightkit-perspective": lambda: case_sphere_kit(False),
    "sphere-lightkit-parallel": lambda: case_sphere_kit(True),
    "spot-ground-perspective": lambda: case_spot_ground(False),
    "spot-ground-parallel": lambda: case_spot_ground(True),
    "headlight-backfaces-transform": case_headlight_backfaces,
    "flat-strips": case_flat_strips,
    "smooth-strips": case_smooth_strips,
    "nonuniform-scale": case_nonuniform_scale,
    "horizontal-view-angle-wide": case_horizontal_view_angle,
    "tall-window": case_tall_window,
    **TEXTURE_CASES,
}


@pytest.fixture(scope="module")
def vtk_renders():
    """name -> (scene from the plotter, VTK's screenshot): the VTK side, device independent."""
    out = {}
    for name, make in CASES.items():
        p = make()
        p.render()
        img = p.screenshot(return_img=True)
        out[name] = (from_plotter(p), img)
        p.close()
    return out


@pytest.mark.parametrize("case", list(CASES))
def test_phong_equals_vtk(renderer, vtk_renders, case):
    scene, vtk_img = vtk_renders[case]
    assert scene.lighting_model == "vtk"
    result = renderer.render(scene, mode="phong")
    assert_finite(result.rgb)
    mine = to_uint8(result.rgb).astype(int)
    ids = object_ids(renderer, scene)
    mask = compared_pixels(ids, vtk_img, scene.render.background)
    assert vtk_img.shape[:2] == (scene.render.height, scene.render.width)
    assert mask.sum() > 0.15 * mask.size, "too few pixels compared: the views do not overlap"
    # coverage agrees away from silhouettes: the cameras are the same
    vtk_covered = ~np.all(vtk_img == to_uint8(np.asarray(scene.render.background)), axis=2)
    far = ~(dilate(ids > 0, MARGIN) & dilate(ids == 0, MARGIN))
    assert np.array_equal(vtk_covered[far], (ids > 0)[far])
    diff = np.abs(mine - vtk_img.astype(int))[mask]
    mean = diff.mean()
    within = (diff.max(axis=1) <= 1).mean()
    least_within, most = TOLERANCE.get(case, (0.999, 255))
    assert mean < 0.5, f"{case}: mean |diff| {mean:.3f}/255"
    assert within >= least_within, f"{case}: only {within:.4%} of pixels within 1/255"
    assert diff.max() <= most, f"{case}: a pixel {diff.max()}/255 off"


TOLERANCE = {"nonuniform-scale": (0.96, 6)}
"""case -> (share of pixels within 1/255, largest |diff| in 1/255), where VTK's model differs from
clrender's by design: under a non-uniform scale VTK interpolates the transformed normals M^-T n at
their own lengths (normalising per fragment), clrender interpolates them made unit (prepare.unit_normals,
as eq. (2) needs).  Measured: 96.5% within 1/255, at most 5/255 (a uniform scale: 100%, 0/255); the
transform n @ M.T instead of n @ inv(M) gives a mean of 41/255 and 1.9% within 1/255."""


def test_nonuniformly_scaled_actor_normals_are_the_ellipsoid_normals():
    """An independent truth for the normal transform: a unit sphere u scaled by S, rotated by R, is the
    ellipsoid p = R S u whose exact normal is R S^-1 u (the gradient of |S^-1 R^T p|^2)."""
    p = pv.Plotter(off_screen=True, window_size=(16, 16))
    sphere = pv.Sphere(radius=1.0, theta_resolution=16, phi_resolution=12)
    actor = p.add_mesh(sphere, smooth_shading=True)
    actor.scale = (2.4, 0.6, 1.0)
    actor.orientation = (25.0, 10.0, 30.0)
    mesh = from_plotter(p).objects[0].mesh
    M = np.array([[actor.GetMatrix().GetElement(i, j) for j in range(3)] for i in range(3)])
    p.close()
    S = np.diag([2.4, 0.6, 1.0])
    R = M @ np.linalg.inv(S)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-12), "the actor matrix is R S"
    u = np.linalg.solve(M, mesh.vertices.T).T  # back on the unit sphere
    assert np.allclose(np.linalg.norm(u, axis=1), 1.0, atol=1e-6)
    truth = (R @ np.linalg.inv(S) @ u.T).T
    truth /= np.linalg.norm(truth, axis=1, keepdims=True)
    # the sphere's vertex normals are VTK's per-vertex averages, not exactly radial: a few 1e-3 rad
    angle = np.arccos(np.clip(np.sum(truth * mesh.normals, axis=1), -1.0, 1.0))
    assert angle.max() < 0.02, f"normals {np.degrees(angle.max()):.2f} deg from the ellipsoid's"
    wrong = (M @ u.T).T  # the normal moved like a point (n @ M.T): off by tens of degrees here
    wrong /= np.linalg.norm(wrong, axis=1, keepdims=True)
    assert np.arccos(np.clip(np.sum(truth * wrong, axis=1), -1, 1)).max() > 0.3


def test_the_crosscheck_can_fail(default_renderer, vtk_renders):
    """The same scene in clrender's own model (Blinn, white specular) differs from VTK clearly."""
    scene, vtk_img = vtk_renders["sphere-lightkit-perspective"]
    mine = to_uint8(default_renderer.render(replace(scene, lighting_model="clrender"), mode="phong").rgb)
    mask = compared_pixels(object_ids(default_renderer, scene), vtk_img, scene.render.background)
    assert np.abs(mine.astype(int) - vtk_img.astype(int))[mask].mean() > 2.0


def test_from_plotter_reads_the_plotter(vtk_renders):
    scene, _ = vtk_renders["spot-ground-perspective"]
    assert (scene.render.width, scene.render.height) == (SIZE, SIZE)
    assert len(scene.objects) == 2 and scene.ambient == 1.0
    sphere = scene.objects[0]
    np.testing.assert_allclose(sphere.material.color, (0.4, 0.8, 0.5), atol=1 / 255)
    assert (sphere.material.ka, sphere.material.kd, sphere.material.ks, sphere.material.n) == (0.15, 0.75, 0.5, 12)
    np.testing.assert_allclose(np.linalg.norm(sphere.mesh.normals, axis=1), 1.0, atol=1e-12)
    spot, sun = scene.lights
    assert spot.type == "point" and spot.cone_angle == 28.0 and spot.spot_exponent == 2.0
    np.testing.assert_allclose(spot.position, (1.0, -1.2, 1.6))
    np.testing.assert_allclose(spot.direction, -np.array([1.1, -1.5, 2.2]) / np.linalg.norm([1.1, -1.5, 2.2]))
    assert sun.type == "directional" and sun.intensity == 0.3
    np.testing.assert_allclose(sun.direction, np.array([1, -1, -0.5]) / 1.5)
    # quads are fanned: (9-1)^2 quads -> 128 triangles
    assert scene.objects[1].mesh.n_faces == 128
    kit, _ = vtk_renders["sphere-lightkit-perspective"]
    assert [l.type for l in kit.lights] == ["headlight"] + ["directional"] * 4
    np.testing.assert_allclose(sorted(l.intensity for l in kit.lights), [0.214285714, 0.214285714, 0.25, 0.25, 0.75])
    flat, _ = vtk_renders["flat-strips"]
    assert flat.objects[0].mesh.n_vertices == 3 * flat.objects[0].mesh.n_faces  # one face normal per triangle
    strips = pv.Sphere(radius=0.8, theta_resolution=12, phi_resolution=8).strip()
    assert strips.n_strips > 0 and strips.GetNumberOfPolys() == 0
    assert flat.objects[0].mesh.n_faces == pv.Sphere(theta_resolution=12, phi_resolution=8).n_cells
    assert vtk_renders["sphere-lightkit-parallel"][0].camera.projection == "parallel"


def test_round_trip_scene_plotter_scene(vtk_renders):
    scene, _ = vtk_renders["spot-ground-parallel"]
    p = to_plotter(scene, off_screen=True)
    back = from_plotter(p)
    p.close()
    assert back.lighting_model == "vtk" and back.render == scene.render
    for a, b in zip(scene.objects, back.objects):
        np.testing.assert_allclose(b.mesh.vertices, a.mesh.vertices, atol=1e-6)
        np.testing.assert_allclose(b.mesh.normals, a.mesh.normals, atol=1e-6)
        np.testing.assert_array_equal(b.mesh.faces, a.mesh.faces)
        assert b.material == a.material
    for field in ("position", "focal_point", "view_up"):
        np.testing.assert_allclose(getattr(back.camera, field), getattr(scene.camera, field), atol=1e-9)
    assert (back.camera.projection, back.camera.parallel_scale) == (scene.camera.projection,
                                                                    scene.camera.parallel_scale)
    assert len(back.lights) == len(scene.lights)
    for a, b in zip(scene.lights, back.lights):
        assert (a.type, a.cone_angle, a.spot_exponent) == (b.type, b.cone_angle, b.spot_exponent)
        np.testing.assert_allclose(b.direction, a.direction, atol=1e-9)
        np.testing.assert_allclose(np.multiply(b.color, b.intensity), np.multiply(a.color, a.intensity), atol=1e-9)


def test_the_textures_are_read_and_show(default_renderer, vtk_renders):
    """The texture is read with its flags, and matters: the untextured render is far from VTK's
    (so the cross-check above can fail), and the red corner texel lies where VTK shows it."""
    for case in TEXTURE_CASES:
        scene, img = vtk_renders[case]
        c = scene.objects[0].colors
        assert c is not None and c.kind == "texture", case
        assert (c.repeat, c.interpolate) == ("repeat" in case, "linear" in case), case
        assert not scene.ignored, (case, scene.ignored)
    scene, img = vtk_renders["texture-plane-repeat-nearest"]
    c = scene.objects[0].colors
    np.testing.assert_allclose(c.table[-1, 0], np.array([250, 30, 20]) / 255.0)  # numpy's top row = v near 1
    plain = replace(scene, objects=[SceneObject(o.mesh, o.material, o.name) for o in scene.objects])
    mine = to_uint8(default_renderer.render(plain, mode="phong").rgb).astype(int)
    mask = compared_pixels(object_ids(default_renderer, scene), img, scene.render.background)
    assert np.abs(mine - img.astype(int))[mask].mean() > 40
    red = (img[..., 0] > 150) & (img[..., 1] < 90) & mask
    ours = to_uint8(default_renderer.render(scene, mode="phong").rgb)
    assert red.sum() > 20 and (ours[red][:, 0] > 150).all()


def test_texture_round_trip_scene_plotter_scene(vtk_renders):
    scene, _ = vtk_renders["texture-globe-clamp-nearest"]
    p = to_plotter(scene, off_screen=True)
    back = from_plotter(p)
    p.close()
    a, b = scene.objects[0].colors, back.objects[0].colors
    assert (b.kind, b.repeat, b.interpolate) == (a.kind, a.repeat, a.interpolate)
    np.testing.assert_array_equal(b.table, a.table)
    np.testing.assert_allclose(b.values, a.values, atol=1e-6)


def test_a_texture_without_coordinates_is_not_drawn_by_vtk_either(default_renderer):
    """VTK binds no texture without texture coordinates: the plain surface, in both."""
    p = _plotter()
    s = pv.Sphere(radius=0.8, theta_resolution=24, phi_resolution=16)
    actor = p.add_mesh(s, color="white", smooth_shading=True)
    actor.texture = _texture(checker_image(), True, False)
    p.camera_position = [(1.6, 1.1, 2.4), (0, 0, 0), (0, 1, 0)]
    p.render()
    img = p.screenshot(return_img=True)
    scene = from_plotter(p)
    p.close()
    assert scene.objects[0].colors is None and not scene.ignored
    mine = to_uint8(default_renderer.render(scene, mode="phong").rgb).astype(int)
    mask = compared_pixels(object_ids(default_renderer, scene), img, scene.render.background)
    assert np.abs(mine - img.astype(int))[mask].mean() < 0.5


def test_genuine_vtk_gouraud_matches_clrender_gouraud(default_renderer, vtk_renders):
    """VTK interpolating host-lit uint8 vertex colours = clrender's gouraud mode within 1/255."""
    from clrender.plotter.convert import set_vtk_camera
    from clrender.plotter.gouraud import add_gouraud_actors

    for case in ("sphere-lightkit-perspective", "spot-ground-parallel"):
        scene, _ = vtk_renders[case]
        p = _plotter(lighting="none")
        p.set_background(scene.render.background)
        add_gouraud_actors(p, scene)
        set_vtk_camera(p.renderer, scene.camera)
        p.render()
        img = p.screenshot(return_img=True).astype(int)
        p.close()
        mine = to_uint8(default_renderer.render(scene, mode="gouraud").rgb).astype(int)
        mask = compared_pixels(object_ids(default_renderer, scene), img.astype(np.uint8), scene.render.background)
        diff = np.abs(mine - img)[mask]
        assert diff.max() <= 1 and diff.mean() < 0.5, case
        # and it is not VTK's 'gouraud' (= its phong): genuine Gouraud differs from phong
        phong = vtk_renders[case][1].astype(int)
        assert np.abs(phong - img)[mask].max() > 8


def test_from_plotter_before_the_first_show(default_renderer):
    """A plotter not shown yet: the scene is what its first screenshot shows, and reading it
    changes nothing."""
    p = _plotter()
    p.add_mesh(pv.Sphere(), smooth_shading=True, specular=0.5, specular_power=10)
    before = from_plotter(p)
    assert not p.camera_set
    img = p.screenshot(return_img=True)
    after = from_plotter(p)
    p.close()
    assert before.camera == after.camera and before.lights == after.lights
    mine = to_uint8(default_renderer.render(before, mode="phong").rgb)
    mask = compared_pixels(object_ids(default_renderer, before), img, before.render.background)
    assert mask.sum() > 0.2 * SIZE * SIZE
    assert np.abs(mine.astype(int) - img.astype(int))[mask].max() <= 1
