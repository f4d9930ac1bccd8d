"""The one memoised OpenCL program builder.

Programs are keyed by (device, source file, build options); PoCL's own disk
cache (POCL_CACHE_DIR) sits behind it.  Kernel sources ship in the package
(``clrender.kernels``); their folder is on the include path so every entry
file shares the device-math headers.  Build failures raise BuildError with
the options and the relevant lines of the log.
"""
from __future__ import annotations

import re
import os
import threading
import time
from importlib import resources
from functools import lru_cache
from pathlib import Path

from clrender.devices import build_quietly, inline_builtins
from clrender.errors import BuildError

_lock = threading.Lock()
_cache: dict = {}
build_count = 0  # how many real builds happened (tests check camera moves never rebuild)


@lru_cache(maxsize=None)
def kernel_dir() -> Path:
    """Folder of the installed *.cl / *.h sources: the package clrender.kernels (kernels/ in the
    source tree), found the way pyopencl finds pyopencl/cl/*.h, from the installed package.  The
    same for an editable install, a wheel and CI."""
    try:
        return Path(str(resources.files("clrender.kernels")))
    except ModuleNotFoundError:  # a source tree on sys.path ahead of the install, or no install
        raise BuildError("the package clrender.kernels is not importable: install clrender "
                         "(pip install -e . in a checkout) and run it from outside the source tree") from None


def kernel_source(name: str) -> str:
    path = kernel_dir() / name
    if not path.is_file():
        raise BuildError(f"kernel source {name} not found in {kernel_dir()} (broken install?)")
    return path.read_text()


_source_hashes: dict = {}


def _stamp(files) -> tuple:
    """(mtime, size) of each file: what tells an edited source."""
    return tuple((st.st_mtime_ns, st.st_size) for st in (p.stat() for p in files))


def _source_hash(name: str) -> int:
    """A hash of the entry file's text and its headers' text: part of the cache key, so
    editing a header rebuilds.  Re-read only when a file's size or mtime changes (a frame
    calls this for every kernel it runs; stat calls cost a fraction of reading the files)."""
    d = kernel_dir()
    hit = _source_hashes.get((d, name))
    if hit is not None:
        try:
            if hit[0] == _stamp(hit[1]):
                return hit[2]
        except OSError:  # a file went away: look again
            pass
    if not (d / name).is_file():
        kernel_source(name)  # the one-line BuildError naming the missing file
    files = [d / name] + sorted(d.glob("*.h"))
    text = "\n".join([kernel_source(name)] + [p.read_text() for p in files[1:]])
    _source_hashes[(d, name)] = (_stamp(files), files, hash(text))
    return hash(text)


# the entry file's name in a build log: PoCL compiles a copy of it and reports its errors against
# that copy; Intel's CPU runtime names it by a number at the start of the line ("120:29:2: error:")
_ENTRY_SOURCE = re.compile(r"\S*tempfile_\w+\.cl|^\d+(?=:\d+:\d+: )", re.M)


def _relevant_log(log: str, limit: int = 12) -> str:
    lines = [ln for ln in log.splitlines() if "error" in ln.lower()]
    return " | ".join((lines or log.splitlines())[:limit]).strip()


def device_inlines_builtins(device) -> bool:
    """clrender.devices.inline_builtins for a pyopencl device (its platform's and driver's versions),
    memoised per device and CLRENDER_INLINE_BUILTINS value."""
    key = (device.int_ptr, os.environ.get("CLRENDER_INLINE_BUILTINS", ""))
    hit = _inline_builtins.get(key)
    if hit is None:
        hit = _inline_builtins[key] = inline_builtins(device.platform.version, device.driver_version)
    return hit


_inline_builtins: dict = {}


def device_defines(device) -> dict:
    """Switches a device's kernels build with unless the caller sets them: CLR_INLINE_BUILTINS
    (kernels/builtins.h) where the builtins are calls (the wheel's PoCL); CLR_NO_TRANSPOSE and
    CLR_BUILTIN_ANY off PoCL (Oclgrind): the 8-lane in-register transpose of kernels/triangles.h
    and the lane-mask OR/AND trees of kernels/common.h were measured on PoCL only, and
    Oclgrind's uninitialised-value tracking flags their shuffles.  PoCL is told by
    its platform's vendor and version ("The pocl project", "OpenCL 3.0 PoCL 3.1..."): its name is
    "Portable Computing Language", and testing the name turned the transpose off on PoCL too."""
    d = {}
    if device_inlines_builtins(device):
        d["CLR_INLINE_BUILTINS"] = True
    if not is_pocl(device):
        d["CLR_NO_TRANSPOSE"] = True
        d["CLR_BUILTIN_ANY"] = True  # kernels/common.h: the lane-mask trees, measured on PoCL only
    return d


def is_pocl(device) -> bool:
    """Whether a pyopencl device is PoCL's (Debian's, the wheel's), by its platform's vendor and version."""
    p = device.platform
    return "pocl" in f"{p.vendor} {p.version}".lower()


