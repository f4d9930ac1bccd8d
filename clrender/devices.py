"""OpenCL devices: listing, the default choice, selection by index or name.

Default: a GPU if present, else the fastest PoCL CPU device: Debian's PoCL
3.1+ inlines OpenCL builtins where the pip wheel's 3.0 does not (docs/design.md),
so a newer PoCL ranks first.  ``--device`` / ``CLRENDER_DEVICE`` select by
index (as ``clrender devices`` lists them) or by a substring of the platform
or device name.
"""
from __future__ import annotations

import os
import re
import sys
import threading
import warnings
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from clrender.errors import DeviceError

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


# Intel's OpenCL CPU runtime from PyPI (the extra `clrender[intel-cpu]`: intel-opencl-rt) is a CPU
# device where pip's PoCL builds nothing (a CPU newer than its LLVM 14).  Its wheel's ICD file names
# a conda placeholder path, not the library, so the ICD loader is given the library itself.
INTEL_CPU_LIBRARY = "libintelocl.so"
ICD_FILENAMES = "OCL_ICD_FILENAMES"  # ocl-icd (pyopencl's loader): extra ICD libraries, ':'-separated


def register_pip_runtimes(environ=os.environ, prefix: str = sys.prefix) -> str | None:
    """Add this environment's Intel CPU runtime, where installed, to the ICD loader's libraries
    (read when the process first lists platforms); the library's path, or None."""
    lib = Path(prefix) / "lib" / INTEL_CPU_LIBRARY
    if not lib.is_file():
        return None
    names = [n for n in environ.get(ICD_FILENAMES, "").split(":") if n]
    if str(lib) not in names:
        environ[ICD_FILENAMES] = ":".join([*names, str(lib)])
    return str(lib)


@lru_cache(maxsize=1)
def _all_devices():
    register_pip_runtimes()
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


def pocl_version(info: DeviceInfo) -> str | None:
    """'3.1+debian' from a PoCL device's platform or driver version (None for other platforms)."""
    m = re.search(r"PoCL (\S+)", f"{info.platform_version} {info.driver_version}")
    return m.group(1) if m else None


# PoCL releases whose kernel library LLVM does not inline into the kernels (the pip wheel's
# 3.0-rc2: its builtins are compiled for another CPU target, so every sqrt, fmax, vload8 of a
# float8 is a call); kernels/builtins.h gives them inline versions (CLR_INLINE_BUILTINS).
OUT_OF_LINE_BUILTINS_POCL = ("3.0",)


def inline_builtins(platform_version: str, driver_version: str = "") -> bool:
    """Whether kernels for this device build with CLR_INLINE_BUILTINS (kernels/builtins.h):
    the PoCL versions of OUT_OF_LINE_BUILTINS_POCL; CLRENDER_INLINE_BUILTINS=1 / 0 forces it on / off
    for every device (to compare the two builds)."""
    forced = os.environ.get("CLRENDER_INLINE_BUILTINS", "").strip()
    if forced in ("0", "1"):
        return forced == "1"
    return _pocl_minor(platform_version, driver_version) in OUT_OF_LINE_BUILTINS_POCL


def _pocl_minor(platform_version: str, driver_version: str = "") -> str | None:
    """'3.0' from a PoCL platform's or driver's version text (None for other platforms)."""
    m = re.search(r"PoCL (\d+\.\d+)", f"{platform_version} {driver_version}")
    return m.group(1) if m else None


def pocl_and_llvm(info: DeviceInfo) -> str:
    """'PoCL 3.1+debian (LLVM 15.0.6)' for a report's device line (the platform version elsewhere)."""
    version = pocl_version(info)
    llvm = re.search(r"LLVM [\d.]+", info.platform_version)
    if version is None:
        return info.platform_version
    return f"PoCL {version}" + (f" ({llvm.group(0)})" if llvm else "")


def pocl_release(info: DeviceInfo) -> tuple:
    """(major, minor) of a PoCL device, (0, 0) for other platforms: for ranking devices."""
    m = re.match(r"(\d+)\.(\d+)", pocl_version(info) or "")
    return (int(m.group(1)), int(m.group(2))) if m else (0, 0)


def device_record(info: DeviceInfo) -> dict:
    """What a benchmark records of the device it measured."""
    return {"label": info.label, "name": info.name, "platform": info.platform,
            "platform_version": info.platform_version, "driver_version": info.driver_version,
            "pocl": pocl_version(info), "type": info.type, "compute_units": info.compute_units,
            "fp64": info.fp64}


def _rank(info: DeviceInfo) -> tuple:
    """Larger is better: GPUs first, then the newest PoCL, then compute units."""
    return (info.type == "GPU", "pthread" in info.name.lower() or info.type == "CPU",
            pocl_release(info), info.compute_units, -info.index)


