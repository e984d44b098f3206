"""python -m reflexstance.bodies.benchmark: 10 s of the coupled MyoLeg (MyoLegStanding.fmu
and two ReflexAnkle.fmu, fmpy master, h = 1 ms, the reference push), wall and CPU time, and
each FMU's share of the stepping; beside it, the same 10 s of ReflexStance.fmu alone (the
whole stance model in one FMU) and of the MuJoCo segment with one ReflexAnkle, as peers.
Figures in BENCHMARKS.md ("Body FMUs")."""
from __future__ import annotations

import argparse
import time

from .coupled import Push, build_fmu, couple, reference


def timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    result = fn()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--ankle", default="target/fmu/ReflexAnkle.fmu")
    p.add_argument("--stance", default=None, help="ReflexStance.fmu (default: $REFLEXSTANCE_FMU or target/fmu)")
    p.add_argument("--fmu-dir", default="target/fmu/bodies")
    p.add_argument("--stop", type=float, default=10.0)
    p.add_argument("--step", type=float, default=1e-3)
    args = p.parse_args(argv)
    n = round(args.stop / args.step)
    rows = []
    for body in ("myoleg", "mujoco"):
        fmu = build_fmu(body, args.fmu_dir)
        run, wall, cpu = timed(lambda: couple(fmu, args.ankle, body, args.stop, args.step, Push(), angle="lean"))
        w = dict(run.wall)
        stepping = w.pop("total")
        init = w.pop("body initialization")
        master = stepping - sum(w.values())
        shares = ", ".join(f"{k} {v:.2f} s ({100 * v / stepping:.0f} %)" for k, v in w.items())
        rows.append(f"{body} + ReflexAnkle: wall {wall:.2f} s, CPU {cpu:.2f} s; body initialization {init:.2f} s; "
                    f"{n} steps {stepping:.2f} s ({1e6 * stepping / n:.0f} us a step): {shares}, master {master:.2f} s "
                    f"({100 * master / stepping:.0f} %)")
    import mujoco

    from . import myoleg_model

    m, d, _ = myoleg_model.build()
    per_ms = round(1e-3 / m.opt.timestep)
    _, wall, cpu = timed(lambda: [mujoco.mj_step(m, d) for _ in range(n * per_ms)])
    rows.append(f"MuJoCo alone, MyoLeg standing: {n * per_ms} mj_step of {m.opt.timestep * 1e3:g} ms: wall {wall:.2f} s, "
                f"CPU {cpu:.2f} s ({1e6 * cpu / n:.0f} us CPU per 1 ms)")
    _, wall, cpu = timed(lambda: reference(Push(), args.stop, args.step, stance_fmu=args.stance))
    rows.append(f"ReflexStance.fmu alone (tolerance 1e-12): wall {wall:.2f} s, CPU {cpu:.2f} s")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
