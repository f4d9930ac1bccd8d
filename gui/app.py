"""`clrender gui SCENE`: the desktop comparison window (pyvistaqt + PySide6).

The window itself is :class:`clrender.gui.window.ComparisonWindow`; this
module is the command line, importing Qt only when the command runs so the
rest of the CLI starts fast and works without the GUI extras.

    clrender gui datasets/sphere.toml --mode footprint --samples 16
    clrender gui SCENE --screenshot docs/gui.png     # render, save the window, exit
"""
from __future__ import annotations

import os
import sys

from clrender.errors import ClrenderError, OptionError
from clrender.cli.args import (add_device_arguments, add_lighting_argument, add_shading_arguments,
                               load_scene_with_overrides, parse_size)
from clrender.options import COMPARE_LIGHTING, check_lighting
from clrender.output import check_output_path


class GuiError(ClrenderError):
    """The window cannot open (no display, GUI extras missing)."""


def configure(p) -> None:
    p.add_argument("scene", help="scene file (.toml)")
    p.add_argument("--screenshot", default=None, metavar="PNG",
                   help="render once, save a screenshot of the window to PNG and exit")
    p.add_argument("--export", default=None, metavar="PNG",
                   help="render once, export the labelled panels to PNG and exit")
    add_lighting_argument(p)
    add_shading_arguments(p)
    add_device_arguments(p)


def _check_display() -> None:
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) \
            and os.environ.get("QT_QPA_PLATFORM", "") not in ("offscreen", "minimal"):
        raise GuiError("clrender gui needs a display: set DISPLAY, or run it under xvfb-run")


def _import_qt():
    try:
        from qtpy import QtWidgets  # noqa: F401
        import pyvistaqt  # noqa: F401
    except ImportError as err:
        raise GuiError(f"the GUI needs its extras ({err.name} is missing): pip install 'clrender[gui]'") from None
    return QtWidgets


def open_window(scene, device=None, panel_size=None, lighting=COMPARE_LIGHTING):
    """A QApplication (reused if one exists) and a shown ComparisonWindow for ``scene`` (panels of
    ``panel_size`` at first, then following the window; clrender's in ``lighting``'s model)."""
    check_lighting(lighting)
    _check_display()
    QtWidgets = _import_qt()
    if sys.platform.startswith("linux"):
        os.environ.setdefault("QT_QPA_PLATFORM", "xcb")  # "offscreen" cannot host the QOpenGLWidget
    import pyvista as pv

    pv.OFF_SCREEN = False
    app = QtWidgets.QApplication.instance() or QtWidgets.QApplication(sys.argv[:1])
    from clrender.gui.window import ComparisonWindow  # here: the window module imports Qt

    window = ComparisonWindow(scene, device=device, panel_size=panel_size, lighting=lighting)
    window.show()
    app.processEvents()
    window.release_size()
    window.refresh()
    return app, window


def run(args) -> int:
    for path in (args.screenshot, args.export):
        if path is not None and not str(path).lower().endswith(".png"):
            raise OptionError(f"{path}: the screenshot must be a .png")
        if path is not None:
            check_output_path(path)
    check_lighting(args.lighting)
    scene = load_scene_with_overrides(args)
    app, window = open_window(scene, args.device, parse_size(args.size), args.lighting)
    if args.screenshot or args.export:
        window.rerender()  # the first frame built the programs: show warm times
        if window.error_text:
            raise GuiError(f"the render failed: {window.error_text}")
        if args.export:
            window.export_png(args.export)
        if args.screenshot:
            save_screenshot(window, args.screenshot)
        window.close()
        return 0
    return int(app.exec() or 0)


def save_screenshot(window, path) -> None:
    """The whole window (controls, panels, status line) as a PNG, written atomically."""
    from pathlib import Path

    p = Path(path)
    tmp = p.with_name(f".{p.name}.part")
    try:
        if not window.grab().save(str(tmp), "PNG"):
            raise GuiError(f"{path}: could not write the screenshot")
        os.replace(tmp, p)
    finally:
        if tmp.exists():
            tmp.unlink()