# A kernel any OpenCL C compiler builds: a device whose compiler refuses it runs none of clrender's
_PROBE_SOURCE = "__kernel void clr_probe(__global float *a) { a[get_global_id(0)] += 1.0f; }"
# The pip wheel's PoCL 3.0-rc2 (LLVM 14) on a CPU that LLVM 14 does not know (AMD Zen 5, family
# 1Ah): PoCL passes LLVM's fallback name "generic" as the target CPU and clang refuses it, for
# every program (the wheel has no way to name another CPU at run time)
UNKNOWN_CPU_HINT = ("its LLVM does not know this CPU model: use a PoCL built with a newer LLVM "
                    "(`apt install pocl-opencl-icd` on Debian or Ubuntu) or Intel's CPU runtime "
                    "(`pip install 'clrender[intel-cpu]'`)")


def build_problem(log: str) -> str:
    """One line from a failed build's log: its first error, and what to do where that is known."""
    lines = [ln.strip() for ln in str(log).splitlines() if ln.strip()]
    first = next((ln for ln in lines if ln.startswith("error:")), lines[0] if lines else "the build failed")
    first = first[:160]
    return f"{first}: {UNKNOWN_CPU_HINT}" if "unknown target CPU" in first else first


_build_lock = threading.Lock()


def build_quietly(program, **options):
    """``program.build(**options)`` without pyopencl's CompilerWarning for a build that succeeded
    with a log: Intel's CPU runtime logs its progress and vectoriser remarks at every build.  A
    failed build still raises with its log; PYOPENCL_COMPILER_OUTPUT set shows the logs as before."""
    if "PYOPENCL_COMPILER_OUTPUT" in os.environ:
        return program.build(**options)
    # catch_warnings swaps the process's filter list: two threads inside it at once could leave
    # the other's filters behind
    with _build_lock, warnings.catch_warnings():
        warnings.simplefilter("ignore", _cl().CompilerWarning)
        return program.build(**options)


@lru_cache(maxsize=None)
def device_problem(index: int) -> str | None:
    """Why device ``index`` cannot run clrender (None where it can): it must build a trivial
    kernel.  Built once per device and process."""
    cl = _cl()
    try:
        ctx, _queue = context_and_queue(index)
        build_quietly(cl.Program(ctx, _PROBE_SOURCE))
    except cl.Error as e:
        return build_problem(str(e))
    return None


def usable(info: DeviceInfo) -> bool:
    return device_problem(info.index) is None


def unusable_message(info: DeviceInfo) -> str:
    return f"device {info.index} ({info.name}, {pocl_and_llvm(info)}) cannot build kernels: {device_problem(info.index)}"


def _best_usable(infos: list[DeviceInfo]) -> DeviceInfo:
    """The best-ranked device of ``infos`` that builds kernels (probed in rank order, so a
    working first choice costs one probe)."""
    ranked = sorted(infos, key=_rank, reverse=True)
    for info in ranked:
        if usable(info):
            return info
    if len(ranked) == 1:
        raise DeviceError(unusable_message(ranked[0]))
    raise DeviceError(f"none of {len(ranked)} devices builds kernels; {unusable_message(ranked[0])}; "
                      f"see `clrender devices`")


def usable_devices() -> list[DeviceInfo]:
    """The devices that build kernels, in index order."""
    return [d for d in list_devices() if usable(d)]


def default_device_index() -> int:
    infos = list_devices()
    if not infos:
        raise DeviceError(NO_DEVICE_HINT)
    return _best_usable(infos).index


def _spec_text(text: str, limit: int = 40) -> str:
    """A device spec as a message shows it (thousands of characters cut short)."""
    return repr(text) if len(text) <= limit else repr(text[:limit - 3] + "...")


def select_device_index(spec: str | int | None = None) -> int:
    """Index of the device ``spec`` names (None: CLRENDER_DEVICE, else the default).

    An index is ASCII digits ('²' or '١' are names, and match none); errors name where the spec
    came from: ``--device`` or the CLRENDER_DEVICE variable.
    """
    infos = list_devices()
    if not infos:
        raise DeviceError(NO_DEVICE_HINT)
    source = "--device"
    if spec is None:
        spec, source = os.environ.get("CLRENDER_DEVICE") or None, "CLRENDER_DEVICE"
    if spec is None:
        return default_device_index()
    text = str(spec).strip()
    where = f"{source} {_spec_text(text)}"
    if not text:
        raise DeviceError(f"{source} '': expected a device index or a name substring; see `clrender devices`")
    if re.fullmatch(r"[+-]?[0-9]+", text, flags=re.ASCII):
        # thousands of digits: int() would refuse them with a traceback, and any such index is too large
        i = int(text) if len(text) <= 9 else len(infos)
        if not 0 <= i < len(infos):
            shown = text if len(text) <= 9 else _spec_text(text)[1:-1]
            raise DeviceError(f"{source} {shown}: only {len(infos)} device(s), numbered 0 to {len(infos) - 1}; "
                              f"see `clrender devices`")
        if not usable(infos[i]):
            raise DeviceError(f"{source} {i}: {unusable_message(infos[i])}")
        return i
    matches = [d for d in infos if text.lower() in (d.name + " " + d.platform + " " + d.platform_version).lower()]
    if not matches:
        raise DeviceError(f"{where}: no device matches; see `clrender devices`")
    try:
        return _best_usable(matches).index
    except DeviceError as e:
        raise DeviceError(f"{where}: {e}") from None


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


