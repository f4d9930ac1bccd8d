"""Issue 18's reliability contracts: thread safety, a cache that is never stale, scale
invariance.  Small images; every threaded image is compared bit for bit with a serial one."""
from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import clrender
from clrender import meshes
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

from conftest import assert_finite

# mixed modes: the raster-only paths, the footprint and per-sample visibility (chunked buffers)
MODES = [("flat", None), ("gouraud", None), ("phong", None), ("footprint", 4), ("supersample", 4)]


def small_scene(scale=1.0, size=(24, 20)) -> Scene:
    mesh = meshes.uv_sphere(radius=scale, segments=12, rings=6)
    cam = Camera(position=(0.3 * scale, 0.4 * scale, 4.0 * scale))
    return Scene(objects=[SceneObject(mesh, Material(color=(0.9, 0.6, 0.3)))],
                 lights=[Light(direction=(-1.0, -0.5, -1.0))], camera=cam,
                 render=RenderSettings(*size))


def _jobs(n):
    return [MODES[k % len(MODES)] for k in range(n)]


@pytest.mark.parametrize("threads", [2, 4])
@pytest.mark.parametrize("via", ["renderer", "render"])
def test_threads_give_the_serial_images(default_renderer, threads, via):
    scene = small_scene()
    serial = {m: default_renderer.render(scene, mode=m, samples=s).rgb for m, s in MODES}
    index = default_renderer.device_index
    shared = clrender.Renderer(index) if via == "renderer" else None
    start = threading.Barrier(threads)

    def work(jobs):
        start.wait()  # all threads enter at once
        out = []
        for m, s in jobs:
            res = (shared.render(scene, mode=m, samples=s) if shared is not None
                   else clrender.render(scene, mode=m, samples=s, device=index))
            out.append((m, res.rgb))
        return out

    per_thread = [_jobs(3 * len(MODES))[k:] + _jobs(k) for k in range(threads)]  # each a different order
    with ThreadPoolExecutor(threads) as pool:
        results = list(pool.map(work, per_thread))
    for out in results:
        for m, rgb in out:
            assert_finite(rgb, m)
            assert np.array_equal(rgb, serial[m]), f"{m}: a threaded render differs from the serial one"


def test_get_renderer_from_threads_gives_one_renderer(device_index):
    from clrender.render import get_renderer

    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda _: get_renderer(device_index), range(8)))
    assert all(r is got[0] for r in got)


