//! `cycle`, `cycle-branch`, `cycle-map`: limit cycles (ankle clonus) beyond the Hopf curve
//! from the command line. clap parses and range-checks the options (each default written
//! once, in its `default_value_t`); the reports are the typed records of
//! `reflex_analysis::cycles::report`, printed as text, as JSON, or drawn as a chart.

use super::emit_json;
use super::error::CliError;
use super::options::{finite_number, non_default_parameters, parameter_map, Gains, GainsOffAxes, ParameterOptions};
use super::progress::Ui;
use super::{emit, rightmost_root_and_verdict};
use reflex_analysis::chart::{ChartSpec, Colour, Marker, MarkerShape, Series};
use reflex_analysis::cycles::continuation::continue_from_hopf_observed;
use reflex_analysis::cycles::report::{BranchReport, HopfCurvePoint, MapReport, MapRow, MULTIPLIERS_TRUSTED};
use reflex_analysis::cycles::stance::{
    analyse_orbit, cycle_map_observed, find_hopf, rightmost_pair, settle, stance_continuation_options, CycleParameter, MapOptions,
    OrbitOptions, SettleOptions, StanceCycleSystem, BRANCH_INTERVALS, BRANCH_REMESH_PASSES,
};
use reflex_analysis::cycles::{MeshAdaptation, PeriodicOrbit};
use reflex_model::{show_number as show, Params, N_STATES};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Default activation floor of `cycle-branch`. The branch is continued at 1e-3 (the
/// continuation does not follow the stiff switched-off CE of the model default 1e-5 through
/// the onset of saturation; docs/cycles.md); `cycle` uses the model default (its orbit is
/// reached by a homotopy in a_min, `stance::lower_activation_floor`).
pub const BRANCH_A_MIN: f64 = 1e-3;

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// The limit cycle (clonus) at one parameter point: simulates from a push until the motion
/// settles, extracts the period, and refines the orbit by orthogonal collocation; reports
/// period, frequency, theta amplitude, peak muscle forces and Floquet multipliers.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct CycleArgs {
    #[command(flatten)]
    parameters: ParameterOptions<Gains>,
    /// activation floor (the model's default)
    #[arg(long, value_name = "X", value_parser = finite_number, default_value_t = Params::default().a_min)]
    a_min: f64,
    /// collocation mesh intervals
    #[arg(long, value_name = "N", default_value_t = OrbitOptions::default().intervals as u32, value_parser = clap::value_parser!(u32).range(4..=2000))]
    intervals: u32,
    /// mesh adaptation passes after the first convergence (0: uniform)
    #[arg(long, value_name = "N", default_value_t = MeshAdaptation::default().passes as u32, value_parser = clap::value_parser!(u32).range(0..=20))]
    remesh: u32,
    /// polynomial degree
    #[arg(long, value_name = "N", default_value_t = OrbitOptions::default().degree as u32, value_parser = clap::value_parser!(u32).range(3..=5))]
    degree: u32,
    /// simulated time before measuring, 2..600 [s]
    #[arg(long, value_name = "X", value_parser = finite_number, default_value_t = SettleOptions::default().duration)]
    duration: f64,
    /// initial push, theta at t = 0 [rad]
    #[arg(long, value_name = "X", value_parser = finite_number, default_value_t = SettleOptions::default().theta_0)]
    theta0: f64,
    /// one JSON object (schema: docs/cycles.md)
    #[arg(long)]
    json: bool,
}

