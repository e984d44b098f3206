//! Scaling benchmark: a grid sweep of N pulse experiments over (kp, kv), run on a rayon pool
//! of 1, 2, ... threads, in-process through `Simulation` (the code the FMU runs, without
//! the C API; its per-call cost is measured separately by crates/cli/examples/call_cost.rs).
//!
//! ```text
//! cargo run --release --example sweep -- [--n 100,1000,10000] [--threads 1,2] [--t-end 10]
//! ```
//! Each experiment: the upright equilibrium, a 10 N.m push on [1, 1.1) s, 1 ms communication
//! steps to `t_end` (10 s), peak |theta| recorded; kp in [20, 400] 1/m and kv in [2, 40] s/m
//! on a sqrt(N) x sqrt(N) grid (some points fall: the run stops there, as a fitting loop
//! would). Prints per (N, threads): wall time, experiments per second, simulated seconds
//! per wall second, and how many fell.

use rayon::prelude::*;
use reflex_model::rhs::THETA;
use reflex_model::{Inputs, Params};
use reflex_sim::simulation::{Simulation, SimulationError, SimulationSettings};
use std::time::Instant;

struct Outcome {
    peak: f64,
    simulated: f64,
    fell: bool,
}

fn pulse_experiment(kp: f64, kv: f64, t_end: f64) -> Outcome {
    let step = 1e-3;
    let params = Params { kp, kv, ..Params::default() };
    let mut sim = Simulation::new(params, SimulationSettings::default()).expect("valid parameters");
    let n = (t_end / step).round() as usize;
    let mut peak = 0.0f64;
    for k in 0..n {
        let t = k as f64 * step;
        let m_p = if (1.0..1.1).contains(&t) { 10.0 } else { 0.0 };
        sim.set_inputs(Inputs { m_p, ..Inputs::default() }).expect("finite input");
        match sim.advance((k + 1) as f64 * step) {
            Ok(()) => peak = peak.max(sim.state_component(THETA).abs()),
            Err(SimulationError::Fell { time, .. }) => return Outcome { peak: 0.5, simulated: time, fell: true },
            Err(e) => panic!("kp={kp} kv={kv}: {e}"),
        }
    }
    Outcome { peak, simulated: t_end, fell: false }
}

/// CPU time of the whole process (all threads) [s]: on a machine shared with other jobs,
/// wall time shows contention, CPU time the work.
#[cfg(unix)]
fn process_cpu_seconds() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(usage.ru_utime) + tv(usage.ru_stime)
}

/// No getrusage outside Unix: NaN, and only the wall times are meaningful there.
#[cfg(not(unix))]
fn process_cpu_seconds() -> f64 {
    f64::NAN
}

fn list<T: std::str::FromStr>(text: &str) -> Vec<T>
where
    T::Err: std::fmt::Debug,
{
    text.split(',').map(|v| v.trim().parse().expect("a number")).collect()
}

fn main() {
    let mut ns: Vec<usize> = vec![100, 1000];
    let mut threads: Vec<usize> = vec![1, 2];
    let mut t_end = 10.0;
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        let value = args.next().unwrap_or_else(|| panic!("{flag} needs a value"));
        match flag.as_str() {
            "--n" => ns = list(&value),
            "--threads" => threads = list(&value),
            "--t-end" => t_end = value.parse().expect("seconds"),
            other => panic!("unknown argument {other}"),
        }
    }
    println!("cores available: {}", std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
    println!(
        "{:>7} {:>7} {:>9} {:>8} {:>11} {:>13} {:>11} {:>6} {:>10}",
        "N", "threads", "wall [s]", "CPU [s]", "exp/s", "sim s/wall s", "ms CPU/exp", "fell", "mean peak"
    );
    for &n in &ns {
        let side = (n as f64).sqrt().round().max(1.0) as usize;
        let grid: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let (a, b) = (i % side, (i / side) % side);
                let frac = |j: usize| if side > 1 { j as f64 / (side - 1) as f64 } else { 0.0 };
                (20.0 + 380.0 * frac(a), 2.0 + 38.0 * frac(b))
            })
            .collect();
        for &t in &threads {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build().expect("thread pool");
            let (start, cpu_start) = (Instant::now(), process_cpu_seconds());
            let outcomes: Vec<Outcome> =
                pool.install(|| grid.par_iter().map(|&(kp, kv)| pulse_experiment(kp, kv, t_end)).collect());
            let (wall, cpu) = (start.elapsed().as_secs_f64(), process_cpu_seconds() - cpu_start);
            let simulated: f64 = outcomes.iter().map(|o| o.simulated).sum();
            let fell = outcomes.iter().filter(|o| o.fell).count();
            let mean_peak = outcomes.iter().map(|o| o.peak).sum::<f64>() / n as f64;
            println!(
                "{n:>7} {t:>7} {wall:>9.3} {cpu:>8.3} {:>11.1} {:>13.0} {:>11.2} {fell:>6} {mean_peak:>10.4}",
                n as f64 / wall,
                simulated / wall,
                1e3 * cpu / n as f64
            );
        }
    }
}
