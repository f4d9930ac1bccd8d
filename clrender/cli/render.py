"""`clrender devices` and `clrender render`: the scripted kernel runs."""
from __future__ import annotations

import sys

from clrender.cli.args import add_device_arguments, add_shading_arguments, load_scene_with_overrides
from clrender.devices import NO_DEVICE_HINT, default_device_index, format_device_table, list_devices, usable_devices
from clrender.output import check_output_path, write_image
from clrender.render import get_renderer


def configure_devices(p) -> None:
    pass


def run_devices(args) -> int:
    infos = list_devices()
    if not infos:
        print(NO_DEVICE_HINT)
        return 1
    usable = usable_devices()
    print(format_device_table(infos, default_device_index() if usable else None))
    if not usable:
        print("clrender: error: no device here builds kernels (last column)", file=sys.stderr)
        return 1
    return 0


def configure_render(p) -> None:
    p.add_argument("scene", help="scene file (.toml)")
    p.add_argument("-o", "--output", required=True, help="output .png or .npy (float32 HxWx3)")
    add_shading_arguments(p)
    add_device_arguments(p)


def run_render(args) -> int:
    out = check_output_path(args.output)
    scene = load_scene_with_overrides(args)
    renderer = get_renderer(args.device)
    result = renderer.render(scene)
    write_image(out, result.rgb)
    print(result.timing_line())
    return 0
