"""Python tooling for ReflexStance.fmu: scripted perturbation experiments
(`reflexstance.experiments`), coupling with other FMUs (`reflexstance.coupling`,
`reflexstance.exoskeleton`) and parameter sweeps on Dask (`reflexstance.sweep`)."""
from .fmu import Run, StanceFMU, run  # noqa: F401
