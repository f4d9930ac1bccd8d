"""Render docs/modes.png: every shading mode on one bench scene, labelled.

    python docs/make_modes.py [SCENE] [-o docs/modes.png] [--size 192]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

import clrender
from clrender.output import to_uint8

PANELS = [
    ("flat", {}), ("gouraud", {}), ("phong", {}), ("quadratic", {}),
    ("toksvig", {}),
    ("footprint x16", {"mode": "footprint", "samples": 16}),
    ("supersample x16", {"mode": "supersample", "samples": 16}),
    ("supersample x256", {"mode": "supersample", "samples": 256}),
]


def main() -> None:
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser()
    ap.add_argument("scene", nargs="?", default=str(here.parent / "datasets/bench/coarse_sphere.toml"))
    ap.add_argument("-o", "--output", default=str(here / "modes.png"))
    ap.add_argument("--size", type=int, default=192)
    args = ap.parse_args()
    scene = clrender.Scene.from_file(args.scene).with_size(args.size, args.size)
    tiles = []
    for label, opts in PANELS:
        opts = opts or {"mode": label}
        res = clrender.render(scene, **opts)
        img = Image.fromarray(to_uint8(res.rgb))
        ImageDraw.Draw(img).text((4, 4), f"{label}  {res.timings['shade_ms']:.1f} ms", fill=(255, 255, 255))
        tiles.append(np.asarray(img))
    row1, row2 = np.concatenate(tiles[:4], axis=1), np.concatenate(tiles[4:], axis=1)
    Image.fromarray(np.concatenate([row1, row2], axis=0)).save(args.output)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
