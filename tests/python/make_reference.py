"""Writes the jitcdde reference trajectories to resources/reference/ (CSV + README.md).

    python tests/python/make_reference.py            # all cases
    python tests/python/make_reference.py NAME ...   # selected cases

Each case is integrated twice, at atol = rtol = REF_TOL (the CSV) and at CHECK_TOL (ten
times tighter). Their difference estimates the error of the CSV and goes into the README,
next to the equilibrium, the rightmost characteristic roots and, for decaying cases, the
decay rate and frequency fitted to the late free oscillation -- all from
stance_jitcdde.py, an implementation independent of the Rust model.
"""
from __future__ import annotations

import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import stance_jitcdde as model  # noqa: E402
from reference_cases import CASES, COLUMNS, REFERENCE_DIR  # noqa: E402

REF_TOL = 1e-12
CHECK_TOL = 1e-13
INTEGRATION_GRID = 1e-3  # [s] steps land exactly on this grid (and on the breaking points)


def run(case, tol):
    p = model.params(**case.params)
    pulse = model.Pulse(case.amplitude, case.t_on, case.t_off)
    times, states = model.simulate(p, pulse, case.t_end, INTEGRATION_GRID, atol=tol, rtol=tol)
    return p, times, states


def table(p, times, states, csv_step):
    stride = int(round(csv_step / INTEGRATION_GRID))
    out = model.outputs(p, states)
    cols = [times] + [out[c] for c in COLUMNS[1:]]
    return np.column_stack(cols)[::stride]


def make(case):
    t0 = time.perf_counter()
    p, times, states = run(case, REF_TOL)
    wall = time.perf_counter() - t0
    _, _, states_check = run(case, CHECK_TOL)
    ref = table(p, times, states, case.csv_step)
    check = table(p, times, states_check, case.csv_step)
    REFERENCE_DIR.mkdir(parents=True, exist_ok=True)
    np.savetxt(case.csv, ref, delimiter=",", header=",".join(COLUMNS), comments="", fmt="%.12g")

    peak = np.max(np.abs(ref[:, 1:]), axis=0)
    err = np.max(np.abs(ref[:, 1:] - check[:, 1:]), axis=0)
    eq = model.equilibrium(p)
    roots = model.characteristic_roots(p)[:2]
    theta = states[:, 4]
    i_peak = int(np.argmax(np.abs(theta)))
    info = dict(
        wall=wall, peak=peak, err=err, eq=eq, roots=roots,
        theta_peak=theta[i_peak], t_peak=times[i_peak], theta_end=theta[-1],
        a_min=states[:, :2].min(), a_max=states[:, :2].max(), rows=len(ref),
    )
    if roots[0].real < 0:
        # Late window: the oscillation is small enough for the linearisation to hold
        # (the tanh activation switch is linear only for |e - a| << 1/SC).
        t_start = case.t_end * 0.6
        info["fit"] = model.fit_damped_oscillation(times, theta, t_start, case.t_end - 0.5)
        info["fit_window"] = (t_start, case.t_end - 0.5)
    print(f"{case.name}: {len(ref)} rows, {wall:.1f} s; max |theta| {np.abs(theta).max():.6g} rad; "
          f"rel. error (vs tol {CHECK_TOL:g}) {np.max(err / peak):.2e}")
    return info


def fmt_complex(z):
    return f"{z.real:.6f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.6f}j"


