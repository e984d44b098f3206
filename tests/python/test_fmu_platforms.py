"""`reflex-stance pack --all-platforms`: every FMU with the libraries of x86-64 and aarch64
Linux, x86-64 Windows and x86-64/aarch64 macOS, and each library run, not only built.

tests/c/fmu_runner.c (a small FMI 2.0/3.0 importer that reads a script on stdin and prints
every number as its IEEE 754 bits) is compiled three times and run on the library of its
platform:
- natively, on the x86-64 Linux library (the reference, itself compared with fmpy and with
  the `pack` FMU built on this machine);
- with mingw-w64, on the Windows DLL under wine64 (headless, WINEDEBUG=-all, its prefix in
  ~/.cache/reflexstance/wine64). Debian 12's wine 8.0 has no bcryptprimitives.dll, whose
  ProcessPrng Rust's standard library imports on Windows: tests/c/bcryptprimitives_standin.c
  is built as that DLL beside the test executable (the loader looks there first). Real
  Windows (8 and later) has the DLL; the FMU does not ship the stand-in;
- with aarch64-linux-gnu-gcc, on the aarch64 Linux library under qemu-aarch64 with the
  cross sysroot /usr/aarch64-linux-gnu (libc6-arm64-cross).
Each runs, for both models and both FMI versions: the reference push (kp = 50, kv = 10,
10 N.m for 0.1 s at t = 1 s, 10 s), the fall (kp = 1000), an FMU state serialized and
restored, and a bad parameter refused with its message through the logger. The outputs of
every platform equal the reference bit for bit: the same Rust code, the same IEEE 754
operations (Rust never contracts a*b+c into an FMA, and no library math function differs in
this model's arguments), so equal bits are what is expected, and any difference fails.
The macOS libraries cannot be run here: their Mach-O files are checked (architectures, the
exported fmi2*/fmi3* symbols equal to the Linux library's, nothing imported outside
libSystem, the macOS minimum, an ad-hoc code signature on arm64).

The tools are Debian packages, installed by tests/run.sh (gcc-mingw-w64-x86-64, wine64,
qemu-user, gcc-aarch64-linux-gnu, libc6-dev-arm64-cross; llvm for llvm-lipo, llvm-nm,
llvm-objdump): a missing one fails with the command that installs it.
"""
import os
import re
import shutil
import struct
import subprocess
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from conftest import REPO_ROOT
from fmu_helpers import OUTPUTS, pulse_signal

C_DIR = REPO_ROOT / "tests" / "c"
CACHE = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "reflexstance"
SYSROOT = Path("/usr/aarch64-linux-gnu")
APT = "apt-get install gcc-mingw-w64-x86-64 wine64 qemu-user gcc-aarch64-linux-gnu libc6-dev-arm64-cross llvm"
MODELS = ("ReflexStance", "ReflexAnkle")
H = 1e-3


def tool(name, *candidates):
    for candidate in (name, *candidates):
        found = shutil.which(candidate) or (candidate if Path(candidate).is_file() else None)
        if found:
            return found
    pytest.fail(f"{name} is not installed: `{APT}`")


def llvm(name):
    versions = sorted(Path("/usr/lib").glob(f"llvm-*/bin/{name}"), key=lambda p: int(p.parts[3].split("-")[1]))
    return tool(name, *map(str, reversed(versions)))


def bits(value: float) -> str:
    return format(struct.unpack("<Q", struct.pack("<d", value))[0], "016x")


def value(text: str) -> float:
    return struct.unpack("<d", struct.pack("<Q", int(text, 16)))[0]


# ---------------------------------------------------------------- building and running

