"""Fixtures for the tests of the packed FMU.

The FMU is built by the test script (`cargo run --release -- pack`) before pytest runs;
`REFLEXSTANCE_FMU` may point elsewhere. A missing FMU is an error, never a skip.
"""
import os
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))


@pytest.fixture(scope="session")
def fmu_path() -> Path:
    path = Path(os.environ.get("REFLEXSTANCE_FMU", REPO_ROOT / "target" / "fmu" / "ReflexStance.fmu"))
    if not path.is_absolute():
        path = REPO_ROOT / path
    if not path.is_file():
        pytest.fail(f"FMU not found at {path}: build it with `cargo run --release -- pack` "
                    "or set REFLEXSTANCE_FMU")
    return path


@pytest.fixture(scope="session")
def model_description(fmu_path):
    from fmpy import read_model_description
    return read_model_description(str(fmu_path))


@pytest.fixture(scope="session")
def unzip_dir(fmu_path, tmp_path_factory) -> Path:
    from fmpy import extract
    return Path(extract(str(fmu_path), unzipdir=str(tmp_path_factory.mktemp("fmu"))))


@pytest.fixture
def saved_figures(monkeypatch):
    """The figures reflexstance.report writes during the test, as (path, figure) pairs, so a
    test checks what a plot shows on the artists it was drawn from (their data, not the
    file's size)."""
    import experiments_support  # noqa: F401  (python/ on sys.path)
    from reflexstance import report

    saved = []
    write = report._save

    def save(fig, path):
        saved.append((Path(path), fig))
        return write(fig, path)

    monkeypatch.setattr(report, "_save", save)
    return saved


@pytest.fixture
def slave_factory(model_description, unzip_dir):
    """Creates instrumented FMU2Slave instances; frees whatever the test leaves behind."""
    from fmu_helpers import Slave

    made = []

    def make(name="instance", **kwargs):
        slave = Slave(model_description, unzip_dir, name, **kwargs)
        made.append(slave)
        return slave

    yield make
    for slave in made:
        slave.free()