/// Continues the limit cycles born at a Hopf point in one parameter (pseudo-arclength), with
/// Floquet multipliers of every orbit. Exactly one of --kp-to, --kv-to, --tau-to, --u-to;
/// --kp-from may be `hopf` (scan from the fold gain kp_min). A branch that stops short of
/// the end asked for (its --points, a failed step, a turn) says so on stderr and in the
/// JSON's `target`; the exit status stays 0, since its orbits are valid.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct BranchArgs {
    /// continue in kp from the Hopf point found scanning [A, B]
    #[arg(long, value_name = "A")]
    kp_from: Option<String>,
    #[arg(long, value_name = "B", value_parser = finite_number)]
    kp_to: Option<f64>,
    /// continue in kv from the Hopf point found scanning [A, B]
    #[arg(long, value_name = "A")]
    kv_from: Option<String>,
    #[arg(long, value_name = "B", value_parser = finite_number)]
    kv_to: Option<f64>,
    /// continue in tau from the Hopf point found scanning [A, B]
    #[arg(long, value_name = "A")]
    tau_from: Option<String>,
    #[arg(long, value_name = "B", value_parser = finite_number)]
    tau_to: Option<f64>,
    /// continue in u from the Hopf point found scanning [A, B]
    #[arg(long, value_name = "A")]
    u_from: Option<String>,
    #[arg(long, value_name = "B", value_parser = finite_number)]
    u_to: Option<f64>,
    #[command(flatten)]
    parameters: ParameterOptions<Gains>,
    /// activation floor
    #[arg(long, value_name = "X", value_parser = finite_number, default_value_t = BRANCH_A_MIN)]
    a_min: f64,
    /// most orbits computed
    #[arg(long, value_name = "N", default_value_t = 50, value_parser = clap::value_parser!(u32).range(1..=2000))]
    points: u32,
    /// mesh intervals (adapted to every orbit)
    #[arg(long, value_name = "N", default_value_t = BRANCH_INTERVALS as u32, value_parser = clap::value_parser!(u32).range(4..=1000))]
    intervals: u32,
    /// most mesh adaptation passes per orbit (0: uniform mesh)
    #[arg(long, value_name = "N", default_value_t = BRANCH_REMESH_PASSES as u32, value_parser = clap::value_parser!(u32).range(0..=20))]
    remesh: u32,
    /// chart (SVG): frequency and amplitude along the branch, coloured by stability
    #[arg(short = 'o', value_name = "FILE")]
    out: Option<PathBuf>,
    /// one JSON object (schema: docs/cycles.md)
    #[arg(long)]
    json: bool,
}

/// Limit cycles over region IV of the (kp, kv) plane, like Fig. 6: for each kv row the Hopf
/// point in kp, then points from --kp-to down towards it, the first from a settled
/// simulation, the others warm-started from their right neighbour. Frequency by colour;
/// stable (filled), unstable (cross), undecided (hollow: trivial multiplier off by more than
/// 1e-2); the Hopf curve and the fold line drawn over it.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct MapArgs {
    /// first row [s/m]
    #[arg(long, value_name = "X", value_parser = finite_number, default_value_t = 10.0)]
    kv_from: f64,
    /// last row [s/m]
    #[arg(long, value_name = "X", value_parser = finite_number, default_value_t = 50.0)]
    kv_to: f64,
    /// rows
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=50))]
    kv_steps: u32,
    /// right edge [1/m]
    #[arg(long, value_name = "X", value_parser = finite_number, default_value_t = 400.0)]
    kp_to: f64,
    /// points per row
    #[arg(long, value_name = "N", default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=50))]
    kp_steps: u32,
    #[command(flatten)]
    parameters: ParameterOptions<GainsOffAxes>,
    /// activation floor (as cycle-branch)
    #[arg(long, value_name = "X", value_parser = finite_number, default_value_t = BRANCH_A_MIN)]
    a_min: f64,
    /// mesh intervals (as cycle-branch)
    #[arg(long, value_name = "N", default_value_t = BRANCH_INTERVALS as u32, value_parser = clap::value_parser!(u32).range(20..=1000))]
    intervals: u32,
    /// chart (SVG)
    #[arg(short = 'o', value_name = "FILE")]
    out: Option<PathBuf>,
    /// one JSON object: {params, fold_kp, hopf_curve: [{kp, kv, frequency_hz}], empty_rows: [kv], points: [{kp, kv, start, failure, period_s, frequency_hz, theta_amplitude_deg, trivial_distance, dominant_multiplier, stable}]}
    #[arg(long)]
    json: bool,
}

/// Parameters from `--a-min`, then `--set` and the `--NAME X` options, validated.
fn params_from<S>(options: &ParameterOptions<S>, a_min: f64, a_min_default: f64) -> Result<Params, CliError> {
    if a_min != a_min_default && options.given.iter().any(|g| g.by_set && g.name == "a_min") {
        return Err(CliError::usage("a_min given both as --a-min and as --set a_min=..."));
    }
    let mut p = Params { a_min, ..Params::default() };
    options.apply(&mut p)?;
    p.validate()?;
    Ok(p)
}

