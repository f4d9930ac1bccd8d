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
