"""Light packing: scene lights into the LIGHT_STRIDE layout of kernels/lighting.h.

One row of LIGHT_STRIDE = 12 reals per light (clrender/layout.py LIGHT):

====== =====================================================================
index  meaning
====== =====================================================================
0      type: LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_VTK_HEADLIGHT, LIGHT_SPOT_AXIS, LIGHT_VTK_EYE
1..3   direction of travel (unit) for directional lights, position for point lights
4..6   colour x intensity
7..9   attenuation (a0, a1, a2): 1/(a0 + a1 d + a2 d^2) for point lights
10     spot lights: cos(cone half-angle)                       (VTK model only)
11     spot lights: the spot exponent                          (VTK model only)
====== =====================================================================

The VTK lighting model (``Scene.lighting_model == "vtk"``) adds three row kinds:

* LIGHT_VTK_HEADLIGHT: VTK's shader for a single headlight (its "lighting
  complexity 1": exactly one light, a headlight), which uses
  df = max(1e-6, N.z_view), sf = pow(df, n) instead of the R.V form.
* LIGHT_SPOT_AXIS: a spot light's axis does not fit in its own row, so the row
  right after a spot light (a point light with cone_angle < 90) carries the
  axis (unit, the way the light travels) at indices 1..3, with colour 0 so any
  code that reads it as a light adds exactly nothing.
* LIGHT_VTK_EYE: always the last row, the camera position at 1..3 (colour 0).
  VTK's shader takes the view vector towards the camera position,
  normalize(-vertexVC), in parallel views too; the kernel's V is the view
  direction there, so the VTK block reads the position from this row.
"""
from __future__ import annotations

import numpy as np

from clrender.errors import SceneError
from clrender.layout import LIGHT, LIGHT_KINDS
from clrender.options import LIGHTING_MODELS
from clrender.scene import Light, Scene, world_lights

LIGHT_DIRECTIONAL, LIGHT_POINT, LIGHT_VTK_HEADLIGHT, LIGHT_SPOT_AXIS, LIGHT_VTK_EYE = (
    LIGHT_KINDS[k] for k in ("DIRECTIONAL", "POINT", "VTK_HEADLIGHT", "SPOT_AXIS", "VTK_EYE"))


def is_spot(light: Light) -> bool:
    """A VTK spot light: a point light whose cone is narrower than 90 degrees."""
    return light.type == "point" and float(light.cone_angle) < 90.0


def vtk_single_headlight(lights) -> bool:
    """VTK's lighting complexity 1: exactly one light and it is a headlight."""
    return len(lights) == 1 and lights[0].type == "headlight"


def _unit(v, what: str, source=None) -> np.ndarray:
    """v / |v|, scaled by its largest component first: |v| of 1e200 overflows and 1e-320 underflows."""
    where = f"{source}: " if source is not None else ""
    d = np.asarray(v, float)
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise SceneError(f"{where}[[light]] {what}: direction must be three finite numbers, not {v!r}")
    big = float(np.max(np.abs(d)))
    if not big > 0:
        raise SceneError(f"{where}[[light]] {what}: direction must not be zero")
    d = d / big
    return d / np.linalg.norm(d)


def pack_lights(scene: Scene, view_direction: np.ndarray, lights=None) -> np.ndarray:
    """One row per light: type, direction (travel, unit) or position, colour x intensity, attenuation.
    ``lights``: the scene's :func:`world_lights`, where the caller has them already (a frame
    computes them once).

    A headlight is a directional light travelling along the camera's view
    direction.  Under the VTK model a lone headlight becomes
    LIGHT_VTK_HEADLIGHT, each spot light is followed by its LIGHT_SPOT_AXIS
    row, and a LIGHT_VTK_EYE row closes the buffer (see the module docstring).
    """
    model = getattr(scene, "lighting_model", "clrender")
    if model not in LIGHTING_MODELS:
        raise SceneError(f"lighting_model {model!r}: expected one of {', '.join(LIGHTING_MODELS)}")
    vtk = model == "vtk"
    rows = []
    if lights is None:
        lights = world_lights(scene)  # camera lights placed for the scene's camera
    for k, light in enumerate(lights, 1):
        row = np.zeros(LIGHT.stride)
        row[LIGHT.span("COLOR")] = np.asarray(light.color, float) * float(light.intensity)
        row[LIGHT.span("ATTEN")] = light.attenuation
        if light.type == "point":
            row[LIGHT.TYPE] = LIGHT_POINT
            row[LIGHT.span("VEC")] = light.position
        else:
            travel = view_direction if light.type == "headlight" else light.direction
            row[LIGHT.TYPE] = LIGHT_DIRECTIONAL
            row[LIGHT.span("VEC")] = _unit(travel, f"#{k}", scene.source)
        if vtk and light.type == "headlight" and vtk_single_headlight(lights):
            row[LIGHT.TYPE] = LIGHT_VTK_HEADLIGHT
        rows.append(row)
        if vtk and is_spot(light):
            row[LIGHT.COS_CONE] = np.cos(np.radians(float(light.cone_angle)))
            row[LIGHT.SPOT_EXP] = float(light.spot_exponent)
            axis = np.zeros(LIGHT.stride)
            axis[LIGHT.TYPE] = LIGHT_SPOT_AXIS
            axis[LIGHT.span("VEC")] = _unit(light.direction, f"#{k}", scene.source)
            rows.append(axis)
    if vtk:
        eye = np.zeros(LIGHT.stride)
        eye[LIGHT.TYPE] = LIGHT_VTK_EYE
        eye[LIGHT.span("VEC")] = scene.camera.position
        rows.append(eye)
    if not rows:
        rows.append(np.zeros(LIGHT.stride))  # no lights: one black light keeps the buffer non-empty
    return np.array(rows)
