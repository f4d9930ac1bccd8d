"""Issue 7's memory item, by counters rather than timings: when only the camera moves,
no device buffer is created, no geometry re-uploaded and no program rebuilt, and the
buffers are the very same objects (speed is reported by `python -m clrender.perf`,
never asserted here)."""
from __future__ import annotations

import numpy as np

from clrender import meshes, programs
from clrender.render import Renderer
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

from conftest import assert_finite


def orbit_scene(azimuth, W=40, H=32):
    a = np.radians(azimuth)
    cam = Camera(position=(4.0 * np.cos(a), 4.0 * np.sin(a), 1.5), focal_point=(0.0, 0.0, 0.0),
                 view_up=(0.0, 0.0, 1.0), view_angle=35.0)
    objs = [SceneObject(meshes.torus(0.8, 0.3, 24, 12), Material(n=16.0))]
    return Scene(objects=objs, lights=[Light()], camera=cam, render=RenderSettings(W, H))


def held(renderer) -> dict:
    """Every device buffer the renderer holds, by name."""
    out = {f"raster.{k}": v for k, v in renderer.rasterizer.buffers().items()}
    out.update({f"shade.{k}": v for k, v in renderer.shader._frame_bufs.items()})
    out.update({f"shade.{k}": getattr(renderer.shader, k) for k in ("tris_buf", "mat_buf", "mats_buf")})
    return out


def counters(renderer) -> tuple:
    r, s = renderer.rasterizer, renderer.shader
    return r.allocations, r.uploads, s.allocations, s.uploads, programs.build_count


def test_camera_moves_reallocate_and_reupload_nothing(device_index):
    renderer = Renderer(device_index)  # its own buffers and counters
    mesh_scene = orbit_scene(0.0)
    for mode, S in (("footprint", 4), ("supersample", 4)):
        first = renderer.render(mesh_scene, mode=mode, samples=S).rgb  # builds, uploads, allocates
        before, buffers, nbytes = counters(renderer), held(renderer), renderer.rasterizer.device_bytes()
        images = [first]
        for az in (25.0, 50.0, 75.0):
            scene = orbit_scene(az)
            scene.objects[0] = mesh_scene.objects[0]  # the same mesh: only the camera moved
            images.append(renderer.render(scene, mode=mode, samples=S).rgb)
            assert counters(renderer) == before, f"{mode}: a camera move allocated, uploaded or built"
            now = held(renderer)
            assert now.keys() == buffers.keys()
            assert all(now[k] is buffers[k] for k in buffers), f"{mode}: a buffer was replaced"
            assert renderer.rasterizer.device_bytes() == nbytes
        for img in images:
            assert_finite(img)
        # the moves were real: every frame differs from the one before
        assert all(np.abs(a - b).max() > 1e-3 for a, b in zip(images, images[1:]))


def test_the_counters_see_new_sizes_and_meshes(device_index):
    """The invariant above is not vacuous: a larger image allocates, a new mesh uploads."""
    renderer = Renderer(device_index)
    scene = orbit_scene(10.0)
    renderer.render(scene, mode="phong")
    alloc, uploads = renderer.rasterizer.allocations, renderer.rasterizer.uploads
    renderer.render(scene.with_size(96, 80), mode="phong")
    assert renderer.rasterizer.allocations > alloc
    other = orbit_scene(10.0)  # a new mesh object with the same content: the cache keys by content
    renderer.render(other, mode="phong")
    assert renderer.rasterizer.uploads == uploads
    other.objects[0].mesh.vertices = other.objects[0].mesh.vertices * 0.9  # new content
    renderer.render(other, mode="phong")
    assert renderer.rasterizer.uploads == uploads + 1
    assert renderer.rasterizer.device_bytes() > 0 and renderer.shader.device_bytes() > 0


def test_the_perf_report_runs_and_is_complete(default_renderer):
    """`python -m clrender.perf --report` at toy sizes (no VTK): every section, positive figures."""
    from clrender.bench import perf

    doc = perf.collect([default_renderer.device_index], 48, perf.MIN_RUNS, vis_triangles=(500, 2000),
                       vis_sizes=(32, 48), frame_triangles=2000, vtk=False)
    text = perf.report_markdown(doc)
    for heading in ("Shading pass", "Visibility pass", "Whole frame", "Memory"):
        assert heading in text
    shade = doc["shading"]["devices"][str(default_renderer.device_index)]
    assert shade["msamples_per_s"]["median"] > 0 and len(shade["shade_ms"]["runs"]) == perf.MIN_RUNS
    assert [(r["size"]) for r in doc["visibility"]["rows"]] == [48, 48, 32]
    assert all(r["device_ms"]["median"] > 0 for r in doc["visibility"]["rows"])
    assert doc["memory"]["camera_move_allocations"] == 0 and doc["memory"]["camera_move_geometry_uploads"] == 0
    assert doc["memory"]["device_bytes"] > 0 and doc["memory"]["host_peak_bytes"] > 0


