"""`clrender devices` and `clrender render`: the scripted kernel runs."""
from __future__ import annotations

import argparse
import re

from .errors import OptionError


def add_device_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--device", "-d", default=None,
                   help="device index or name substring (default: CLRENDER_DEVICE or the best device)")


def add_shading_arguments(p: argparse.ArgumentParser) -> None:
    """The ShadingOptions flags shared by render, compare, bench and gui (None = the scene's value)."""
    p.add_argument("--mode", "-m", default=None,
                   help="flat | gouraud | phong | quadratic | footprint | supersample | toksvig")
    p.add_argument("--samples", "-s", type=int, default=None, help="samples per pixel (1..256)")
    p.add_argument("--pattern", default=None, help="stratified | r2")
    p.add_argument("--footprint", default=None, help="quad | ellipse")
    p.add_argument("--normals", default=None, help="linear | quadratic")
    p.add_argument("--field", default=None, help="extend | hybrid | enlarged")
    p.add_argument("--edges", default=None, help="enlarged | clip | neighbours")
    p.add_argument("--barycentric", default=None, help="signed | sides | kahan")
    p.add_argument("--max-anisotropy", type=float, default=None, dest="max_anisotropy")
    p.add_argument("--specular", default=None, help="blinn | phong")
    p.add_argument("--precision", default=None, help="float32 | float64")
    p.add_argument("--adaptive", type=float, default=None, metavar="TOL",
                   help="footprint mode: the full sample count only where the 3-point pilot's variation "
                        "reaches TOL (0: everywhere, equal to fixed sampling)")
    p.add_argument("--max-walk", type=int, default=None, dest="max_walk",
                   help="--edges neighbours: most edge crossings of a sample's walk across the mesh")
    p.add_argument("--size", default=None, help="WxH, e.g. 512x512")


SHADING_FIELDS = ("mode", "samples", "pattern", "footprint", "normals", "field", "edges", "barycentric",
                  "max_anisotropy", "specular", "precision", "adaptive",
                  "max_walk")


def shading_overrides(args) -> dict:
    return {k: getattr(args, k) for k in SHADING_FIELDS if getattr(args, k, None) is not None}


def parse_size(text: str | None):
    if text is None:
        return None
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m:
        raise OptionError(f"--size {text!r}: expected WxH, e.g. 512x512")
    return int(m.group(1)), int(m.group(2))


def load_scene_with_overrides(args):
    """The scene file with --size and the shading flags applied (validated, nothing rendered)."""
    from .scene import Scene
    from .shade import check_options

    scene = Scene.from_file(args.scene)
    size = parse_size(getattr(args, "size", None))
    if size:
        from .render import _check_size

        _check_size(*size)
        scene = scene.with_size(*size)
    scene = scene.with_shading(**shading_overrides(args))
    if scene.shading.mode in ("flat", "gouraud", "phong", "quadratic") and getattr(args, "samples", None) is None:
        scene = scene.with_shading(samples=1)
    check_options(scene.shading)
    return scene


def configure_devices(p):
    pass


def run_devices(args) -> int:
    from .devices import NO_DEVICE_HINT, default_device_index, format_device_table, list_devices

    infos = list_devices()
    if not infos:
        print(NO_DEVICE_HINT)
        return 1
    print(format_device_table(infos, default_device_index()))
    return 0


def configure_render(p):
    p.add_argument("scene", help="scene file (.toml)")
    p.add_argument("-o", "--output", required=True, help="output .png or .npy (float32 HxWx3)")
    add_shading_arguments(p)
    add_device_arguments(p)


def run_render(args) -> int:
    from .output import check_output_path, write_image
    from .render import get_renderer

    out = check_output_path(args.output)
    scene = load_scene_with_overrides(args)
    renderer = get_renderer(args.device)
    result = renderer.render(scene)
    write_image(out, result.rgb)
    print(result.timing_line())
    return 0
