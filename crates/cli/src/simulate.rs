//! `simulate`: the pulse experiment on the native simulation (no FMU), reporting the
//! integrator's work: steps per simulated second, rejections, Jacobians, wall time.
//! Same options as `pulse`, plus `--rtol`.

use super::error::CliError;
use super::pulse::{experiment, PulseArgs, PulseExperiment};
use reflex_model::Params;
use reflex_model::rhs::THETA;
use reflex_model::Inputs;
use reflex_sim::simulation::{Simulation, SimulationError, SimulationSettings, DEFAULT_RTOL};
use reflex_sim::simulation::{LOOSEST_TOLERANCE, TIGHTEST_TOLERANCE};
use reflex_sim::variables::{by_name, Binding};

fn params_of(e: &PulseExperiment) -> Result<Params, CliError> {
    let mut params = Params::default();
    for (name, value) in &e.parameters {
        match by_name(name).map(|v| v.binding) {
            Some(Binding::Param(field)) => *field(&mut params) = *value,
            _ => return Err(CliError::usage(format!("`{name}` is not a parameter of the model"))),
        }
    }
    params.validate()?;
    Ok(params)
}

/// The pulse experiment on the native simulation (no FMU), with the integrator's work:
/// internal steps per simulated second, rejections, Jacobians, wall time.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true, args_override_self = true)]
pub struct SimulateArgs {
    /// relative tolerance of the integrator, 1e-12 <= X <= 1e-2: theta within about X of
    /// its motion (BENCHMARKS.md, the tolerance table)
    #[arg(long, value_name = "X", default_value_t = DEFAULT_RTOL, value_parser = super::options::finite_number)]
    rtol: f64,
    #[command(flatten)]
    pulse: PulseArgs,
}

pub fn run_simulate(options: &SimulateArgs) -> Result<(), CliError> {
    let rtol = options.rtol;
    if rtol > LOOSEST_TOLERANCE {
        return Err(CliError::usage(format!("--rtol = {rtol} is too loose for this model (at most {LOOSEST_TOLERANCE}; the FMU caps it there)")));
    }
    if rtol > 0.0 && rtol < TIGHTEST_TOLERANCE {
        return Err(CliError::usage(format!("--rtol = {rtol:e} is below what double precision resolves (at least {TIGHTEST_TOLERANCE:e}; the FMU raises it there)")));
    }
    let e = experiment(&options.pulse).map_err(CliError::Usage)?;
    let params = params_of(&e)?;
    // History for the delay whatever it is: the 1 s default is the FMU's allocation, and
    // `simulate --tau 1.5` was refused for exceeding it.
    let max_delay = params.tau.max(reflex_sim::simulation::DEFAULT_MAX_DELAY);
    let mut sim = Simulation::new(params, SimulationSettings { rtol, max_delay, ..SimulationSettings::default() }).map_err(|e| CliError::usage(e.to_string()))?;
    let times = e.communication_times();
    let started = std::time::Instant::now();
    let mut peak: f64 = 0.0;
    let mut fell = None;
    for pair in times.windows(2) {
        let m_p = e.moment_over(pair[0], pair[1]);
        sim.set_inputs(Inputs { m_p, ..Inputs::default() }).map_err(|e| CliError::usage(e.to_string()))?;
        match sim.advance(pair[1]) {
            Ok(()) => peak = peak.max(sim.state_component(THETA).abs()),
            Err(SimulationError::Fell { time, .. }) => {
                // The state is the one at the fall (|theta| = theta_fall), past every
                // communication point read before.
                peak = peak.max(sim.state()[THETA].abs());
                fell = Some(time);
                break;
            }
            Err(other) => return Err(CliError::usage(format!("at t = {} s: {other}", sim.time()))),
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let stats = sim.solver_stats();
    let simulated = sim.time();
    println!("simulated {simulated:.3} s in {:.2} ms wall ({:.0}x real time), communication step {} s, rtol {rtol:e}", wall * 1e3, simulated / wall, e.step);
    println!(
        "internal steps {} ({:.0} per simulated second), rejected {}, rhs evaluations {}, Jacobians {}, LU {}",
        stats.steps,
        stats.steps as f64 / simulated.max(1e-12),
        stats.rejected_steps,
        stats.rhs_evaluations,
        stats.jacobian_evaluations,
        stats.lu_decompositions
    );
    let peak_deg = peak.to_degrees();
    // A push of 1e308 N.m passes theta_fall within one ulp of the time: the state at the
    // fall is then astronomically large, and {:.4} wrote 280 digits of it.
    if peak_deg < 1e6 { println!("peak sway {peak_deg:.4} deg") } else { println!("peak sway {peak_deg:.4e} deg") }
    if let Some(t) = fell {
        println!("the body fell at t = {t:.3} s");
    }
    Ok(())
}
