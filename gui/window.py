"""The comparison window: VTK's and clrender's renders of one scene, cameras linked.

Five panels in one pyvistaqt QtInteractor (one renderer each, one shared
camera): VTK Gouraud (genuine), VTK Phong (which VTK's own 'gouraud' equals),
clrender phong, clrender with the chosen settings, and a difference heatmap.
clrender's images are shown pixel-exact (vtkImageData -> vtkImageMapper ->
vtkActor2D, updated in place).  The panels follow the window's size: each is a
fifth of the render window, read at every frame.

Like against like: clrender's panels light with VTK's model (R.V) by default,
the model of the VTK panels beside them; the "lighting" control switches to
clrender's eq. (1), whose specular model (Blinn's N.H or Phong's R.V) the
"specular" control picks.  Every panel's title names its model.

Re-rendering: the render window's StartEvent (once per VTK frame, after the
interactor has finished moving the camera; a camera's ModifiedEvent fires
several times per move) compares the camera state and the settings with
those of the last clrender render and renders only when they changed.
While the mouse drags (the interactor style's Start/EndInteractionEvent)
clrender renders at 1/DRAG_FACTOR of the resolution, shown enlarged; the
release renders at full resolution.  Errors are shown in the window and
never close it.
"""
from __future__ import annotations

import sys
import time
import traceback
from dataclasses import replace

import numpy as np
from qtpy import QtCore, QtWidgets

from clrender.plotter.compare import VTK_MODEL_TEXT, Panel, compose, heatmap, model_text, with_lighting
from clrender.errors import ClrenderError
from clrender.options import (CHOICES, COMPARE_LIGHTING, LIGHTING_MODELS, MODES as OPTION_MODES, SAMPLED_MODES,
                              check_lighting)
from clrender.output import to_uint8, write_image
from clrender.plotter.convert import (add_scene_lights, add_scene_objects, camera_from_vtk, camera_state,
                                    set_vtk_camera)
from clrender.render import get_renderer
from clrender.plotter.gouraud import add_gouraud_actors

DRAG_FACTOR = 3
MODES = SAMPLED_MODES + tuple(m for m in OPTION_MODES if m not in SAMPLED_MODES)  # footprint first
SINGLE_SAMPLE = tuple(m for m in OPTION_MODES if m not in SAMPLED_MODES)
TITLES = ("VTK Gouraud (genuine)", "VTK Phong (= VTK 'gouraud')", "clrender phong", "clrender", "difference")
VTK_GOURAUD, VTK_PHONG, CLR_PHONG, CLR_MODE, DIFF = range(5)


class ImagePanel:
    """A uint8 RGB image shown pixel for pixel at the bottom left of a renderer."""

    def __init__(self, renderer):
        import vtk
        from vtk.util.numpy_support import numpy_to_vtk

        self._numpy_to_vtk = numpy_to_vtk
        self.data = vtk.vtkImageData()
        self.mapper = vtk.vtkImageMapper()
        self.mapper.SetInputData(self.data)
        self.mapper.SetColorWindow(255.0)
        self.mapper.SetColorLevel(127.5)
        self.actor = vtk.vtkActor2D()
        self.actor.SetMapper(self.mapper)
        self.actor.SetPosition(0, 0)
        renderer.AddViewProp(self.actor)
        self.image = np.zeros((1, 1, 3), np.uint8)
        self._buffer = None

    def show(self, rgb: np.ndarray) -> None:
        """Show ``rgb`` ((H, W, 3) uint8, row 0 at the top); in place when the size is unchanged."""
        rgb = np.ascontiguousarray(rgb, np.uint8)
        H, W = rgb.shape[:2]
        flat = np.ascontiguousarray(rgb[::-1]).reshape(-1, 3)  # VTK's rows go upwards
        if self._buffer is None or self._buffer.shape != flat.shape:
            self._buffer = flat
            self.data.SetDimensions(W, H, 1)
            self.data.GetPointData().SetScalars(self._numpy_to_vtk(self._buffer, deep=False))
        else:
            self._buffer[:] = flat
            self.data.GetPointData().GetScalars().Modified()
        self.data.Modified()
        self.image = rgb


