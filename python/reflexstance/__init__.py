"""Python tooling for ReflexStance.fmu: scripted perturbation experiments
(`reflexstance.experiments`), coupling with other FMUs (`reflexstance.coupling`,
`reflexstance.exoskeleton`) and parameter sweeps on Dask (`reflexstance.sweep`); the model itself at native speed
(`reflexstance.simulate`, `simulate_many`, `stability`, `roots`: reflexstance.native)."""
from .fmu import Run, StanceFMU, run  # noqa: F401
from .native import roots, simulate, simulate_many, stability  # noqa: F401,E402