/// Why the simulation may have found no cycle: the stability of the upright posture by its
/// rightmost root, real or complex (the rightmost complex pair alone, which the Hopf
/// analysis follows, calls a posture below the fold stable while a real root makes it fall).
fn posture(params: &Params) -> String {
    match reflex_analysis::stability_report(params) {
        Ok(r) => {
            let (root, verdict) = rightmost_root_and_verdict(r.lambda_re, r.lambda_im);
            format!(" (the upright posture is {verdict}: rightmost root {root})")
        }
        Err(_) => String::new(),
    }
}

fn verdict_mark(stable: Option<bool>) -> &'static str {
    match stable {
        Some(true) => "yes",
        Some(false) => "no",
        None => "?",
    }
}

pub fn run_cycle(options: &CycleArgs) -> Result<(), CliError> {
    let params = params_from(&options.parameters, options.a_min, Params::default().a_min)?;
    let (intervals, degree) = (options.intervals as usize, options.degree as usize);
    let (duration, theta_0) = (options.duration, options.theta0);
    if !(duration >= 2.0 && duration <= 600.0) {
        return Err(CliError::usage(format!("--duration {duration} must be between 2 and 600 s")));
    }
    if !(theta_0.abs() > 0.0 && theta_0.abs() < params.theta_fall) {
        return Err(CliError::usage(format!("--theta0 {theta_0} must be non-zero and below theta_fall = {} rad", params.theta_fall)));
    }
    let root = rightmost_pair(&params)?;
    let settle_options = SettleOptions { theta_0, duration, ..SettleOptions::default() };
    let settled = settle(&params, &settle_options, 2000).map_err(|e| CliError::usage(format!("{e}{}", posture(&params))))?;
    let guess = PeriodicOrbit::from_samples(N_STATES, &settled.samples, settled.period, intervals, degree);
    let adaptation = MeshAdaptation { passes: options.remesh as usize, ..Default::default() };
    let orbit_options = OrbitOptions { intervals, degree, adaptation, ..Default::default() };
    let cycle = analyse_orbit(&params, &guess, &orbit_options).map_err(|e| {
        // A simulation whose amplitude still changes a lot from period to period had not
        // settled on a cycle (a push that decays slowly above the 1e-9 rad "died out" bound
        // starts the collocation from no cycle at all): say so, with the posture's verdict.
        let unsettled = if settled.amplitude_drift > 0.05 {
            format!("; the simulated oscillation had not settled (its amplitude, {:.2e} deg, still changed by {:.0} % over three periods: it may decay){}", settled.theta_amplitude_deg, 100.0 * settled.amplitude_drift.min(99.99), posture(&params))
        } else {
            String::new()
        };
        CliError::usage(format!("collocation from the simulated orbit (T = {:.4} s): {e}{unsettled}", settled.period))
    })?;
    let s = &cycle.summary;
    for (name, v) in [("period", s.period), ("amplitude", s.theta_amplitude_deg), ("peak force", s.peak_force_ta.max(s.peak_force_sol))] {
        if !v.is_finite() {
            return Err(CliError::usage(format!("{name} came out non-finite")));
        }
    }
    let stable = reflex_analysis::cycles::report::stability_verdict(&cycle.floquet);
    if options.json {
        let json = serde_json::json!({
            "params": {"u": params.u, "kp": params.kp, "kv": params.kv, "kf": params.kf, "tau": params.tau, "a_min": params.a_min},
            "parameters": parameter_map(&params),
            "period_s": s.period,
            "frequency_hz": s.frequency_hz,
            "theta_amplitude_deg": s.theta_amplitude_deg,
            "theta_max_deg": s.theta_max_deg,
            "theta_min_deg": s.theta_min_deg,
            "peak_force_ta_n": s.peak_force_ta,
            "peak_force_sol_n": s.peak_force_sol,
            "multipliers": cycle.floquet.multipliers,
            "trivial_multiplier": cycle.floquet.trivial,
            "trivial_distance": cycle.floquet.trivial_distance,
            "unstable_multipliers": cycle.floquet.unstable_count,
            "stable": stable,
            "mesh": {"intervals": intervals, "degree": degree},
            "newton_iterations": cycle.newton_iterations,
            "residual": cycle.residual,
            "simulation": {"period_s": settled.period, "theta_amplitude_deg": settled.theta_amplitude_deg, "period_spread": settled.period_spread, "amplitude_drift": settled.amplitude_drift},
            "equilibrium_rightmost_pair": root.map(|(re, im)| serde_json::json!({"re": re, "im": im})),
        });
        return emit_json(&json);
    }
    let mut out = String::new();
    let _ = writeln!(out, "limit cycle at u = {}, kp = {} 1/m, kv = {} s/m, kf = {} 1/N, tau = {} s (a_min = {})", show(params.u), show(params.kp), show(params.kv), show(params.kf), show(params.tau), show(params.a_min));
    let others = non_default_parameters(&params, &["u", "kp", "kv", "kf", "tau", "a_min"]);
    if !others.is_empty() {
        let _ = writeln!(out, "  other parameters (SI): {others}");
    }
    if let Some((re, im)) = root {
        let _ = writeln!(out, "  equilibrium: rightmost pair {re:.4} +- {im:.4}j ({:.3} Hz)", im / TWO_PI);
    }
    let _ = writeln!(out, "  period      {:.5} s   frequency {:.4} Hz", s.period, s.frequency_hz);
    let _ = writeln!(out, "  theta       amplitude {:.4} deg  (range {:.4} .. {:.4} deg)", s.theta_amplitude_deg, s.theta_min_deg, s.theta_max_deg);
    let _ = writeln!(out, "  peak force  tibialis {:.1} N, soleus {:.1} N (one leg)", s.peak_force_ta, s.peak_force_sol);
    let _ = writeln!(out, "  simulation  period {:.5} s, amplitude {:.4} deg (settled: period spread {:.1e}, amplitude drift {:.1e})", settled.period, settled.theta_amplitude_deg, settled.period_spread, settled.amplitude_drift);
    let _ = writeln!(out, "  collocation {intervals} intervals, degree {degree}: {} Newton steps, residual {:.1e}", cycle.newton_iterations, cycle.residual);
    let _ = writeln!(out, "  trivial multiplier {:.6} {:+.6}j  (|mu - 1| = {:.2e})", cycle.floquet.trivial.re, cycle.floquet.trivial.im, cycle.floquet.trivial_distance);
    for m in &cycle.floquet.multipliers {
        let _ = writeln!(out, "  multiplier  {:.6} {:+.6}j  |mu| = {:.6}", m.re, m.im, m.modulus);
    }
    let verdict = match stable {
        Some(true) => "stable (all nontrivial multipliers inside the unit circle)".to_string(),
        Some(false) => format!("unstable ({} multipliers outside the unit circle)", cycle.floquet.unstable_count),
        None => format!("not decided by the multipliers (trivial multiplier off by {:.2e} > {MULTIPLIERS_TRUSTED}: the mesh does not resolve the non-smooth variational equation); the simulation settled on it, so it attracts", cycle.floquet.trivial_distance),
    };
    let _ = writeln!(out, "  stability   {verdict}");
    emit(&out)
}

