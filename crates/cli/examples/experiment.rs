//! The perturbed-stance experiment of the benchmarks, run through the C API of the packed FMU
//! (`cargo run --release -- pack` first) the way any importer would, or in-process through
//! `Simulation` (`--direct`, which also prints the solver's work counters).
//!
//! ```text
//! cargo run --release --example experiment -- --torque torque.txt [--kp 50] [--kv 10]
//!     [--tol 1e-5] [--step 1e-3] [--repeat 5] [--out theta.txt] [--direct] [--fmu path]
//! ```
//! `torque.txt` holds the ankle torque M_p [N.m], one value per communication step (held
//! over the step: zero-order hold, as the FMU's discrete input is). The run ends after the
//! last value or when the body falls (fmi2Discard / `Fell`). Only the simulation is timed:
//! from fmi2SetupExperiment to the last fmi2DoStep/fmi2GetReal (unpacking the FMU and
//! dlopen are excluded). Prints one JSON line: wall times of each repetition [s], their
//! median, simulated time, fall time; `--out` writes `t theta` per communication point.

use reflex_cli::importer::{LoadedFmu, DISCARD};
use reflex_cli::pack::default_fmu_path;
use reflex_model::rhs::THETA;
use reflex_model::{Inputs, Params};
use reflex_sim::simulation::{Simulation, SimulationError, SimulationSettings};
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

struct Args {
    torque: PathBuf,
    kp: f64,
    kv: f64,
    tol: f64,
    step: f64,
    repeat: usize,
    out: Option<PathBuf>,
    direct: bool,
    fmu: Option<PathBuf>,
}

fn parse() -> Result<Args, String> {
    let mut args = Args {
        torque: PathBuf::new(),
        kp: 50.0,
        kv: 10.0,
        tol: reflex_sim::simulation::DEFAULT_RTOL,
        step: 1e-3,
        repeat: 1,
        out: None,
        direct: false,
        fmu: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{flag} needs a value"));
        let number = |v: String| v.parse::<f64>().map_err(|e| format!("{flag} {v}: {e}"));
        match flag.as_str() {
            "--torque" => args.torque = PathBuf::from(value()?),
            "--kp" => args.kp = number(value()?)?,
            "--kv" => args.kv = number(value()?)?,
            "--tol" => args.tol = number(value()?)?,
            "--step" => args.step = number(value()?)?,
            "--repeat" => args.repeat = value()?.parse().map_err(|e| format!("--repeat: {e}"))?,
            "--out" => args.out = Some(PathBuf::from(value()?)),
            "--fmu" => args.fmu = Some(PathBuf::from(value()?)),
            "--direct" => args.direct = true,
            other => return Err(format!("unknown argument {other}")),
        }
    }
    if args.torque.as_os_str().is_empty() {
        return Err("--torque FILE is required".into());
    }
    Ok(args)
}

/// theta at every communication point reached, and the fall time if the body fell.
struct Run {
    theta: Vec<f64>,
    fell_at: Option<f64>,
    seconds: f64,
    cpu_seconds: f64,
    stats: Option<reflex_dde::SolverStats>,
}

fn through_fmu(fmu: &std::path::Path, args: &Args, torque: &[f64]) -> Result<Run, String> {
    let mut instance = LoadedFmu::open(fmu, "experiment")?;
    let (m_p, theta_vr) = (instance.value_reference("M_p")?, instance.value_reference("theta")?);
    instance.set_real("kp", args.kp)?;
    instance.set_real("kv", args.kv)?;
    let mut theta = Vec::with_capacity(torque.len() + 1);
    let mut out = [0.0];
    let (start, cpu_start) = (Instant::now(), thread_cpu_seconds());
    instance.initialize(0.0, Some(args.tol))?;
    instance.get_reals(&[theta_vr], &mut out)?;
    theta.push(out[0]);
    let mut fell_at = None;
    for (k, &m) in torque.iter().enumerate() {
        instance.set_reals(&[m_p], &[m])?;
        if instance.do_step(k as f64 * args.step, args.step)? == DISCARD {
            fell_at = Some(k as f64 * args.step);
            break;
        }
        instance.get_reals(&[theta_vr], &mut out)?;
        theta.push(out[0]);
    }
    let (seconds, cpu_seconds) = (start.elapsed().as_secs_f64(), thread_cpu_seconds() - cpu_start);
    Ok(Run { theta, fell_at, seconds, cpu_seconds, stats: None })
}

