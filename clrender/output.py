"""Writers: .npy (float32 linear HxWx3, row 0 at the top) and .png (clamp, round(x*255)).

Files are written to a temporary name and renamed, so a failure never leaves
a half-written output.
"""
from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np

from clrender.errors import OptionError
from clrender.hostmath import column_totals

SUFFIXES = (".png", ".npy")


def to_uint8(rgb: np.ndarray) -> np.ndarray:
    return np.round(np.clip(rgb, 0.0, 1.0) * 255.0).astype(np.uint8)


def png_bytes(rgb: np.ndarray) -> bytes:
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(to_uint8(rgb)).save(buf, format="PNG")
    return buf.getvalue()


FINITE_BLOCK = 1024  # the width of all_finite's rows


def all_finite(values: np.ndarray) -> bool:
    """No Inf or NaN in ``values``, by one pass: their sum is finite.  Exact one way (a NaN makes
    the sum NaN, an Inf makes it Inf or NaN); a sum that overflows is checked value by value.
    The values are summed as rows of FINITE_BLOCK (clrender/hostmath.py column_totals): on a fresh
    1024x1024 RGB float32 image 0.40 ms, against 0.59 ms for np.add.reduce and 0.49 ms for
    np.isfinite(...).all(), which also writes a boolean array (numpy 2, one thread,
    docs/profile.md).  A matrix-vector product with a vector of ones is as fast, but OpenBLAS's
    threads then spin after it, doubling the process's CPU time and taking it from the next
    frame's kernels."""
    flat = np.asarray(values).reshape(-1)
    if flat.dtype not in (np.float32, np.float64):
        return bool(np.isfinite(flat).all())
    with np.errstate(over="ignore", invalid="ignore"):  # the sum's own overflow says nothing
        total = np.add.reduce(column_totals(flat.reshape(-1, 1), FINITE_BLOCK, dtype=None))
        return bool(np.isfinite(total) or np.isfinite(flat).all())


def check_finite_image(rgb, what: str) -> None:
    """Refuse an image with Inf or NaN, checked on the array as it will be stored (float32)."""
    if all_finite(rgb):
        return
    finite = np.isfinite(rgb)
    if not finite.all():
        big = float(np.max(np.abs(np.asarray(rgb, np.float64)[finite]), initial=0.0))
        raise OptionError(f"{what}: {int(np.count_nonzero(~finite))} values are not finite in float32 "
                          f"(the largest finite one {big:.3g}); lower the light, material or background "
                          f"values, nothing was written")


def _part_path(p: Path) -> Path:
    return p.with_name(f".{p.name}.part")


def check_output_path(path) -> Path:
    """Validate before rendering: known suffix, existing folder, and that we can write there
    (probed by creating and removing the temporary file: permission bits alone do not tell,
    e.g. for root or a read-only file system)."""
    if "\0" in str(path):
        raise OptionError(f"-o {path!r}: the path contains a NUL byte")
    p = Path(path)
    if p.suffix.lower() not in SUFFIXES:
        raise OptionError(f"-o {path}: output must end in .png or .npy")
    try:
        if not p.parent.exists() and str(p.parent) not in ("", "."):
            raise OptionError(f"-o {path}: folder {p.parent} does not exist")
        if p.is_dir():
            raise OptionError(f"-o {path}: is a folder, not a file name")
    except OSError as err:  # a symlink loop, a name too long
        raise OptionError(f"-o {path}: {err.strerror or err}") from None
    tmp = _part_path(p)
    try:
        with open(tmp, "wb"):
            pass
        tmp.unlink()
    except OSError as err:
        raise OptionError(f"-o {path}: cannot write in folder {p.parent}: {err.strerror or err}") from None
    return p


def write_image(path, rgb: np.ndarray) -> Path:
    p = check_output_path(path)
    with np.errstate(over="ignore"):
        stored = np.ascontiguousarray(rgb, np.float32)
    check_finite_image(stored, f"-o {path}")  # checked last, after the cast, for every format
    tmp = _part_path(p)
    try:
        if p.suffix.lower() == ".npy":
            with open(tmp, "wb") as fh:
                np.save(fh, stored)
        else:
            tmp.write_bytes(png_bytes(rgb))
        os.replace(tmp, p)
    except OSError as err:  # e.g. the disk filled up: one line, and no half-written file
        raise OptionError(f"-o {path}: cannot write: {err.strerror or err}") from None
    finally:
        if tmp.exists():
            tmp.unlink()
    return p
