"""Shared fixtures: every test that takes `device_index` or `renderer` runs on
every OpenCL device present (pyopencl sees the wheel's PoCL and Debian's
PoCL as separate platforms; POCL_DEVICES can add more)."""
from __future__ import annotations

import os
import re

import numpy as np
import pytest

os.environ.setdefault("PYVISTA_OFF_SCREEN", "true")

# .ci/run installs every part the suite can use (Debian's PoCL beside the wheel's, Oclgrind, Xvfb,
# VTK's EGL, the extras) and sets CLRENDER_REQUIRE_ALL=1: there a test skipped for a missing part
# fails instead, so CI proves it ran them all.  Elsewhere (pip alone) they skip with their reason.
REQUIRE_ALL = os.environ.get("CLRENDER_REQUIRE_ALL") == "1"
MISSING_PART = re.compile(r"no OpenCL device|no device|needs two devices|only PoCL|oclgrind is not installed|"
                          r"xvfb-run is not installed|no X display|VTK cannot render|flip_evaluator not installed|"
                          r"could not import|No module named|no PoCL 'basic' device")


def _skip_reason(report) -> str:
    return str(report.longrepr[2]) if isinstance(report.longrepr, tuple) else str(report.longrepr)


def _require(report) -> None:
    if REQUIRE_ALL and report.skipped and MISSING_PART.search(_skip_reason(report)):
        reason = _skip_reason(report)
        report.outcome = "failed"
        report.longrepr = f"CLRENDER_REQUIRE_ALL=1: CI must run this, but a part is missing: {reason}"


# `pytest -n auto` (the README's test command, pytest-xdist): one worker per core, at most
# MAX_WORKERS, since each worker holds its own OpenCL contexts, VTK and compiled programs, and
# PoCL already spreads every kernel over all cores.  Each test file goes to one worker whole, so a
# module's fixtures (tests/test_bench.py's bench run) are built once, not once per worker.
MAX_WORKERS = 4


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config):
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(cores, MAX_WORKERS))


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    if config.getoption("dist") != "load":  # another --dist given (loadscope, worksteal, ...) wins
        return None
    from xdist.scheduler import LoadFileScheduling

    return LoadFileScheduling(config, log)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    _require(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    _require(outcome.get_result())


def _device_ids():
    """(the devices that build kernels, one line per device that does not)"""
    try:
        from clrender.devices import list_devices, unusable_message, usable

        infos = list_devices()
        return [d.index for d in infos if usable(d)], [unusable_message(d) for d in infos if not usable(d)]
    except Exception:  # no OpenCL at all: the tests that need a device are skipped
        return [], []


# A device that is present but whose compiler refuses every kernel (the wheel's PoCL 3.0 on a CPU
# its LLVM 14 does not know) is not one the suite can run on: it is left out, and tests that need
# two devices say why they skip (not a missing part, so CLRENDER_REQUIRE_ALL does not fail them).
DEVICES, UNUSABLE = _device_ids()
# why a test that needs a device skips: none at all, or none whose compiler builds kernels
NO_DEVICE = f"no OpenCL device here builds kernels: {UNUSABLE[0]}" if UNUSABLE else "no OpenCL device"
needs_device = pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)


def two_devices():
    """Two devices that build kernels, or a skip that says why there are not two."""
    if len(DEVICES) >= 2:
        return DEVICES[:2]
    if UNUSABLE and DEVICES:
        pytest.skip(f"only one device here builds kernels: {UNUSABLE[0]}")
    pytest.skip("needs two devices (Debian's pocl-opencl-icd beside the wheel's PoCL)")


def _label(i):
    from clrender.devices import list_devices

    d = list_devices()[i]
    return f"dev{i}-{d.platform_version.split()[3] if len(d.platform_version.split()) > 3 else i}"


@pytest.fixture(params=DEVICES or [pytest.param(None, marks=pytest.mark.skip(NO_DEVICE))],
                ids=[_label(i) for i in DEVICES] or ["none"])
def device_index(request):
    """Index of each OpenCL device in turn."""
    return request.param


@pytest.fixture
def renderer(device_index):
    """A shared clrender Renderer on each device in turn."""
    from clrender.render import get_renderer

    return get_renderer(device_index)


@pytest.fixture
def default_renderer():
    """The default device's renderer, for tests that need one device only."""
    if not DEVICES:
        pytest.skip(NO_DEVICE)
    from clrender.render import get_renderer

    return get_renderer()


_math_kernels: dict = {}


def math_kernels(device_index, precision):
    """MathKernels (kernels/mathtest.cl: the device-math functions one by one) on one device in
    one precision, built once per session; float64 skips where the device has no fp64."""
    from clrender.devices import cl_device
    from clrender.mathtest import MathKernels

    if precision == "float64" and "cl_khr_fp64" not in cl_device(device_index).extensions:
        pytest.skip("no fp64 on this device")
    key = (device_index, precision)
    if key not in _math_kernels:
        _math_kernels[key] = MathKernels(device_index, precision)
    return _math_kernels[key]


@pytest.fixture(params=["float32", "float64"])
def mk(request, device_index):
    """MathKernels on each device, in each precision."""
    return math_kernels(device_index, request.param)


@pytest.fixture
def mk32(device_index):
    """MathKernels on each device, float32."""
    return math_kernels(device_index, "float32")


def assert_finite(a, what="image"):
    """Never trust a kernel result without a NaN/Inf check."""
    a = np.asarray(a)
    bad = ~np.isfinite(a)
    assert not bad.any(), f"{what}: {int(bad.sum())} non-finite values"


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def run_cli(capsys, *args):
    """(exit code, stderr lines, stdout) of clrender.cli.main.main(args), in-process; argparse's
    usage errors exit, and count as their exit code."""
    from clrender.cli.main import main

    try:
        rc = main([str(a) for a in args])
    except SystemExit as stop:
        rc = stop.code
    captured = capsys.readouterr()
    return rc, captured.err.strip().splitlines(), captured.out