pub fn run_cycle_branch(options: &BranchArgs, ui: &Ui) -> Result<(), CliError> {
    let params = params_from(&options.parameters, options.a_min, BRANCH_A_MIN)?;
    let ends = [("kp", &options.kp_from, options.kp_to), ("kv", &options.kv_from, options.kv_to), ("tau", &options.tau_from, options.tau_to), ("u", &options.u_from, options.u_to)];
    let chosen: Vec<_> = ends.iter().filter(|(_, _, to)| to.is_some()).collect();
    let [&(name, from_text, Some(to))] = chosen[..] else {
        return Err(CliError::usage("give exactly one of --kp-to, --kv-to, --tau-to, --u-to (reflex-stance cycle-branch --help)"));
    };
    let parameter = CycleParameter::parse(name)?;
    let from = match from_text.as_deref() {
        None | Some("hopf") => match parameter {
            CycleParameter::Kp => {
                let kp_min = reflex_analysis::ReflexLoop::new(&params).and_then(|l| l.fold_kp())?;
                kp_min + 1e-6 * kp_min.abs().max(1.0)
            }
            _ => return Err(CliError::usage(format!("--{name}-from needs a number (`hopf` is only for kp)"))),
        },
        Some(text) => finite_number(text).map_err(|e| CliError::usage(format!("--{name}-from: {e}")))?,
    };
    let hopf = find_hopf(&params, parameter, from, to)?;
    let mut cont = stance_continuation_options(parameter, hopf.param, to, options.points as usize);
    cont.intervals = options.intervals as usize;
    cont.remesh_passes = options.remesh as usize;
    if cont.remesh_passes == 0 {
        cont.remesh_every = 0;
    }
    let build = |value: f64| StanceCycleSystem::new(&parameter.with(&params, value));
    let progress = ui.bar(cont.max_points as u64, "cycle-branch: orbits");
    let mut computed = 0;
    let branch = continue_from_hopf_observed(build, &hopf, &cont, &mut |point| {
        computed += 1;
        progress.set(computed, format!("{name} = {:.4}", point.param));
    })?;
    drop(progress);
    let report = BranchReport::new(&params, parameter, &hopf, &branch, to)?;
    if !report.target.reached {
        let last = report.target.last.map_or("no orbit".to_string(), |v| format!("its last orbit is at {name} = {v:.4} {}", parameter.unit()));
        let why = if branch.points.len() >= cont.max_points {
            format!("all {} orbits of --points were used; more --points go further", cont.max_points)
        } else {
            report.stop_reason.clone()
        };
        ui.warn(&format!("the branch did not reach --{name}-to {}: {last} ({why})", show(to)));
    }
    if let Some(path) = options.out.as_ref() {
        let chart = branch_chart(&report, parameter.unit())?;
        write_svg(path, ChartSpec::stacked_svg(&chart, 350))?;
    }
    if options.json {
        let mut json = serde_json::to_value(&report)?;
        json["params"] = serde_json::json!({"u": params.u, "kp": params.kp, "kv": params.kv, "kf": params.kf, "tau": params.tau, "a_min": params.a_min});
        json["parameters"] = serde_json::Value::Object(parameter_map(&params));
        return emit_json(&json);
    }
    let c = &report.criticality;
    let lyapunov_text = match (c.lyapunov.l1, c.lyapunov.verdict, &c.lyapunov.error) {
        (Some(l1), Some(verdict), _) => format!("first Lyapunov coefficient l1 = {l1:.4e} ({}, valid within the tanh smoothing scale)", verdict.name()),
        (_, _, error) => format!("first Lyapunov coefficient not computed ({})", error.as_deref().unwrap_or("?")),
    };
    let mut out = String::new();
    let _ = writeln!(out, "Hopf point {name} = {:.6} {} ({:.4} rad/s, {:.4} Hz); {} orbits, {}", hopf.param, parameter.unit(), hopf.omega, report.hopf.frequency_hz, branch.points.len(), report.stop_reason);
    let _ = writeln!(out, "criticality: {lyapunov_text}; branch: local (first orbits) {}, effective (first orbit beyond 1 deg) {}; the verdict is the effective one", c.local.map_or("undecided", |c| c.name()), c.effective.map_or("undecided (no orbit beyond 1 deg)", |c| c.name()));
    let _ = writeln!(out, "{:>12} {:>9} {:>8} {:>11} {:>9} {:>9} {:>9} {:>9}  stable", name, "T [s]", "f [Hz]", "theta [deg]", "F_ta [N]", "F_sol [N]", "|mu|max", "|mu0-1|");
    for o in &report.orbits {
        let s = &o.summary;
        let _ = writeln!(out, "{:>12.5} {:>9.5} {:>8.4} {:>11.4e} {:>9.1} {:>9.1} {:>9.5} {:>9.1e}  {}", o.value, s.period, s.frequency_hz, s.theta_amplitude_deg, s.peak_force_ta, s.peak_force_sol, o.dominant_modulus, o.trivial_distance.unwrap_or(f64::NAN), verdict_mark(o.stable));
    }
    for e in &report.events {
        let _ = writeln!(out, "event: {:?} between {name} = {:.5} and {:.5} (multiplier {:.4} {:+.4}j)", e.kind, e.param_before, e.param_after, e.multiplier.re, e.multiplier.im);
    }
    emit(&out)
}

