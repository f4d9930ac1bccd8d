"""OpenCL devices: listing, the default choice, selection by index or name.

Default: a GPU if present, else the fastest PoCL CPU device: Debian's PoCL
3.1+ inlines OpenCL builtins where the pip wheel's 3.0 does not (DESIGN.md),
so a newer PoCL ranks first.  ``--device`` / ``CLRENDER_DEVICE`` select by
index (as ``clrender devices`` lists them) or by a substring of the platform
or device name.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass
from functools import lru_cache

from .errors import DeviceError

NO_DEVICE_HINT = ("no OpenCL device found: `pip install pocl-binary-distribution` "
                  "(or `apt install pocl-opencl-icd`) gives a CPU device")


@dataclass(frozen=True)
class DeviceInfo:
    index: int
    platform: str
    name: str
    type: str
    opencl_version: str
    driver_version: str
    compute_units: int
    fp64: bool
    platform_version: str

    @property
    def label(self) -> str:
        return f"{self.name} [{self.platform_version}]"


def _cl():
    import pyopencl as cl

    return cl


@lru_cache(maxsize=1)
def _all_devices():
    cl = _cl()
    found = []
    try:
        platforms = cl.get_platforms()
    except cl.Error:
        platforms = []
    for p in platforms:
        try:
            found.extend((p, d) for d in p.get_devices())
        except cl.Error:
            continue
    return tuple(found)


def _type_name(dev) -> str:
    cl = _cl()
    t = dev.type
    if t & cl.device_type.GPU:
        return "GPU"
    if t & cl.device_type.CPU:
        return "CPU"
    if t & cl.device_type.ACCELERATOR:
        return "ACCELERATOR"
    return "OTHER"


def _info(index, platform, dev) -> DeviceInfo:
    fp64 = "cl_khr_fp64" in dev.extensions or getattr(dev, "double_fp_config", 0) != 0
    return DeviceInfo(index, platform.name, dev.name.strip(), _type_name(dev), dev.version,
                      dev.driver_version, int(dev.max_compute_units), bool(fp64), platform.version)


def list_devices() -> list[DeviceInfo]:
    """Every device of every platform, in a stable order."""
    return [_info(i, p, d) for i, (p, d) in enumerate(_all_devices())]


def _pocl_version(info: DeviceInfo) -> tuple:
    m = re.search(r"PoCL (\d+)\.(\d+)", info.platform_version + " " + info.driver_version)
    return (int(m.group(1)), int(m.group(2))) if m else (0, 0)


def _rank(info: DeviceInfo) -> tuple:
    """Larger is better: GPUs first, then the newest PoCL, then compute units."""
    return (info.type == "GPU", "pthread" in info.name.lower() or info.type == "CPU",
            _pocl_version(info), info.compute_units, -info.index)


def default_device_index() -> int:
    infos = list_devices()
    if not infos:
        raise DeviceError(NO_DEVICE_HINT)
    return max(infos, key=_rank).index


def select_device_index(spec: str | int | None = None) -> int:
    """Index of the device ``spec`` names (None: CLRENDER_DEVICE, else the default)."""
    infos = list_devices()
    if not infos:
        raise DeviceError(NO_DEVICE_HINT)
    if spec is None:
        spec = os.environ.get("CLRENDER_DEVICE") or None
    if spec is None:
        return default_device_index()
    text = str(spec).strip()
    if text.isdigit():
        i = int(text)
        if i >= len(infos):
            raise DeviceError(f"--device {i}: only {len(infos)} device(s); see `clrender devices`")
        return i
    matches = [d for d in infos if text.lower() in (d.name + " " + d.platform + " " + d.platform_version).lower()]
    if not matches:
        raise DeviceError(f"--device '{text}': no device matches; see `clrender devices`")
    return max(matches, key=_rank).index


def cl_device(index: int):
    return _all_devices()[index][1]


@lru_cache(maxsize=None)
def _context_and_queue(index: int):
    cl = _cl()
    dev = cl_device(index)
    ctx = cl.Context([dev])
    queue = cl.CommandQueue(ctx, properties=cl.command_queue_properties.PROFILING_ENABLE)
    return ctx, queue


def context_and_queue(index: int):
    """A (context, profiling queue) pair per device, shared across renders."""
    return _context_and_queue(index)


def format_device_table(infos: list[DeviceInfo], default: int) -> str:
    rows = [("#", "platform", "device", "type", "OpenCL", "driver", "CUs", "fp64")]
    for d in infos:
        mark = "*" if d.index == default else " "
        rows.append((f"{mark}{d.index}", d.platform_version, d.name, d.type, d.opencl_version,
                     d.driver_version, str(d.compute_units), "yes" if d.fp64 else "no"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.append("* = default (a GPU if present, else the newest PoCL CPU device); "
                 "select with --device N|NAME or CLRENDER_DEVICE")
    return "\n".join(lines)
