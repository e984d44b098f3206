"""The jitcdde reference experiments (shared by make_reference.py and the FMU tests).

Each case starts at the upright equilibrium (constant initial history) and applies a
rectangular perturbation moment M_p = amplitude on [t_on, t_off). Parameters not listed
take the model defaults (u=0.1, kp=50, kv=10, kf=0, tau=0.05, SC=1000, n_legs=2, a_min=1e-5).
"""
from dataclasses import dataclass, field
from pathlib import Path

REFERENCE_DIR = Path(__file__).resolve().parents[2] / "resources" / "reference"
#: The rightmost characteristic root [1/s] at the paper's defaults (kp = 50 1/m, kv = 10 s/m;
#: Sect. 2.3 and Appendix C, docs/model.md), to the 4 decimals the tests compare.
PAPER_ROOT = complex(-1.4559, 4.5393)
#: The rightmost root at kp = 1000 1/m (far beyond the Hopf curve: the body falls).
KP1000_ROOT = complex(6.8791, 12.3115)
COLUMNS = ("time", "theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus")


@dataclass(frozen=True)
class Case:
    name: str
    description: str
    params: dict = field(default_factory=dict)
    amplitude: float = 10.0  # [N.m]
    t_on: float = 1.0  # [s]
    t_off: float = 1.1  # [s]
    t_end: float = 10.0  # [s]
    csv_step: float = 1e-3  # [s] spacing of the rows in the CSV

    @property
    def csv(self) -> Path:
        return REFERENCE_DIR / f"{self.name}.csv"


CASES = {
    c.name: c
    for c in (
        Case(
            name="pulse_kp50_kv10",
            description="The paper's default parameters, a 10 N.m push of 0.1 s: damped sway "
            f"(rightmost roots {PAPER_ROOT.real:.3f} +- {PAPER_ROOT.imag:.3f}j).",
            params=dict(kp=50.0, kv=10.0),
            amplitude=10.0, t_end=10.0, csv_step=1e-3,
        ),
        Case(
            name="pulse_u015_kp60_kv16_kf2e-5_tau008",
            description="Beyond the paper: more co-contraction, positive force feedback, "
            "a longer delay (0.08 s, not a divisor of the pulse length) and a 20 N.m push; "
            "lightly damped (rightmost roots -0.871 +- 6.805j).",
            params=dict(u=0.15, kp=60.0, kv=16.0, kf=2e-5, tau=0.08),
            amplitude=20.0, t_end=6.0, csv_step=2e-3,
        ),
        Case(
            name="clonus_kp200_kv20",
            description="Beyond the Hopf curve (rightmost roots +0.999 +- 9.674j): the 20 N.m "
            "push grows into a clonus-like oscillation in which both muscles switch off "
            "(activation clipped at a_min) and saturate (a near 0.4) every cycle.",
            params=dict(kp=200.0, kv=20.0),
            amplitude=20.0, t_end=5.0, csv_step=2e-3,
        ),
    )
}