def readme(infos):
    lines = [
        "# Reference trajectories of the stance DDE (jitcdde)",
        "",
        "Independent check of the Rust model and its DDE integrator: the stance model of",
        "Verdaasdonk et al. (Appendix A, read as `docs/model.md` says) written again in Python",
        "with symengine (`tests/python/stance_jitcdde.py`, not a translation of the Rust code) and",
        "integrated by [jitcdde](https://jitcdde.readthedocs.io) (adaptive Bogacki-Shampine 3(2)",
        "with cubic Hermite history, compiled to C).",
        "",
        "Made by",
        "",
        "    python tests/python/make_reference.py",
        "",
        f"with jitcdde {version('jitcdde')}, jitcxde_common {version('jitcxde_common')}, "
        f"symengine {version('symengine')}, numpy {version('numpy')}, scipy {version('scipy')}.",
        "",
        "How:",
        f"- tolerances atol = rtol = {REF_TOL:g} on every state (normalised CE lengths, rad, rad/s);",
        f"  the error estimate below is the largest difference to a second run at {CHECK_TOL:g};",
        f"- every step lands exactly on a {INTEGRATION_GRID * 1e3:g} ms grid and on the breaking points",
        "  (pulse on/off and their first two propagations by tau): no dense-output interpolation",
        "  in the CSV;",
        "- history: the upright equilibrium (constant initial function, docs/model.md §9). The",
        "  equilibrium is an exact solution, so rows before the pulse are the equilibrium itself",
        "  and integration starts at the pulse onset;",
        "- M_p is a jitcdde control parameter switched exactly at t_on and t_off; the stored",
        "  derivative of the last anchor is then refreshed with `adjust_diff` (jump width",
        "  <= 1e-9 s, see the comments in `stance_jitcdde.py`);",
        "- min/max/clip are exact (C fmin/fmax), the Appendix B switches tanh with SC = 1000.",
        "",
        "Columns (SI): `time` [s], `theta` [rad], `omega` [rad/s], `a_ta`, `a_sol` [-], `l_ce_ta`,",
        "`l_ce_sol` [m], `F_ta`, `F_sol` [N] (SE force of one muscle of one leg), `M_mus` [N.m]",
        "= n_legs * r * (F_ta - F_sol). Written with 12 significant digits.",
        "",
    ]
    for name, info in infos.items():
        case = CASES[name]
        eq = info["eq"]
        par = ", ".join(f"{k}={v:g}" for k, v in model.params(**case.params).items()
                        if k in ("u", "kp", "kv", "kf", "tau"))
        lines += [
            f"## `{name}.csv`",
            "",
            case.description,
            "",
            f"- parameters: {par} (all others default); M_p = {case.amplitude:g} N.m on "
            f"[{case.t_on:g}, {case.t_off:g}) s; 0..{case.t_end:g} s, a row every "
            f"{case.csv_step * 1e3:g} ms ({info['rows']} rows);",
            f"- equilibrium: a = {eq.activation:.6f}, l_ce = {eq.l_ce_normalised:.6f} l_m0 = "
            f"{eq.l_ce * 1e3:.4f} mm, F_se = {eq.f_se:.4f} N;",
            "- rightmost characteristic roots (Newton on det(lambda I - A0 - A1 exp(-lambda tau)),"
            f" symbolic Jacobians): {', '.join(fmt_complex(z) for z in info['roots'])} 1/s;",
            f"- peak sway theta = {info['theta_peak']:.6g} rad ({np.degrees(info['theta_peak']):.4f} deg)"
            f" at t = {info['t_peak']:.3f} s; theta(end) = {info['theta_end']:.3g} rad;"
            f" activations in [{info['a_min']:.3g}, {info['a_max']:.3g}];",
        ]
        if "fit" in info:
            s, w = info["fit"]
            lines.append(f"- decay and frequency fitted to theta on [{info['fit_window'][0]:g}, "
                         f"{info['fit_window'][1]:g}] s: {s:.6f} +- {w:.6f}j 1/s;")
        lines += [
            "- estimated error (max over the run, |tol 1e-12 - tol 1e-13|): "
            + ", ".join(f"{c} {e:.1e}" for c, e in zip(COLUMNS[1:], info["err"]))
            + "; relative to the column's peak at most "
            + f"{np.max(info['err'] / info['peak']):.1e};",
            f"- wall time {info['wall']:.1f} s (incl. compiling the C module).",
            "",
        ]
    return "\n".join(lines)


def main(names):
    names = names or list(CASES)
    infos = {name: make(CASES[name]) for name in names}
    if set(names) == set(CASES):
        (REFERENCE_DIR / "README.md").write_text(readme(infos))
    else:
        print("README.md not rewritten (only part of the cases ran)")


if __name__ == "__main__":
    main(sys.argv[1:])