fn write_svg(path: &Path, svg: Result<String, reflex_analysis::AnalysisError>) -> Result<(), CliError> {
    let svg = svg.map_err(|source| CliError::Chart { path: path.to_path_buf(), source })?;
    std::fs::write(path, svg).map_err(|source| CliError::Io { action: "write", path: path.to_path_buf(), source })
}

/// Padded range of the finite values.
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x), hi.max(x)));
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

fn stability_colour(stable: Option<bool>) -> Colour {
    match stable {
        Some(true) => Colour::Palette(2),
        Some(false) => Colour::Palette(1),
        None => Colour::Grey,
    }
}

/// Two panels, frequency and amplitude along the branch, orbits coloured by stability, the
/// Hopf point (zero amplitude) marked.
fn branch_chart(report: &BranchReport, unit: &str) -> Result<Vec<ChartSpec>, CliError> {
    let name = report.parameter;
    let hopf = report.hopf;
    let panels: [(&str, fn(&reflex_analysis::cycles::report::BranchOrbit) -> f64, f64); 2] =
        [("clonus frequency [Hz]", |o| o.summary.frequency_hz, hopf.frequency_hz), ("theta amplitude [deg]", |o| o.summary.theta_amplitude_deg, 0.0)];
    let xs = || report.orbits.iter().map(|o| o.value).chain([hopf.value]);
    Ok(panels
        .iter()
        .enumerate()
        .map(|(i, &(label, value, at_hopf))| {
            let mut spec = ChartSpec {
                title: if i == 0 { "Limit cycles beyond the Hopf point (green stable, vermillion unstable, grey undecided)".into() } else { String::new() },
                x_label: format!("{name} [{unit}]"),
                y_label: label.into(),
                x_range: padded_range(xs()),
                y_range: padded_range(report.orbits.iter().map(value).chain([at_hopf])),
                ..Default::default()
            };
            spec.series.push(Series { label: String::new(), points: report.orbits.iter().map(|o| (o.value, value(o))).collect(), color: 6, dashed: false });
            for o in &report.orbits {
                spec.markers.push(Marker { x: o.value, y: value(o), shape: MarkerShape::Circle, color: stability_colour(o.stable), text: None, legend: None });
            }
            spec.markers.push(Marker { x: hopf.value, y: at_hopf, shape: MarkerShape::Cross, color: Colour::Palette(0), text: None, legend: Some("Hopf point".into()) });
            spec
        })
        .collect())
}

