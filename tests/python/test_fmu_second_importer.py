"""A second, independent importer: fmu-manipulation-toolbox (PyPI, Renault).

1. `fmutool -check`: its XSD and semantic checks of modelDescription.xml (exit code 0 and
   no error lines);
2. `fmucontainer`: builds a container FMU around ours. The container's own C runtime
   (container.so, shipped in the wheel for linux64) loads ReflexStance.so and drives it
   through the FMI 2.0 C API; fmpy only talks to the container. The pushed run must match
   the jitcdde reference like the direct fmpy run does.
"""
import subprocess
import sys

import numpy as np
from fmpy import read_model_description, simulate_fmu

from fmu_helpers import reference
from reference_cases import CASES


def toolbox(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "fmu_manipulation_toolbox", *args],
                          capture_output=True, text=True, timeout=300, cwd=cwd)


def test_fmutool_check_reports_no_error(fmu_path):
    done = toolbox("-input", str(fmu_path), "-check", "-summary")
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    assert "compliant with FMI-2.0" in out, out
    assert "No semantic error" in out, out
    level = lambda line: line.split("|")[0].strip().upper()  # noqa: E731  "INFO     | ..."
    bad = [line for line in out.splitlines() if level(line) in ("ERROR", "CRITICAL", "FATAL")]
    assert not bad, "\n".join(bad)


def test_container_runtime_drives_the_fmu_like_fmpy(fmu_path, tmp_path):
    workdir = tmp_path / "container"
    workdir.mkdir()
    (workdir / "ReflexStance.fmu").write_bytes(fmu_path.read_bytes())
    (workdir / "wrapped.csv").write_text(
        "rule;from_fmu;from_port;to_fmu;to_port\n"
        "FMU;ReflexStance.fmu;;;\n"
    )
    done = subprocess.run(
        [sys.executable, "-c",
         "from fmu_manipulation_toolbox.cli.fmucontainer import fmucontainer; fmucontainer()",
         "-container", "wrapped.csv:0.001", "-fmu-directory", str(workdir), "-auto-parameter"],
        capture_output=True, text=True, timeout=300, cwd=workdir)
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    container = workdir / "wrapped.fmu"
    assert container.is_file(), out

    md = read_model_description(str(container))
    names = {v.name: v for v in md.modelVariables}

    def port(suffix, causality):
        found = [n for n, v in names.items() if n.split(".")[-1] == suffix and v.causality == causality]
        assert len(found) == 1, f"container port for {suffix}: {found} in {sorted(names)}"
        return found[0]

    m_p, theta = port("M_p", "input"), port("theta", "output")
    case = CASES["pulse_kp50_kv10"]
    rows = [(0.0, 0.0), (case.t_on, 0.0), (case.t_on, case.amplitude),
            (case.t_off, case.amplitude), (case.t_off, 0.0), (case.t_end, 0.0)]
    sig = np.array(rows, dtype=[("time", float), (m_p, float)])
    res = simulate_fmu(str(container), fmi_type="CoSimulation", stop_time=case.t_end,
                       output_interval=1e-3, input=sig, output=[theta])
    ref = reference(case)
    t = res["time"]
    idx = np.minimum(np.searchsorted(t, ref["time"] - 1e-9), len(t) - 1)
    assert np.all(np.abs(t[idx] - ref["time"]) < 1e-9)
    peak = np.max(np.abs(ref["theta"]))
    err = np.max(np.abs(res[theta][idx] - ref["theta"]))
    assert err < 1e-3 * peak, f"container run: max |theta error| {err:.3e}, peak {peak:.3e}"
