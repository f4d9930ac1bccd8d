"""The comparison window under Xvfb.

The window runs in a child process started through ``xvfb-run`` (Qt's xcb
platform needs an X server; QT_QPA_PLATFORM=offscreen cannot host the
QOpenGLWidget), which writes what it saw; this process checks it, rendering
clrender directly for the camera the window reported.  Skipped cleanly when
no X server can be started or the GUI extras are missing.

Run as a script (``python tests/test_gui.py OUTDIR``) it is that child.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

PANEL = (72, 64)
NO_DISPLAY = 77  # the child's exit code when Qt cannot reach the X server


def _scene():
    from clrender import Camera, Light, Material, RenderSettings, Scene, SceneObject, ShadingOptions, meshes

    return Scene(objects=[SceneObject(meshes.uv_sphere(radius=1.0, segments=16, rings=8),
                                      Material(color=(1.0, 0.55, 0.25), ka=0.2, kd=0.7, ks=0.6, n=30))],
                 lights=[Light(type="directional", direction=(-1.0, -0.6, -1.0)),
                         Light(type="headlight", intensity=0.3)],
                 camera=Camera(position=(0.4, 0.5, 3.6), view_angle=38.0),
                 render=RenderSettings(*PANEL, background=(0.2, 0.4, 0.6)),
                 shading=ShadingOptions(mode="footprint", samples=4, pattern="stratified"))


def _camera_dict(camera) -> dict:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in camera.__dict__.items()}


def _child(out: Path) -> int:
    """Open the window, move the camera from code, record what the panels show."""
    from qtpy import QtWidgets

    from clrender.gui.app import open_window
    from clrender.gui.window import CLR_MODE, CLR_PHONG

    try:
        app, w = open_window(_scene(), panel_size=PANEL)
    except Exception as err:  # no X server reachable: tell the parent to skip
        print(f"cannot open the window: {err}", file=sys.stderr)
        return NO_DISPLAY
    w.samples_box.setValue(4)
    w.refresh()
    record = {"options": w.shading_options(), "panel": list(w.panel_size), "window_width": w.width()}
    before = w.panel_image(CLR_MODE)
    record["camera_before"] = _camera_dict(w.last_results["scene"].camera)
    # nothing changed: more VTK frames and camera ModifiedEvents do not re-render clrender
    n0 = w.render_count
    cam = w.plotter.renderers[0].GetActiveCamera()
    for _ in range(3):
        cam.Modified()
        w.refresh()
    record["renders_without_change"] = w.render_count - n0
    # the camera moves from code
    cam.Azimuth(40.0)
    cam.Elevation(15.0)
    cam.OrthogonalizeViewUp()
    w.refresh()
    record["renders_after_move"] = w.render_count - n0
    after = w.panel_image(CLR_MODE)
    record["camera_after"] = _camera_dict(w.last_results["scene"].camera)
    record["size_after"] = list(w.last_render_size)
    # a drag renders at reduced resolution, its release at full resolution
    style = w.plotter.iren.interactor.GetInteractorStyle()
    style.InvokeEvent("StartInteractionEvent")
    cam.Azimuth(5.0)
    w.refresh()
    record["size_dragging"] = list(w.last_render_size)
    style.InvokeEvent("EndInteractionEvent")
    QtWidgets.QApplication.processEvents()
    record["size_released"] = list(w.last_render_size)
    # an invalid setting shows an error in the window, which stays open; a valid one clears it
    w.mode_box.setCurrentText("supersample")
    w.samples_box.setValue(3)  # stratified needs a square sample count
    w.refresh()
    record["error"] = w.error_text
    record["visible_after_error"] = w.isVisible()
    w.samples_box.setValue(9)
    w.refresh()
    record["error_cleared"] = w.error_text == ""
    # like against like: VTK's model by default; the specular control is eq. (1)'s
    images = {}
    record["specular_enabled"] = {"vtk": w.specular_box.isEnabled()}
    record["model"] = {"vtk": w.last_results["model"]}
    for lighting, specular in (("clrender", "blinn"), ("clrender", "phong"), ("vtk", "blinn")):
        w.lighting_box.setCurrentText(lighting)
        w.specular_box.setCurrentText(specular)
        w.refresh()
        key = lighting if lighting == "vtk" else specular
        record["model"][key] = w.last_results["model"]
        record["specular_enabled"][key] = w.specular_box.isEnabled()
        images[key] = w.panel_image(CLR_PHONG)
    record["camera_lighting"] = _camera_dict(w.last_results["scene"].camera)
    # the panels follow the window's size
    w.resize(w.width() + 100, w.height() + 40)
    QtWidgets.QApplication.processEvents()
    w.refresh()
    record["panel_resized"] = list(w.panel_size)
    record["camera_resized"] = _camera_dict(w.last_results["scene"].camera)
    images["resized"] = w.panel_image(CLR_PHONG)
    w.export_png(out / "panels.png")
    w.grab().save(str(out / "window.png"), "PNG")
    np.savez(out / "panels.npz", before=before, after=after, **images)
    (out / "record.json").write_text(json.dumps(record))
    w.close()
    app.processEvents()
    return 0


def _run_child(tmp_path: Path):
    if shutil.which("xvfb-run") is None:
        pytest.skip("xvfb-run is not installed")
    pytest.importorskip("pyvistaqt")
    pytest.importorskip("qtpy")
    env = dict(os.environ, QT_QPA_PLATFORM="xcb", PYVISTA_OFF_SCREEN="false")
    cmd = ["xvfb-run", "-a", "-s", "-screen 0 1024x600x24", sys.executable, str(Path(__file__).resolve()),
           str(tmp_path)]
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    except subprocess.TimeoutExpired:
        pytest.fail("the GUI child did not finish in 300 s")
    if proc.returncode == NO_DISPLAY or "xvfb-run: error" in proc.stderr:
        pytest.skip(f"no X display could be started: {proc.stderr.strip()[-300:]}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((tmp_path / "record.json").read_text()), np.load(tmp_path / "panels.npz")


@pytest.mark.gui
def test_window_follows_the_camera(tmp_path, default_renderer):
    from dataclasses import replace
    from PIL import Image

    from clrender import Camera
    from clrender.output import to_uint8

    from clrender.plotter.compare import with_lighting

    record, panels = _run_child(tmp_path)
    W, H = record["panel"]
    assert W >= PANEL[0] and H == PANEL[1]  # the controls may make the window wider than 5 panels
    before, after = panels["before"], panels["after"]
    assert before.shape == after.shape == (H, W, 3)
    # re-rendered only when the camera really changed
    assert record["renders_without_change"] == 0
    assert record["renders_after_move"] == 1
    assert record["camera_after"]["position"] != record["camera_before"]["position"]
    assert np.abs(after.astype(int) - before.astype(int)).mean() > 1.0
    # the panel equals a direct render of the new camera, in this process
    def camera(name):
        return Camera(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in record[name].items()})

    scene = replace(_scene(), camera=camera("camera_after")).with_size(W, H)
    direct = default_renderer.render(with_lighting(scene, "vtk"), **record["options"])
    assert np.array_equal(to_uint8(direct.rgb), after)
    # drag at reduced resolution, release at full
    assert record["size_after"] == [W, H]
    assert record["size_dragging"][0] < W and record["size_dragging"][1] < H
    assert record["size_released"] == [W, H]
    # the lighting controls: each clrender phong panel is the direct render in its model
    assert record["model"] == {"vtk": "VTK model (R.V)", "blinn": "clrender model (Blinn N.H)",
                               "phong": "clrender model (R.V)"}
    assert record["specular_enabled"] == {"vtk": False, "blinn": True, "phong": True}
    scene = replace(_scene(), camera=camera("camera_lighting")).with_size(W, H)
    for key, (lighting, specular) in {"vtk": ("vtk", None), "blinn": ("clrender", "blinn"),
                                      "phong": ("clrender", "phong")}.items():
        direct = default_renderer.render(with_lighting(scene, lighting, specular), mode="phong")
        assert np.array_equal(to_uint8(direct.rgb), panels[key]), key
    assert np.abs(panels["blinn"].astype(int) - panels["vtk"].astype(int)).mean() > 0.5
    # a larger window: larger panels, rendered at their new size
    W2, H2 = record["panel_resized"]
    assert W2 > W and H2 > H
    scene = replace(_scene(), camera=camera("camera_resized")).with_size(W2, H2)
    direct = default_renderer.render(with_lighting(scene, "vtk"), mode="phong")
    assert panels["resized"].shape == (H2, W2, 3)
    assert np.array_equal(to_uint8(direct.rgb), panels["resized"])
    # errors in the window
    assert "--samples 3" in record["error"] and record["visible_after_error"] and record["error_cleared"]
    # the window's screenshot is not blank: controls, five panels, status line
    shot = np.asarray(Image.open(tmp_path / "window.png").convert("RGB")).astype(int)
    assert shot.shape[1] >= 5 * PANEL[0] and shot.std() > 20
    assert len(np.unique(shot.reshape(-1, 3), axis=0)) > 200
    bg = to_uint8(np.asarray(scene.render.background))
    assert (np.all(shot == bg, axis=2)).sum() > 1000  # the panels' background is in the window
    exported = np.asarray(Image.open(tmp_path / "panels.png").convert("RGB"))
    assert exported.shape[1] >= 5 * PANEL[0] and exported.std() > 20


if __name__ == "__main__":
    sys.exit(_child(Path(sys.argv[1])))
