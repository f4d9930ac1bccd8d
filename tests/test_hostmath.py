"""clrender/hostmath.py: cross3 gives np.cross's results bit for bit."""
from __future__ import annotations

import numpy as np
import pytest

from clrender.hostmath import cross3


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Bit for bit, NaNs of either sign and payload counted equal."""
    both_nan = np.isnan(a) & np.isnan(b)
    return bool(np.all(both_nan | (a.view(np.uint64) == b.view(np.uint64))))


def test_cross3_is_numpys_cross_bit_for_bit():
    """Random vectors over 400 decades, so products overflow to Inf and underflow to subnormals
    and zero; each component must round as np.cross's does."""
    rng = np.random.default_rng(7)
    a = rng.normal(size=(20000, 3)) * 10.0 ** rng.uniform(-200, 200, (20000, 3))
    b = rng.normal(size=(20000, 3)) * 10.0 ** rng.uniform(-200, 200, (20000, 3))
    with np.errstate(all="ignore"):
        want = np.cross(a, b)
        got = np.array([cross3(x, y) for x, y in zip(a, b)])
    assert _same(got, want)
    assert not np.isfinite(want).all() and (want == 0).any()  # the hard cases were there


@pytest.mark.parametrize("a, b", [((1, 0, 0), (0, 1, 0)), ((0.0, -0.0, 0.0), (1.0, 2.0, 3.0)),
                                  ((np.inf, 1.0, 0.0), (0.0, 1.0, 0.0)), ((np.nan, 0.0, 0.0), (1.0, 1.0, 1.0)),
                                  ((1e308, 1e308, 1e308), (-1e308, 1e308, 1e-308))])
def test_cross3_on_special_values(a, b):
    """Integers, signed zeros, Inf, NaN, overflow: the same values (and zero signs) as np.cross."""
    with np.errstate(all="ignore"):
        want = np.cross(np.asarray(a, float), np.asarray(b, float))
        got = cross3(a, b)
    assert got.dtype == np.float64 and got.shape == (3,)
    assert _same(got, want)


@pytest.mark.parametrize("n", [0, 1, 63, 64, 65, 307109])
def test_column_totals_equal_numpys_sum(n):
    """hostmath.column_totals (the info's sample counters folded into wide rows) against numpy's
    plain int64 sum down axis 0, with counters large enough that an int32 total would overflow."""
    from clrender.hostmath import column_totals

    rows = np.random.default_rng(n).integers(0, 2**31 - 1, (n, 5), dtype=np.int64).astype(np.int32)
    got = column_totals(rows)
    assert got.dtype == np.int64
    np.testing.assert_array_equal(got, rows.astype(np.int64).sum(axis=0))


def test_sample_offsets_are_the_patterns_and_a_fresh_copy_each_call():
    """clrender/patterns.py keeps each pattern's offsets; a caller writing into the array it got
    must not change what the next frame gets, and the kept values are the pattern's own."""
    from clrender.patterns import r2, sample_offsets, stratified

    for pattern, make in (("stratified", stratified), ("r2", r2)):
        first = sample_offsets(pattern, 16)
        np.testing.assert_array_equal(first, make(16).astype(np.float32))
        first[:] = -1.0
        again = sample_offsets(pattern, 16)
        assert again is not first
        np.testing.assert_array_equal(again, make(16).astype(np.float32))


def test_front_orientation_with_kept_probes_is_the_direct_vote():
    """clrender/raster.py: the probes kept on a prepared mesh give the vote computed from its
    vertices directly (independent numpy here), for several cameras and for a second mesh, so a
    probe set kept for one mesh or one camera is never reused for another."""
    from clrender import meshes
    from clrender.camera import ray_camera
    from clrender.prepare import prepare_scene
    from clrender.raster import front_orientation, window_matrix
    from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

    def direct(prepared, raycam, M):
        f = prepared.faces
        pick = f[np.linspace(0, len(f) - 1, min(256, len(f))).astype(np.int64)]
        v = prepared.vertices[pick]
        h = np.einsum("ij,nkj->nki", np.asarray(M, np.float64)[:3, :3], v - prepared.center) + M[:3, 3]
        det = np.linalg.det(h)
        eye = np.asarray(raycam.eye, float)
        facing = np.einsum("ni,ni->n", prepared.normals[pick].sum(axis=1), eye - v.mean(axis=1)) > 0
        votes = np.sign(det)[facing & (det != 0)]
        return -1.0 if votes.size and votes.sum() < 0 else 1.0

    torus = meshes.torus(32, 16)
    flipped = type(torus)(torus.vertices, torus.faces[:, ::-1].copy(), torus.normals)  # the other winding
    seen = set()
    for mesh in (meshes.uv_sphere(24, 12), torus, flipped):
        prepared = None
        for position in ((0.0, 0.0, 4.0), (3.0, 1.0, -2.0), (0.0, -4.0, 0.5)):
            scene = Scene(objects=[SceneObject(mesh, Material())], lights=[Light()],
                          camera=Camera(position=position, view_up=(0.0, 0.0, 1.0) if position[1] else (0.0, 1.0, 0.0)),
                          render=RenderSettings(64, 64))
            prepared = prepared or prepare_scene(scene, scene.shading)
            raycam = ray_camera(scene, 64, 64, prepared.bounds)
            M, _ = window_matrix(raycam, prepared.center, prepared.bounds)
            got = front_orientation(prepared, raycam, M)
            assert got == direct(prepared, raycam, M), (mesh, position)
            seen.add(got)
        assert prepared.front_probes is not None
    assert seen == {1.0, -1.0}  # both windings voted for
