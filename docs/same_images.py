"""Whether two builds of clrender render the same images, bit for bit (docs/profile.md).

Renders the bench sphere (20k triangles, 192x192) as bench --perf's one-light scene and as the
PyVista plotter's light-kit scene, in every mode family (footprint float32/float64/linear-clip/
generic program, enlarged and hybrid fields, ellipse, edges "neighbours" at x16 and x4 and in
float64; supersample x4 float32/float64/linear; phong, flat, gouraud, quadratic, toksvig),
on the first two devices that build kernels, and saves the images; --compare prints each pair's largest difference.

    python docs/same_images.py /tmp/new.npz                       # the installed build
    PYTHONPATH=/tmp/base python docs/same_images.py /tmp/base.npz  # an exported revision
    python docs/same_images.py --compare /tmp/base.npz /tmp/new.npz

(export a revision as docs/ab.py does: `git archive REV | tar -x -C /tmp/base`, then copy
kernels/ into /tmp/base/clrender/kernels.)
"""
from __future__ import annotations

import argparse

import numpy as np


def render_all(out: str, size: int = 192) -> None:
    from clrender.bench.perf import FRAME_OPTIONS, PHONG_OPTIONS, SUPERSAMPLE_OPTIONS, sphere_mesh, sphere_scene
    from clrender.bench.perf import vtk_plotter
    from clrender.plotter.convert import from_plotter
    from clrender.devices import usable_devices
    from clrender.render import get_renderer

    mesh = sphere_mesh(20_000)
    plotter = vtk_plotter(mesh, size)
    plotter.render()
    kit = from_plotter(plotter)
    plotter.close()
    ss4 = {**SUPERSAMPLE_OPTIONS, "samples": 4}
    jobs = {"fp": FRAME_OPTIONS, "fp64": {**FRAME_OPTIONS, "precision": "float64"},
            "fplin": {**FRAME_OPTIONS, "normals": "linear", "edges": "clip"},
            "gen": {**FRAME_OPTIONS, "specialize": False}, "fpenl": {**FRAME_OPTIONS, "field": "enlarged"},
            "fphyb": {**FRAME_OPTIONS, "field": "hybrid"}, "fpell": {**FRAME_OPTIONS, "footprint": "ellipse"}, "ss": ss4, "ss64": {**ss4, "precision": "float64"},
            "sslin": {**ss4, "normals": "linear"}, "ph": PHONG_OPTIONS, "flat": {"mode": "flat"},
            "gour": {"mode": "gouraud"}, "quad": {"mode": "quadratic"}, "tok": {"mode": "toksvig"},
            "nb": {**FRAME_OPTIONS, "edges": "neighbours"}, "nb4": {**FRAME_OPTIONS, "edges": "neighbours", "samples": 4},
            "nb64": {**FRAME_OPTIONS, "edges": "neighbours", "precision": "float64"}}
    images = {}
    for dev in [d.index for d in usable_devices()][:2]:
        r = get_renderer(dev)
        for sname, scene in (("kit", kit), ("sphere", sphere_scene(mesh, size))):
            for jname, opts in jobs.items():
                opts = dict(opts)
                spec = opts.pop("specialize", True)
                res = r.render(scene, specialize=spec, **opts)
                images[f"{dev}_{sname}_{jname}"] = res.rgb_native if res.rgb_native is not None else res.rgb
    np.savez(out, **images)
    print(f"{out}: {len(images)} images")


def compare(a_path: str, b_path: str) -> None:
    a, b = np.load(a_path), np.load(b_path)
    same = 0
    for k in a.files:
        d = float(np.abs(a[k].astype(np.float64) - b[k]).max())
        equal = np.array_equal(a[k], b[k])
        same += equal
        print(f"{k:16s} max|diff| {d:.3g}{'  identical' if equal else ''}  finite {bool(np.isfinite(b[k]).all())}")
    print(f"{same} of {len(a.files)} identical")


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("paths", nargs="+")
    p.add_argument("--compare", action="store_true")
    a = p.parse_args(argv)
    if a.compare:
        compare(*a.paths)
    else:
        render_all(a.paths[0])


if __name__ == "__main__":
    main()
