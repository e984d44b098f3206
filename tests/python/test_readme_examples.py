"""The README's Python examples run as printed (from the repository's root, where the
fmpy example finds target/fmu/ReflexStance.fmu) and print what their comments say: a
broken front-page example fails the suite.

Needs the native module, pandas and the packed FMU (tests/run.sh runs it in .venv-native).
"""
import contextlib
import io
import os
import re
from pathlib import Path

import pytest

try:
    import pandas  # noqa: F401
    from reflexstance import native  # noqa: F401
except ImportError as error:
    pytest.skip(f"the native module or pandas not importable here ({error}); tests/run.sh runs this file in "
                ".venv-native", allow_module_level=True)

REPO_ROOT = Path(__file__).resolve().parents[2]


def python_blocks() -> dict[str, str]:
    text = (REPO_ROOT / "README.md").read_text()
    blocks = {}
    for heading, body in re.findall(r"^## (.+?)\n(.*?)(?=^## |\Z)", text, re.S | re.M):
        code = re.findall(r"```python\n(.*?)```", body, re.S)
        if code:
            blocks[heading] = code[0]
    return blocks


def run(code: str) -> str:
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(REPO_ROOT)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README.md", "exec"), {"__name__": "readme"})
    finally:
        os.chdir(cwd)
    return out.getvalue()


def test_the_readme_has_the_two_commands_first_then_its_examples():
    text = (REPO_ROOT / "README.md").read_text()
    first_block = re.search(r"```sh\n(.*?)```", text, re.S).group(1)
    assert [line.split("#")[0].strip() for line in first_block.strip().splitlines()] == \
        ["cargo run --release -- pulse", "bash tests/run.sh"]
    before = text[text.index("# ReflexStance") + len("# ReflexStance"):text.index("```sh")]
    assert re.sub(r"<!--.*?-->", "", before).strip() == ""  # nothing but the title (and snippet markers) before them
    assert set(python_blocks()) >= {"The FMU in fmpy", "Native Python"}


def test_the_fmpy_example_prints_the_reference_peak(fmu_path):  # the fixture: the packed FMU exists
    printed = run(python_blocks()["The FMU in fmpy"]).splitlines()  # fmpy's own warnings first
    assert float(printed[-1]) == pytest.approx(0.0953, abs=5e-5)


def test_the_native_example_prints_the_reference_peak_and_the_roots():
    printed = run(python_blocks()["Native Python"]).splitlines()
    assert float(printed[0]) == pytest.approx(0.0953, abs=5e-5)
    assert "'lambda_re': -1.4559" in printed[1] and "'kp_min': 11.734" in printed[1]
