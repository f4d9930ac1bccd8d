#!/usr/bin/env python3
"""The README's PyVista pictures: clrender's render of a plotter beside VTK's own screenshot.

    python docs/examples.py            # writes docs/examples/colormapped.png and textured.png

(a) colormapped: PyVista's random hills coloured by their ``Elevation`` scalars through
    ``cmap="viridis"`` (interpolated before mapping, PyVista's default);
(b) textured: PyVista's bundled globe (``examples.load_globe``'s mesh and texture coordinates)
    with its bundled 2048 x 1024 earth texture (``examples.mapfile``), VTK's default nearest
    filter and repeat.

Each picture is three panels: VTK (offscreen, MSAA off), clrender's ``phong`` render of
``Scene.from_plotter(plotter)``, and |difference| x 8.  Printed per example: the mean and the
share within 1/255 of |clrender - VTK| over the pixels both cover, more than 2 px from any
silhouette (tests/test_vtk_crosscheck.py's criterion; measured on the default device).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
OUT = HERE / "examples"
W, H = 256, 192
BACKGROUND = (0.12, 0.12, 0.16)


def _plotter():
    import pyvista as pv

    p = pv.Plotter(off_screen=True, window_size=(W, H))
    p.disable_anti_aliasing()
    p.set_background(BACKGROUND)
    return p


def colormapped():
    from pyvista import examples

    p = _plotter()
    hills = examples.load_random_hills()
    p.add_mesh(hills, scalars="Elevation", cmap="viridis", smooth_shading=True, specular=0.3,
               show_scalar_bar=False)
    p.camera_position = [(22.0, -20.0, 26.0), (0.0, 10.0, 2.0), (0.0, 0.0, 1.0)]
    return p


def textured():
    import pyvista as pv
    from pyvista import examples

    p = _plotter()
    globe = examples.load_globe()  # the globe.vtk mesh; its texture from the bundled earth map
    p.add_mesh(globe, texture=pv.read_texture(examples.mapfile), smooth_shading=True)
    p.camera_position = [(2.6e10, -1.9e10, 1.1e10), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    return p


def _interior(a: np.ndarray, b: np.ndarray, margin: int = 2) -> np.ndarray:
    """Pixels both images cover (not the background), more than ``margin`` px from a silhouette."""
    bg = np.round(np.asarray(BACKGROUND) * 255).astype(int)
    covered = ~np.all(a == bg, axis=2) & ~np.all(b == bg, axis=2)
    inner = covered.copy()
    padded = np.pad(covered, margin)
    for dy in range(2 * margin + 1):
        for dx in range(2 * margin + 1):
            inner &= padded[dy:dy + covered.shape[0], dx:dx + covered.shape[1]]
    return inner


def compare(make, name: str) -> dict:
    """VTK's screenshot, clrender's render and the measured difference of one example."""
    import clrender
    from clrender.output import to_uint8

    p = make()
    p.render()
    vtk_img = np.asarray(p.screenshot(return_img=True))[..., :3].astype(int)
    scene = clrender.Scene.from_plotter(p)
    p.close()
    mine = to_uint8(clrender.render(scene, mode="phong").rgb).astype(int)
    diff = np.abs(mine - vtk_img)
    mask = _interior(mine, vtk_img)
    d = diff[mask]
    return {"name": name, "vtk": vtk_img, "clrender": mine, "diff": diff, "mean": float(d.mean()),
            "within": float((d.max(axis=1) <= 1).mean()), "pixels": int(mask.sum()), "ignored": scene.ignored}


def save(result: dict, path: Path) -> None:
    from PIL import Image, ImageDraw

    panels = [result["vtk"], result["clrender"], np.clip(result["diff"] * 8, 0, 255)]
    strip = np.concatenate([np.asarray(x, np.uint8) for x in panels], axis=1)
    img = Image.fromarray(strip)
    draw = ImageDraw.Draw(img)
    for k, text in enumerate(("VTK", "clrender phong", f"|diff| x 8, mean {result['mean']:.2f}/255")):
        draw.text((k * W + 6, 4), text, fill=(255, 255, 255))
    img.save(path, optimize=True)


def main() -> int:
    OUT.mkdir(exist_ok=True)
    for make, name in ((colormapped, "colormapped"), (textured, "textured")):
        result = compare(make, name)
        path = OUT / f"{name}.png"
        save(result, path)
        print(f"{name}: mean |clrender - VTK| {result['mean']:.3f}/255, {result['within']:.2%} of "
              f"{result['pixels']} interior pixels within 1/255; ignored: {result['ignored'] or 'nothing'}; "
              f"wrote {path.relative_to(HERE.parent)} ({path.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
