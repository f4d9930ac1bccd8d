"""Camera stage: VTK's camera conventions turned into what the kernels need.

The view is affine in window coordinates (x, y) (pixel units, y upwards,
pixel centres at +0.5):  a ray is ``O0 + x Ox + y Oy`` + t ``(D0 + x Dx + y Dy)``.
Perspective: Ox = Oy = 0; parallel: Dx = Dy = 0.  The raster pass uses the
inverse map, homogeneous window coordinates h = (x w, y w, w), and the depth
along the view axis; the shading pass uses the rays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from clrender.errors import SceneError
from clrender.layout import CAMERA
from clrender.scene import Camera, Scene
from clrender.hostmath import cross3


@dataclass
class CameraFrame:
    """Orthonormal view frame: forward f, right r, up u (VTK orthogonalises view_up)."""

    eye: np.ndarray
    f: np.ndarray
    r: np.ndarray
    u: np.ndarray


def _scaled(v: np.ndarray) -> np.ndarray:
    """v / max|v_i|: a direction whose length neither overflows (1e308) nor underflows."""
    m = float(np.max(np.abs(v)))
    return v / m if m > 0 and np.isfinite(m) else v


def camera_frame(camera: Camera) -> CameraFrame:
    eye = np.asarray(camera.position, float)
    with np.errstate(over="ignore", invalid="ignore"):
        f = _scaled(np.asarray(camera.focal_point, float) - eye)
    if not np.linalg.norm(f) > 0:
        raise SceneError("[camera] position equals focal_point")
    f /= np.linalg.norm(f)
    r = cross3(f, _scaled(np.asarray(camera.view_up, float)))
    if np.linalg.norm(r) < 1e-12:
        raise SceneError("[camera] view_up is parallel to the view direction")
    r /= np.linalg.norm(r)
    return CameraFrame(eye, f, r, cross3(r, f))


def reset_camera(lo, hi, aspect: float = 1.0, view_angle: float = 30.0) -> Camera:
    """The camera VTK's ResetCamera gives the default view of the box (lo, hi): looking along -z
    (from +z) at the box's centre, view-up +y, at the distance where the bounding sphere (radius half
    the diagonal; 1 for a point) fills the view angle, radius / sin(angle / 2); a tall image
    (aspect < 1) narrows the angle as VTK does.  Parallel scale = the radius; clipping derived."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    centre = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    radius = radius if radius > 0 else 1.0
    angle = np.radians(view_angle)
    if aspect < 1.0:
        angle = 2.0 * np.arctan(np.tan(angle / 2.0) * aspect)
    distance = radius / np.sin(angle / 2.0)
    return Camera(position=tuple(float(c) for c in centre + np.array([0.0, 0.0, distance])),
                  focal_point=tuple(float(c) for c in centre), view_up=(0.0, 1.0, 0.0),
                  view_angle=float(view_angle), parallel_scale=radius)


def clipping_range(scene: Scene, bounds=None) -> tuple[float, float]:
    """(near, far) depths: the camera's own, else from the bounding box as VTK does.

    ``bounds`` (lo, hi) saves recomputing the box per frame (PreparedMesh.bounds)."""
    if scene.camera.clipping_range is not None:
        return tuple(float(v) for v in scene.camera.clipping_range)
    frame = camera_frame(scene.camera)
    lo, hi = scene.bounds() if bounds is None else bounds
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    depth = (corners - frame.eye) @ frame.f
    # a margin relative to the scene (a fixed 1e-9 swallowed a scene of size 1e-13)
    extent = max(float(np.max(np.abs(corners - frame.eye))), float(np.max(hi - lo)))
    far = 1.01 * float(depth.max()) + 1e-9 * extent
    near = max(0.99 * float(depth.min()), 1e-3 * far)
    return near, far


@dataclass
class RayCamera:
    """The affine ray map of one view, float64."""

    O0: np.ndarray
    Ox: np.ndarray
    Oy: np.ndarray
    D0: np.ndarray
    Dx: np.ndarray
    Dy: np.ndarray
    eye: np.ndarray
    f: np.ndarray
    parallel: bool
    near: float
    far: float

    def packed(self) -> np.ndarray:
        """The CAM_* layout of kernels/footprint.h (24 reals)."""
        out = np.zeros(CAMERA.stride)
        fields = {"O0": self.O0, "OX": self.Ox, "OY": self.Oy, "D0": self.D0, "DX": self.Dx, "DY": self.Dy,
                  "EYE": self.eye, "F": self.f}
        for name, value in fields.items():
            out[CAMERA.span(name)] = value
        return out

    def rays(self, x, y):
        """Origins and directions for window coordinates x, y (broadcast)."""
        x = np.asarray(x, float)[..., None]
        y = np.asarray(y, float)[..., None]
        return self.O0 + x * self.Ox + y * self.Oy, self.D0 + x * self.Dx + y * self.Dy

    def homogeneous_matrix(self, center=np.zeros(3)) -> np.ndarray:
        """4x4 M with M (v - center..., 1) = (x w, y w, w, depth) for vertices stored relative to center."""
        if self.parallel:
            # (x, y, t) = [Ox Oy f]^-1 (v - O0); w = 1
            B = np.column_stack([self.Ox, self.Oy, self.f])
            Binv = np.linalg.inv(B)
            M = np.zeros((4, 4))
            M[0, :3] = Binv[0]
            M[1, :3] = Binv[1]
            M[0, 3] = -Binv[0] @ self.O0
            M[1, 3] = -Binv[1] @ self.O0
            M[2, 3] = 1.0
        else:
            B = np.column_stack([self.Dx, self.Dy, self.D0])
            Binv = np.linalg.inv(B)
            M = np.zeros((4, 4))
            M[:3, :3] = Binv
            M[:3, 3] = -Binv @ self.eye
        M[3, :3] = self.f
        M[3, 3] = -self.f @ self.eye
        # vertices are uploaded relative to `center`: fold the shift into M
        M[:, 3] += M[:, :3] @ np.asarray(center, float)
        return M


def ray_camera(scene: Scene, width: int | None = None, height: int | None = None, bounds=None) -> RayCamera:
    """The ray map for ``scene``'s camera at the given image size."""
    W = width or scene.render.width
    H = height or scene.render.height
    cam = scene.camera
    fr = camera_frame(cam)
    aspect = W / H
    near, far = clipping_range(scene, bounds)
    zero = np.zeros(3)
    if cam.projection == "parallel":
        s = float(cam.parallel_scale)
        # ndc = 2x/W - 1: origin = eye + ndc_x s a r + ndc_y s u
        Ox = (2.0 * s * aspect / W) * fr.r
        Oy = (2.0 * s / H) * fr.u
        O0 = fr.eye - s * aspect * fr.r - s * fr.u
        return RayCamera(O0, Ox, Oy, fr.f.copy(), zero, zero, fr.eye, fr.f, True, near, far)
    t = np.tan(np.radians(cam.view_angle) / 2.0)
    Dx = (2.0 * t * aspect / W) * fr.r
    Dy = (2.0 * t / H) * fr.u
    D0 = fr.f - t * aspect * fr.r - t * fr.u
    return RayCamera(fr.eye.copy(), zero, zero, D0, Dx, Dy, fr.eye, fr.f, False, near, far)