# -- the prepared-mesh cache is keyed by content -------------------------------------------------
def _changes():
    def scale_in_place(m):
        m.vertices *= 0.5

    def new_vertices(m):
        m.vertices = m.vertices + np.array([0.3, 0.0, 0.0])

    def new_normals(m):
        m.normals = -m.normals

    def fewer_faces(m):
        m.faces = m.faces[: len(m.faces) // 2]

    def one_vertex_in_place(m):
        m.vertices[np.argmax(m.vertices[:, 2]), 2] += 0.7  # the vertex facing the camera

    return [scale_in_place, new_vertices, new_normals, fewer_faces, one_vertex_in_place]


@pytest.mark.parametrize("change", _changes(), ids=lambda f: f.__name__)
def test_a_changed_mesh_is_prepared_again(default_renderer, change):
    scene = small_scene()
    before = default_renderer.render(scene, mode="phong").rgb
    count = default_renderer.prepare_count
    again = default_renderer.render(scene, mode="phong").rgb
    assert default_renderer.prepare_count == count, "an unchanged mesh was prepared again"
    assert np.array_equal(before, again)
    change(scene.objects[0].mesh)
    after = default_renderer.render(scene, mode="phong").rgb
    assert default_renderer.prepare_count == count + 1, "a changed mesh was not prepared again"
    fresh = clrender.Renderer(default_renderer.device_index).render(scene, mode="phong").rgb
    assert np.array_equal(after, fresh), "the cached render differs from a fresh renderer's"
    assert not np.array_equal(after, before)


def test_an_equal_copy_is_not_prepared_again(default_renderer):
    scene = small_scene()
    default_renderer.render(scene, mode="phong")
    count = default_renderer.prepare_count
    m = scene.objects[0].mesh
    copy = clrender.Mesh(m.vertices.copy(), m.faces.copy(), m.normals.copy())
    default_renderer.render(Scene(objects=[SceneObject(copy, scene.objects[0].material)], lights=scene.lights,
                                  camera=scene.camera, render=scene.render), mode="phong")
    assert default_renderer.prepare_count == count


# -- scale invariance ---------------------------------------------------------------------------
def _scaled_scene(e: int, projection: str) -> Scene:
    s = 10.0 ** e
    sc = small_scene(s, (24, 24))
    sc.camera.projection = projection
    sc.camera.parallel_scale = 1.5 * s
    # a point light whose attenuation scales with the scene (a2 d^2 the same at every scale)
    sc.lights = [Light(direction=(-1.0, -0.5, -1.0), intensity=0.5),
                 Light(type="point", position=(3 * s, 2 * s, 4 * s), attenuation=(0.5, 0.1 / s, 0.05 / s**2))]
    return sc


SWEEP = {"float64": range(-30, 31, 6), "float32": range(-15, 16, 3)}


@pytest.mark.parametrize("projection", ["perspective", "parallel"])
@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("mode", ["phong", "footprint"])
def test_a_scene_renders_alike_at_any_uniform_scale(default_renderer, precision, projection, mode):
    """1e-30..1e30 in float64, 1e-15..1e15 in float32: the image of the scale-1 scene, to rounding
    (the scales are powers of ten: not exact in binary, so not bit for bit).  Before issue 18 the
    object was lost below 1e-12 and above 1e11."""
    samples = 4 if mode == "footprint" else None
    base = default_renderer.render(_scaled_scene(0, projection), mode=mode, samples=samples, precision=precision).rgb
    assert (base.sum(-1) > 0).mean() > 0.25
    tol = 1e-5 if precision == "float32" else 1e-9
    for e in SWEEP[precision]:
        img = default_renderer.render(_scaled_scene(e, projection), mode=mode, samples=samples,
                                      precision=precision).rgb
        assert_finite(img, f"scale 1e{e}")
        diff = float(np.abs(img - base).max())
        assert diff < tol, f"scale 1e{e}: differs from scale 1 by {diff:.3g}"


def test_a_power_of_two_scale_is_bit_identical(default_renderer):
    """The host normalises lengths by powers of two: a scene scaled by 2^40 gives the same bits."""
    for prec in ("float32", "float64"):
        a = default_renderer.render(_scaled_scene(0, "perspective"), mode="footprint", samples=4, precision=prec)
        sc = _scaled_scene(0, "perspective")
        k = 2.0 ** 40
        sc.objects[0].mesh.vertices = sc.objects[0].mesh.vertices * k
        sc.camera.position = tuple(np.asarray(sc.camera.position) * k)
        sc.lights[1].position = tuple(np.asarray(sc.lights[1].position) * k)
        sc.lights[1].attenuation = (0.5, 0.1 / k, 0.05 / k**2)
        b = default_renderer.render(sc, mode="footprint", samples=4, precision=prec)
        assert np.array_equal(a.rgb, b.rgb), prec


@pytest.mark.parametrize("angle", [1e-3, 1e-10, 1e-15, 1e-20])
def test_a_tiny_view_angle_renders_or_is_refused(default_renderer, angle):
    """view_angle (or parallel_scale) down to 1e-15 looking at a patch of a plane: the raster
    matrix is normalised before its float32 cast, so the plane fills the image; at 1e-20 the plane
    spans 1e22 pixels, past float32's edge functions, and the render is refused in one line
    (before issue 18 it was background only)."""
    from clrender.errors import SceneError

    plane = meshes.plane(size=2.0)
    for cam in (Camera(position=(0.0, 0.0, 3.0), view_angle=angle),
                Camera(position=(0.0, 0.0, 3.0), projection="parallel", parallel_scale=angle)):
        sc = Scene(objects=[SceneObject(plane)], lights=[Light(direction=(0.0, 0.0, -1.0))], camera=cam,
                   render=RenderSettings(8, 8))
        if angle < 1e-18:
            with pytest.raises(SceneError, match="view_angle / parallel_scale"):
                default_renderer.render(sc, mode="phong", precision="float64")
            continue
        img = default_renderer.render(sc, mode="phong", precision="float64").rgb
        assert_finite(img)
        assert (img.sum(-1) > 0).all(), f"{cam.projection}: background pixels in a view filled by the plane"