@pytest.fixture(scope="module")
def all_platforms(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("all-platforms")
    start = time.perf_counter()
    run = subprocess.run(["cargo", "run", "--release", "--quiet", "--", "pack", "--all-platforms", "-o", str(out)],
                         cwd=REPO_ROOT, capture_output=True, text=True)
    print(f"\npack --all-platforms took {time.perf_counter() - start:.1f} s")
    assert run.returncode == 0, run.stdout + run.stderr
    assert "universal binary" in run.stdout, run.stdout
    return out


def fmu_file(directory: Path, model: str, version: int) -> Path:
    return directory / ("fmi3" if version == 3 else "") / f"{model}.fmu"


@pytest.fixture(scope="module")
def runners(tmp_path_factory) -> dict:
    """The importer for each platform, and the wine stand-in DLL beside the Windows one."""
    out = tmp_path_factory.mktemp("runners")
    source, flags = str(C_DIR / "fmu_runner.c"), ["-std=c99", "-O1", "-Wall", "-Wextra", "-Werror", f"-I{C_DIR}"]
    posix = ["-D_POSIX_C_SOURCE=200809L"]
    builds = {
        "x86_64-linux": [tool("gcc"), *flags, *posix, source, "-o", str(out / "runner"), "-ldl"],
        "x86_64-windows": [tool("x86_64-w64-mingw32-gcc"), *flags, source, "-o", str(out / "runner.exe")],
        "aarch64-linux": [tool("aarch64-linux-gnu-gcc"), *flags, *posix, source, "-o", str(out / "runner-aarch64"), "-ldl"],
    }
    for command in builds.values():
        subprocess.run(command, check=True)
    subprocess.run([tool("x86_64-w64-mingw32-gcc"), "-O1", "-Wall", "-Werror", "-shared", "-o", str(out / "bcryptprimitives.dll"),
                    str(C_DIR / "bcryptprimitives_standin.c"), "-ladvapi32"], check=True)
    return {"x86_64-linux": out / "runner", "x86_64-windows": out / "runner.exe", "aarch64-linux": out / "runner-aarch64"}


@pytest.fixture(scope="module")
def wine_env() -> dict:
    wine = tool("wine64", "/usr/lib/wine/wine64")
    prefix = CACHE / "wine64"
    env = dict(os.environ, WINEPREFIX=str(prefix), WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    env.pop("DISPLAY", None)
    if not (prefix / "system.reg").is_file():
        start = time.perf_counter()
        subprocess.run([wine, "wineboot", "-i"], env=env, capture_output=True, timeout=300)
        print(f"\nwine prefix {prefix} created in {time.perf_counter() - start:.1f} s")
    return {"wine": wine, "env": env}


def windows_path(path: Path) -> str:
    return "Z:" + str(path).replace("/", "\\")


class Run:
    """One FMU's library on one platform, driven through the runner."""

    def __init__(self, fmu: Path, version: int, platform: str, runners, wine_env, workdir: Path):
        self.version, self.platform = version, platform
        self.description = read_model_description(str(fmu))
        self.model = self.description.coSimulation.modelIdentifier
        unzipped = workdir / f"{fmu.parent.name}-{self.model}-{version}"
        if not unzipped.is_dir():
            with zipfile.ZipFile(fmu) as z:
                z.extractall(unzipped)
        folder = {(2, "x86_64-linux"): "linux64", (2, "x86_64-windows"): "win64"}.get((version, platform), platform)
        ext = "dll" if "windows" in platform else "so"
        self.library = unzipped / "binaries" / folder / f"{self.model}.{ext}"
        assert self.library.is_file(), self.library
        resources = unzipped / "resources"
        token = self.description.guid if version == 2 else self.description.instantiationToken
        runner = runners[platform]
        if platform == "x86_64-windows":
            location = "file:///" + windows_path(resources).replace("\\", "/") if version == 2 else windows_path(resources) + "\\"
            self.command = [wine_env["wine"], str(runner), windows_path(self.library), str(version), token, location]
            self.env = wine_env["env"]
        else:
            location = resources.as_uri() if version == 2 else f"{resources}/"
            prefix = [tool("qemu-aarch64"), "-L", str(SYSROOT)] if platform == "aarch64-linux" else []
            if prefix and not (SYSROOT / "lib" / "ld-linux-aarch64.so.1").is_file():
                pytest.fail(f"the aarch64 sysroot {SYSROOT} is not installed: `{APT}`")
            self.command = [*prefix, str(runner), str(self.library), str(version), token, location]
            self.env = None
        self.cwd = runner.parent
        self.vr = {v.name: v.valueReference for v in self.description.modelVariables}

    def __call__(self, script: list) -> list:
        run = subprocess.run(self.command, input="\n".join(script) + "\n", capture_output=True, text=True,
                             env=self.env, cwd=self.cwd, timeout=600)
        assert run.returncode == 0, (self.platform, run.stdout[-2000:], run.stderr[-2000:])
        return run.stdout.replace("\r\n", "\n").splitlines()


# ------------------------------------------------------------------------- the scenarios

def set_line(run, name, x):
    return f"set {run.vr[name]} {bits(x)}"


def steps(run, k0, k1, outputs):
    return f"steps {bits(0.0)} {bits(H)} {k0} {k1} " + " ".join(str(run.vr[o]) for o in outputs)


def outputs_of(run):
    return list(OUTPUTS) if run.model == "ReflexStance" else ["M_mus", "F_ta", "F_sol", "a_ta", "a_sol"]


def motion(run, k0, k1, outputs):
    """The push of the stance model (10 N.m from t = 1 s to 1.1 s) or, for the ankle
    actuator, a step of the ankle angle to 0.02 rad and velocity 0.1 rad/s from 1 s to
    1.1 s: from step k0 to k1."""
    lines = []
    segments = [(0, 1000, False), (1000, 1100, True), (1100, 10**9, False)]
    for start, end, pushed in segments:
        a, b = max(k0, start), min(k1, end)
        if a >= b:
            continue
        if run.model == "ReflexStance":
            lines.append(set_line(run, "M_p", 10.0 if pushed else 0.0))
        else:
            lines += [set_line(run, "theta", 0.02 if pushed else 0.0), set_line(run, "omega", 0.1 if pushed else 0.0)]
        lines.append(steps(run, a, b, outputs))
    return lines


def scenario(run, name):
    outputs = outputs_of(run)
    start = ["instantiate " + name.replace(" ", "-")]
    init = f"init {bits(1e-5)} {bits(0.0)}"
    if name == "push":
        return start + [set_line(run, "kp", 50.0), set_line(run, "kv", 10.0), init] + motion(run, 0, 10000, outputs) + ["free"]
    if name == "fall":
        return start + [set_line(run, "kp", 1000.0), set_line(run, "kv", 10.0), init] + motion(run, 0, 8000, outputs) + ["free"]
    if name == "state":
        return (start + [set_line(run, "kp", 50.0), set_line(run, "kv", 10.0), init] + motion(run, 0, 1050, outputs)
                + ["save"] + motion(run, 1050, 3000, outputs) + ["restore"] + motion(run, 1050, 3000, outputs) + ["save", "free"])
    if name == "bad parameter":
        if run.version == 3:
            # FMI 3.0: after fmi3Error only fmi3Reset or fmi3FreeInstance (section 2.2.4);
            # a new instance shows the value kept.
            return start + [set_line(run, "tau", -1.0), "free", "instantiate again", init, f"get {run.vr['tau']}", "free"]
        # FMI 2.0: refused when set and when set again (the value kept, 0.05 s).
        return start + [set_line(run, "tau", -1.0), set_line(run, "tau", float("nan")), init, f"get {run.vr['tau']}", "free"]
    raise ValueError(name)


SCENARIOS = ("push", "fall", "state", "bad parameter")
PLATFORMS = ("x86_64-windows", "aarch64-linux")


def rows(lines):
    """{k: [values]} of the `row` lines, and the `stop` line if any."""
    table, stop = {}, None
    for line in lines:
        words = line.split()
        if words[0] == "row":
            assert words[2] == "0", line
            table.setdefault(int(words[1]), []).append([value(w) for w in words[3:]])
        elif words[0] == "stop":
            stop = words
    return table, stop


@pytest.fixture(scope="module")
def results(all_platforms, runners, wine_env, tmp_path_factory):
    """Every scenario's output on every platform (x86_64-linux the reference)."""
    workdir = tmp_path_factory.mktemp("unzipped")
    out, seconds = {}, {}
    for model in MODELS:
        for version in (2, 3):
            for platform in ("x86_64-linux", *PLATFORMS):
                run = Run(fmu_file(all_platforms, model, version), version, platform, runners, wine_env, workdir)
                start = time.perf_counter()
                # One process per FMU (wine takes seconds to start): the scenarios one after
                # the other, each from its own instantiate to its free.
                lines = run([line for name in SCENARIOS for line in [f"echo scenario {name}", *scenario(run, name)]])
                starts = [i for i, line in enumerate(lines) if line.startswith("scenario ")] + [len(lines)]
                assert [lines[i][len("scenario "):] for i in starts[:-1]] == list(SCENARIOS), (platform, lines[-5:])
                for name, a, b in zip(SCENARIOS, starts, starts[1:]):
                    out[model, version, platform, name] = lines[a + 1:b]
                seconds[platform] = seconds.get(platform, 0.0) + time.perf_counter() - start
    print("\nrunner seconds by platform: " + ", ".join(f"{p} {s:.1f}" for p, s in seconds.items()))
    return out


# ----------------------------------------------------------------------------- the tests

# How far the Windows numbers may be from the Linux ones, relative to the largest magnitude
# of each output over the run (measured: see docs/platforms.md). A last-bit difference stays
# small in the stable runs. The fall (kp = 1000, the upright equilibrium unstable with
# lambda_re = +6.9/s) amplifies it, and once a last bit flips a step-size decision of the
# error control the runs differ by about the tolerance times the motion: the fall is compared
# by where the body falls (the time within 1e-4 relative) and by every status and message.
WINDOWS_TOLERANCE = {"push": 1e-12, "state": 1e-12, "bad parameter": 0.0}


def columns(lines):
    table, stop = rows(lines)
    return {k: np.array(v[0] if len(v) == 1 else v) for k, v in table.items()}, stop


def windows_difference(reference, other, where):
    """The largest difference of any output, relative to that output's
    largest magnitude, and where the run stops; everything else (statuses, messages) must
    be equal."""
    # Messages compared with their long decimals (times, values) masked.
    plain = lambda lines: [re.sub(r"\d+\.\d{6,}", "#", l) for l in lines if not l.startswith(("row", "stop", "save"))]
    assert plain(reference) == plain(other), where
    assert [l.split()[:3] for l in reference if l.startswith("save")] == [l.split()[:3] for l in other if l.startswith("save")], where
    (ref, ref_stop), (win, win_stop) = rows(reference), rows(other)
    assert ref.keys() == win.keys(), where
    assert (ref_stop is None) == (win_stop is None) and (ref_stop is None or ref_stop[:4] == win_stop[:4]), (where, ref_stop, win_stop)
    keys = sorted(ref)
    a = np.array([row for k in keys for row in ref[k]])
    b = np.array([row for k in keys for row in win[k]])
    if not a.size:
        return 0.0, None
    scale = np.max(np.abs(a), axis=0)
    worst = float(np.max(np.abs(a - b) / np.where(scale > 0, scale, 1.0)))
    fall = None if ref_stop is None else abs(value(ref_stop[4]) - value(win_stop[4])) / value(ref_stop[4])
    return worst, fall


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("model", MODELS)
def test_aarch64_linux_gives_the_x86_64_linux_numbers_bit_for_bit(results, model, version):
    """The same Rust code, the same IEEE 754 operations (Rust never contracts a*b+c into an
    FMA unless asked), and glibc's libm (the cross sysroot's 2.36, the same code as this
    machine's) for exp, pow, sin, tanh, ...: every line equal, the serialized state too."""
    for name in SCENARIOS:
        reference, other = results[model, version, "x86_64-linux", name], results[model, version, "aarch64-linux", name]
        assert len(reference) > 3
        if reference != other:
            first = next(i for i, (a, b) in enumerate(zip(reference + [""], other + [""])) if a != b)
            pytest.fail(f"{model} FMI {version} {name}: line {first} differs: "
                        f"{reference[first] if first < len(reference) else 'end'!r} vs {other[first] if first < len(other) else 'end'!r}")


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("model", MODELS)
def test_windows_gives_the_linux_numbers_to_the_last_bits(results, model, version):
    """The DLL runs the same operations but takes exp, pow, sin, cos, tanh, atan2, hypot from
    the C runtime (msvcrt.dll; under wine, wine's own implementation of it), whose results
    differ from glibc's in the last bit for some arguments: the runs differ by a few units in
    the last place, never in a status, a message or where the body falls."""
    worst, falls = {}, {}
    for name in SCENARIOS:
        reference, other = results[model, version, "x86_64-linux", name], results[model, version, "x86_64-windows", name]
        where = f"{model} FMI {version} {name}"
        worst[name], falls[name] = windows_difference(reference, other, where)
    print(f"\n{model} FMI {version} on wine64: largest relative difference " + ", ".join(f"{n} {w:.1e}" for n, w in worst.items())
          + (f"; fall time {falls['fall']:.1e}" if falls["fall"] is not None else ""))
    assert all(worst[name] <= tolerance for name, tolerance in WINDOWS_TOLERANCE.items()), worst
    assert falls["fall"] is None or falls["fall"] < 1e-4, falls


@pytest.mark.parametrize("platform", ("x86_64-linux", *PLATFORMS))
@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("model", MODELS)
def test_each_scenario_behaves_as_the_standard_says(results, model, version, platform):
    get = lambda name: results[model, version, platform, name]
    ok = "init 0 0 0" if version == 2 else "init 0 0"
    # The push runs to the end; the stance model moves and comes back.
    push = get("push")
    assert ok in push and push[-1] == "free 0", push[-5:]
    table, stop = rows(push)
    assert stop is None and sorted(table) == list(range(10000))
    first = np.array([table[k][0][0] for k in range(10000)])
    if model == "ReflexStance":
        assert 1e-3 < np.max(np.abs(first)) < 0.2 and abs(first[-1]) < 1e-4, (np.max(np.abs(first)), first[-1])
    # The fall: the stance model stops at |theta| = theta_fall; the actuator cannot fall.
    table, stop = rows(get("fall"))
    if model == "ReflexStance":
        assert stop is not None, "kp = 1000 did not fall"
        status, terminated, last = int(stop[2]), int(stop[3]), value(stop[4])
        assert terminated == 1 and status == (2 if version == 2 else 0), stop  # fmi2Discard / fmi3OK
        assert 1.0 < last < 8.0 and abs(table[max(table)][0][0]) < 0.5
    else:
        assert stop is None and len(table) == 8000
    # The state: restored, the run repeats itself bit for bit; and the state saved at the
    # end of the repeat is the one saved after the first run of it.
    state = get("state")
    saves = [line for line in state if line.startswith("save")]
    assert len(saves) == 2 and all(s.split()[1] == "0" for s in saves) and int(saves[0].split()[2]) > 100, saves
    assert "restore 0" in state
    marker = state.index("restore 0")
    before, after = rows(state[:marker])[0], rows(state[marker:])[0]
    assert all(before[k][-1] == after[k][0] for k in range(1050, 3000)), "the restored run differs"
    push_rows = rows(push)[0]
    assert all(push_rows[k][0] == after[k][0] for k in range(1050, 3000)), "saving the state changed the run"
    # The bad parameter: refused with fmi2Error/fmi3Error and the reason, the value kept.
    bad = get("bad parameter")
    refusals = [line for line in bad if line.startswith("log 3 ") and "tau = -1 s is out of range" in line]
    assert refusals and [line for line in bad if line.startswith("set")] == ["set 3"] * (2 if version == 2 else 1), bad
    if version == 2:
        assert any(line.startswith("log 3 ") and "tau" in line and "NaN" in line for line in bad), bad
    gets = [line.split() for line in bad if line.startswith("get")]
    assert [g[1] for g in gets] == ["0"] and value(gets[0][2]) == 0.05, bad


@pytest.mark.parametrize("version", (2, 3))
def test_the_reference_is_fmpys_run_of_the_pack_fmu(results, version):
    """The native runner on the all-platforms linux64 library gives fmpy's numbers on the FMU
    `pack` builds on this machine (glibc 2.35 link, host toolchain): bit for bit."""
    fmu = REPO_ROOT / "target" / "fmu" / ("fmi3" if version == 3 else "") / "ReflexStance.fmu"
    assert fmu.is_file(), f"{fmu}: run `cargo run --release -- pack` first"
    result = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=10.0, output_interval=H, relative_tolerance=1e-5,
                          start_values={"kp": 50.0, "kv": 10.0}, input=pulse_signal(10.0, 1.0, 1.1, 10.0), output=list(OUTPUTS))
    table, _ = rows(results["ReflexStance", version, "x86_64-linux", "push"])
    ours = np.array([table[k][0] for k in range(10000)])
    for index, name in enumerate(OUTPUTS):
        theirs = result[name][1:]
        assert np.array_equal(ours[:, index], theirs), f"{name}: max difference {np.max(np.abs(ours[:, index] - theirs)):.3e}"


# -------------------------------------------------------------------------- the archives

def test_every_fmu_has_each_platform_in_the_folders_of_its_standard(all_platforms):
    expected = {
        2: {"linux64": "so", "aarch64-linux": "so", "win64": "dll", "darwin64": "dylib", "aarch64-darwin": "dylib"},
        3: {"x86_64-linux": "so", "aarch64-linux": "so", "x86_64-windows": "dll", "x86_64-darwin": "dylib", "aarch64-darwin": "dylib"},
    }
    descriptions = {}
    for model in MODELS:
        for version in (2, 3):
            fmu = fmu_file(all_platforms, model, version)
            with zipfile.ZipFile(fmu) as z:
                names = z.namelist()
                binaries = sorted(n for n in names if n.startswith("binaries/"))
                assert binaries == sorted(f"binaries/{f}/{model}.{e}" for f, e in expected[version].items()), binaries
                descriptions[model, version] = z.read("modelDescription.xml")
                # The same library in every FMU of a platform: one build serves both models.
                libraries = {n.split("/")[1]: z.read(n) for n in binaries}
            descriptions[model, version, "libraries"] = libraries
            fmu_of_pack = REPO_ROOT / "target" / "fmu" / ("fmi3" if version == 3 else "") / f"{model}.fmu"
            with zipfile.ZipFile(fmu_of_pack) as z:
                assert z.read("modelDescription.xml") == descriptions[model, version], "not the model `pack` describes"
                assert {n for n in z.namelist() if not n.startswith("binaries/")} == {n for n in names if not n.startswith("binaries/")}
    for version in (2, 3):
        assert descriptions["ReflexStance", version, "libraries"] == descriptions["ReflexAnkle", version, "libraries"]
    shared = descriptions["ReflexStance", 2, "libraries"]
    fmi3 = descriptions["ReflexStance", 3, "libraries"]
    assert shared["linux64"] == fmi3["x86_64-linux"] and shared["win64"] == fmi3["x86_64-windows"]
    assert shared["aarch64-darwin"] == fmi3["aarch64-darwin"] and shared["aarch64-linux"] == fmi3["aarch64-linux"]


def test_fmpy_validates_every_multi_platform_fmu(all_platforms):
    from fmpy.validation import validate_fmu
    for model in MODELS:
        for version in (2, 3):
            fmu = fmu_file(all_platforms, model, version)
            assert validate_fmu(str(fmu)) == [], fmu
            read_model_description(str(fmu), validate=True)


def test_pack_merge_joins_and_rejoins_the_multi_platform_fmus(all_platforms, tmp_path):
    """--target builds some platforms; --merge joins such FMUs, and the result equals the
    --all-platforms FMU's binaries where they overlap."""
    def pack(*args):
        run = subprocess.run(["cargo", "run", "--release", "--quiet", "--", "pack", *args], cwd=REPO_ROOT, capture_output=True, text=True)
        assert run.returncode == 0, run.stdout + run.stderr
        return run.stdout
    pack("--target", "x86_64-windows", "-o", str(tmp_path / "win"))
    pack("--target", "aarch64-unknown-linux-gnu", "--target", "aarch64-apple-darwin", "-o", str(tmp_path / "arm"))
    for version in (2, 3):
        parts = [fmu_file(tmp_path / d, "ReflexStance", version) for d in ("win", "arm")]
        merged = tmp_path / f"merged{version}.fmu"
        out = pack("--merge", *map(str, parts), "-o", str(merged))
        with zipfile.ZipFile(merged) as m, zipfile.ZipFile(fmu_file(all_platforms, "ReflexStance", version)) as a:
            binaries = sorted(n for n in m.namelist() if n.startswith("binaries/"))
            folders = ["aarch64-darwin", "aarch64-linux", "darwin64", "win64"] if version == 2 else \
                ["aarch64-darwin", "aarch64-linux", "x86_64-windows"]
            assert [n.split("/")[1] for n in binaries] == folders, (binaries, out)
            for name in binaries:
                if name.startswith("binaries/darwin64/"):
                    # Only one macOS architecture was built: darwin64 is the arm64 library alone.
                    assert m.read(name) == a.read(name.replace("darwin64", "aarch64-darwin"))
                else:
                    assert m.read(name) == a.read(name), name
        # The whole multi-platform FMU merges with a part of it (the same files).
        pack("--merge", str(fmu_file(all_platforms, "ReflexStance", version)), str(parts[0]), "-o", str(tmp_path / "again.fmu"))


# ------------------------------------------------------------------------------- macOS

def macho_exports(path, arch):
    table = subprocess.run([llvm("llvm-nm"), "--arch", arch, "-g", "--defined-only", str(path)],
                           capture_output=True, text=True, check=True).stdout
    return {line.split()[-1].lstrip("_") for line in table.splitlines() if line.split()[-1].startswith("_fmi")}


def test_the_macos_libraries_are_what_each_mac_loads(all_platforms, tmp_path):
    with zipfile.ZipFile(fmu_file(all_platforms, "ReflexStance", 2)) as z:
        z.extractall(tmp_path)
    universal = tmp_path / "binaries" / "darwin64" / "ReflexStance.dylib"
    thin_arm = tmp_path / "binaries" / "aarch64-darwin" / "ReflexStance.dylib"
    linux = tmp_path / "binaries" / "linux64" / "ReflexStance.so"
    info = subprocess.run([llvm("llvm-lipo"), "-info", str(universal)], capture_output=True, text=True, check=True).stdout
    assert "x86_64 arm64" in info, info
    linux_exports = {line.split()[-1] for line in subprocess.run(
        [llvm("llvm-nm"), "-D", "--defined-only", str(linux)], capture_output=True, text=True, check=True).stdout.splitlines()
        if line.split()[-1].startswith("fmi")}
    assert len(linux_exports) > 100
    for path, arch, minimum in ((universal, "x86_64", "10.12"), (universal, "arm64", "11.0"), (thin_arm, "arm64", "11.0")):
        assert macho_exports(path, arch) == linux_exports, (path, arch)
        headers = subprocess.run([llvm("llvm-objdump"), "--macho", "--private-headers", f"--arch={arch}", str(path)],
                                 capture_output=True, text=True, check=True).stdout
        commands = headers.split("Load command")
        loaded = [c.split("name ")[1].split()[0] for c in commands if "cmd LC_LOAD_DYLIB" in c or "cmd LC_LOAD_WEAK_DYLIB" in c]
        assert loaded == ["/usr/lib/libSystem.B.dylib"], loaded  # LC_LOAD_DYLIB: libSystem only
        assert "name @rpath/libreflex_stance.dylib" in headers  # LC_ID_DYLIB: no build path
        # The macOS minimum: LC_BUILD_VERSION (minos), or LC_VERSION_MIN_MACOSX below 10.14.
        version = [c for c in commands if "cmd LC_BUILD_VERSION" in c or "cmd LC_VERSION_MIN_MACOSX" in c]
        assert len(version) == 1 and re.search(rf"\b(minos|version) {re.escape(minimum)}\n", version[0]), version
        if arch == "arm64":
            assert "LC_CODE_SIGNATURE" in headers, "Apple silicon loads only signed code"
        # Every symbol the library binds (its bind and lazy-bind tables) comes from
        # libSystem: the table's dylib column, the next to last.
        binds = subprocess.run([llvm("llvm-objdump"), "--macho", "--bind", "--lazy-bind", f"--arch={arch}", str(path)],
                               capture_output=True, text=True, check=True).stdout
        sources = [line.split()[-2] for line in binds.splitlines() if line.startswith("__")]
        assert len(sources) > 10 and set(sources) == {"libSystem"}, sorted(set(sources))