def test_camera_moves_hash_no_mesh_and_write_only_the_camera(device_index):
    """A camera move compares the meshes' bytes with the copies the digest cache keeps (no SHA-1)
    and writes the shading constants once, ahead of the raster pass (Shader.stage); the same scene
    again writes none.  A change of light is written: the cached bytes never go stale."""
    renderer = Renderer(device_index)
    scene = orbit_scene(0.0)
    renderer.render(scene, mode="phong")
    hashed, writes = renderer._digests.hashed, renderer.shader.constant_writes
    renderer.render(scene, mode="phong")
    assert renderer._digests.hashed == hashed and renderer.shader.constant_writes == writes
    moved = orbit_scene(30.0)
    moved.objects[0] = scene.objects[0]
    renderer.render(moved, mode="phong")
    assert renderer._digests.hashed == hashed
    assert renderer.shader.constant_writes == writes + 1  # the camera record only
    moved.lights = [Light(direction=(0.3, -1.0, -0.2), color=(1.0, 0.5, 0.2))]
    lit = renderer.render(moved, mode="phong").rgb
    assert np.array_equal(lit, Renderer(device_index).render(moved, mode="phong").rgb)
    scene.objects[0].mesh.vertices *= 0.9  # in place: hashed again, prepared again
    renderer.render(scene, mode="phong")
    assert renderer._digests.hashed == hashed + 1


def test_alternating_scenes_keep_their_shading_buffers(device_index):
    """clrender/shade.py KEPT_MESHES: a renderer that alternates meshes uploads each once, its
    images are those of a renderer of its own, and a mesh past the kept ones uploads again."""
    from clrender import shade

    def scene_of(k):
        scene = orbit_scene(20.0 * k)
        scene.objects[0].mesh.vertices = scene.objects[0].mesh.vertices * (1.0 + 0.1 * k)  # content of its own
        return scene

    scenes = [scene_of(k) for k in range(shade.KEPT_MESHES + 2)]
    renderer = Renderer(device_index)
    first = [renderer.render(s, mode="footprint", samples=4).rgb for s in scenes[:2]]
    uploads = renderer.shader.uploads
    again = [renderer.render(s, mode="footprint", samples=4).rgb for s in scenes[:2] * 2][2:]
    assert renderer.shader.uploads == uploads, "an alternated mesh was uploaded again"
    alone = [Renderer(device_index).render(s, mode="footprint", samples=4).rgb for s in scenes[:2]]
    for a, b, c in zip(first, again, alone):
        assert_finite(a)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    for s in scenes:  # KEPT_MESHES + 2 meshes in turn: the first has left the kept ones
        renderer.render(s, mode="phong")
    before = renderer.shader.uploads
    renderer.render(scenes[0], mode="phong")
    assert renderer.shader.uploads == before + 1
    assert len(renderer.shader._kept) == shade.KEPT_MESHES


def test_scalar_argument_types_follow_the_kernel_signature():
    """By-value arguments get their numpy type (``real`` by the build's precision), pointers None;
    a by-value type the table does not know leaves the whole kernel undeclared."""
    f64, f32, i32 = np.dtype("float64"), np.dtype("float32"), np.dtype("int32")
    names, private = ["real*", "int", "real", "float*", "float", "uint"], [False, True, True, False, True, True]
    assert programs.scalar_arg_dtypes(names, private, True) == [None, i32, f64, None, f32, np.dtype("uint32")]
    assert programs.scalar_arg_dtypes(names, private, False)[2] == f32
    assert programs.scalar_arg_dtypes(["int", "float4"], [True, True], False) is None
    assert programs.scalar_arg_dtypes(["float4*"], [False], False) == [None]


def test_the_shading_kernel_declares_its_scalar_arguments(device_index):
    """The device reports argument types (built with -cl-kernel-arg-info), so pyopencl packs the
    shading kernel's scalars directly; its real-valued ones follow the precision."""
    import pyopencl as cl

    from clrender.devices import cl_device

    device = cl_device(device_index)
    ctx = Renderer(device_index).ctx
    for real_double, want in ((False, np.dtype("float32")), (True, np.dtype("float64"))):
        defines = {"VW": 1, **({"REAL_DOUBLE": True} if real_double else {})}
        if real_double and "cl_khr_fp64" not in device.extensions:
            continue
        knl = cl.Kernel(programs.get_program(ctx, device, "shade.cl", defines), "shade")
        dtypes = programs.declare_scalar_args(knl, real_double)
        assert dtypes is not None and len(dtypes) == knl.num_args
        names = [knl.get_arg_info(i, cl.kernel_arg_info.NAME) for i in range(knl.num_args)]
        by_name = dict(zip(names, dtypes))
        assert by_name["n_lights"] == np.dtype("int32") and by_name["ambient"] == want
        assert by_name["vis"] is None and by_name["out"] is None
