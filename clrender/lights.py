"""Light packing: scene lights into the LIGHT_STRIDE layout of kernels/lighting.h."""
from __future__ import annotations

import numpy as np

from .scene import Scene

LIGHT_STRIDE = 12
LIGHT_DIRECTIONAL = 0
LIGHT_POINT = 1


def pack_lights(scene: Scene, view_direction: np.ndarray) -> np.ndarray:
    """One row per light: type, direction (travel, unit) or position, colour x intensity, attenuation.

    A headlight is a directional light travelling along the camera's view direction.
    """
    rows = np.zeros((max(len(scene.lights), 1), LIGHT_STRIDE))
    for k, light in enumerate(scene.lights):
        color = np.asarray(light.color, float) * float(light.intensity)
        if light.type == "point":
            rows[k, 0] = LIGHT_POINT
            rows[k, 1:4] = light.position
        else:
            d = np.asarray(view_direction if light.type == "headlight" else light.direction, float)
            rows[k, 0] = LIGHT_DIRECTIONAL
            rows[k, 1:4] = d / np.linalg.norm(d)
        rows[k, 4:7] = color
        rows[k, 7:10] = light.attenuation
    return rows
