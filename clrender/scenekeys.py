"""The scene file's places and value readers: every value of a scene file is read through one of
these, so that every mistake is a :class:`~clrender.errors.SceneError` of one line naming the file,
the table and the key path (clrender/scenefile.py, clrender/scenecolors.py, clrender/camerapath.py).
"""
from __future__ import annotations

import math
import re
from typing import Any, Callable

from clrender.errors import SceneError

_GENERATOR_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def is_generator(spec: str) -> bool:
    """A bare name (uv_sphere) is a built-in generator; anything else is a file path."""
    return bool(_GENERATOR_NAME.match(spec))


class Where:
    """A place in a scene file (file label, table header, key path) that errors name."""

    def __init__(self, file: str, head: str = "", keys: tuple[str, ...] = ()):
        self.file, self.head, self.keys = file, head, keys

    def table(self, head: str) -> "Where":
        """The place of a table header such as ``[camera]`` or ``[[object]] #2``."""
        return Where(self.file, head)

    def key(self, name: str) -> "Where":
        """The place of a key inside this one (``material`` then ``material.kd``)."""
        return Where(self.file, self.head, self.keys + (name,))

    def __str__(self) -> str:
        path = " ".join(p for p in (self.head, ".".join(self.keys)) if p)
        return f"{self.file}: {path}" if path else self.file

    def error(self, message: str) -> SceneError:
        """A SceneError naming this place."""
        return SceneError(f"{self}: {message}")


def spell(value: Any) -> str:
    """A value as the user wrote it: TOML's true/false, Python's repr otherwise."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(map(spell, value)) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {spell(v)}" for k, v in value.items()) + "}"
    return repr(value)


def show(value: Any, limit: int = 60) -> str:
    """A short one-line rendering of a user's value for a message."""
    text = spell(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


# ---------------------------------------------------------------- value readers


def is_number(value: Any) -> bool:
    """True for TOML integers and floats; a bool is not a number."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _bounds_text(lo, hi, lo_open: bool, hi_open: bool) -> str:
    """' >= 0', ' > 0' or ' in (0, 180)' for a message."""
    if lo is not None and hi is not None:
        return f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo is not None:
        return f" {'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f" {'<' if hi_open else '<='} {hi:g}"
    return ""


def _in_bounds(x: float, lo, hi, lo_open: bool, hi_open: bool) -> bool:
    """Whether x lies within the (open or closed) bounds."""
    if lo is not None and (x <= lo if lo_open else x < lo):
        return False
    return not (hi is not None and (x >= hi if hi_open else x > hi))


def as_number(value: Any, where: Where, lo=None, hi=None, *, lo_open=False, hi_open=False) -> float:
    """A finite float within the bounds, else a SceneError at ``where``."""
    wanted = "a number" + _bounds_text(lo, hi, lo_open, hi_open)
    if not is_number(value):
        raise where.error(f"expected {wanted}, got {show(value)}")
    if not math.isfinite(value):
        raise where.error(f"expected a finite number, got {show(value)}")
    if not _in_bounds(value, lo, hi, lo_open, hi_open):
        raise where.error(f"expected {wanted}, got {show(value)}")
    return float(value)


def as_integer(value: Any, where: Where, lo: int, hi: int) -> int:
    """An int in [lo, hi] (a float such as 512.0 is refused: sizes are counts)."""
    if not isinstance(value, int) or isinstance(value, bool) or not lo <= value <= hi:
        raise where.error(f"expected an integer in [{lo}, {hi}], got {show(value)}")
    return value


def as_vector(value: Any, where: Where, n: int, *, nonneg: bool = False) -> tuple[float, ...]:
    """A tuple of n finite floats (each >= 0 if ``nonneg``), else a SceneError."""
    wanted = f"{n} numbers" + (" >= 0" if nonneg else "")
    if not isinstance(value, list) or len(value) != n or not all(map(is_number, value)):
        raise where.error(f"expected {wanted}, got {show(value)}")
    if not all(map(math.isfinite, value)):
        raise where.error(f"expected {n} finite numbers, got {show(value)}")
    if nonneg and min(value) < 0:
        raise where.error(f"expected {wanted}, got {show(value)}")
    return tuple(float(x) for x in value)


def as_direction(value: Any, where: Where) -> tuple[float, float, float]:
    """A 3-vector of non-zero length (it is normalised later, so any length > 0 will do)."""
    v = as_vector(value, where, 3)
    if math.hypot(*v) == 0.0:
        raise where.error(f"expected a direction of non-zero length, got {show(value)}")
    return v


def as_boolean(value: Any, where: Where) -> bool:
    """true or false, else a SceneError."""
    if not isinstance(value, bool):
        raise where.error(f"expected true or false, got {show(value)}")
    return value


def as_choice(value: Any, where: Where, choices: tuple[str, ...]) -> str:
    """One of the allowed strings, else a SceneError listing them."""
    if not isinstance(value, str) or value not in choices:
        allowed = ", ".join(repr(c) for c in choices)
        raise where.error(f"expected one of {allowed}, got {show(value)}")
    return value


def as_string(value: Any, where: Where) -> str:
    """A string, else a SceneError."""
    if not isinstance(value, str):
        raise where.error(f"expected a string, got {show(value)}")
    return value


def check_table(value: Any, where: Where, allowed: tuple[str, ...]) -> dict:
    """A table whose keys are all allowed, else a SceneError naming the first stray key."""
    if not isinstance(value, dict):
        raise where.error(f"expected a table, got {show(value)}")
    for key in value:
        if key not in allowed:
            raise where.key(key).error(f"unknown key; allowed: {', '.join(allowed)}")
    return value


def read_keys(table: dict, where: Where, readers: dict[str, Callable[[Any, Where], Any]]) -> dict:
    """Apply each key's reader to the keys present; absent keys are left to the defaults."""
    return {key: readers[key](table[key], where.key(key)) for key in readers if key in table}