class ComparisonWindow(QtWidgets.QMainWindow):
    """The desktop comparison of one scene (see the module docstring).

    Parameters
    ----------
    scene : clrender.Scene
    device : int or str, optional
        OpenCL device for clrender (default: the default device).
    panel_size : (int, int), optional
        Initial size of each panel in pixels (default: the scene's, at most 320 wide); the
        panels then follow the window's size.
    lighting : str, default "vtk"
        The lighting model of clrender's panels (clrender.options.LIGHTING_MODELS).
    """

    def __init__(self, scene, device=None, panel_size=None, lighting=COMPARE_LIGHTING, parent=None):
        super().__init__(parent)
        from pyvistaqt import QtInteractor

        self.scene = scene
        self.initial_lighting = check_lighting(lighting)
        self.renderer = get_renderer(device)
        W, H = panel_size or _default_panel_size(scene)
        self.panel_size = (int(W), int(H))
        self.requested_panel_size = self.panel_size
        self.render_count = 0
        self.last_render_size = None
        self.last_results = {}
        self.dragging = False
        self.error_text = ""
        self._last_key = None
        self._busy = False
        self.setWindowTitle(f"clrender gui: {scene.source.name if scene.source else 'scene'}")

        central = QtWidgets.QWidget()
        layout = QtWidgets.QVBoxLayout(central)
        layout.addLayout(self._build_controls())
        self.plotter = QtInteractor(central, shape=(1, 5), border=False, auto_update=False)
        # the initial size; release_size() then lets the panels follow the window
        self.plotter.interactor.setMinimumSize(5 * self.panel_size[0], self.panel_size[1])
        self.plotter.interactor.setSizePolicy(QtWidgets.QSizePolicy.Policy.Expanding,
                                              QtWidgets.QSizePolicy.Policy.Expanding)
        layout.addWidget(self.plotter.interactor, 1)
        self.status = QtWidgets.QLabel("")
        self.error_label = QtWidgets.QLabel("")
        self.error_label.setStyleSheet("color: #c0392b;")
        self.error_label.setWordWrap(True)
        for label in (self.status, self.error_label):  # long texts must not widen the window (and the panels)
            label.setWordWrap(True)
            label.setSizePolicy(QtWidgets.QSizePolicy.Policy.Ignored, QtWidgets.QSizePolicy.Policy.Preferred)
        layout.addWidget(self.status)
        layout.addWidget(self.error_label)
        self.setCentralWidget(central)
        self._build_scene()

    # ------------------------------------------------------------ layout

    def _build_controls(self):
        grid = QtWidgets.QGridLayout()
        sh = self.scene.shading
        self.mode_box = QtWidgets.QComboBox()
        self.mode_box.addItems(MODES)
        self.mode_box.setCurrentText(sh.mode if sh.mode in MODES and sh.mode != "phong" else "footprint")
        self.samples_box = QtWidgets.QSpinBox()
        self.samples_box.setRange(1, 256)
        self.samples_box.setValue(sh.samples if sh.samples > 1 else 16)
        self.normals_box = QtWidgets.QComboBox()
        self.normals_box.addItems(CHOICES["normals"])
        self.normals_box.setCurrentText(sh.normals)
        self.edges_box = QtWidgets.QComboBox()
        self.edges_box.addItems(CHOICES["edges"])
        self.edges_box.setCurrentText(sh.edges)
        self.exponent_box = QtWidgets.QDoubleSpinBox()
        self.exponent_box.setRange(0.0, 10000.0)
        self.exponent_box.setDecimals(1)
        self.exponent_box.setSpecialValueText("material")  # 0: each material's own n
        self.diff_box = QtWidgets.QComboBox()
        self.diff_box.addItems(("vs clrender phong", "vs supersample x64"))
        self.lighting_box = QtWidgets.QComboBox()
        self.lighting_box.addItems(LIGHTING_MODELS)
        self.lighting_box.setCurrentText(self.initial_lighting)
        self.specular_box = QtWidgets.QComboBox()  # eq. (1)'s specular model (the VTK model's is R.V)
        self.specular_box.addItems(CHOICES["specular"])
        self.specular_box.setCurrentText(sh.specular)
        export = QtWidgets.QPushButton("Export PNG...")
        export.clicked.connect(self._export_dialog)
        controls = (("mode", self.mode_box), ("samples", self.samples_box), ("normals", self.normals_box),
                    ("edges", self.edges_box), ("lighting", self.lighting_box), ("specular", self.specular_box),
                    ("specular n", self.exponent_box), ("difference", self.diff_box))
        for k, (label, widget) in enumerate(controls):  # two rows, so narrow windows can hold them
            grid.addWidget(QtWidgets.QLabel(label), k // 4, 2 * (k % 4))
            grid.addWidget(widget, k // 4, 2 * (k % 4) + 1)
        grid.addWidget(export, 1, 8)
        grid.setColumnStretch(9, 1)
        for box in (self.mode_box, self.normals_box, self.edges_box, self.diff_box, self.lighting_box,
                    self.specular_box):
            box.currentTextChanged.connect(self.settings_changed)
        self._sync_specular_box()
        self.samples_box.valueChanged.connect(self.settings_changed)
        self.exponent_box.valueChanged.connect(self.settings_changed)
        return grid

    def _build_scene(self):
        pl = self.plotter
        bg = tuple(self.scene.render.background)
        pl.subplot(0, VTK_GOURAUD)
        self.gouraud = add_gouraud_actors(pl, self.scene)
        pl.subplot(0, VTK_PHONG)
        self.phong_actors = add_scene_objects(pl, self.scene)
        self.images, self.titles = {}, {}
        for k, title in enumerate(TITLES):
            pl.subplot(0, k)
            pl.set_background(bg)
            if k >= CLR_PHONG:
                self.images[k] = ImagePanel(pl.renderer)
            model = f"\n{VTK_MODEL_TEXT}" if k in (VTK_GOURAUD, VTK_PHONG) else ""
            self.titles[k] = pl.add_text(title + model, font_size=7, color="white", name=f"title {k}")
        for k in (VTK_GOURAUD, VTK_PHONG):
            add_scene_lights(pl.renderers[k], self.scene)
        pl.link_views()
        set_vtk_camera(pl.renderers[0], self.scene.camera, self.scene)
        pl.disable_anti_aliasing()
        pl.ren_win.AddObserver("StartEvent", self._before_render)
        if pl.iren is not None:
            style = pl.iren.interactor.GetInteractorStyle()
            style.AddObserver("StartInteractionEvent", self._drag_started)
            style.AddObserver("EndInteractionEvent", self._drag_ended)

    # ------------------------------------------------------------ settings

    def shading_options(self) -> dict:
        """The clrender-mode panel's options, from the controls."""
        mode = self.mode_box.currentText()
        opts = {"mode": mode, "normals": self.normals_box.currentText(), "edges": self.edges_box.currentText()}
        opts["samples"] = 1 if mode in SINGLE_SAMPLE else int(self.samples_box.value())
        return opts

    def lighting(self) -> tuple[str, str | None]:
        """(lighting model, specular model) of clrender's panels, from the controls (the specular
        model is eq. (1)'s, None in the VTK model, whose specular is R.V)."""
        model = self.lighting_box.currentText()
        return model, (self.specular_box.currentText() if model == "clrender" else None)

    def _sync_specular_box(self) -> None:
        """The specular control applies to the clrender model; the VTK model's is R.V."""
        self.specular_box.setEnabled(self.lighting_box.currentText() == "clrender")

    def current_scene(self, size=None):
        """The scene as the panels show it now: the shared VTK camera, the exponent and lighting controls."""
        W, H = size or self.panel_size
        cam = camera_from_vtk(self.plotter.renderers[0].GetActiveCamera(), self.panel_size[0] / self.panel_size[1])
        scene = replace(self.scene, camera=cam, render=replace(self.scene.render, width=int(W), height=int(H)))
        scene = with_lighting(scene, *self.lighting())
        n = float(self.exponent_box.value())
        if n > 0:
            scene = replace(scene, objects=[replace(o, material=replace(o.material, n=n)) for o in scene.objects])
        return scene

    def settings_changed(self, *_):
        self._sync_specular_box()
        n = float(self.exponent_box.value())
        for actor, obj in zip(self.phong_actors, self.scene.objects):
            actor.GetProperty().SetSpecularPower(n if n > 0 else obj.material.n)
        self._last_key = None
        self.plotter.render()

    # ------------------------------------------------------------ rendering

    def _drag_started(self, *_):
        self.dragging = True

    def _drag_ended(self, *_):
        self.dragging = False
        self.plotter.render()  # the full-resolution frame

    def _key(self):
        return (camera_state(self.plotter.renderers[0]), tuple(sorted(self.shading_options().items())),
                self.exponent_box.value(), self.diff_box.currentText(), self.lighting(), self.dragging,
                self.panel_size)

    def window_panel_size(self) -> tuple[int, int]:
        """Each panel's size now: a fifth of the render window (its pixels, as VTK draws them)."""
        W, H = self.plotter.ren_win.GetSize()
        return max(1, int(W) // 5), max(1, int(H))

    def release_size(self) -> None:
        """After the first show: panels of the initial size as far as the controls allow, and a
        window that may shrink below it too."""
        W, H = self.requested_panel_size
        self.plotter.interactor.setMinimumSize(5 * 16, 16)
        widget = self.plotter.interactor
        self.resize(self.width() + 5 * W - widget.width(), self.height() + H - widget.height())
        QtWidgets.QApplication.processEvents()

    def _before_render(self, *_):
        """StartEvent of every VTK frame: re-render clrender only if something really changed."""
        self.panel_size = self.window_panel_size()
        key = self._key()
        if key == self._last_key or self._busy:
            return
        self._last_key = key
        self._busy = True
        try:
            self._render_panels()
            self.show_error("")
        except ClrenderError as err:
            self.show_error(str(err))
        except Exception as err:  # a bug: keep the window, report it
            traceback.print_exc(file=sys.stderr)
            self.show_error(f"{type(err).__name__}: {err}")
        finally:
            self._busy = False

    def _render_panels(self):
        W, H = self.panel_size
        size = (max(1, W // DRAG_FACTOR), max(1, H // DRAG_FACTOR)) if self.dragging else (W, H)
        scene = self.current_scene(size)
        t0 = time.perf_counter()
        host_ms = self.gouraud.update(self.current_scene())
        phong = self.renderer.render(scene, mode="phong", samples=1)
        chosen = self.renderer.render(scene, **self.shading_options())
        if self.diff_box.currentIndex() == 0:
            ref = phong
        else:
            ref = self.renderer.render(scene, mode="supersample", samples=64)
        img, stats = heatmap(np.clip(chosen.rgb, 0, 1), np.clip(ref.rgb, 0, 1))
        for k, rgb in ((CLR_PHONG, to_uint8(phong.rgb)), (CLR_MODE, to_uint8(chosen.rgb)), (DIFF, img)):
            self.images[k].show(_enlarge(rgb, W, H))
        model = model_text(scene)
        self._set_title(CLR_PHONG, f"{TITLES[CLR_PHONG]}\n{model}")
        self._set_title(CLR_MODE, f"clrender {chosen.mode}" + (f" x{chosen.samples}" if chosen.samples > 1 else "")
                        + f"\n{model}")
        self._set_title(DIFF, f"|{chosen.mode} - {'phong' if ref is phong else 'supersample x64'}|")

        self.render_count += 1
        self.last_render_size = size
        self.last_results = {"phong": phong, "mode": chosen, "reference": ref, "diff": stats, "scene": scene,
                             "gouraud_host_ms": host_ms, "model": model}
        t = chosen.timings
        self.status.setText(
            f"{chosen.mode} x{chosen.samples}: {t['total_ms']:.1f} ms ({t['msamples_per_s']:.0f} Msamples/s)"
            f" | phong {phong.timings['total_ms']:.1f} ms | VTK Gouraud host lighting {host_ms:.1f} ms"
            f" | diff mean {stats['mean'] * 255:.2f}/255 | {size[0]}x{size[1]}"
            + (" (dragging)" if self.dragging else "")
            + f" | frame {(time.perf_counter() - t0) * 1e3:.0f} ms")

    def _set_title(self, k: int, text: str) -> None:
        actor = self.titles[k]
        if hasattr(actor, "SetInput"):
            actor.SetInput(text)
        else:  # a vtkCornerAnnotation: 2 is the upper left corner
            actor.SetText(2, text)

    def rerender(self) -> None:
        """Render clrender's panels again even if nothing changed (warm timings after the first)."""
        self._last_key = None
        self.refresh()

    def show_error(self, text: str) -> None:
        self.error_text = text
        self.error_label.setText(text)

    def refresh(self) -> None:
        """Render now (synchronously) and let Qt paint."""
        self.plotter.render()
        QtWidgets.QApplication.processEvents()

    # ------------------------------------------------------------ output

    def panel_image(self, k: int) -> np.ndarray:
        """The clrender panel ``k``'s current image (CLR_PHONG, CLR_MODE or DIFF), uint8."""
        return self.images[k].image.copy()

    def panels(self) -> list[Panel]:
        """All five panels as images with their titles and times (VTK's cropped from the window)."""
        shot = self.plotter.screenshot(return_img=True)[..., :3]
        H, W = shot.shape[:2]
        out = []
        res = self.last_results
        times = {CLR_PHONG: res.get("phong"), CLR_MODE: res.get("mode")}
        for k, title in enumerate(TITLES):
            x0, y0, x1, y1 = self.plotter.renderers[k].GetViewport()
            crop = shot[H - int(round(y1 * H)):H - int(round(y0 * H)), int(round(x0 * W)):int(round(x1 * W))]
            r = times.get(k)
            if k == CLR_MODE and r is not None:
                title = f"clrender {r.mode} x{r.samples}"
            if k == DIFF and "diff" in res:
                title = f"difference, mean {res['diff']['mean'] * 255:.2f}/255"
            note = VTK_MODEL_TEXT if k in (VTK_GOURAUD, VTK_PHONG) else res.get("model", "") if r is not None else ""
            out.append(Panel(title, crop, r.timings["total_ms"] if r is not None else None, note))
        return out

    def export_png(self, path) -> None:
        """Write the current panels as one labelled PNG (the grid of ``clrender compare``)."""

        write_image(path, compose(self.panels()).astype(np.float32) / 255.0)

    def _export_dialog(self):
        path, _ = QtWidgets.QFileDialog.getSaveFileName(self, "Export panels", "panels.png", "PNG (*.png)")
        if path:
            try:
                self.export_png(path)
            except ClrenderError as err:
                self.show_error(str(err))

    def closeEvent(self, event):
        self.plotter.close()
        super().closeEvent(event)


def _enlarge(rgb: np.ndarray, W: int, H: int) -> np.ndarray:
    """A reduced-resolution image shown at the panel size (nearest neighbour)."""
    h, w = rgb.shape[:2]
    if (w, h) == (W, H):
        return rgb
    rows = (np.arange(H) * h) // H
    cols = (np.arange(W) * w) // W
    return rgb[rows[:, None], cols[None, :]]


def _default_panel_size(scene) -> tuple[int, int]:
    W, H = scene.render.width, scene.render.height
    if W > 320:
        W, H = 320, max(1, round(H * 320 / W))
    return W, H