pub fn run_cycle_map(options: &MapArgs, ui: &Ui) -> Result<(), CliError> {
    options.parameters.refuse_assignments_to(&["kp", "kv"], "kp and kv are the map's axes (--kp-to, --kv-from, --kv-to set its window)")?;
    let params = params_from(&options.parameters, options.a_min, BRANCH_A_MIN)?;
    let (kv_from, kv_to, kp_to) = (options.kv_from, options.kv_to, options.kp_to);
    let (kv_steps, kp_steps) = (options.kv_steps as usize, options.kp_steps as usize);
    if !(kv_from >= 0.0 && kv_to > kv_from) {
        return Err(CliError::usage(format!("--kv-from {kv_from} --kv-to {kv_to}: need 0 <= kv-from < kv-to")));
    }
    if !(kp_to > 0.0 && kp_to < 1e5) {
        return Err(CliError::usage(format!("--kp-to {kp_to} must be positive (and below 1e5)")));
    }
    let kv_values: Vec<f64> = if kv_steps == 1 { vec![kv_from] } else { (0..kv_steps).map(|i| kv_from + (kv_to - kv_from) * i as f64 / (kv_steps - 1) as f64).collect() };
    let orbit = OrbitOptions { intervals: options.intervals as usize, ..Default::default() };
    let map_options = MapOptions { kv_values, kp_to, kp_steps, orbit };
    let progress = ui.bar((kv_steps * kp_steps) as u64, "cycle-map: points");
    let points = cycle_map_observed(&params, &map_options, &mut |done, _| progress.set(done as u64, ""))?;
    drop(progress);
    let curve = reflex_analysis::hopf::hopf_branch(&params, &reflex_analysis::hopf::SweepOptions::default())?;
    let hopf_curve: Vec<HopfCurvePoint> = curve
        .hopf
        .iter()
        .filter(|h| h.kp >= curve.fold_kp.min(0.0) && h.kp <= kp_to && h.kv >= 0.0 && h.kv <= kv_to * 1.1)
        .map(|h| HopfCurvePoint { kp: h.kp, kv: h.kv, frequency_hz: h.omega / TWO_PI })
        .collect();
    let empty_rows: Vec<f64> = map_options.kv_values.iter().copied().filter(|&kv| !points.iter().any(|p| p.kv == kv)).collect();
    let report = MapReport { fold_kp: curve.fold_kp, hopf_curve, empty_rows, points: points.iter().map(MapRow::from).collect() };
    // Rows without a Hopf point (or without region-IV points) have no points: say so rather
    // than leave the reader to count rows.
    let empty_note = (!report.empty_rows.is_empty()).then(|| {
        let rows: Vec<String> = report.empty_rows.iter().map(|kv| format!("{kv}")).collect();
        format!("no points at kv = {} s/m: no Hopf point for kp in ({:.3}, {kp_to}], or no region-IV point on the row", rows.join(", "), curve.fold_kp)
    });
    if let Some(path) = options.out.as_ref() {
        write_svg(path, map_chart(&params, &report, kp_to, kv_from, kv_to).to_svg())?;
    }
    if options.json {
        if let Some(note) = &empty_note {
            ui.warn(note);
        }
        let mut json = serde_json::to_value(&report)?;
        json["params"] = serde_json::json!({"u": params.u, "kf": params.kf, "tau": params.tau, "a_min": params.a_min});
        json["parameters"] = serde_json::Value::Object(parameter_map(&params));
        return emit_json(&json);
    }
    let mut out = String::new();
    let _ = writeln!(out, "limit cycles over region IV (u = {}, kf = {}, tau = {} s, a_min = {}); fold line kp = {:.3}", show(params.u), show(params.kf), show(params.tau), show(params.a_min), curve.fold_kp);
    let _ = writeln!(out, "{:>9} {:>7} {:>9} {:>8} {:>11} {:>9} {:>9}  stable  start", "kp", "kv", "T [s]", "f [Hz]", "theta [deg]", "|mu|max", "|mu0-1|");
    for r in &report.points {
        match (r.period_s, r.frequency_hz, r.theta_amplitude_deg, r.dominant_modulus, r.trivial_distance) {
            (Some(period), Some(frequency), Some(amplitude), Some(modulus), Some(trivial)) => {
                let _ = writeln!(out, "{:>9.2} {:>7.2} {:>9.5} {:>8.4} {:>11.4} {:>9.5} {:>9.1e}  {:<6}  {}", r.kp, r.kv, period, frequency, amplitude, modulus, trivial, verdict_mark(r.stable), r.start.unwrap_or("-"));
            }
            _ => {
                let _ = writeln!(out, "{:>9.2} {:>7.2}  no cycle: {}", r.kp, r.kv, r.failure.as_deref().unwrap_or("?"));
            }
        }
    }
    if let Some(note) = empty_note {
        let _ = writeln!(out, "{note}");
    }
    emit(&out)
}

