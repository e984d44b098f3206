"""Shared by tests/python/test_bodies_*.py: the body FMUs (reflexstance.bodies) need
mujoco, myo-sim, opensim and pythonfmu, installed in .venv-bodies by tests/run.sh, which
sets REFLEXSTANCE_BODIES=1: there a missing package is an error. In the suite's .venv
(without them) the body tests skip themselves."""
import os

import pytest

import experiments_support  # noqa: F401  (python/ on sys.path)

REQUIRED = os.environ.get("REFLEXSTANCE_BODIES") == "1"


def require_bodies():
    missing = []
    for name in ("mujoco", "myo_sim", "opensim", "pythonfmu", "libcosimpy"):
        try:
            __import__(name)
        except ImportError:
            missing.append(name)
    if missing:
        if REQUIRED:
            pytest.fail(f"REFLEXSTANCE_BODIES=1 but {missing} are not importable", pytrace=False)
        pytest.skip(f"{missing} not installed here: the body tests run in .venv-bodies (tests/run.sh)",
                    allow_module_level=True)
