"""`clrender explain SCENE`: the scene's effect set, the build options and why each effect is on."""
from __future__ import annotations

import argparse

import numpy as np

from clrender.camera import ray_camera
from clrender.cli.args import add_device_arguments, add_shading_arguments, load_scene_with_overrides
from clrender.devices import cl_device, default_lanes, list_devices, select_device_index
from clrender.effects import build_defines, derive_effects, object_name
from clrender.errors import ClrenderError
from clrender.mesh import closed_outward, winding_number
from clrender.programs import build_options_text
from clrender.scene import Scene


def back_face_analysis(scene: Scene) -> tuple[bool, str]:
    """(visible, why): whether any back face can be seen from the scene's camera."""
    cam = ray_camera(scene)
    for k, obj in enumerate(scene.objects):
        ok, why = closed_outward(obj.mesh.vertices, obj.mesh.faces)
        if not ok:
            return True, f"back faces can show: {object_name(scene, k)}: {why}"
        depth = (np.asarray(obj.mesh.vertices, float) - cam.eye) @ cam.f
        if depth.min() <= cam.near:
            return True, f"back faces can show: the near plane cuts {object_name(scene, k)}"
        if not cam.parallel and abs(winding_number(cam.eye, obj.mesh.vertices, obj.mesh.faces)) > 0.5:
            return True, f"back faces can show: the eye is inside {object_name(scene, k)}"
    return False, ("no back face is visible (every mesh closed and outward-facing, the eye outside them, "
                   "the near plane clear), so ONE_SIDED would give the same image")


def configure(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene file (.toml)")
    add_shading_arguments(p)
    add_device_arguments(p)


def _lanes_for(device_spec, precision: str, mode: str) -> tuple[int | None, str]:
    try:
        i = select_device_index(device_spec)
        return default_lanes(cl_device(i), precision, mode), list_devices()[i].label
    except Exception as err:  # explain also works without OpenCL: lanes are then unknown
        if isinstance(err, ClrenderError) and device_spec is not None:
            raise
        return None, "no OpenCL device (VW shown as 1)"


def explain_text(scene: Scene, lanes: int | None = None, device_label: str = "") -> str:
    """The effect set, both programs' build options and each effect's reason, as text."""
    opts = scene.shading
    visible, why = back_face_analysis(scene)
    fx = derive_effects(scene, opts, back_faces=why)
    W, H = scene.render.width, scene.render.height
    lines = [f"scene: {scene.source or '(in memory)'}  {W}x{H}, --mode {opts.mode}, "
             f"{opts.samples} sample(s)" + (f", device {device_label}" if device_label else ""), "",
             "effect set:"]
    width = max(len(e.name) for e in fx.effects)
    for e in fx.effects:
        switches = " ".join(f"-D{k}" if v is True else f"-D{k}={v}" for k, v in e.defines)
        lines.append(f"  {e.name:<{width}}  {e.state}" + (f"   [{switches}]" if switches else ""))
        lines.append(f"  {'':<{width}}    why: {e.why}")
    vw = lanes or 1
    lines += ["", "build options:",
              "  specialised: " + build_options_text(build_defines(scene, opts, vw, True)),
              "  generic:     " + build_options_text(build_defines(scene, opts, vw, False))]
    if lanes is None:
        lines.append("  (no OpenCL device: VW, the SIMD lane count, depends on the device)")
    return "\n".join(lines)


def run(args) -> int:
    scene = load_scene_with_overrides(args)
    lanes, label = _lanes_for(args.device, scene.shading.precision, scene.shading.mode)
    print(explain_text(scene, lanes, label))
    return 0
