"""Device listing and selection (clrender/devices.py)."""
from __future__ import annotations

import re

import pytest

from clrender import devices
from clrender.devices import DeviceInfo, default_device_index, list_devices, select_device_index
from clrender.errors import ClrenderError, DeviceError

from conftest import DEVICES, NO_DEVICE

pytestmark = pytest.mark.skipif(not DEVICES, reason=NO_DEVICE)


def test_list_devices_describes_each_device():
    infos = list_devices()
    assert infos, "no OpenCL device: the pip wheel's PoCL should always give one"
    assert [d.index for d in infos] == list(range(len(infos)))
    for d in infos:
        assert d.name and d.platform and d.opencl_version.startswith("OpenCL")
        assert d.compute_units >= 1 and d.type in ("CPU", "GPU", "ACCELERATOR", "OTHER")
        assert isinstance(d.fp64, bool)


def test_both_pocl_builds_are_seen_here():
    """This machine has Debian's pocl-opencl-icd and the pip wheel's PoCL (docs/design.md)."""
    versions = {re.search(r"PoCL (\S+)", d.platform_version).group(1) for d in list_devices()
                if "PoCL" in d.platform_version}
    if len(versions) < 2:
        pytest.skip(f"only PoCL {versions} installed here")
    assert len(versions) >= 2


def test_selection_by_index_name_and_environment(monkeypatch):
    monkeypatch.delenv("CLRENDER_DEVICE", raising=False)
    infos = [d for d in list_devices() if d.index in DEVICES]  # test_cli.py: the devices that cannot build
    for d in infos:
        assert select_device_index(d.index) == d.index
        assert select_device_index(str(d.index)) == d.index
        monkeypatch.setenv("CLRENDER_DEVICE", str(d.index))
        assert select_device_index() == d.index
        assert select_device_index(None) == d.index
        monkeypatch.delenv("CLRENDER_DEVICE")
    for d in infos:  # a name substring picks the best device that matches it, case-insensitively
        version = d.platform_version.split()[3] if len(d.platform_version.split()) > 3 else d.name
        matches = [o.index for o in infos if version.lower() in (o.name + " " + o.platform + " " +
                                                                 o.platform_version).lower()]
        assert select_device_index(version.upper()) in matches
        if matches == [d.index]:
            monkeypatch.setenv("CLRENDER_DEVICE", version)
            assert select_device_index() == d.index
            monkeypatch.delenv("CLRENDER_DEVICE")
    # an explicit spec wins over the environment
    monkeypatch.setenv("CLRENDER_DEVICE", str(len(infos) - 1))
    assert select_device_index(0) == 0


def test_empty_environment_means_default(monkeypatch):
    monkeypatch.setenv("CLRENDER_DEVICE", "")
    assert select_device_index() == default_device_index()


@pytest.mark.parametrize("spec", ["99", "no-such-device-xyz", "-1"])
def test_bad_selection_is_one_line_device_error(monkeypatch, spec):
    monkeypatch.delenv("CLRENDER_DEVICE", raising=False)
    with pytest.raises(DeviceError) as err:
        select_device_index(spec)
    msg = str(err.value)
    assert isinstance(err.value, ClrenderError) and err.value.exit_code == 2
    assert "\n" not in msg and "--device" in msg and spec.lstrip("-") in msg
    monkeypatch.setenv("CLRENDER_DEVICE", spec)
    with pytest.raises(DeviceError):
        select_device_index()


def _info(index, type_="CPU", version="OpenCL 3.0 PoCL 3.1+debian", name="pthread-cpu", cus=2):
    return DeviceInfo(index, "Portable Computing Language", name, type_, "OpenCL 3.0", "x", cus, True, version)


def test_default_is_newest_pocl_cpu_without_gpu(monkeypatch):
    fake = [_info(0, version="OpenCL 3.0 PoCL 3.0-rc2  Linux"), _info(1, version="OpenCL 3.0 PoCL 3.1+debian  Linux"),
            _info(2, version="OpenCL 1.2 PoCL 1.8  Linux", cus=8)]
    refuses = set()
    monkeypatch.setattr(devices, "list_devices", lambda: fake)
    monkeypatch.setattr(devices, "device_problem", lambda i: "error: unknown target CPU 'generic'" if i in refuses else None)
    assert default_device_index() == 1
    fake.append(_info(3, type_="GPU", version="OpenCL 3.0 CUDA", name="NVIDIA H100"))
    assert default_device_index() == 3, "a GPU comes first"
    refuses.update({3, 1})  # the best devices cannot build kernels: the best one that can
    assert default_device_index() == 0
    with pytest.raises(DeviceError, match=r"--device 3: device 3 \(NVIDIA H100, .*\) cannot build kernels: error: unknown"):
        select_device_index("3")
    refuses.update({0, 2})
    with pytest.raises(DeviceError, match="none of 4 devices builds kernels; device 3 "):
        default_device_index()