fn direct(args: &Args, torque: &[f64]) -> Result<Run, String> {
    let params = Params { kp: args.kp, kv: args.kv, ..Params::default() };
    let settings = SimulationSettings { rtol: args.tol, ..SimulationSettings::default() };
    let mut theta = Vec::with_capacity(torque.len() + 1);
    let (start, cpu_start) = (Instant::now(), thread_cpu_seconds());
    let mut sim = Simulation::new(params, settings).map_err(|e| e.to_string())?;
    theta.push(sim.state()[THETA]);
    let mut fell_at = None;
    for (k, &m) in torque.iter().enumerate() {
        sim.set_inputs(Inputs { m_p: m, ..Inputs::default() }).map_err(|e| e.to_string())?;
        match sim.advance((k + 1) as f64 * args.step) {
            Ok(()) => theta.push(sim.state_component(THETA)),
            Err(SimulationError::Fell { time, .. }) => {
                fell_at = Some(time);
                break;
            }
            Err(e) => return Err(e.to_string()),
        }
    }
    let (seconds, cpu_seconds) = (start.elapsed().as_secs_f64(), thread_cpu_seconds() - cpu_start);
    Ok(Run { theta, fell_at, seconds, cpu_seconds, stats: Some(sim.solver_stats()) })
}

/// CPU time of this thread [s]: less disturbed than wall time on a machine shared with
/// other builds (waiting for a core does not count).
#[cfg(unix)]
fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid timespec to write into.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// No thread CPU clock through libc outside Unix: NaN, and only the wall times are
/// meaningful there.
#[cfg(not(unix))]
fn thread_cpu_seconds() -> f64 {
    f64::NAN
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted[sorted.len() / 2]
}

fn main() -> Result<(), String> {
    let args = parse()?;
    let text = std::fs::read_to_string(&args.torque).map_err(|e| format!("{}: {e}", args.torque.display()))?;
    let torque: Vec<f64> = text
        .split_whitespace()
        .map(|v| v.parse::<f64>().map_err(|e| format!("{}: {v}: {e}", args.torque.display())))
        .collect::<Result<_, _>>()?;
    let fmu = match &args.fmu {
        Some(p) => p.clone(),
        // Where `reflex-stance pack` puts it (default_fmu_path() is relative to the running
        // binary, which for an example is one directory deeper).
        None => default_fmu_path()
            .ok()
            .filter(|p| p.is_file())
            .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target/fmu/ReflexStance.fmu")),
    };
    if !args.direct && !fmu.is_file() {
        return Err(format!("{} missing: run `cargo run --release -- pack` first", fmu.display()));
    }
    let (mut seconds, mut cpu) = (Vec::new(), Vec::new());
    let mut last = None;
    for _ in 0..args.repeat.max(1) {
        let run = if args.direct { direct(&args, &torque)? } else { through_fmu(&fmu, &args, &torque)? };
        seconds.push(run.seconds);
        cpu.push(run.cpu_seconds);
        last = Some(run);
    }
    let run = last.expect("at least one run");
    let (median, median_cpu) = (median(&seconds), median(&cpu));
    let simulated = (run.theta.len() - 1) as f64 * args.step;
    if let Some(path) = &args.out {
        let mut file = std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?);
        for (k, th) in run.theta.iter().enumerate() {
            writeln!(file, "{:.6} {:.17e}", k as f64 * args.step, th).map_err(|e| e.to_string())?;
        }
    }
    let stats = run.stats.map(|s| {
        format!(
            ", \"steps\": {}, \"rejected\": {}, \"rhs\": {}, \"jacobians\": {}, \"lu\": {}",
            s.steps, s.rejected_steps, s.rhs_evaluations, s.jacobian_evaluations, s.lu_decompositions
        )
    });
    println!(
        "{{\"seconds\": {seconds:?}, \"median_s\": {median}, \"cpu_seconds\": {cpu:?}, \"median_cpu_s\": {median_cpu}, \"simulated_s\": {simulated}, \"real_time_factor\": {}, \"fell_at\": {}{}}}",
        simulated / median,
        run.fell_at.map_or("null".to_string(), |t| t.to_string()),
        stats.unwrap_or_default()
    );
    Ok(())
}
