//! What a relative tolerance gives: the reference push (kp = 50, kv = 10, M_p = 10 N.m on
//! [1, 1.1) s, 10 s at 1 ms communication steps, as `tests/python/test_fmu_simulate.py` and
//! fmpy run it) at each tolerance, its theta against a tight run and that run against the
//! independent jitcdde reference (`resources/reference/pulse_kp50_kv10.csv`).
//!
//! ```text
//! cargo run --release -p reflex-sim --example tolerance_table [-- --tols 1e-2,1e-3,... --reference 1e-13]
//! ```
//! Prints a Markdown table: tolerance, peak theta, largest |theta - theta_ref| over the
//! 10001 points, that error over the peak and over `rtol * peak`, and the solver's work.
//! Other experiments, for the tolerance caps: `--kp K --kv K --amplitude N.m --t-end S
//! --theta0 RAD` (no jitcdde comparison then).

use reflex_dde::SolverStats;
use reflex_model::rhs::THETA;
use reflex_model::{Inputs, Params};
use reflex_sim::simulation::{Simulation, SimulationSettings};

/// A push of `amplitude` on [1, 1.1) s, 1 ms communication steps.
#[derive(Clone, Copy, PartialEq)]
struct Push {
    kp: f64,
    kv: f64,
    amplitude: f64,
    t_end: f64,
    theta_0: f64,
}

const REFERENCE_PUSH: Push = Push { kp: 50.0, kv: 10.0, amplitude: 10.0, t_end: 10.0, theta_0: 0.0 };

/// theta every 1 ms of `push` at relative tolerance `rtol`.
fn run(push: Push, rtol: f64) -> (Vec<f64>, SolverStats) {
    let params = Params { kp: push.kp, kv: push.kv, theta_0: push.theta_0, ..Params::default() };
    let mut sim = Simulation::new(params, SimulationSettings { rtol, ..SimulationSettings::default() }).expect("the push starts");
    let mut theta = vec![sim.state()[THETA]];
    for k in 1..=(push.t_end * 1e3).round() as usize {
        let t = k as f64 * 1e-3;
        let t_start = (k - 1) as f64 * 1e-3;
        let m_p = if (1.0..1.1).contains(&(t_start + 1e-9)) { push.amplitude } else { 0.0 };
        sim.set_inputs(Inputs { m_p, ..Inputs::default() }).expect("finite input");
        sim.advance(t).expect("the push is survived");
        theta.push(sim.state()[THETA]);
    }
    (theta, sim.solver_stats())
}

fn jitcdde_theta() -> Option<Vec<f64>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../resources/reference/pulse_kp50_kv10.csv");
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let column = lines.next()?.split(',').position(|c| c == "theta")?;
    lines.map(|l| l.split(',').nth(column)?.parse().ok()).collect()
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn main() {
    let mut tols: Vec<f64> = (2..=10).map(|k| 10f64.powi(-k)).collect();
    let mut reference_tol = 1e-13;
    let mut push = REFERENCE_PUSH;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().unwrap_or_else(|| panic!("{flag} needs a value"));
        match flag.as_str() {
            "--tols" => tols = value.split(',').map(|v| v.parse().expect("a number")).collect(),
            "--reference" => reference_tol = value.parse().expect("a number"),
            "--kp" => push.kp = value.parse().expect("a number"),
            "--kv" => push.kv = value.parse().expect("a number"),
            "--amplitude" => push.amplitude = value.parse().expect("a number"),
            "--t-end" => push.t_end = value.parse().expect("a number"),
            "--theta0" => push.theta_0 = value.parse().expect("a number"),
            other => panic!("unknown argument {other}"),
        }
    }
    let (reference, ref_stats) = run(push, reference_tol);
    let peak = reference.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
    print!("reference: rtol {reference_tol:e}, peak theta {peak:.6e} rad, {} steps", ref_stats.steps);
    match jitcdde_theta() {
        Some(jit) if push == REFERENCE_PUSH => {
            let d = max_difference(&reference, &jit);
            println!("; against jitcdde: {d:.2e} rad ({:.1e} of the peak)\n", d / peak);
        }
        _ => println!("\n"),
    }
    println!("| rtol | peak theta [rad] | max abs error [rad] | error / peak | error / (rtol peak) | steps | rhs evaluations |");
    println!("|---|---|---|---|---|---|---|");
    for rtol in tols {
        let (theta, stats) = run(push, rtol);
        let p = theta.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let e = max_difference(&theta, &reference);
        println!("| {rtol:.0e} | {p:.4e} | {e:.2e} | {:.2e} | {:.2} | {} | {} |", e / peak, e / peak / rtol, stats.steps, stats.rhs_evaluations);
    }
}
