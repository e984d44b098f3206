"""Two stance FMI 3 FMUs side by side, interleaved: the time of a step (setFloat64(M_p) +
fmi3DoStep through fmpy, 20,000 steps, 5 runs each) and theta after 20 s (bit for bit).

    .venv/bin/python benches/fmi3_dispatch_before_after.py BEFORE.fmu [AFTER.fmu]

AFTER defaults to target/fmu/fmi3/ReflexStance.fmu. A "before" FMU from an older commit C
is the current FMU with C's library in place of its binary (the GUID is the same):

    git archive C | tar -x -C BASE && (cd BASE && cargo build --release -p reflex-stance --lib --target-dir BASE/target)
    cp target/fmu/fmi3/ReflexStance.fmu BEFORE.fmu
    mkdir -p Z/binaries/x86_64-linux && cp BASE/target/release/libreflex_stance.so Z/binaries/x86_64-linux/ReflexStance.so
    (cd Z && zip -q BEFORE.fmu binaries/x86_64-linux/ReflexStance.so)
"""
import sys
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
if len(sys.argv) not in (2, 3):
    sys.exit(__doc__)
paths={"before": sys.argv[1], "after": sys.argv[2] if len(sys.argv) > 2 else "target/fmu/fmi3/ReflexStance.fmu"}
dirs={k:extract(p) for k,p in paths.items()}
res={k:[] for k in paths}
thetas={}
for rep in range(5):
    for k,p in paths.items():
        us,th=run(p,dirs[k]); res[k].append(us); thetas.setdefault(k,set()).add(th.hex())
for k in paths: print(k, "min %.2f us/step (setFloat64+doStep via fmpy), median %.2f" % (min(res[k]), sorted(res[k])[2]), "theta(20 s)", thetas[k])
