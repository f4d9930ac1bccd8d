"""Round trips between PyVista and clrender (issue 16): camera-relative light kits through
to_plotter, Scene.to_file, and scene files without [camera] framed as VTK's ResetCamera."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from conftest import assert_finite

pv = pytest.importorskip("pyvista")

from clrender import Scene  # noqa: E402
from clrender.output import to_uint8  # noqa: E402
from clrender.plotter.convert import camera_from_vtk, from_plotter, to_plotter  # noqa: E402
from test_vtk_crosscheck import SIZE, _plotter, compared_pixels, object_ids, pytestmark  # noqa: E402,F401


def _agree(renderer, scene, vtk_img):
    """(mean |diff| in 1/255, share within 1/255) of clrender phong against VTK on interior pixels."""
    result = renderer.render(scene, mode="phong")
    assert_finite(result.rgb)
    mask = compared_pixels(object_ids(renderer, scene), vtk_img, scene.render.background)
    assert mask.sum() > 0.2 * SIZE * SIZE
    d = np.abs(to_uint8(result.rgb).astype(int) - vtk_img[..., :3].astype(int))[mask]
    return d.mean(), (d.max(axis=1) <= 1).mean()


def _kit_scene():
    p = _plotter()  # PyVista's light kit: camera lights
    p.add_mesh(pv.Sphere(radius=0.8, theta_resolution=24, phi_resolution=16), color=(0.9, 0.6, 0.3),
               smooth_shading=True, ambient=0.1, diffuse=0.8, specular=0.6, specular_power=20, name="ball")
    p.render()
    scene = from_plotter(p)
    p.close()
    return scene


def test_light_kit_stays_camera_relative_through_to_plotter(renderer):
    """from_plotter keeps the light kit's camera lights; to_plotter gives them back as camera lights,
    so an orbit of the new plotter matches clrender's render of the orbited scene (before: 14.5/255)."""
    scene = _kit_scene()
    kit = [light for light in scene.lights if light.camera_light]
    assert len(kit) >= 3
    p = to_plotter(scene, off_screen=True)
    lights = [p.renderer.GetLights().GetItemAsObject(k) for k in range(p.renderer.GetLights().GetNumberOfItems())]
    assert sum(light.LightTypeIsCameraLight() for light in lights) == len(kit)
    cam = p.renderer.GetActiveCamera()
    cam.Azimuth(70.0)
    cam.Elevation(35.0)
    cam.OrthogonalizeViewUp()
    p.render()
    img = p.screenshot(return_img=True)
    orbited = replace(scene, camera=camera_from_vtk(cam, 1.0))
    p.close()
    mean, within = _agree(renderer, orbited, img)
    assert mean < 0.5 and within >= 0.999, (mean, within)
    # the same orbit with the lights frozen in the world (what to_plotter did before) is far off
    frozen = replace(orbited, lights=[replace(light, camera_light=False, direction=tuple(d), position=tuple(q))
                                      for light, d, q in _world(scene)])
    assert _agree(renderer, frozen, img)[0] > 2.0


def _world(scene):
    from clrender.scene import world_lights

    return [(light, w.direction, w.position) for light, w in zip(scene.lights, world_lights(scene))]
