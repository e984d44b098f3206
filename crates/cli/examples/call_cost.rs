//! Cost per call through the packed FMU's C API (`cargo run --release -- pack` first), and
//! the integrator's work per simulated second at rest, after a push and in clonus.
//!
//! ```text
//! cargo run --release --example call_cost -- [--fmu target/fmu/ReflexStance.fmu]
//! ```
//! Per-call costs: batches of calls timed with the wall clock, median and range over 7
//! batches (ns per call). Work per simulated second: `SolverStats` of an in-process
//! `Simulation` (the code the FMU runs) over 10 s at 1 ms communication steps, a 10 N.m
//! push on [1, 1.1) s, and the same in one call (`advance(10)`: the solver's own steps).

use reflex_cli::importer::LoadedFmu;
use reflex_model::{Inputs, Params};
use reflex_sim::simulation::{Simulation, SimulationError, SimulationSettings};
use std::path::PathBuf;
use std::time::Instant;

fn fmu_path() -> PathBuf {
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        if a == "--fmu" {
            return PathBuf::from(args.next().expect("--fmu PATH"));
        }
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu/ReflexStance.fmu")
}

/// Median and range of ns per call over 7 batches of `calls`.
fn time_calls(calls: usize, mut f: impl FnMut(usize)) -> (f64, f64, f64) {
    let mut per_call: Vec<f64> = (0..7)
        .map(|b| {
            let start = Instant::now();
            for k in 0..calls {
                f(b * calls + k);
            }
            start.elapsed().as_secs_f64() * 1e9 / calls as f64
        })
        .collect();
    per_call.sort_by(f64::total_cmp);
    (per_call[3], per_call[0], per_call[6])
}

fn print_cost(name: &str, (median, lo, hi): (f64, f64, f64)) {
    println!("  {name:48} {median:8.0} ns  [{lo:.0}, {hi:.0}]");
}

fn c_api(fmu: &std::path::Path) -> Result<(), String> {
    println!("cost per call through the C API (median of 7 batches [min, max]):");
    let calls = 100_000;
    {
        let mut i = LoadedFmu::open(fmu, "tiny")?;
        i.initialize(0.0, None)?;
        let h = 1e-6;
        print_cost("fmi2DoStep, 1 us step at rest", time_calls(calls, |k| {
            i.do_step(k as f64 * h, h).expect("step");
        }));
    }
    {
        let mut i = LoadedFmu::open(fmu, "rest")?;
        i.initialize(0.0, None)?;
        let h = 1e-3;
        print_cost("fmi2DoStep, 1 ms step at rest", time_calls(calls / 10, |k| {
            i.do_step(k as f64 * h, h).expect("step");
        }));
    }
    let mut i = LoadedFmu::open(fmu, "getters")?;
    i.initialize(0.0, None)?;
    i.set_real("M_p", 5.0)?;
    i.do_step(0.0, 0.2)?;
    let (theta, f_ta, m_p) = (i.value_reference("theta")?, i.value_reference("F_ta")?, i.value_reference("M_p")?);
    let mut out = [0.0];
    print_cost("fmi2GetReal(theta)", time_calls(calls, |_| i.get_reals(&[theta], &mut out).expect("get")));
    print_cost("fmi2GetReal(F_ta) (muscle forces computed)", time_calls(calls, |_| i.get_reals(&[f_ta], &mut out).expect("get")));
    print_cost("fmi2SetReal(M_p), value unchanged", time_calls(calls, |_| i.set_reals(&[m_p], &[5.0]).expect("set")));
    Ok(())
}

fn work(name: &str, kp: f64, kv: f64, push_amplitude: f64, communication_step: Option<f64>) {
    let params = Params { kp, kv, ..Params::default() };
    let mut sim = Simulation::new(params, SimulationSettings::default()).expect("valid parameters");
    let t_end = 10.0;
    let push = |t: f64| if (1.0..1.1).contains(&t) { push_amplitude } else { 0.0 };
    let mut reached = t_end;
    let mut run = |sim: &mut Simulation, t0: f64, t1: f64| -> bool {
        sim.set_inputs(Inputs { m_p: push(t0), ..Inputs::default() }).expect("finite");
        match sim.advance(t1) {
            Ok(()) => true,
            Err(SimulationError::Fell { time, .. }) => {
                reached = time;
                false
            }
            Err(e) => panic!("{name}: {e}"),
        }
    };
    match communication_step {
        Some(h) => {
            let n = (t_end / h).round() as usize;
            for k in 0..n {
                if !run(&mut sim, k as f64 * h, (k + 1) as f64 * h) {
                    break;
                }
            }
        }
        // The push's edges are communication points, the rest one call each.
        None => {
            let _ = run(&mut sim, 0.0, 1.0) && run(&mut sim, 1.0, 1.1) && run(&mut sim, 1.1, t_end);
        }
    }
    let s = sim.solver_stats();
    let per_s = |v: u64| v as f64 / reached;
    println!(
        "  {name:40} {:>8.0} {:>8.1} {:>8.0} {:>8.1} {:>8.0}   {}",
        per_s(s.steps),
        per_s(s.rejected_steps),
        per_s(s.rhs_evaluations),
        per_s(s.jacobian_evaluations),
        per_s(s.lu_decompositions),
        if reached < t_end { format!("fell at {reached:.3} s") } else { String::new() }
    );
}

fn main() -> Result<(), String> {
    let fmu = fmu_path();
    if !fmu.is_file() {
        return Err(format!("{} missing: run `cargo run --release -- pack` first", fmu.display()));
    }
    c_api(&fmu)?;
    println!("\nwork per simulated second (10 s, 10 N.m push on [1, 1.1) s unless at rest, rtol 1e-6):");
    println!("  {:40} {:>8} {:>8} {:>8} {:>8} {:>8}", "case", "steps", "rejected", "rhs", "Jacob.", "LU");
    for (label, comm) in [("1 ms communication steps", Some(1e-3)), ("free stepping", None)] {
        println!("  -- {label}");
        work("at rest (no push), kp=50 kv=10", 50.0, 10.0, 0.0, comm);
        work("push, kp=50 kv=10 (damped sway)", 50.0, 10.0, 10.0, comm);
        work("push, kp=200 kv=20 (clonus)", 200.0, 20.0, 10.0, comm);
        work("push, kp=1000 kv=10 (unstable)", 1000.0, 10.0, 10.0, comm);
    }
    Ok(())
}
