"""Mode "toksvig" (kernels/shade.cl MODE_TOKSVIG): Toksvig's specular antialiasing, the benchmark's
single-sample competitor, against a float64 numpy evaluation of its formula built on the oracle
of clrender/oracle/."""
from __future__ import annotations

import numpy as np
import pytest

from clrender import meshes
from clrender import oracle as oracle
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject
from conftest import assert_finite

CORNERS = np.array([[-0.5, -0.5], [0.5, -0.5], [-0.5, 0.5], [0.5, 0.5]])


def _scene(mesh, n=200.0, size=(32, 32)):
    return Scene(objects=[SceneObject(mesh, Material(color=(1.0, 0.6, 0.3), ka=0.2, kd=0.6, ks=0.5, n=n))],
                 lights=[Light("directional", direction=(-1.0, 0.6, -1.0))],
                 camera=Camera(position=(0.2, -3.0, 1.2), view_up=(0.0, 0.0, 1.0), view_angle=40.0),
                 ambient=0.2, render=RenderSettings(*size))


def toksvig_numpy(scene, normals: str, max_anisotropy: float = 16.0):
    """Toksvig 2005 at the pixel centre: |Na| from the field at the footprint's corners Pc + J c."""
    geo = oracle.flatten_scene(scene)
    face, P, bary, _, _ = oracle._centre_hits(scene, geo, None)
    hit = face >= 0
    fh, Pc = face[hit], P[hit]
    xc, yc = oracle._window_coords(scene, [[0.5, 0.5]])
    J = oracle.footprint_jacobian(scene, fh, geo, xc[hit][:, 0], yc[hit][:, 0])
    Pk = Pc[:, None, :] + np.einsum("kij,sj->ksi", J, CORNERS)
    U, sv, _ = np.linalg.svd(J)  # the anisotropy clamp, as the footprint mode's
    k = np.where(sv[:, 0] > max_anisotropy * sv[:, 1], 1.0 - max_anisotropy * sv[:, 1] / sv[:, 0], 0.0)
    along = np.einsum("ksi,ki->ks", Pk - Pc[:, None, :], U[:, :, 0])
    Pk = Pk - (k[:, None] * along)[..., None] * U[:, None, :, 0]
    interp = oracle.linear_normal if normals == "linear" else oracle.quadratic_normal
    c = oracle.signed_barycentrics(Pk, geo.A[fh][:, None], geo.B[fh][:, None], geo.C[fh][:, None])
    Na = interp(c, geo.NA[fh][:, None], geo.NB[fh][:, None], geo.NC[fh][:, None]).mean(axis=1)
    length = np.minimum(np.linalg.norm(Na, axis=1), 1.0)
    col, ka, kd, ks, n = geo.material_of(fh)
    ft = length / (length + n * (1.0 - length))
    V = oracle.view_vectors(scene, Pc)
    s = np.where(np.einsum("ij,ij->i", geo.Ng[fh], V) < 0.0, -1.0, 1.0)[:, None]
    N = interp(bary[hit], s * geo.NA[fh], s * geo.NB[fh], s * geo.NC[fh])
    f = oracle.camera_frame(scene.camera)[1]
    rgb = oracle.shade(Pc, N, V, col, ka, kd, ks * (1.0 + n * ft) / (1.0 + n), n * ft, scene.lights,
                       scene.ambient, view_dir=f)
    img = np.zeros((scene.render.height, scene.render.width, 3))
    img[hit] = rgb
    return img, face, length


def _raster_faces(renderer, scene):
    import pyopencl as cl

    from clrender.camera import ray_camera
    from clrender.scene import ShadingOptions

    prepared = renderer.prepare(scene, ShadingOptions(mode="toksvig"))
    W, H = scene.render.width, scene.render.height
    buf, _, _ = renderer.rasterizer.visibility(prepared, ray_camera(scene, W, H), W, H,
                                               np.array([[0.5, 0.5]], np.float32))
    ids = np.empty(W * H, np.int32)
    cl.enqueue_copy(renderer.queue, ids, buf)
    return ids.reshape(H, W)


@pytest.mark.parametrize("normals", ["linear", "quadratic"])
def test_toksvig_matches_numpy(renderer, normals):
    scene = _scene(meshes.uv_sphere(segments=8, rings=4))
    precision = "float64" if "cl_khr_fp64" in renderer.device.extensions else "float32"
    res = renderer.render(scene, mode="toksvig", samples=1, normals=normals, precision=precision)
    got = res.rgb_native if res.rgb_native is not None else res.rgb
    assert_finite(got)
    want, face, length = toksvig_numpy(scene, normals)
    same = (face == _raster_faces(renderer, scene)) & (face >= 0)  # shared edges may go either way
    assert same.sum() > 300
    tol = 1e-9 if precision == "float64" else 2e-5
    np.testing.assert_allclose(got[same], want[same], rtol=0, atol=tol)
    assert length.min() < 0.99  # the footprints do spread the normals: the formula is exercised


def test_toksvig_is_phong_where_the_normals_do_not_spread(default_renderer):
    """A flat plane: |Na| = 1, so ft = 1 and the shading is exactly Phong's."""
    scene = _scene(meshes.plane(size=4.0, resolution=3))
    tok = default_renderer.render(scene, mode="toksvig", samples=1, normals="linear").rgb
    phong = default_renderer.render(scene, mode="phong").rgb
    assert_finite(tok)
    np.testing.assert_allclose(tok, phong, rtol=0, atol=2e-6)


def test_toksvig_widens_a_sharp_highlight(default_renderer):
    """Where the normals spread, the peak drops and the lobe's tails rise (energy-scaled)."""
    scene = _scene(meshes.uv_sphere(segments=8, rings=4), n=400.0, size=(48, 48))
    tok = default_renderer.render(scene, mode="toksvig", samples=1, normals="linear").rgb
    phong = default_renderer.render(scene, mode="phong").rgb
    assert tok.max() < phong.max()
    assert np.count_nonzero(tok.sum(-1) > phong.sum(-1) + 1e-4) > 10