/// The map: Hopf curve and fold line, each point coloured by its frequency (blue low, red
/// high) with the frequency written below it; stable filled, unstable a cross, undecided
/// hollow, grey x where no cycle was found.
fn map_chart(params: &Params, report: &MapReport, kp_to: f64, kv_from: f64, kv_to: f64) -> ChartSpec {
    let (f_lo, f_hi) = report.points.iter().filter_map(|r| r.frequency_hz).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), f| (lo.min(f), hi.max(f)));
    let kv_pad = 0.05 * (kv_to - kv_from);
    let mut spec = ChartSpec {
        title: format!("Clonus over region IV (tau = {} s, u = {}), frequency in Hz: {:.2} (blue) .. {:.2} (red)", params.tau, params.u, f_lo, f_hi),
        x_label: "kp [1/m]".into(),
        y_label: "kv [s/m]".into(),
        x_range: (report.fold_kp.min(0.0), kp_to * 1.03),
        y_range: (0.0, kv_to + kv_pad),
        ..Default::default()
    };
    spec.series.push(Series { label: "Hopf curve".into(), points: report.hopf_curve.iter().map(|h| (h.kp, h.kv)).collect(), color: 6, dashed: false });
    spec.series.push(Series { label: "fold".into(), points: vec![(report.fold_kp, (kv_from - kv_pad).max(0.0)), (report.fold_kp, kv_to + kv_pad)], color: 6, dashed: true });
    for r in &report.points {
        let Some(f) = r.frequency_hz else {
            spec.markers.push(Marker { x: r.kp, y: r.kv, shape: MarkerShape::Cross, color: Colour::Grey, text: None, legend: Some("no cycle".into()) });
            continue;
        };
        let ramp = if f_hi > f_lo { (f - f_lo) / (f_hi - f_lo) } else { 0.5 };
        let (shape, legend) = match r.stable {
            Some(true) => (MarkerShape::Circle, "stable"),
            Some(false) => (MarkerShape::Cross, "unstable"),
            None => (MarkerShape::Ring, "undecided"),
        };
        spec.markers.push(Marker { x: r.kp, y: r.kv, shape, color: Colour::Ramp(ramp), text: Some(format!(" {f:.2}")), legend: Some(legend.into()) });
    }
    spec
}
