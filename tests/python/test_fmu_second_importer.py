"""A second, independent importer: fmu-manipulation-toolbox (PyPI, Renault).

1. `fmutool -check`: its XSD and semantic checks of modelDescription.xml (exit code 0 and
   no error lines);
2. `fmucontainer`: builds a container FMU around ours. The container's own C runtime
   (container.so, shipped in the wheel for linux64) loads ReflexStance.so and drives it
   through the FMI 2.0 C API; fmpy only talks to the container. The pushed run must match
   the jitcdde reference like the direct fmpy run does.
"""
from fmu_helpers import assert_container_follows_the_reference, assert_fmutool_finds_no_error, wrap_in_container
from reference_cases import CASES


def test_fmutool_check_reports_no_error(fmu_path):
    assert_fmutool_finds_no_error(fmu_path, "2.0")


def test_container_runtime_drives_the_fmu_like_fmpy(fmu_path, tmp_path):
    container = wrap_in_container(fmu_path, tmp_path / "container")
    assert_container_follows_the_reference(container, CASES["pulse_kp50_kv10"])