def get_program(ctx, device, name: str, defines: dict | None = None, extra_options=()):
    """Build (or fetch) ``name`` for ``device`` with ``-D`` ``defines``."""
    import pyopencl as cl

    global build_count
    defines = {**device_defines(device), **(defines or {})}
    opts = [f"-D{k}" if v is None or v is True else f"-D{k}={v}" for k, v in sorted(defines.items())
            if v is not False]
    opts += list(extra_options)
    opts.append(ARG_INFO_OPTION)
    opts.append(f"-I{kernel_dir()}")
    key = (device.int_ptr, name, tuple(opts), _source_hash(name))
    with _lock:
        prg = _cache.get(key)
        if prg is not None:
            return prg
        try:
            source = kernel_source(name)
            prg = build_quietly(cl.Program(ctx, source), options=opts, devices=[device])
            if not prg.kernel_names.strip():
                # PoCL 3.0-rc2 (the pip wheel) loads some programs back from its disk cache without
                # their kernels (seen with 512-bit vector types on its AVX2 target): clCreateKernel
                # would fail with INVALID_KERNEL_NAME.  Options no cache entry has build afresh.
                salt = f"-DCLR_UNCACHED_BUILD={os.getpid()}_{time.time_ns()}"
                prg = build_quietly(cl.Program(ctx, source), options=opts + [salt], devices=[device])
        except cl.Error as exc:  # build failure: show the options and the log's errors
            log = str(exc)
            raise BuildError(f"building {name} with {' '.join(o for o in opts if not o.startswith('-I'))} "
                             f"failed: {_relevant_log(_ENTRY_SOURCE.sub(name, log))}") from None
        build_count += 1
        _cache[key] = prg
        return prg


_kernels: dict = {}


def get_kernel(ctx, device, name: str, kernel: str, defines: dict | None = None):
    """A cached cl.Kernel of the program get_program gives (pyopencl warns that
    fetching a kernel attribute each call recompiles its argument handling), its by-value
    arguments' types declared (declare_scalar_args)."""
    import pyopencl as cl

    prg = get_program(ctx, device, name, defines)
    key = (id(prg), kernel)
    k = _kernels.get(key)
    if k is None:
        knl = cl.Kernel(prg, kernel)
        declare_scalar_args(knl, real_double=bool((defines or {}).get("REAL_DOUBLE")))
        k = _kernels[key] = (prg, knl)
    return k[1]


# the by-value argument types of the kernels (kernels/common.h: real is double under REAL_DOUBLE)
ARG_INFO_OPTION = "-cl-kernel-arg-info"
SCALAR_ARG_TYPES = {"int": "int32", "uint": "uint32", "unsigned int": "uint32", "long": "int64",
                    "ulong": "uint64", "unsigned long": "uint64", "float": "float32", "double": "float64"}


def scalar_arg_dtypes(type_names, private, real_double: bool):
    """The list set_scalar_arg_dtypes takes: each by-value argument's numpy dtype (None for
    the others), from the kernel's argument type names and whether each is by value; None where a
    by-value type is not a known scalar (then pyopencl converts each argument as before)."""
    import numpy as np

    names = {**SCALAR_ARG_TYPES, "real": "float64" if real_double else "float32"}
    out = []
    for type_name, by_value in zip(type_names, private):
        if not by_value:
            out.append(None)
        elif type_name.strip() in names:
            out.append(np.dtype(names[type_name.strip()]))
        else:
            return None
    return out


def declare_scalar_args(knl, real_double: bool):
    """Declare ``knl``'s by-value argument types to pyopencl, which then packs each scalar
    argument straight to bytes: its generic conversion took about 5 to 10 us an argument
    (pyopencl 2026.1; a 20-argument call 121 us against 17 us declared).  It shows where the
    queue is idle: a 256x256 footprint x16 frame went from 4.50 to 3.73 ms (docs/profile.md,
    "Eleventh step").  Where the device gives no argument information, the kernel keeps the
    generic conversion.  Returns the declared list (None: nothing declared)."""
    import pyopencl as cl

    try:
        n = knl.num_args
        names = [knl.get_arg_info(i, cl.kernel_arg_info.TYPE_NAME) for i in range(n)]
        private = [knl.get_arg_info(i, cl.kernel_arg_info.ADDRESS_QUALIFIER)
                   == cl.kernel_arg_address_qualifier.PRIVATE for i in range(n)]
    except cl.Error:
        return None
    dtypes = scalar_arg_dtypes(names, private, real_double)
    if dtypes is not None:
        knl.set_scalar_arg_dtypes(dtypes)
    return dtypes


def build_options_text(defines: dict) -> str:
    return " ".join(f"-D{k}" if v is None or v is True else f"-D{k}={v}" for k, v in sorted(defines.items())
                    if v is not False)


def event_ms(ev) -> float:
    """A command's device time in ms, from its profiling event (waited for first)."""
    ev.wait()
    return (ev.profile.end - ev.profile.start) * 1e-6
