"""The PyVista side: scenes from and to a plotter (convert), VTK's genuine Gouraud (gouraud), and
the side-by-side comparison image (compare).  Importing this package does not import PyVista."""
import os

# Without a display VTK's default X11 window prints "bad X server connection" before it falls
# back to offscreen rendering; EGL (Mesa llvmpipe here) renders offscreen without one.  The
# variable is read when a render window is made, so setting it here, before any, is enough.
if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
