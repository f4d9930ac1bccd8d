"""`clrender compare SCENE -o grid.png`: VTK and clrender side by side, offscreen.

One image of labelled panels, each with its render time:

1. VTK Gouraud (genuine): vertices lit on the host with VTK's model, colours
   interpolated by VTK (clrender/plotter/gouraud.py);
2. VTK Phong: VTK's own per-fragment lighting (its 'gouraud' is the same);
3. clrender phong;
4. clrender with the scene's settings (footprint unless the scene or --mode
   says otherwise);
5. a heatmap of |panel 4 - reference|, the reference being clrender's
   supersampled render (--diff reference, default) or VTK Phong (--diff vtk).

VTK renders through PyVista offscreen with MSAA off, from
:func:`clrender.plotter.convert.to_plotter`'s scene.  VTK lights with its own
model (R.V specular), so clrender's panels use that model too by default
(``--lighting vtk``, :func:`with_lighting`): panels 2 and 3 then compare like
against like and differ only by the renderers.  ``--lighting clrender`` renders
clrender's panels with eq. (1) as docs/method.md states it (Blinn's N.H unless
``--specular phong``).  Each caption names its panel's model.  Times are warm:
every program is built and every VTK shader compiled by an untimed render first.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from clrender.errors import ClrenderError, OptionError
from clrender.options import COMPARE_LIGHTING, CLASSIC_MODES, NORMALS_OPTION_MODES, check_lighting, check_samples
from clrender.plotter.convert import add_scene_lights, add_scene_objects, set_vtk_camera
from clrender.plotter.gouraud import add_gouraud_actors
from clrender.output import to_uint8, check_output_path, write_image
from clrender.render import get_renderer
from clrender.cli.args import (add_device_arguments, add_lighting_argument, add_shading_arguments,
                               load_scene_with_overrides)


class VTKError(ClrenderError):
    """VTK cannot render here (no OpenGL context offscreen)."""


@dataclass
class Panel:
    """One labelled image of the grid."""

    title: str
    image: np.ndarray  # (H, W, 3) uint8
    ms: float | None = None
    note: str = ""

    def caption(self) -> str:
        parts = [f"{self.ms:.1f} ms" if self.ms is not None else "", self.note]
        return ", ".join(p for p in parts if p)


# ---------------------------------------------------------------- lighting models

def _with_specular_colour(m, colour):
    """``m`` (and its back-face material) with an unset specular colour set to ``colour(m)``."""
    if m is None:
        return None
    spec = m.specular_color if m.specular_color is not None else tuple(colour(m))
    return replace(m, specular_color=spec, backface=_with_specular_colour(m.backface, colour))


def with_lighting(scene, lighting: str = COMPARE_LIGHTING, specular: str | None = None):
    """``scene`` as clrender's comparison panels render it, in lighting model ``lighting``.

    "vtk": VTK's own model (kernels/lighting.h VTK_LIGHTING: R.V specular, its
    lone-headlight case), the model of the VTK panels beside them.  A scene in
    the clrender model keeps its look: its white specular colour (eq. (1)) is
    set explicitly, as clrender/plotter/convert.py gives it to VTK.
    "clrender": eq. (1) with ``specular`` ("blinn" N.H or "phong" R.V; None:
    the scene's); a VTK-model scene keeps VTK's specular colour, its colour C.
    The VTK panels show the same scene either way."""
    check_lighting(lighting)
    if lighting == "vtk":
        if scene.lighting_model == "vtk":
            return scene
        white = [replace(o, material=_with_specular_colour(o.material, lambda m: (1.0, 1.0, 1.0)))
                 for o in scene.objects]
        return replace(scene, objects=white, lighting_model="vtk")
    if scene.lighting_model == "vtk":
        tinted = [replace(o, material=_with_specular_colour(o.material, lambda m: m.color)) for o in scene.objects]
        scene = replace(scene, objects=tinted, lighting_model="clrender")
    return scene.with_shading(specular=specular)


def model_text(scene) -> str:
    """The lighting model a clrender render of ``scene`` uses, for captions."""
    if scene.lighting_model == "vtk":
        return "VTK model (R.V)"
    return "clrender model (" + ("R.V" if scene.shading.specular == "phong" else "Blinn N.H") + ")"


VTK_MODEL_TEXT = "VTK model (R.V)"
"""VTK's panels always light with VTK's own model."""


# ---------------------------------------------------------------- grid layout

def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        return ImageFont.load_default()


def compose(panels: list[Panel], background=(24, 24, 28)) -> np.ndarray:
    """The panels side by side, each under a two-line label (title, caption); uint8 RGB."""
    from PIL import Image, ImageDraw

    H = max(p.image.shape[0] for p in panels)
    size = int(np.clip(max(p.image.shape[1] for p in panels) / 18, 12, 18))
    font = _font(size)
    pad = 4
    line = size + 4
    widths = []
    for p in panels:
        text = max(font.getbbox(t)[2] for t in (p.title, p.caption() or " "))
        widths.append(max(p.image.shape[1], text + 2 * pad))
    grid = Image.new("RGB", (sum(widths) + pad * (len(panels) + 1), H + 2 * line + 2 * pad), background)
    draw = ImageDraw.Draw(grid)
    x = pad
    for p, w in zip(panels, widths):
        draw.text((x + pad, pad), p.title, fill=(235, 235, 235), font=font)
        draw.text((x + pad, pad + line), p.caption(), fill=(170, 200, 170), font=font)
        img = Image.fromarray(np.ascontiguousarray(p.image, np.uint8))
        grid.paste(img, (x + (w - p.image.shape[1]) // 2, 2 * line + pad))
        x += w + pad
    return np.asarray(grid)


def heatmap(a: np.ndarray, b: np.ndarray, vmax: float | None = None) -> tuple[np.ndarray, dict]:
    """Per-pixel max-channel |a - b| (float RGB in [0, 1]) as a magma image, and its statistics.

    The colour scale ends at ``vmax``, by default the 99.5th percentile (at
    least 1/255), so a few silhouette pixels do not hide the interior."""
    from matplotlib import colormaps

    d = np.max(np.abs(np.asarray(a, float) - np.asarray(b, float)), axis=2)
    stats = {"max": float(d.max()), "mean": float(d.mean())}
    scale = vmax if vmax is not None else max(float(np.percentile(d, 99.5)), 1.0 / 255.0)
    rgb = colormaps["magma"](np.clip(d / scale, 0.0, 1.0))[..., :3]
    stats["scale"] = scale
    return np.round(rgb * 255.0).astype(np.uint8), stats


# ---------------------------------------------------------------- the renders

def vtk_panels(scene) -> tuple[Panel, Panel, np.ndarray]:
    """(VTK Gouraud genuine, VTK Phong, VTK Phong as float RGB) rendered offscreen."""
    try:
        import pyvista as pv


        W, H = scene.render.width, scene.render.height
        pl = pv.Plotter(off_screen=True, window_size=(W, H), lighting="none")
    except Exception as err:  # no OpenGL: say so in one line
        raise VTKError(f"VTK cannot render offscreen here: {err}") from None
    try:
        pl.disable_anti_aliasing()
        pl.set_background(tuple(scene.render.background))
        phong = add_scene_objects(pl, scene)
        gouraud = add_gouraud_actors(pl, scene)
        add_scene_lights(pl.renderer, scene)
        set_vtk_camera(pl.renderer, scene.camera, scene)

        def shot(show, hide):
            for a in show:
                a.SetVisibility(True)
            for a in hide:
                a.SetVisibility(False)
            pl.render()  # warm: shaders compiled, buffers uploaded, readback set up
            pl.screenshot(return_img=True)
            t0 = time.perf_counter()
            pl.render()
            img = pl.screenshot(return_img=True)
            return np.ascontiguousarray(img[..., :3]), (time.perf_counter() - t0) * 1e3

        img_p, ms_p = shot(phong, gouraud.actors)
        host_ms = gouraud.update(scene)
        img_g, ms_g = shot(gouraud.actors, phong)
    except ClrenderError:
        raise
    except Exception as err:
        raise VTKError(f"VTK failed to render the scene: {err}") from None
    finally:
        pl.close()
    return (Panel("VTK Gouraud (genuine)", img_g, host_ms + ms_g, f"{VTK_MODEL_TEXT}, host {host_ms:.1f} ms"),
            Panel("VTK Phong", img_p, ms_p, f"{VTK_MODEL_TEXT}, = VTK 'gouraud'"),
            img_p.astype(np.float64) / 255.0)


def _warm(renderer, scene, **opts):
    """Build the programs on a tiny image (the image size is not a build option)."""
    renderer.render(scene.with_size(8, 8), **opts)


def clrender_panel(renderer, scene, title: str, **opts) -> tuple[Panel, object]:
    _warm(renderer, scene, **opts)
    result = renderer.render(scene, **opts)
    t = result.timings
    return (Panel(title, to_uint8(result.rgb), t["total_ms"],
                  f"{model_text(scene)}, {t['msamples_per_s']:.0f} Msamples/s"), result)


def settings_mode(shading) -> dict:
    """The fourth panel's options: the scene's, with footprint for a classic mode."""
    if shading.mode in NORMALS_OPTION_MODES:
        return {"mode": shading.mode, "samples": shading.samples}
    if shading.mode in CLASSIC_MODES and shading.mode != "phong":
        return {"mode": shading.mode, "samples": 1}
    return {"mode": "footprint", "samples": shading.samples if shading.samples > 1 else 16}


def compare_panels(scene, device=None, diff: str = "reference", reference_samples: int = 64,
                   lighting: str = COMPARE_LIGHTING) -> list[Panel]:
    """Render the five panels of ``scene`` (see the module docstring); clrender's in ``lighting``'s
    model (:func:`with_lighting`)."""

    if diff not in ("reference", "vtk"):
        raise OptionError(f"--diff {diff!r}: expected reference or vtk")
    scene = with_lighting(scene, lighting)
    renderer = get_renderer(device)
    gouraud, vtk_phong, vtk_rgb = vtk_panels(scene)
    phong, _ = clrender_panel(renderer, scene, "clrender phong", mode="phong", samples=1)
    mode = settings_mode(scene.shading)
    label = f"clrender {mode['mode']}" + (f" x{mode['samples']}" if mode["samples"] > 1 else "")
    chosen, chosen_result = clrender_panel(renderer, scene, label, **mode)
    if diff == "vtk":
        ref, ref_title, ref_ms = vtk_rgb, "VTK Phong", vtk_phong.ms
    else:
        _, ref_result = clrender_panel(renderer, scene, "reference", mode="supersample",
                                       samples=reference_samples)
        ref, ref_title, ref_ms = ref_result.rgb, f"supersample x{reference_samples}", ref_result.timings["total_ms"]
    img, stats = heatmap(np.clip(chosen_result.rgb, 0, 1), np.clip(ref, 0, 1))
    heat = Panel(f"|{mode['mode']} - {ref_title}|", img, ref_ms,
                 f"mean {stats['mean'] * 255:.2f}, max {stats['max'] * 255:.0f}, "
                 f"scale 0-{stats['scale'] * 255:.0f} /255")
    return [gouraud, vtk_phong, phong, chosen, heat]


# ---------------------------------------------------------------- CLI

def configure(p) -> None:
    p.add_argument("scene", help="scene file (.toml)")
    p.add_argument("-o", "--output", default=None, help="output .png (default: SCENE-compare.png here)")
    p.add_argument("--diff", default="reference", help="heatmap against: reference (supersampled) | vtk")
    p.add_argument("--reference-samples", type=int, default=64, dest="reference_samples",
                   help="samples per pixel of the supersampled reference (default 64)")
    add_lighting_argument(p)
    add_shading_arguments(p)
    add_device_arguments(p)


def run(args) -> int:
    out = check_output_path(args.output or f"{Path(args.scene).stem}-compare.png")
    if args.diff not in ("reference", "vtk"):
        raise OptionError(f"--diff {args.diff!r}: expected reference or vtk")
    check_samples(args.reference_samples, "--reference-samples")
    check_lighting(args.lighting)
    scene = load_scene_with_overrides(args)
    panels = compare_panels(scene, args.device, args.diff, args.reference_samples, args.lighting)
    write_image(out, compose(panels).astype(np.float32) / 255.0)
    for p in panels:
        print(f"{p.title:28s} {p.caption()}")
    print(f"wrote {out}")
    return 0