def format_device_table(infos: list[DeviceInfo], default: int | None) -> str:
    """The device list; ``default`` None where no device builds kernels."""
    rows = [("#", "platform", "device", "type", "OpenCL", "driver", "CUs", "fp64", "builds kernels")]
    for d in infos:
        mark = "*" if d.index == default else " "
        rows.append((f"{mark}{d.index}", d.platform_version, d.name, d.type, d.opencl_version,
                     d.driver_version, str(d.compute_units), "yes" if d.fp64 else "no",
                     "yes" if usable(d) else f"no: {device_problem(d.index)}"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.append("* = default (a GPU if present, else the newest PoCL CPU device that builds kernels); "
                 "select with --device N|NAME or CLRENDER_DEVICE")
    return "\n".join(lines)


# LLVM CPU names (PoCL's "HSTR: ...-<cpu>" target) that have 512-bit vectors
_AVX512_TARGETS = ("avx512", "cascadelake", "cooperlake", "cannonlake", "icelake", "tigerlake", "rocketlake",
                   "sapphirerapids", "graniterapids", "emeraldrapids", "znver4", "znver5", "knl", "knm")


# PoCL releases whose 512-bit lanes run slower than 256-bit ones on AVX-512 CPUs: the pip wheel's
# 3.0-rc2 (LLVM 14) shaded footprint x16 in 44.4 ms at 16 lanes against 19.0 at 8, supersample x16
# in 243 against 36 ms (docs/profile.md, "Eighth step")
NARROW_LANES_POCL = ("3.0",)


# shading modes and passes whose kernels run faster at 256-bit lanes on every PoCL (same page):
# supersample's lanes change triangle sample by sample, and 16 lanes re-gather more often (66.8
# against 33.0 ms on PoCL 3.1); the raster pass ("raster": set-up and tiles, 7.1 against 6.0 ms)
NARROW_LANE_WORK = ("supersample", "raster")


@lru_cache(maxsize=1)
def host_has_avx512() -> bool:
    """Whether this machine's CPU has 512-bit vectors (Linux: the avx512f flag of /proc/cpuinfo)."""
    try:
        with open("/proc/cpuinfo") as fh:
            return any(line.startswith("flags") and " avx512f" in line for line in fh)
    except OSError:
        return False


def _512_bit_cpu(device, pocl: str | None) -> bool:
    """PoCL builds for the CPU its target names (HSTR); another CPU runtime (Intel's) for this
    host's CPU, where 16 lanes measured faster on AVX-512 too (footprint x16 17.8 against 20.9 ms,
    docs/profile.md, "Ninth step")."""
    if pocl is None:
        return host_has_avx512()
    return any(cpu in (device.name + " " + device.version).lower() for cpu in _AVX512_TARGETS)


def default_lanes(device, precision: str, mode: str | None = None) -> int:
    """SIMD lanes per work-item for a shading ``mode`` (or "raster"): one 512-bit (AVX-512 targets)
    or 256-bit vector of pixels on CPUs, one pixel per work-item elsewhere.  512-bit lanes only
    where they were measured faster: not on NARROW_LANES_POCL, not for NARROW_LANE_WORK.  On an
    AVX2 machine the wheel's PoCL 3.0 targets znver3: 512-bit lanes there took minutes to compile,
    could crash LLVM, and a program loaded back from PoCL's cache then had no kernels
    (clCreateKernel: INVALID_KERNEL_NAME)."""
    import pyopencl as cl

    if device.type & cl.device_type.CPU:
        pocl = _pocl_minor(device.platform.version, device.driver_version)
        wide = _512_bit_cpu(device, pocl) and mode not in NARROW_LANE_WORK and pocl not in NARROW_LANES_POCL
        return (512 if wide else 256) // (64 if precision == "float64" else 32)
    return 1


def work_group_shape(device) -> tuple:
    """An explicit local size: left to itself PoCL picks work-groups of thousands of
    work-items whose private lane structs overflow a worker thread's stack."""
    import pyopencl as cl

    return (8, 1) if device.type & cl.device_type.CPU else (64, 1)
