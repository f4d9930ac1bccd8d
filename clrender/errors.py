"""Exception classes for user-facing errors.

Every error a user can cause (bad scene file, bad mesh, bad option, no device)
is a :class:`ClrenderError`.  The CLI prints ``str(err)`` as one line and exits
with code 2; nothing is written.  Messages name the file and the key or
element at fault.
"""


def show(value, limit: int = 80) -> str:
    """A value as one short line for a message (an array's repr spans lines)."""
    try:
        text = " ".join(repr(value).split())
    except Exception:  # a hostile __repr__: the type is enough
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[:limit - 3] + "..."


class ClrenderError(Exception):
    """A user-facing error: one line, no traceback, exit code 2."""

    exit_code = 2


class SceneError(ClrenderError):
    """Invalid scene file or scene object (names the file and the key)."""


class MeshError(ClrenderError):
    """Invalid or unreadable mesh (names the file and the element)."""


class DeviceError(ClrenderError):
    """No usable OpenCL device, or a device lacks a requested feature."""


class BuildError(ClrenderError):
    """An OpenCL program failed to build (shows the options and the log's relevant lines)."""


class OptionError(ClrenderError):
    """An invalid rendering option (names the option)."""
