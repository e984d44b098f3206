"""Python tooling for ReflexStance.fmu: scripted perturbation experiments
(`reflexstance.experiments`), coupling with other FMUs (`reflexstance.coupling`,
`reflexstance.exoskeleton`, `reflexstance.ankle_coupling`, `reflexstance.two_segment`) and
parameter sweeps on Dask (`reflexstance.sweep`); the model itself at native speed
(`reflexstance.simulate`, `simulate_many`, `stability`, `roots`, `chart`, `variables`:
reflexstance.native), which the experiments and sweeps use by default where it is installed.

The layers, each importing only those before it (tools/module_cycles.py checks there is no
circle): `runs` (the Run every simulation returns, the plan of an experiment's steps, the
errors, the model's variable table); `report` (writes, plots and prints what the others
compute); `slave` (any FMI 2 FMU through fmpy); `native` (the native module); `fmu` (the
stance FMU, and `run` on either of the two); `ssp` (SSP files and their fmpy and libcosim
runners); the experiments, couplings and sweeps, which compute their data and hand it to
`report`. A body FMU of one's own couples through `slave.Slave`, `ssp` and `runs.Run` the
way `ankle_coupling` does."""
from .fmu import Run, StanceFMU, run  # noqa: F401

_NATIVE = ("simulate", "simulate_many", "stability", "roots", "chart", "variables", "NativeResult")


def __getattr__(name):
    # Loaded on first use: the pure-Python tools work from the source tree (python/ on
    # sys.path) where the extension reflexstance._native is not built.
    if name in _NATIVE:
        from . import native
        return getattr(native, name)
    raise AttributeError(f"module 'reflexstance' has no attribute {name!r}")
