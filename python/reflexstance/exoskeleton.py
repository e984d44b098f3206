"""The ankle-exoskeleton FMU (pythonfmu): builds fmu_sources/AnkleExo.py into AnkleExo.fmu.

The FMU embeds the Python class; the importing process needs a Python with pythonfmu
installed (pythonfmu's binary starts or joins the interpreter), which fmpy and libcosimpy
running in this venv provide.
"""
from __future__ import annotations

from pathlib import Path

SOURCE = Path(__file__).resolve().parent / "fmu_sources" / "AnkleExo.py"
VARIABLES = ("K", "B", "theta", "omega", "M_ext", "M")


def build(dest: str | Path = "target/fmu") -> Path:
    """Builds AnkleExo.fmu into `dest` (a directory) and returns its path. canGetAndSetFMUstate
    is declared so masters can roll it back with the stance FMU (the class has no state
    beyond its variables, which pythonfmu saves)."""
    from pythonfmu.builder import FmuBuilder

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    return Path(FmuBuilder.build_FMU(SOURCE, dest=dest, canGetAndSetFMUstate=True))
