"""The arguments every command shares: the device, the shading options and the image size.

The help texts are built from clrender/options.py, the one home of every allowed value.
"""
from __future__ import annotations

import argparse
import re

from clrender.errors import OptionError
from clrender.options import (CHOICES, CLASSIC_MODES, COMPARE_LIGHTING, LIGHTING_MODELS, MAX_SAMPLES, MAX_SIDE,
                              check_options, check_size, choices_text)
from clrender.scene import Scene


def add_device_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--device", "-d", default=None,
                   help="device index or name substring (default: CLRENDER_DEVICE or the best device)")


SHADING_FIELDS = ("mode", "samples", "pattern", "footprint", "normals", "field", "edges", "barycentric",
                  "max_anisotropy", "specular", "precision", "adaptive", "max_walk")
"""The ShadingOptions fields the command line sets."""


def add_shading_arguments(p: argparse.ArgumentParser) -> None:
    """The ShadingOptions flags shared by render, compare, bench and gui (None = the scene's value)."""
    p.add_argument("--mode", "-m", default=None, help=choices_text("mode"))
    p.add_argument("--samples", "-s", type=int, default=None, help=f"samples per pixel (1..{MAX_SAMPLES})")
    for name in CHOICES:
        if name != "mode":
            p.add_argument("--" + name, default=None, help=choices_text(name))
    p.add_argument("--max-anisotropy", type=float, default=None, dest="max_anisotropy")
    p.add_argument("--adaptive", type=float, default=None, metavar="TOL",
                   help="footprint mode: the full sample count only where the 3-point pilot's variation "
                        "reaches TOL (0: everywhere, equal to fixed sampling)")
    p.add_argument("--max-walk", type=int, default=None, dest="max_walk",
                   help="--edges neighbours: most edge crossings of a sample's walk across the mesh")
    p.add_argument("--size", default=None, help=f"WxH, e.g. 512x512 (each side at most {MAX_SIDE})")


def add_lighting_argument(p: argparse.ArgumentParser) -> None:
    """--lighting of the comparison commands (compare, gui): the model of clrender's panels."""
    p.add_argument("--lighting", default=COMPARE_LIGHTING,
                   help=f"lighting model of clrender's panels: {' | '.join(LIGHTING_MODELS)} (default "
                        f"{COMPARE_LIGHTING}: VTK's own, R.V specular, as the VTK panels beside them; clrender: "
                        "eq. (1) with the scene's --specular)")


def shading_overrides(args) -> dict:
    return {k: getattr(args, k) for k in SHADING_FIELDS if getattr(args, k, None) is not None}


def parse_size(text: str | None):
    """(W, H) from "WxH", checked against the size limits (None when not given)."""
    if text is None:
        return None
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise OptionError(f"--size {text[:40]!r}: expected WxH, e.g. 512x512")
    # thousands of digits: int() would refuse them with a traceback, and any such side is too large
    size = tuple(int(g) if len(g) <= 9 else 10 ** 9 for g in m.groups())
    check_size(*size)
    return size


def load_scene_with_overrides(args) -> Scene:
    """The scene file with --size and the shading flags applied (validated, nothing rendered)."""
    scene = Scene.from_file(args.scene)
    size = parse_size(getattr(args, "size", None))
    if size:
        scene = scene.with_size(*size)
    scene = scene.with_shading(**shading_overrides(args))
    if scene.shading.mode in CLASSIC_MODES and getattr(args, "samples", None) is None:
        scene = scene.with_shading(samples=1)
    check_options(scene.shading)
    return scene
