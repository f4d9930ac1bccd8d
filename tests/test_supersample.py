"""Supersample's samples in the order of their triangles (kernels/samples.h, SAMPLE_SORT).

(a) the sorting network in samples.h sorts every 0-1 input (the 0-1 principle: then it sorts
every input), the 8-key part alone for blocks of 8 or fewer samples; (b) the sorted loop shades
the same samples as the pattern's order (SAMPLE_SORT off): the images differ only by the order
of each pixel's sum, at every sample count the blocks meet (one block of 4 or 9 with pads, 16
exactly, 25 in two blocks), at 1, 8 and 16 lanes and with a partial vector at each row's end;
(c) the host leaves the order off where a key could overflow.  The float64-oracle tests of the
supersample images (tests/test_shading.py, test_reference.py, test_hardcases.py) run on the
sorted loop, the build's default.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import clrender.shade as shade
from clrender import meshes
from clrender.options import SAMPLE_SORT_MAX_TRIANGLES
from clrender.scene import Camera, Light, Material, RenderSettings, Scene, SceneObject

from conftest import assert_finite

SAMPLES_H = Path(__file__).resolve().parents[1] / "kernels" / "samples.h"
EPS32 = 2.0 ** -24


def network(macro: str, offset: int = 0) -> list:
    """The compare-exchanges (a, b) of samples.h's SORT8(o) or MERGE16, in order."""
    lines = SAMPLES_H.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if re.match(rf"#define {macro}\b", line))
    body = lines[at]
    while lines[at].endswith("\\"):  # the macro's continuation lines
        at += 1
        body += lines[at]
    pairs = re.findall(r"CE\((?:o \+ )?(\d+), (?:o \+ )?(\d+)\)", body)
    return [(int(a) + offset, int(b) + offset) for a, b in pairs]


def sorts_every_01_input(net, n: int) -> bool:
    """Whether net sorts every 0-1 input of n keys padded to 16 with the largest key."""
    x = ((np.arange(1 << n)[:, None] >> np.arange(n)) & 1).astype(np.int8)
    x = np.concatenate([x, np.full((x.shape[0], 16 - n), 2, np.int8)], axis=1)
    for a, b in net:
        lo, hi = np.minimum(x[:, a], x[:, b]), np.maximum(x[:, a], x[:, b])
        x[:, a], x[:, b] = lo, hi
    return bool((np.diff(x, axis=1) >= 0).all())


def test_sort_network():
    sort8, merge = network("SORT8"), network("MERGE16")
    assert len(sort8) == 19 and len(merge) == 25
    for n in range(1, 9):
        assert sorts_every_01_input(sort8, n), n
    full = sort8 + network("SORT8", 8) + merge
    for n in range(9, 17):
        assert sorts_every_01_input(full, n), n
    # the test can fail: the network without its last comparator leaves some input unsorted
    assert not sorts_every_01_input(full[:-1], 16)


def torus_scene(w=45, h=30):
    """A torus at grazing angles (pixels across several triangles' edges, background around),
    45 columns: a partial vector of 8 or 16 lanes at each row's end."""
    cam = Camera(position=(0.0, -4.0, 0.6), focal_point=(0.0, 0.0, 0.0), view_up=(0.0, 0.0, 1.0), view_angle=45.0)
    mat = Material(color=(0.9, 0.55, 0.25), ka=0.3, kd=0.65, ks=0.45, n=24.0)
    return Scene(objects=[SceneObject(meshes.torus(1.0, 0.35, 24, 12), mat)],
                 lights=[Light("point", position=(0.0, -1.0, 0.0)), Light("headlight", intensity=0.5)],
                 camera=cam, render=RenderSettings(w, h))


@pytest.mark.parametrize("samples", [4, 9, 16, 25])
@pytest.mark.parametrize("lanes", [None, 1, 16])
def test_sorted_order_shades_the_same_samples(renderer, samples, lanes):
    """Sorted by triangle against the pattern's order: the same samples, summed in another order,
    so each pixel differs by at most 2 (n - 1) roundings of its largest sample (a lost or doubled
    sample moves an edge pixel by about 1 / n)."""
    if samples == 25 and lanes is not None:
        pytest.skip("two blocks: the default lanes are enough")
    scene = torus_scene()
    kw = dict(mode="supersample", samples=samples, lanes=lanes)
    sorted_rgb = renderer.render(scene, **kw).rgb
    plain = renderer.render(scene, extra_defines={"SAMPLE_SORT": False}, **kw).rgb
    assert_finite(sorted_rgb, "supersample")
    bound = 2 * (samples - 1) * EPS32 * max(1.0, float(np.abs(plain).max()))
    diff = np.abs(sorted_rgb.astype(np.float64) - plain)
    assert diff.max() <= bound, (diff.max(), bound)
    # the frame has edges, where a wrong sample set would show
    assert (np.abs(np.diff(plain, axis=1)).max(axis=2) > 0.05).sum() > 20


def test_order_off_where_keys_could_overflow(renderer, monkeypatch):
    """With m triangles the largest key (id + 1) * 16 + 15 is 16 m + 15, which must stay below the
    pads' INT_MAX: above SAMPLE_SORT_MAX_TRIANGLES the host builds the pattern's order instead."""
    assert 16 * SAMPLE_SORT_MAX_TRIANGLES + 15 < 2 ** 31 - 1 <= 16 * (SAMPLE_SORT_MAX_TRIANGLES + 1) + 15
    built = []
    real_get_kernel = shade.get_kernel

    def spy(ctx, device, name, kernel, defines=None):
        built.append(dict(defines or {}))
        return real_get_kernel(ctx, device, name, kernel, defines)

    monkeypatch.setattr(shade, "get_kernel", spy)
    scene = torus_scene(16, 8)
    renderer.render(scene, mode="supersample", samples=4)
    assert built[-1].get("SAMPLE_SORT") is True
    monkeypatch.setattr(shade, "SAMPLE_SORT_MAX_TRIANGLES", 10)
    renderer.render(scene, mode="supersample", samples=4)
    assert "SAMPLE_SORT" not in built[-1]
