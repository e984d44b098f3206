"""The Python package's binary wheels (`bash tools/build_wheels.sh`, maturin --zig): the
x86-64 Linux wheel is manylinux2014 by auditwheel, abi3 (one wheel for CPython >= 3.10),
and installed by pip into a fresh venv on a PATH without cargo it gives the FMU's numbers;
the aarch64 Linux and Windows wheels, where built, are checked by auditwheel and by their
contents (they cannot be imported here).

tests/run.sh builds the wheels before the Python tests; its .venv-native installs the
x86-64 one for the native-module tests.
"""
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from conftest import REPO_ROOT
from fmu_helpers import OUTPUTS, pulse_signal

WHEELS = REPO_ROOT / "target" / "wheels"
TOOLS = Path(os.environ.get("REFLEXSTANCE_TOOLS_DIR") or
             Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "reflexstance" / "zigbuild")
BUILD = "bash tools/build_wheels.sh"


def wheel(platform_tag: str) -> Path:
    found = sorted(WHEELS.glob(f"reflexstance-*-cp310-abi3-*{platform_tag}*.whl"))
    if not found:
        pytest.fail(f"no {platform_tag} wheel in {WHEELS}: build it with `{BUILD}`")
    return found[-1]


def auditwheel_show(path: Path) -> str:
    tool = TOOLS / "bin" / "auditwheel"
    assert tool.is_file(), f"{tool}: `{BUILD}` installs it"
    return " ".join(subprocess.run([str(tool), "show", str(path)], capture_output=True, text=True, check=True).stdout.split())


def test_the_linux_wheel_is_manylinux2014_and_abi3():
    path = wheel("manylinux_2_17_x86_64")
    assert 'consistent with the following platform tag: "manylinux_2_17_x86_64"' in auditwheel_show(path)
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        info = z.read(next(n for n in names if n.endswith(".dist-info/WHEEL"))).decode()
    assert "Tag: cp310-abi3-manylinux_2_17_x86_64" in info and "Root-Is-Purelib: false" in info, info
    assert "reflexstance/_native.abi3.so" in names and "reflexstance/experiments.py" in names


def test_the_wheel_installed_without_cargo_gives_the_fmus_numbers(tmp_path, fmu_path):
    """A fresh venv; pip installs the wheel with no cargo, rustc or maturin on PATH (its
    dependencies, numpy and fmpy, come from this venv through a .pth file instead of PyPI);
    reflexstance.simulate there must equal simulate_fmu on the packed FMU, bit for bit."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    Path(site, "suite-dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    no_cargo = os.pathsep.join(p for p in os.environ["PATH"].split(os.pathsep)
                               if not any(Path(p, tool).exists() for tool in ("cargo", "rustc", "maturin")))
    assert not shutil.which("cargo", path=no_cargo)
    env = dict(os.environ, PATH=no_cargo)
    subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-deps",
                    "--no-index", str(wheel("manylinux_2_17_x86_64"))], check=True, env=env, cwd=tmp_path)
    script = f"""
import numpy as np, reflexstance, sys
assert reflexstance.__file__.startswith({str(venv)!r}), reflexstance.__file__
signal = np.array({pulse_signal(10.0, 1.0, 1.1, 10.0).tolist()!r}, dtype=[("time", float), ("M_p", float)])
result = reflexstance.simulate(stop_time=10.0, output_interval=1e-3, input=signal, start_values={{"kp": 50.0, "kv": 10.0}},
                               output={list(OUTPUTS)!r}, relative_tolerance=1e-5)
np.save(sys.argv[1], np.array([result[name] for name in ("time", *{list(OUTPUTS)!r})]))
"""
    out = tmp_path / "native.npy"
    subprocess.run([str(python), "-c", script, str(out)], check=True, env=env, cwd=tmp_path)
    native = np.load(out)
    through_fmu = simulate_fmu(str(fmu_path), fmi_type="CoSimulation", stop_time=10.0, output_interval=1e-3,
                               input=pulse_signal(10.0, 1.0, 1.1, 10.0), start_values={"kp": 50.0, "kv": 10.0},
                               output=list(OUTPUTS), relative_tolerance=1e-5)
    assert np.max(np.abs(through_fmu["theta"])) > 1e-3
    for row, name in enumerate(("time", *OUTPUTS)):
        assert np.array_equal(native[row], through_fmu[name]), f"{name}: {np.max(np.abs(native[row] - through_fmu[name])):.3e}"


def test_the_aarch64_linux_wheel_is_manylinux2014():
    path = wheel("manylinux_2_17_aarch64")
    assert 'consistent with the following platform tag: "manylinux_2_17_aarch64"' in auditwheel_show(path)
    with zipfile.ZipFile(path) as z:
        library = z.read("reflexstance/_native.abi3.so")
    assert library[:4] == b"\x7fELF" and int.from_bytes(library[18:20], "little") == 183  # EM_AARCH64


def test_the_windows_wheel_holds_a_native_module_windows_loads():
    path = wheel("win_amd64")
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        library = z.read("reflexstance/_native.pyd")
    assert "reflexstance/experiments.py" in names
    assert library[:2] == b"MZ"
    objdump = shutil.which("x86_64-w64-mingw32-objdump")
    assert objdump, "x86_64-w64-mingw32-objdump: apt-get install binutils-mingw-w64-x86-64"
    scratch = WHEELS / "_native.pyd.check"
    scratch.write_bytes(library)
    try:
        imports = [line.split(":")[1].strip() for line in subprocess.run([objdump, "-p", str(scratch)], capture_output=True,
                   text=True, check=True).stdout.splitlines() if "DLL Name:" in line]
    finally:
        scratch.unlink()
    # abi3: the stable-ABI python3.dll, not a versioned python3XY.dll; otherwise system DLLs.
    assert "python3.dll" in imports and not any(i.lower().startswith("python3") and i != "python3.dll" for i in imports), imports
    assert not any(i.lower().startswith(("libgcc", "libwinpthread", "libstdc++", "vcruntime")) for i in imports), imports
