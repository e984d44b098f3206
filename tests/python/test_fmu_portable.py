"""`reflex-stance pack --portable`: the FMU with a linux64 library that needs glibc 2.17 at
most (manylinux2014), built with cargo-zigbuild and zig from PyPI.

The build is timed (printed with -s; BENCHMARKS.md has the figures): from cold it compiles
the crate and its dependencies once more for the target x86_64-unknown-linux-gnu (in
target/x86_64-unknown-linux-gnu), afterwards only what changed.

Results: the portable FMU must give the same numbers bit for bit. The code is the same
(same rustc, same target, same flags: zig only links), and at run time both libraries call
the same libm.so.6 of this system: the older symbol versions the portable library binds to
(exp@GLIBC_2.2.5 instead of exp@GLIBC_2.29, ...) are wrappers around the same
implementations that differ only in how they report errors (errno, for arguments outside
the domain), which this model never passes.
"""
import re
import shutil
import subprocess
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from conftest import REPO_ROOT
from fmu_helpers import OUTPUTS, pulse_signal

GLIBC_LIMIT = (2, 17)
LIBRARY = "binaries/linux64/ReflexStance.so"


@pytest.fixture(scope="module")
def portable_fmu(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("portable") / "ReflexStance.fmu"
    start = time.perf_counter()
    run = subprocess.run(["cargo", "run", "--release", "--quiet", "--", "pack", "--portable", "-o", str(out)],
                         cwd=REPO_ROOT, capture_output=True, text=True)
    print(f"\npack --portable took {time.perf_counter() - start:.1f} s")
    assert run.returncode == 0, run.stdout + run.stderr
    assert "needs glibc 2.17 at most" in run.stdout
    return out


def glibc_versions(library: Path) -> set:
    """The GLIBC_x.y versions of the dynamic symbols (`objdump -T`; binutils is there
    wherever Rust links on Linux)."""
    objdump = shutil.which("objdump")
    assert objdump, "objdump (binutils) is needed to read the library's symbol versions"
    table = subprocess.run([objdump, "-T", str(library)], capture_output=True, text=True, check=True).stdout
    return {tuple(map(int, m.groups())) for m in re.finditer(r"\bGLIBC_(\d+)\.(\d+)(?:\.\d+)?\b", table)}


def test_the_portable_library_needs_no_glibc_newer_than_2_17(portable_fmu, tmp_path):
    with zipfile.ZipFile(portable_fmu) as z:
        assert [n for n in z.namelist() if n.startswith("binaries/")] == [LIBRARY]
        z.extract(LIBRARY, tmp_path)
    versions = glibc_versions(tmp_path / LIBRARY)
    assert versions, "no GLIBC_ symbol versions found: not a glibc library?"
    assert max(versions) <= GLIBC_LIMIT, f"needs GLIBC_{max(versions)[0]}.{max(versions)[1]}"


def test_the_portable_fmu_describes_the_same_model(portable_fmu, fmu_path):
    with zipfile.ZipFile(portable_fmu) as a, zipfile.ZipFile(fmu_path) as b:
        assert a.read("modelDescription.xml") == b.read("modelDescription.xml")
        assert set(a.namelist()) == set(b.namelist())
    read_model_description(str(portable_fmu), validate=True)


def test_the_portable_fmu_simulates_bit_for_bit_like_the_normal_one(portable_fmu, fmu_path):
    def push(fmu):
        return simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=10.0, output_interval=1e-3,
                            start_values={"kp": 50.0, "kv": 10.0},
                            input=pulse_signal(10.0, 1.0, 1.1, 10.0), output=list(OUTPUTS))

    portable, normal = push(portable_fmu), push(fmu_path)
    assert np.max(np.abs(normal["theta"])) > 1e-3
    for name in OUTPUTS:
        assert np.array_equal(portable[name], normal[name]), \
            f"{name}: max difference {np.max(np.abs(portable[name] - normal[name])):.3e}"
