"""Issue 18: finite output checked last, the OBJ rules for relative indices, lights of any
length, one limit per side, and every OS error on a path as one line."""
from __future__ import annotations

import os

import numpy as np
import pytest

from clrender.errors import ClrenderError, MeshError, OptionError
from clrender.meshio import load_mesh, obj_absolute_indices
from clrender.scene import Light

from test_reliability import small_scene


def test_npy_from_a_float64_render_beyond_float32_is_refused(default_renderer, tmp_path):
    scene = small_scene()
    scene.render.background = (1e39, 0.0, 0.0)  # finite in float64, inf in the float32 image
    # refused before rendering (the value range counts the float32 image in both precisions)
    with pytest.raises(ClrenderError, match="background.*float64's range"):
        default_renderer.render(scene, mode="phong", precision="float64")


@pytest.mark.parametrize("suffix", [".npy", ".png"])
def test_writing_an_image_checks_it_after_the_cast(tmp_path, suffix):
    from clrender.output import write_image

    rgb = np.full((2, 3, 3), 0.5)
    rgb[1, 2, 0] = 1e39  # float64: finite; float32: inf
    out = tmp_path / f"a{suffix}"
    with pytest.raises(OptionError, match="1 values are not finite"):
        write_image(out, rgb)
    assert list(tmp_path.iterdir()) == [], "something was written"


def test_obj_relative_indices_count_from_the_vertices_read_so_far(tmp_path):
    """Hand-written truth: each face's -3 -2 -1 are the three vertices just above it."""
    p = tmp_path / "rel.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n"
                 "v 0 0 1\nv 1 0 1\nv 0 1 1\nf -3 -2 -1\nf 1 -2 -1\n")
    m = load_mesh(p)
    got = {tuple(np.round(m.vertices[f], 6).reshape(-1)) for f in m.faces}
    want = {(0, 0, 0, 1, 0, 0, 0, 1, 0), (0, 0, 1, 1, 0, 1, 0, 1, 1), (0, 0, 0, 1, 0, 1, 0, 1, 1)}
    assert got == {tuple(float(x) for x in w) for w in want}


def test_obj_relative_index_before_the_first_vertex_is_named():
    with pytest.raises(MeshError, match="line 2: relative index -2"):
        obj_absolute_indices(b"v 0 0 0\nf -2 -1 -1\n", "x.obj")
    assert obj_absolute_indices(b"v 0 0 0\nvn 0 0 1\nf -1//-1 1//1 -1//-1", "x") == b"v 0 0 0\nvn 0 0 1\nf 1//1 1//1 1//1"


@pytest.mark.parametrize("length", [1e200, 1e-320, 1.0])
def test_a_light_direction_of_any_length_is_the_unit_one(default_renderer, length):
    scene = small_scene()
    unit = default_renderer.render(scene, mode="phong").rgb
    scene.lights = [Light(direction=tuple(length * np.asarray(scene.lights[0].direction)))]
    assert np.array_equal(default_renderer.render(scene, mode="phong").rgb, unit)


def test_a_zero_light_direction_names_the_file(default_renderer, tmp_path):
    scene = small_scene()
    scene.source = tmp_path / "s.toml"
    scene.lights = [Light(direction=(0.0, 0.0, 0.0))]
    with pytest.raises(ClrenderError, match=r"s\.toml: lights\[0\]\.direction: must not be zero"):
        default_renderer.render(scene, mode="phong")


def test_size_limits_one_per_side_and_exactly_64_megapixels():
    from clrender.options import check_size as _check_size

    _check_size(8192, 8192)      # exactly 64 Mpx: allowed (checked without allocating)
    _check_size(16384, 4096)
    for w, h in ((67108864, 1), (1, 16385), (8193, 8192), (True, 4)):
        with pytest.raises(OptionError):
            _check_size(w, h)


def _paths(tmp_path):
    loop = tmp_path / "loop.obj"
    os.symlink(loop, loop)
    fifo = tmp_path / "fifo.obj"
    os.mkfifo(fifo)
    folder = tmp_path / "dir.obj"
    folder.mkdir()
    return [(loop, "Too many levels of symbolic links"), (tmp_path / ("n" * 300 + ".obj"), "File name too long"),
            (str(tmp_path / "a\0b.obj"), "NUL byte"), (folder, "is a folder"), (fifo, "not a regular file")]


def test_every_os_error_on_a_mesh_path_is_one_line(tmp_path):
    for path, reason in _paths(tmp_path):
        with pytest.raises(MeshError) as err:
            load_mesh(path)
        assert reason in str(err.value) and "\n" not in str(err.value)


def test_dev_zero_as_a_mesh_is_not_a_regular_file(tmp_path):
    link = tmp_path / "zero.obj"
    os.symlink("/dev/zero", link)
    with pytest.raises(MeshError, match="not a regular file"):
        load_mesh(link)


@pytest.mark.parametrize("name", ["loop", "long", "nul"])
def test_every_os_error_on_an_output_path_is_one_line(tmp_path, name):
    from clrender.output import write_image

    loop = tmp_path / "loop"
    os.symlink(loop, loop)
    path = {"loop": loop / "a.png", "long": tmp_path / ("n" * 300 + ".png"), "nul": str(tmp_path / "a\0.png")}[name]
    with pytest.raises(OptionError) as err:
        write_image(path, np.zeros((2, 2, 3)))
    assert "\n" not in str(err.value)
    assert [p.name for p in tmp_path.iterdir()] == ["loop"]


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_the_finiteness_check_finds_one_bad_value_anywhere(dtype, bad):
    """clrender/output.py all_finite (the sum, as a matrix-vector product, instead of
    np.isfinite): one NaN or Inf at the first, an odd, the middle and the last position of an
    image and at the edges of the product's rows; finite values whose sum overflows are finite."""
    from clrender.output import all_finite
    from clrender.render import check_finite

    rgb = np.random.default_rng(1).uniform(-1e30, 1e30, (37, 29, 3)).astype(dtype)
    assert all_finite(rgb) and np.isfinite(rgb).all()
    check_finite(rgb, "phong")
    for pos in (0, 1, 17, rgb.size // 2, rgb.size - 1):
        img = rgb.copy()
        img.reshape(-1)[pos] = bad
        assert not all_finite(img), pos
        with pytest.raises(RuntimeError, match="1 non-finite values"):
            check_finite(img, "phong")
    assert all_finite(np.empty((0, 4, 3), dtype))
    # an image of whole FINITE_BLOCK rows and one with a tail: both sides of each row's edge
    from clrender.output import FINITE_BLOCK
    for shape in ((64, 48, 3), (64, 49, 3)):
        img = np.random.default_rng(2).uniform(0, 1, shape).astype(dtype)
        assert all_finite(img)
        n = img.size
        for pos in (FINITE_BLOCK - 1, FINITE_BLOCK, n - n % FINITE_BLOCK - 1, n - n % FINITE_BLOCK, n - 1):
            if pos < n:
                bad_img = img.copy()
                bad_img.reshape(-1)[pos] = bad
                assert not all_finite(bad_img), (shape, pos)
    huge = np.full((5, 7, 3), np.finfo(dtype).max, dtype)  # the sum is Inf, every value finite
    assert all_finite(huge) and all_finite(-huge)
    check_finite(huge, "phong")
