"""datasets/: the bench scenes load, and the teapot file is what datasets/generate.py makes,
with normals that agree with the tessellated geometry."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
DATASETS = ROOT / "datasets"


@pytest.fixture(scope="module")
def generate():
    spec = importlib.util.spec_from_file_location("datasets_generate", DATASETS / "generate.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_teapot_file_is_up_to_date(generate):
    assert len(generate.POINTS) == 306 and len(generate.PATCHES) == 32
    assert max(max(p) for p in generate.PATCHES) == 305
    assert generate.TEAPOT_OBJ.read_text() == generate.teapot_obj()  # `python datasets/generate.py`


def test_patch_normals_are_exact(generate, rng):
    """The normal is perpendicular to finite-difference tangents of the patch, at random parameters."""
    points = np.asarray(generate.POINTS)
    for patch in generate.PATCHES[::5]:
        cp = points[list(patch)].reshape(4, 4, 3)
        u, v = rng.uniform(0.05, 0.95, 50), rng.uniform(0.05, 0.95, 50)
        n = generate.patch_normals(cp, u, v)
        h = 1e-6
        du = (generate.patch_eval(cp, u + h, v)[0] - generate.patch_eval(cp, u - h, v)[0]) / (2 * h)
        dv = (generate.patch_eval(cp, u, v + h)[0] - generate.patch_eval(cp, u, v - h)[0]) / (2 * h)
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
        for t in (du, dv):
            cos = np.einsum("ij,ij->i", n, t) / np.linalg.norm(t, axis=1)
            assert np.abs(cos).max() < 1e-6
        corner = generate.patch_eval(cp, np.array([0.0]), np.array([0.0]))[0][0]
        np.testing.assert_allclose(corner, cp[0, 0], atol=1e-14)  # Bezier patches interpolate corners


def test_teapot_normals_agree_with_its_geometry():
    from clrender.meshio import angle_weighted_normals, clean_mesh, load_mesh

    mesh = clean_mesh(load_mesh(DATASETS / "meshes" / "teapot.obj"), "teapot")
    assert mesh.n_faces == 4032 and mesh.info.get("normals_computed", 0) == 0
    geometric = angle_weighted_normals(mesh.vertices, mesh.faces, weld=True)
    cos = np.einsum("ij,ij->i", mesh.normals, geometric)
    angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    assert np.median(angle) < 2.0 and np.percentile(angle, 90) < 8.0  # same side, close where smooth


def test_bench_scenes_load():
    from clrender import Scene

    paths = sorted((DATASETS / "bench").glob("*.toml"))
    names = {p.stem for p in paths}
    assert {"coarse_sphere", "torus_grazing", "wavy_plane", "teapot"} <= names
    for p in paths:
        scene = Scene.from_file(p)
        assert scene.objects and scene.render.width >= 64
    sphere = Scene.from_file(DATASETS / "bench" / "coarse_sphere.toml")
    assert sphere.objects[0].material.n >= 100 and sphere.objects[0].mesh.n_faces <= 200
    quick = Scene.from_file(DATASETS / "sphere.toml")
    assert (quick.render.width, quick.render.height) == (512, 512)


def test_quickstart_scene_shows_the_methods_differ(default_renderer):
    """datasets/quickstart.toml: a coarse sphere with a small highlight, where footprint and phong
    differ visibly (datasets/sphere.toml's smooth sphere hides it: under 5/255 everywhere)."""
    from clrender import Scene

    scene = Scene.from_file(DATASETS / "quickstart.toml").with_size(160, 160)
    fp = default_renderer.render(scene, mode="footprint", samples=16).rgb
    ph = default_renderer.render(scene, mode="phong").rgb
    diff = np.abs(np.clip(fp, 0, 1) - np.clip(ph, 0, 1)).max(axis=-1) * 255
    assert diff.max() > 30 and (diff > 8).sum() >= 10
