"""Intel's OpenCL CPU runtime from PyPI (the extra clrender[intel-cpu]): clrender hands its library
to the ICD loader (clrender.devices.register_pip_runtimes), since the wheel's own ICD file names a
conda placeholder path.  A device where pip's PoCL builds nothing (a CPU newer than its LLVM)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from clrender.devices import ICD_FILENAMES, INTEL_CPU_LIBRARY, register_pip_runtimes

INSTALLED = Path(sys.prefix, "lib", INTEL_CPU_LIBRARY)
# .ci/run's Intel stage installs the extra and sets this: there a missing runtime fails the test
EXPECTED = os.environ.get("CLRENDER_EXPECT_INTEL_CPU") == "1"


def _prefix(tmp_path, with_library=True):
    (tmp_path / "lib").mkdir()
    if with_library:
        (tmp_path / "lib" / INTEL_CPU_LIBRARY).write_bytes(b"\x7fELF")
    return str(tmp_path)


def test_nothing_is_registered_without_the_runtime(tmp_path):
    env = {ICD_FILENAMES: "/opt/other/libfoo.so"}
    assert register_pip_runtimes(env, _prefix(tmp_path, with_library=False)) is None
    assert env == {ICD_FILENAMES: "/opt/other/libfoo.so"}


def test_the_runtime_is_added_once_after_the_users_libraries(tmp_path):
    prefix = _prefix(tmp_path)
    lib = str(Path(prefix, "lib", INTEL_CPU_LIBRARY))
    env = {}
    assert register_pip_runtimes(env, prefix) == lib
    assert env[ICD_FILENAMES] == lib
    env = {ICD_FILENAMES: "/opt/other/libfoo.so:"}
    register_pip_runtimes(env, prefix)
    register_pip_runtimes(env, prefix)
    assert env[ICD_FILENAMES] == f"/opt/other/libfoo.so:{lib}"


@pytest.mark.skipif(not (INSTALLED.is_file() or EXPECTED),
                    reason="Intel's CPU runtime is not installed (pip install '.[intel-cpu]')")
def test_the_installed_runtime_is_a_device_that_renders(tmp_path):
    """In a fresh process (the loader reads the variable once): the runtime's platform is listed, it
    builds kernels, and the quick-start scene on it is finite and within 1e-4 of the default device's."""
    assert INSTALLED.is_file(), f"CLRENDER_EXPECT_INTEL_CPU=1, but {INSTALLED} is missing"
    code = (
        "import sys, numpy as np\n"
        "from clrender.devices import list_devices, usable, default_device_index\n"
        "from clrender.scenefile import load_scene\n"
        "from clrender.render import get_renderer\n"
        "intel = [d for d in list_devices() if d.platform.startswith('Intel')]\n"
        "assert intel and usable(intel[0]), [d.platform for d in list_devices()]\n"
        "scene = load_scene(sys.argv[1])\n"
        "a = get_renderer(intel[0].index).render(scene).rgb\n"
        "b = get_renderer(default_device_index()).render(scene).rgb\n"
        "assert np.isfinite(a).all() and np.isfinite(b).all()\n"
        "print(float(np.abs(a - b).max()))\n")
    scene = Path(__file__).resolve().parents[1] / "datasets" / "quickstart.toml"
    proc = subprocess.run([sys.executable, "-c", code, str(scene)], capture_output=True, text=True,
                          timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert float(proc.stdout.split()[-1]) <= 1e-4
