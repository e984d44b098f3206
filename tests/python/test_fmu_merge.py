"""`reflex-stance pack --merge A.fmu B.fmu ... -o OUT.fmu` on this Linux machine.

An FMU built on macOS is stood in for by a copy of the packed FMU whose binary is moved to
binaries/darwin64/ReflexStance.dylib (the bytes are the Linux library: only the layout is
tested; importers here load linux64). fmpy validates and simulates the merged FMU; the
refusals (different GUIDs, different modelDescription.xml, two builds for one platform, a
platform folder without the model's binary) are checked with their reasons.
"""
import re
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu

from conftest import REPO_ROOT
from fmu_helpers import OUTPUTS, pulse_signal

LINUX = "binaries/linux64/ReflexStance.so"
DARWIN = "binaries/darwin64/ReflexStance.dylib"


def reflex_stance(*args):
    return subprocess.run(["cargo", "run", "--release", "--quiet", "--", *args], cwd=REPO_ROOT,
                          capture_output=True, text=True)


def contents(fmu: Path) -> dict:
    with zipfile.ZipFile(fmu) as z:
        return {i.filename: z.read(i) for i in z.infolist() if not i.is_dir()}


def rewrite(source: Path, target: Path, edit) -> Path:
    """A copy of `source` with its files passed through edit(name, bytes) -> (name, bytes) or None."""
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        for name, data in contents(source).items():
            kept = edit(name, data)
            if kept is not None:
                out.writestr(kept[0], kept[1])
    return target


@pytest.fixture
def darwin_fmu(fmu_path, tmp_path) -> Path:
    return rewrite(fmu_path, tmp_path / "darwin.fmu",
                   lambda n, d: (DARWIN, d) if n == LINUX else (n, d))


def test_the_merged_fmu_has_both_platforms_and_everything_else_once(fmu_path, darwin_fmu, tmp_path):
    out = tmp_path / "merged" / "ReflexStance.fmu"
    run = reflex_stance("pack", "--merge", str(fmu_path), str(darwin_fmu), "-o", str(out))
    assert run.returncode == 0, run.stderr
    assert "binaries for darwin64, linux64" in run.stdout
    merged, linux, darwin = contents(out), contents(fmu_path), contents(darwin_fmu)
    assert set(merged) == set(linux) | {DARWIN}
    assert merged[LINUX] == linux[LINUX] and merged[DARWIN] == darwin[DARWIN]
    assert all(merged[n] == linux[n] for n in linux)
    with zipfile.ZipFile(out) as z:
        assert z.infolist()[0].filename == "modelDescription.xml"
    assert set(fmpy.supported_platforms(str(out))) >= {"linux64", "darwin64"}


def test_fmpy_validates_and_simulates_the_merged_fmu_like_the_original(fmu_path, darwin_fmu, tmp_path):
    out = tmp_path / "ReflexStance.fmu"
    assert reflex_stance("pack", "--merge", str(darwin_fmu), str(fmu_path), "-o", str(out)).returncode == 0
    assert read_model_description(str(out), validate=True).guid == read_model_description(str(fmu_path)).guid

    def push(fmu):
        return simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=3.0, output_interval=1e-2,
                            input=pulse_signal(10.0, 1.0, 1.1, 3.0), output=list(OUTPUTS))

    merged, original = push(out), push(fmu_path)
    assert np.max(np.abs(merged["theta"])) > 1e-3  # the push moved the body
    for name in OUTPUTS:  # the same linux64 binary: bit for bit
        assert np.array_equal(merged[name], original[name]), name


def test_merging_an_fmu_with_itself_keeps_one_copy(fmu_path, tmp_path):
    out = tmp_path / "same.fmu"
    run = reflex_stance("pack", "--merge", str(fmu_path), str(fmu_path), "-o", str(out))
    assert run.returncode == 0, run.stderr
    assert contents(out) == contents(fmu_path)


def refusal(*fmus, out) -> str:
    run = reflex_stance("pack", "--merge", *map(str, fmus), "-o", str(out))
    assert run.returncode == 1, run.stdout
    assert not out.exists()
    return run.stderr


def test_fmus_with_different_guids_are_refused(fmu_path, darwin_fmu, tmp_path):
    def other_guid(name, data):
        if name == "modelDescription.xml":
            data = re.sub(rb'guid="\{[^}]*\}"', b'guid="{00000000-0000-0000-0000-000000000001}"', data)
        return name, data
    other = rewrite(darwin_fmu, tmp_path / "other.fmu", other_guid)
    message = refusal(fmu_path, other, out=tmp_path / "out.fmu")
    assert "GUID {00000000-0000-0000-0000-000000000001}" in message and "different models" in message


def test_a_different_model_description_with_the_same_guid_is_refused(fmu_path, darwin_fmu, tmp_path):
    edited = rewrite(darwin_fmu, tmp_path / "edited.fmu",
                     lambda n, d: (n, d.replace(b'description="', b'description="edited ', 1))
                     if n == "modelDescription.xml" else (n, d))
    message = refusal(fmu_path, edited, out=tmp_path / "out.fmu")
    assert "differs" in message and "edited" in message and "line " in message


def test_two_builds_for_one_platform_are_refused(fmu_path, tmp_path):
    rebuilt = rewrite(fmu_path, tmp_path / "rebuilt.fmu",
                      lambda n, d: (n, d + b"\0") if n == LINUX else (n, d))
    message = refusal(fmu_path, rebuilt, out=tmp_path / "out.fmu")
    assert "conflicting binaries for platform linux64" in message


def test_a_platform_folder_without_the_models_binary_is_refused(fmu_path, tmp_path):
    misnamed = rewrite(fmu_path, tmp_path / "misnamed.fmu",
                       lambda n, d: ("binaries/win64/libreflex_stance.dll", d) if n == LINUX else (n, d))
    message = refusal(fmu_path, misnamed, out=tmp_path / "out.fmu")
    assert "binaries/win64/ReflexStance.dll" in message


def test_different_resources_are_refused(fmu_path, darwin_fmu, tmp_path):
    names = [n for n in contents(fmu_path) if n.startswith("documentation/")]
    assert names
    changed = rewrite(darwin_fmu, tmp_path / "changed.fmu",
                      lambda n, d: (n, d + b"<!-- other -->") if n == names[0] else (n, d))
    message = refusal(fmu_path, changed, out=tmp_path / "out.fmu")
    assert names[0] in message and "differs" in message
