"""Packaging: a non-editable install finds its OpenCL sources.

Under .ci/run (CLRENDER_EXPECT_INSTALLED=1, the package pip-installed from a
wheel) the imported clrender must be the installed copy, its kernel folder
must hold every .cl and .h, and a render must work from there.  Elsewhere
(an editable install for development) the wheel is built and its contents
checked instead, which is fast and needs no install.
"""
from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest

import clrender
from clrender import programs

SOURCE_TREE = Path(__file__).resolve().parent.parent
EXPECT_INSTALLED = os.environ.get("CLRENDER_EXPECT_INSTALLED") == "1"
REQUIRED = ("shade.cl", "raster.cl")


def source_kernels():
    """Every OpenCL source of the repository's kernels/ folder."""
    return sorted(p.name for p in (SOURCE_TREE / "kernels").iterdir() if p.suffix in (".cl", ".h"))


@pytest.mark.skipif(not EXPECT_INSTALLED, reason="only under .ci/run (CLRENDER_EXPECT_INSTALLED=1)")
def test_installed_package_is_imported_and_finds_its_kernels():
    pkg = Path(clrender.__file__).resolve()
    site = {Path(sysconfig.get_paths()[k]).resolve() for k in ("purelib", "platlib")}
    assert any(s in pkg.parents for s in site), f"clrender imported from {pkg}, not from {site}"
    assert pkg.parent != SOURCE_TREE / "clrender", "the tests ran against the source tree, not the installed wheel"
    kdir = programs.kernel_dir().resolve()
    assert any(s in kdir.parents for s in site), kdir
    present = sorted(p.name for p in kdir.iterdir() if p.suffix in (".cl", ".h"))
    for name in REQUIRED:
        assert name in present
    assert present == source_kernels(), "the wheel's kernel folder differs from kernels/"


@pytest.mark.skipif(not EXPECT_INSTALLED, reason="only under .ci/run (CLRENDER_EXPECT_INSTALLED=1)")
def test_installed_package_renders(default_renderer):
    from clrender import meshes
    from clrender.scene import RenderSettings, Scene, SceneObject

    scene = Scene(objects=[SceneObject(meshes.icosphere(1.0, 1))], render=RenderSettings(24, 20))
    for mode, samples in (("phong", None), ("footprint", 4)):
        res = default_renderer.render(scene, mode=mode, samples=samples)
        assert res.rgb.shape == (20, 24, 3) and np.isfinite(res.rgb).all()
        assert res.rgb[10, 12].max() > 0.1


@pytest.mark.skipif(not EXPECT_INSTALLED, reason="only under .ci/run (CLRENDER_EXPECT_INSTALLED=1)")
def test_installed_console_script(tmp_path):
    script = Path(sys.executable).parent / "clrender"
    assert script.is_file(), "pip did not install the clrender console script"
    proc = subprocess.run([str(script), "devices"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0 and "*" in proc.stdout, proc.stderr


@pytest.mark.skipif(EXPECT_INSTALLED, reason="under .ci/run the installed package itself is checked")
def test_wheel_ships_every_kernel_source(tmp_path):
    # build from a clean copy: setuptools' build/ folder would keep files deleted since
    src = tmp_path / "src"
    shutil.copytree(SOURCE_TREE, src, ignore=shutil.ignore_patterns(
        ".git", "build", "dist", "*.egg-info", "__pycache__", ".*cache", ".hypothesis", ".ci-venv"))
    # offline and fast with this environment's setuptools + wheel (pyproject's build-system);
    # without the wheel package pip fetches the build backend into an isolated environment
    flags = ["--no-build-isolation"] if importlib.util.find_spec("wheel") else []
    out = tmp_path / "dist"
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", *flags, "-q", str(src), "-w", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    wheels = list(out.glob("clrender-*.whl"))
    assert len(wheels) == 1
    names = set(zipfile.ZipFile(wheels[0]).namelist())
    shipped = sorted(n.split("/")[-1] for n in names if n.startswith("clrender/kernels/") and
                     n.endswith((".cl", ".h")))
    for name in REQUIRED:
        assert f"clrender/kernels/{name}" in names
    assert shipped == source_kernels(), "the wheel's kernels differ from kernels/ (package-data?)"
    assert "clrender/programs.py" in names and "clrender/cli/main.py" in names
    bench = sorted(p.name for p in (SOURCE_TREE / "datasets" / "bench").glob("*.toml"))
    assert bench and all(f"clrender/datasets/bench/{b}" in names for b in bench), "the bench scenes are not shipped"
    assert "clrender/datasets/meshes/teapot.obj" in names, "the bench scenes' meshes are not shipped"
    entry = [n for n in names if n.endswith("entry_points.txt")]
    assert entry and "clrender = clrender.cli.main:main" in zipfile.ZipFile(wheels[0]).read(entry[0]).decode()