def test_build_problem_is_the_first_error_line_and_a_hint():
    log = ("clBuildProgram failed: BUILD_PROGRAM_FAILURE - clBuildProgram failed\n\nBuild on <Device>:\n\n"
           "error: unknown target CPU 'generic'\nDevice pthread-AMD EPYC failed to build the program\n")
    msg = devices.build_problem(log)
    assert msg.startswith("error: unknown target CPU 'generic': its LLVM does not know this CPU model")
    assert "\n" not in msg and "pocl-opencl-icd" in msg and "clrender[intel-cpu]" in msg
    assert devices.build_problem("error: something else\nerror: more") == "error: something else"
    assert devices.build_problem("") == "the build failed"


def test_default_here_is_the_newest_pocl():
    infos = list_devices()
    if any(d.type == "GPU" for d in infos):
        pytest.skip("a GPU is present")

    def version(d):
        m = re.search(r"PoCL (\d+)\.(\d+)", d.platform_version)
        return (int(m.group(1)), int(m.group(2))) if m else (0, 0)

    best = max(version(d) for d in infos if d.type == "CPU" and d.index in DEVICES)
    assert version(infos[default_device_index()]) == best


def test_no_device_says_how_to_get_one(monkeypatch):
    monkeypatch.setattr(devices, "list_devices", lambda: [])
    with pytest.raises(DeviceError, match="pip install pocl-binary-distribution"):
        select_device_index()
    with pytest.raises(DeviceError):
        default_device_index()


def test_pocl_devices_build_the_transposed_gather():
    """kernels/triangles.h's 8-lane transpose is on for every PoCL device: PoCL's platform is named
    "Portable Computing Language", and a test of the name for "pocl" had turned it off on both
    PoCL builds."""
    from clrender.devices import cl_device
    from clrender.programs import device_defines

    pocl = [d for d in list_devices() if "PoCL" in d.platform_version]
    if not pocl:
        pytest.skip("no PoCL device")
    for d in pocl:
        defines = device_defines(cl_device(d.index))
        assert "CLR_NO_TRANSPOSE" not in defines and "CLR_BUILTIN_ANY" not in defines, d.label


def test_bench_measures_the_default_device_first_then_a_pocl(monkeypatch):
    """bench --perf's device 0 is the default (not the lowest index: pip's Intel CPU runtime lists
    before Debian's PoCL), its second a PoCL device before another platform's."""
    from clrender.bench import perf

    intel = DeviceInfo(0, "Intel(R) OpenCL", "AMD EPYC", "CPU", "OpenCL 3.1", "2026.22", 2, True, "OpenCL 3.1 LINUX")
    fake = [intel, _info(1, version="OpenCL 3.0 PoCL 3.1+debian  Linux"), _info(2, version="OpenCL 3.0 PoCL 3.0-rc2")]
    monkeypatch.setattr(devices, "list_devices", lambda: fake)
    monkeypatch.setattr(devices, "device_problem", lambda i: None)
    assert perf._default_devices() == [1, 2]
    monkeypatch.setattr(devices, "device_problem", lambda i: "error: unknown target CPU 'generic'" if i == 2 else None)
    assert perf._default_devices() == [1, 0]


class _FakeDevice:
    """What default_lanes reads of a pyopencl device."""

    def __init__(self, platform_version, name="AMD EPYC", version="OpenCL 3.1 (Build 0)"):
        import pyopencl as cl

        self.type, self.name, self.version, self.driver_version = cl.device_type.CPU, name, version, "x"
        self.platform = type("P", (), {"version": platform_version})()


@pytest.mark.parametrize("avx512", [True, False])
def test_lanes_of_another_cpu_runtime_follow_this_cpu(monkeypatch, avx512):
    """Intel's CPU runtime names no target: its lanes follow this host's AVX-512; PoCL's follow its
    target (HSTR), whatever the host says."""
    monkeypatch.setattr(devices, "host_has_avx512", lambda: avx512)
    intel = _FakeDevice("OpenCL 3.1 LINUX")
    assert devices.default_lanes(intel, "float32", "footprint") == (16 if avx512 else 8)
    assert devices.default_lanes(intel, "float32", "supersample") == 8
    assert devices.default_lanes(intel, "float64", "footprint") == (8 if avx512 else 4)
    pocl = _FakeDevice("OpenCL 3.0 PoCL 3.1+debian", "pthread-skylake-avx512-AMD EPYC",
                       "OpenCL 3.0 PoCL HSTR: pthread-x86_64-pc-linux-gnu-skylake-avx512")
    assert devices.default_lanes(pocl, "float32", "footprint") == 16
    avx2 = _FakeDevice("OpenCL 3.0 PoCL 3.1+debian", "pthread-znver3", "OpenCL 3.0 PoCL HSTR: pthread-x86_64-znver3")
    assert devices.default_lanes(avx2, "float32", "footprint") == 8
