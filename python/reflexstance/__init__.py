"""Python tooling for ReflexStance.fmu: scripted perturbation experiments
(`reflexstance.experiments`), coupling with other FMUs (`reflexstance.coupling`,
`reflexstance.exoskeleton`) and parameter sweeps on Dask (`reflexstance.sweep`); the model itself at native speed
(`reflexstance.simulate`, `simulate_many`, `stability`, `roots`, `chart`, `variables`:
reflexstance.native), which the experiments and sweeps use by default where it is installed."""
from .fmu import Run, StanceFMU, run  # noqa: F401

_NATIVE = ("simulate", "simulate_many", "stability", "roots", "chart", "variables", "NativeResult")


def __getattr__(name):
    # Loaded on first use: the pure-Python tools work from the source tree (python/ on
    # sys.path) where the extension reflexstance._native is not built.
    if name in _NATIVE:
        from . import native
        return getattr(native, name)
    raise AttributeError(f"module 'reflexstance' has no attribute {name!r}")
