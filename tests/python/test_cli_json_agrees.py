"""The command line's --json outputs and the Python results agree: `reflex-stance roots
--json` with `reflexstance.roots` and `reflexstance.stability`, `reflex-stance chart --json`
with `reflexstance.chart`, on the paper's parameters and beyond them (another delay, force
feedback, co-contraction, body; a gain past the Hopf curve). Both sides run the same Rust
analysis, one through the CLI's argument parsing and JSON writer, the other through pyo3:
the numbers must be equal, not close. One setting differs by design: `reflex-stance roots`
discretises the history with 24 Chebyshev nodes by default (it lists several roots, and those
further left need them), the FMU's calculated parameters and `reflexstance.roots` with the
library's 12; at `--nodes 12` the CLI gives the Python numbers bit for bit, at its default
the Newton-polished roots agree to a few units in the last place.

Needs the native module and target/release/reflex-stance (tests/run.sh runs it in
.venv-native after `cargo run --release -- pack`); elsewhere it skips.
"""
import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

try:
    import reflexstance
    from reflexstance import native  # noqa: F401  (fails where _native is not built)
except ImportError as error:
    pytest.skip(f"reflexstance._native not importable here ({error}); tests/run.sh runs this file in .venv-native",
                allow_module_level=True)

REPO_ROOT = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("REFLEXSTANCE_CLI", REPO_ROOT / "target" / "release" / "reflex-stance"))

CASES = {
    "paper": {},
    "kp 80 kv 12": {"kp": 80.0, "kv": 12.0},
    "beyond the paper": {"u": 0.15, "kf": 2e-5, "tau": 0.08, "kp": 60.0, "kv": 14.0},
    "heavier, one leg": {"mass": 95.0, "n_legs": 1.0, "kp": 80.0},
    "clonus side": {"kp": 300.0, "kv": 20.0},
}


def cli_json(*args: str) -> dict:
    assert CLI.is_file(), f"{CLI}: built by `cargo run --release -- pack` (tests/run.sh)"
    done = subprocess.run([str(CLI), *args, "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads(done.stdout)


def sets(values: dict) -> list[str]:
    return [f"--set={name}={value!r}" for name, value in values.items()]


@pytest.mark.parametrize("values", CASES.values(), ids=CASES.keys())
def test_roots_json_equals_roots_and_stability(values):
    out = cli_json("roots", "--count", "4", "--nodes", "12", *sets(values))
    roots = reflexstance.roots(values, count=4)
    assert [complex(r["re"], r["im"]) for r in out["roots"]] == list(roots)
    finer = cli_json("roots", "--count", "4", *sets(values))  # 24 nodes
    np.testing.assert_allclose([complex(r["re"], r["im"]) for r in finer["roots"]], roots, rtol=1e-13)
    stability = reflexstance.stability(values)
    assert stability["lambda_re"] == out["roots"][0]["re"] and stability["lambda_im"] == out["roots"][0]["im"]
    assert stability["kp_min"] == out["kp_min"] and stability["K_ankle"] == out["k_ankle"]
    for name, value in values.items():
        assert out["parameters"][name] == value, name


@pytest.mark.parametrize("values", [{}, {"u": 0.15, "kf": 2e-5, "mass": 95.0}], ids=["paper", "beyond the paper"])
def test_chart_json_equals_chart(values):
    taus = [0.05, 0.1]
    out = cli_json("chart", "--tau", ",".join(map(str, taus)), *sets(values))
    got = reflexstance.chart(values, tau=taus)
    assert got.keys() == out.keys()
    assert got["fold_kp"] == out["fold_kp"]
    for a, b in zip(got["branches"], out["branches"]):
        assert a["tau"] == b["tau"] and a["hopf"] == b["hopf"], a["tau"]
        for key in ("bogdanov_takens", "turning_point", "fold_hopf"):
            assert a[key] == b[key], key
    assert got == out


def test_the_rightmost_root_is_a_root_of_the_characteristic_equation_near_the_sweep_row():
    # The sweep's lambda_re column is the same root (one value, three doors).
    from reflexstance import sweep

    rows = sweep.sweep([80.0], [12.0], (0.05,), backend="native")
    out = cli_json("roots", "--count", "1", "--nodes", "12", "--kp", "80", "--kv", "12")
    assert rows[0]["lambda_re"] == out["roots"][0]["re"] and rows[0]["lambda_im"] == out["roots"][0]["im"]
    assert rows[0]["kp_min"] == out["kp_min"] and rows[0]["K_ankle"] == out["k_ankle"]
    assert math.isfinite(rows[0]["sigma_fit"]) and np.isclose(rows[0]["sigma_fit"], out["roots"][0]["re"], rtol=0.05)
