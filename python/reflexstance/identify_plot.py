"""The figure of an identification: recorded and fitted theta with the residuals (time
domain), and the Bode plot of the estimated FRF with the fitted stance model and the
independent-channel baseline (where the record is periodic)."""
from __future__ import annotations

import numpy as np


def plot_identification(result, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .identify_frequency import independent_channel_response, stance_response

    rec = result.details.get("recording")
    frf = result.details.get("frf")
    rows = 2 + (2 if frf is not None else 0)
    fig, axes = plt.subplots(rows, 1, figsize=(8, 2.4 * rows), constrained_layout=True)
    t = rec.time
    params = dict(result.details.get("fixed", {}))
    params.update({n: e["value"] for n, e in result.estimates.items() if e["value"] is not None})
    if "fitted" in result.details:
        fitted = result.details["fitted"][0]
    else:
        from . import _native
        raw = _native.simulate_recording(list(params.items()), t.tolist(), rec.m_p.tolist(), [], 1e-8,
                                         float(max(np.max(np.abs(rec.theta)), 1e-9)))[0]
        fitted = np.frombuffer(raw).reshape(-1, 6)[:, 4]
    ax = axes[0]
    ax.plot(t, rec.theta, lw=0.6, label="recorded")
    ax.plot(t, fitted, lw=0.8, label="model (fitted)")
    ax.set_ylabel("theta [rad]")
    ax.legend(loc="upper right", fontsize=8)
    summary = ", ".join(f"{n} = {e['value']:.4g} +- {e['stderr']:.2g}" for n, e in result.estimates.items()
                        if e["value"] is not None)
    ax.set_title(f"{result.method} fit: {summary}" + (f"; VAF {result.vaf:.2f} %" if result.vaf is not None else ""),
                 fontsize=9)
    axes[1].plot(t, rec.theta - fitted, lw=0.6, color="k")
    axes[1].set_ylabel("residual [rad]")
    axes[1].set_xlabel("time [s]")
    if frf is not None:
        f = frf.omega / (2 * np.pi)
        model = stance_response(params, frf.omega, frf.dt)
        sd = np.sqrt(frf.var)
        axes[2].errorbar(f, np.abs(frf.h), yerr=1.96 * sd, fmt="o", ms=3, lw=0.6, label="FRF estimate (95 %)")
        axes[2].loglog(f, np.abs(model), label="stance model (fitted)")
        phase = lambda z: np.unwrap(np.angle(z)) * 180 / np.pi  # noqa: E731
        axes[3].semilogx(f, phase(frf.h), "o", ms=3)
        axes[3].semilogx(f, phase(model))
        if result.baseline is not None:
            q = {n: e["value"] for n, e in result.baseline["estimates"].items()}
            mgh = params.get("mass", 80.0) * params.get("g", 9.81) * params.get("l_com", 1.0)
            ic = independent_channel_response(q, frf.omega, params.get("inertia", 121.6), mgh, frf.dt)
            axes[2].loglog(f, np.abs(ic), "--", label=f"independent channel (FRF VAF {result.baseline['frf_vaf']:.2f} %)")
            axes[3].semilogx(f, phase(ic), "--")
            axes[2].set_title(f"stance model FRF VAF {result.baseline['stance_model_frf_vaf']:.2f} %", fontsize=9)
        axes[2].set_ylabel("|theta / M_p| [rad/(N.m)]")
        axes[2].legend(fontsize=8)
        axes[3].set_ylabel("phase [deg]")
        axes[3].set_xlabel("frequency [Hz]")
    fig.savefig(path, dpi=110)
    plt.close(fig)
