"""Exception classes for user-facing errors.

Every error a user can cause (bad scene file, bad mesh, bad option, no device)
is a :class:`ClrenderError`.  The CLI prints ``str(err)`` as one line and exits
with code 2; nothing is written.  Messages name the file and the key or
element at fault.
"""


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
