"""Our users' bodies for ReflexAnkle.fmu: MuJoCo and OpenSim models exported as FMI 2.0
Co-Simulation FMUs with pythonfmu (the optional extra `pip install ./python[bodies]`:
mujoco, myo-sim, opensim, pythonfmu).

* `build_fmu("mujoco" | "opensim" | "myoleg", dest)`: the FMU of that body
  (fmu_sources/*.py; what each is, in its module text);
* `couple(...)`: an fmpy master coupling a body FMU with ReflexAnkle instances;
  `reference(...)`: ReflexStance.fmu under the same push;
* `myoleg.mass_properties()`: MyoLeg's mass above the ankles, centre-of-mass distance from
  the ankle axis and inertia about it, computed from the MuJoCo model;
* `python -m reflexstance.bodies mujoco|opensim|myoleg [options]`: one coupled push, its
  CSV and figure (docs/bodies.md).
"""
from .coupled import BODIES, Push, Run, build_fmu, couple, convergence_table, error, open_body, reference  # noqa: F401
