"""The stance FMI 3 FMU before and after the FMI 3 glue became generic over the hosted model
(one more tag load and compare per call). The "before" FMU is the current one with the
library of commit 2aa6b1c in place of its binary:

    git archive 2aa6b1c | tar -x -C /tmp/base && (cd /tmp/base && cargo build --release -p reflex-stance --lib --target-dir /tmp/base-target)
    cp target/fmu/fmi3/ReflexStance.fmu /tmp/fmi3a_base_stance3.fmu
    mkdir -p /tmp/z/binaries/x86_64-linux && cp /tmp/base-target/release/libreflex_stance.so /tmp/z/binaries/x86_64-linux/ReflexStance.so
    (cd /tmp/z && zip -q /tmp/fmi3a_base_stance3.fmu binaries/x86_64-linux/ReflexStance.so)
    .venv/bin/python benches/fmi3_dispatch_before_after.py

Prints the time a step (setFloat64(M_p) + fmi3DoStep through fmpy) and theta after 20 s.
"""
import time
from fmpy import read_model_description, extract
from fmpy.fmi3 import FMU3Slave
H=1e-3; N=20000
def run(path, d):
    md=read_model_description(path)
    s=FMU3Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="ReflexStance", instanceName="b")
    s.instantiate(); s.enterInitializationMode(startTime=0.0); s.exitInitializationMode()
    mp=next(v.valueReference for v in md.modelVariables if v.name=="M_p")
    th=next(v.valueReference for v in md.modelVariables if v.name=="theta")
    t0=time.perf_counter()
    for k in range(N):
        s.setFloat64([mp],[10.0 if 1000<=k<1100 else 0.0]); s.doStep(k*H,H)
    dt=time.perf_counter()-t0
    theta=s.getFloat64([th])[0]
    s.terminate(); s.freeInstance()
    return dt/N*1e6, theta
paths={"before (2aa6b1c)":"/tmp/fmi3a_base_stance3.fmu","after":"target/fmu/fmi3/ReflexStance.fmu"}
dirs={k:extract(p) for k,p in paths.items()}
res={k:[] for k in paths}
thetas={}
for rep in range(5):
    for k,p in paths.items():
        us,th=run(p,dirs[k]); res[k].append(us); thetas.setdefault(k,set()).add(th.hex())
for k in paths: print(k, "min %.2f us/step (setFloat64+doStep via fmpy), median %.2f" % (min(res[k]), sorted(res[k])[2]), "theta(20 s)", thetas[k])
