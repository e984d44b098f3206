"""ReflexAnkle and ReflexStance, FMI 2 vs FMI 3 through fmpy: the time of set(theta) + doStep
(ReflexAnkle) and of doStep (ReflexStance), best of 3 runs of 5,000 steps.
Run after `cargo run --release -- pack`:

    .venv/bin/python benches/fmi3_ankle_overhead.py [FMU_DIR]   (default target/fmu)
"""
import time, sys
from fmpy import read_model_description, extract
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
H=1e-3; N=5000
def run(path, v3):
    md=read_model_description(path); d=extract(path)
    cls = FMU3Slave if v3 else FMU2Slave
    s=cls(guid=md.guid, unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
    s.instantiate()
    if v3: s.enterInitializationMode(startTime=0.0)
    else: s.setupExperiment(startTime=0.0); s.enterInitializationMode()
    s.exitInitializationMode()
    th=next(v.valueReference for v in md.modelVariables if v.name=="theta")
    t0=time.perf_counter()
    for k in range(N):
        if "Ankle" in path:
            (s.setFloat64 if v3 else s.setReal)([th],[0.01 if k>=100 else 0.0])
        s.doStep(k*H,H)
    dt=time.perf_counter()-t0
    s.terminate(); s.freeInstance()
    return dt/N*1e6
root = sys.argv[1] if len(sys.argv) > 1 else "target/fmu"
for p,v3 in [(f"{root}/ReflexAnkle.fmu",False),(f"{root}/fmi3/ReflexAnkle.fmu",True),(f"{root}/ReflexStance.fmu",False),(f"{root}/fmi3/ReflexStance.fmu",True)]:
    print(p, "%.1f us/step" % min(run(p,v3) for _ in range(3)))
