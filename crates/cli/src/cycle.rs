//! `cycle`, `cycle-branch`: limit cycles (ankle clonus) beyond the Hopf curve from the
//! command line. clap parses the options; every value is checked and bad input is an
//! error message, never a panic or a NaN.

use reflex_analysis::cycles::stance::{
    analyse_orbit, find_hopf, rightmost_pair, settle, stance_continuation_options, summarise, CycleParameter, SettleOptions,
    StanceCycleSystem,
};
use reflex_analysis::cycles::continuation::continue_from_hopf;
use reflex_analysis::cycles::{Floquet, PeriodicOrbit};
use reflex_model::{Params, StanceModel, N_STATES};
use plotters::prelude::*;
use super::emit;
use super::options::{count, non_default_parameters, number, parameter_map, parse_number, show, Gains, GainsOffAxes, ParameterOptions};
use std::fmt::Write as _;

/// The trivial multiplier must be this close to 1 for the others to be trusted: beyond it
/// the mesh does not resolve the variational equation (the stance model's saturating
/// reflexes and switched-off muscles make it non-smooth; docs/cycles.md).
pub const MULTIPLIERS_TRUSTED: f64 = 1e-2;

/// Default activation floor of `cycle-branch`. The branch is continued at 1e-3 (the
/// continuation does not follow the stiff switched-off CE of the model default 1e-5 through
/// the onset of saturation; docs/cycles.md); `cycle` uses the model default (its orbit is
/// reached by a homotopy in a_min, `stance::lower_activation_floor`).
pub const BRANCH_A_MIN: f64 = 1e-3;

/// The limit cycle (clonus) at one parameter point: simulates from a push until the motion
/// settles, extracts the period, and refines the orbit by orthogonal collocation; reports
/// period, frequency, theta amplitude, peak muscle forces and Floquet multipliers.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct CycleArgs {
    #[command(flatten)]
    parameters: ParameterOptions<Gains>,
    /// activation floor (default: the model's, 1e-5)
    #[arg(long, value_name = "X")]
    a_min: Option<String>,
    /// collocation mesh intervals (default 200)
    #[arg(long, value_name = "N")]
    intervals: Option<String>,
    /// mesh adaptation passes after the first convergence (default 8, 0: uniform)
    #[arg(long, value_name = "N")]
    remesh: Option<String>,
    /// polynomial degree, 3..5 (default 4)
    #[arg(long, value_name = "N")]
    degree: Option<String>,
    /// simulated time before measuring [s] (default 20)
    #[arg(long, value_name = "X")]
    duration: Option<String>,
    /// initial push, theta at t = 0 [rad] (default 0.01)
    #[arg(long, value_name = "X")]
    theta0: Option<String>,
    /// one JSON object (schema: docs/cycles.md)
    #[arg(long)]
    json: bool,
}

/// Continues the limit cycles born at a Hopf point in one parameter (pseudo-arclength), with
/// Floquet multipliers of every orbit. Exactly one of --kp-to, --kv-to, --tau-to, --u-to;
/// --kp-from may be `hopf` (scan from the fold gain kp_min).
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct BranchArgs {
    /// continue in kp from the Hopf point found scanning [A, B]
    #[arg(long, value_name = "A")]
    kp_from: Option<String>,
    #[arg(long, value_name = "B")]
    kp_to: Option<String>,
    /// continue in kv from the Hopf point found scanning [A, B]
    #[arg(long, value_name = "A")]
    kv_from: Option<String>,
    #[arg(long, value_name = "B")]
    kv_to: Option<String>,
    /// continue in tau from the Hopf point found scanning [A, B]
    #[arg(long, value_name = "A")]
    tau_from: Option<String>,
    #[arg(long, value_name = "B")]
    tau_to: Option<String>,
    /// continue in u from the Hopf point found scanning [A, B]
    #[arg(long, value_name = "A")]
    u_from: Option<String>,
    #[arg(long, value_name = "B")]
    u_to: Option<String>,
    #[command(flatten)]
    parameters: ParameterOptions<Gains>,
    /// activation floor (default 1e-3)
    #[arg(long, value_name = "X")]
    a_min: Option<String>,
    /// orbits computed (default 50)
    #[arg(long, value_name = "N")]
    points: Option<String>,
    /// mesh intervals (default 150; adapted to every orbit)
    #[arg(long, value_name = "N")]
    intervals: Option<String>,
    /// most mesh adaptation passes per orbit (default 4; 0: uniform mesh)
    #[arg(long, value_name = "N")]
    remesh: Option<String>,
    /// chart (SVG): frequency and amplitude along the branch, coloured by stability
    #[arg(short = 'o', value_name = "FILE")]
    out: Option<String>,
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
    /// first row [s/m] (default 10)
    #[arg(long, value_name = "X")]
    kv_from: Option<String>,
    /// last row [s/m] (default 50)
    #[arg(long, value_name = "X")]
    kv_to: Option<String>,
    /// rows (default 5)
    #[arg(long, value_name = "N")]
    kv_steps: Option<String>,
    /// right edge [1/m] (default 400)
    #[arg(long, value_name = "X")]
    kp_to: Option<String>,
    /// points per row (default 5)
    #[arg(long, value_name = "N")]
    kp_steps: Option<String>,
    #[command(flatten)]
    parameters: ParameterOptions<GainsOffAxes>,
    /// activation floor (default 1e-3, as cycle-branch)
    #[arg(long, value_name = "X")]
    a_min: Option<String>,
    /// mesh intervals (default 150)
    #[arg(long, value_name = "N")]
    intervals: Option<String>,
    /// chart (SVG)
    #[arg(short = 'o', value_name = "FILE")]
    out: Option<String>,
    /// one JSON object: {params, hopf_curve: [{kp, kv, frequency_hz}], points: [{kp, kv, start, failure, period_s, frequency_hz, theta_amplitude_deg, trivial_distance, dominant_multiplier, stable}]}
    #[arg(long)]
    json: bool,
}

/// Parameters from `--set`, the `--NAME X` options and `--a-min` (default `a_min`).
fn params_from<S>(options: &ParameterOptions<S>, a_min_option: Option<&str>, a_min: f64) -> Result<Params, String> {
    let mut p = Params { a_min, ..Params::default() };
    options.apply(&mut p)?;
    if let Some(v) = number("--a-min", a_min_option)? {
        p.a_min = v;
    }
    p.validate().map_err(|e| e.to_string())?;
    Ok(p)
}

/// `Some(stable)` when the multipliers are trusted, else `None`.
fn stability_verdict(floquet: &Floquet) -> Option<bool> {
    (floquet.trivial_distance <= MULTIPLIERS_TRUSTED).then(|| floquet.stable())
}

fn finite_or_error(name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() { Ok(v) } else { Err(format!("{name} came out non-finite")) }
}

/// Why the simulation may have found no cycle: the stability of the upright posture by its
/// rightmost root, real or complex (the rightmost complex pair alone, which the Hopf
/// analysis follows, calls a posture below the fold stable while a real root makes it fall).
fn posture(params: &Params) -> String {
    match reflex_analysis::stability_report(params) {
        Ok(r) => {
            let (root, verdict) = super::rightmost_root_and_verdict(r.lambda_re, r.lambda_im);
            format!(" (the upright posture is {verdict}: rightmost root {root})")
        }
        Err(_) => String::new(),
    }
}

pub fn run_cycle(options: &CycleArgs) -> Result<(), String> {
    let params = params_from(&options.parameters, options.a_min.as_deref(), Params::default().a_min)?;
    let intervals = count("--intervals", options.intervals.as_deref(), 200, 4, 2000)?;
    let degree = count("--degree", options.degree.as_deref(), 4, 3, 5)?;
    let duration = number("--duration", options.duration.as_deref())?.unwrap_or(20.0);
    let theta_0 = number("--theta0", options.theta0.as_deref())?.unwrap_or(0.01);
    if !(duration >= 2.0 && duration <= 600.0) {
        return Err(format!("--duration {duration} must be between 2 and 600 s"));
    }
    if !(theta_0.abs() > 0.0 && theta_0.abs() < params.theta_fall) {
        return Err(format!("--theta0 {theta_0} must be non-zero and below theta_fall = {} rad", params.theta_fall));
    }
    let root = rightmost_pair(&params).map_err(|e| e.to_string())?;
    let settle_options = SettleOptions { theta_0, duration, ..SettleOptions::default() };
    let settled = settle(&params, &settle_options, 2000).map_err(|e| format!("{e}{}", posture(&params)))?;
    let guess = PeriodicOrbit::from_samples(N_STATES, &settled.samples, settled.period, intervals, degree);
    let passes = count("--remesh", options.remesh.as_deref(), 8, 0, 20)?;
    let adaptation = reflex_analysis::cycles::MeshAdaptation { passes, ..Default::default() };
    let orbit_options = reflex_analysis::cycles::stance::OrbitOptions { intervals, degree, adaptation, ..Default::default() };
    let cycle = analyse_orbit(&params, &guess, &orbit_options).map_err(|e| {
        // A simulation whose amplitude still changes a lot from period to period had not
        // settled on a cycle (a push that decays slowly above the 1e-9 rad "died out" bound
        // starts the collocation from no cycle at all): say so, with the posture's verdict.
        let unsettled = if settled.amplitude_drift > 0.05 {
            format!("; the simulated oscillation had not settled (its amplitude, {:.2e} deg, still changed by {:.0} % over three periods: it may decay){}", settled.theta_amplitude_deg, 100.0 * settled.amplitude_drift.min(99.99), posture(&params))
        } else {
            String::new()
        };
        format!("collocation from the simulated orbit (T = {:.4} s): {e}{unsettled}", settled.period)
    })?;
    let s = &cycle.summary;
    for (name, v) in [("period", s.period), ("amplitude", s.theta_amplitude_deg), ("peak force", s.peak_force_ta.max(s.peak_force_sol))] {
        finite_or_error(name, v)?;
    }
    let stable = stability_verdict(&cycle.floquet);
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
        return emit(&(serde_json::to_string_pretty(&json).map_err(|e| e.to_string())? + "\n"));
    }
    let mut out = String::new();
    let _ = writeln!(out, "limit cycle at u = {}, kp = {} 1/m, kv = {} s/m, kf = {} 1/N, tau = {} s (a_min = {})", show(params.u), show(params.kp), show(params.kv), show(params.kf), show(params.tau), show(params.a_min));
    let others = non_default_parameters(&params, &["u", "kp", "kv", "kf", "tau", "a_min"]);
    if !others.is_empty() {
        let _ = writeln!(out, "  other parameters (SI): {others}");
    }
    if let Some((re, im)) = root {
        let _ = writeln!(out, "  equilibrium: rightmost pair {re:.4} +- {im:.4}j ({:.3} Hz)", im / (2.0 * std::f64::consts::PI));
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

pub fn run_cycle_branch(options: &BranchArgs) -> Result<(), String> {
    let params = params_from(&options.parameters, options.a_min.as_deref(), BRANCH_A_MIN)?;
    let ends = [("kp", &options.kp_from, &options.kp_to), ("kv", &options.kv_from, &options.kv_to), ("tau", &options.tau_from, &options.tau_to), ("u", &options.u_from, &options.u_to)];
    let chosen: Vec<_> = ends.iter().filter(|(_, _, to)| to.is_some()).collect();
    let [&(name, from_text, to_text)] = chosen[..] else {
        return Err("give exactly one of --kp-to, --kv-to, --tau-to, --u-to (reflex-stance cycle-branch --help)".into());
    };
    let parameter = CycleParameter::parse(name).map_err(|e| e.to_string())?;
    let to = parse_number(&format!("--{name}-to"), to_text.as_deref().unwrap_or_default())?;
    let from = match from_text.as_deref() {
        None | Some("hopf") => match parameter {
            CycleParameter::Kp => {
                let kp_min = reflex_analysis::ReflexLoop::new(&params).and_then(|l| l.fold_kp()).map_err(|e| e.to_string())?;
                kp_min + 1e-6 * kp_min.abs().max(1.0)
            }
            _ => return Err(format!("--{name}-from needs a number (`hopf` is only for kp)")),
        },
        Some(text) => parse_number(&format!("--{name}-from"), text)?,
    };
    let points = count("--points", options.points.as_deref(), 50, 1, 2000)?;
    let intervals = count("--intervals", options.intervals.as_deref(), 150, 4, 1000)?;
    let hopf = find_hopf(&params, parameter, from, to).map_err(|e| e.to_string())?;
    let mut cont = stance_continuation_options(parameter, hopf.param, to, points);
    cont.intervals = intervals;
    cont.remesh_passes = count("--remesh", options.remesh.as_deref(), cont.remesh_passes, 0, 20)?;
    if cont.remesh_passes == 0 {
        cont.remesh_every = 0;
    }
    let build = |value: f64| StanceCycleSystem::new(&parameter.with(&params, value));
    let branch = continue_from_hopf(build, &hopf, &cont).map_err(|e| e.to_string())?;
    let model = StanceModel::new(params.clone());
    let rows: Vec<serde_json::Value> = branch
        .points
        .iter()
        .map(|p| {
            let s = summarise(&model, &p.orbit);
            let f = p.floquet.as_ref();
            serde_json::json!({
                name: p.param,
                "period_s": s.period,
                "frequency_hz": s.frequency_hz,
                "theta_amplitude_deg": s.theta_amplitude_deg,
                "peak_force_ta_n": s.peak_force_ta,
                "peak_force_sol_n": s.peak_force_sol,
                "dominant_multiplier": f.and_then(|f| f.multipliers.first().copied()),
                "trivial_distance": f.map(|f| f.trivial_distance),
                "unstable_multipliers": f.map(|f| f.unstable_count),
                "stable": f.and_then(stability_verdict),
            })
        })
        .collect();
    // Criticality from the direction of the branch (docs/cycles.md): `local` from the first
    // orbits (amplitudes within the tanh smoothing scale, what the first Lyapunov coefficient
    // describes), `effective` from the first orbit beyond 1 deg of theta.
    let hopf_unstable_side = {
        let probe = hopf.param + 1e-3 * hopf.param.abs().max(1e-3) * (to - hopf.param).signum();
        let re = rightmost_pair(&parameter.with(&params, probe)).map_err(|e| e.to_string())?.map_or(0.0, |r| r.0);
        if re > 0.0 { (to - hopf.param).signum() } else { -(to - hopf.param).signum() }
    };
    let side_of = |p: &reflex_analysis::cycles::BranchPoint| {
        let beyond = (p.param - hopf.param).signum() == hopf_unstable_side;
        let stable = p.floquet.as_ref().and_then(stability_verdict);
        match (beyond, stable) {
            (true, Some(true)) | (true, None) => "supercritical",
            _ => "subcritical",
        }
    };
    let local_criticality = branch.points.first().map(side_of);
    // The first Lyapunov coefficient at the Hopf point: the local answer from the cubic
    // normal form, independent of the branch (docs/cycles.md).
    let normal_form = reflex_analysis::cycles::stance::hopf_normal_form(&params, parameter, &hopf);
    let lyapunov_json = match &normal_form {
        Ok(nf) => serde_json::json!({"l1": nf.l1, "c1": {"re": nf.c1_re, "im": nf.c1_im}, "verdict": if nf.l1 < 0.0 { "supercritical" } else { "subcritical" }}),
        Err(e) => serde_json::json!({"l1": null, "error": e.to_string()}),
    };
    let lyapunov_text = match &normal_form {
        Ok(nf) => format!("first Lyapunov coefficient l1 = {:.4e} ({}, valid within the tanh smoothing scale)", nf.l1, if nf.l1 < 0.0 { "supercritical" } else { "subcritical" }),
        Err(e) => format!("first Lyapunov coefficient not computed ({e})"),
    };
    let criticality = branch.points.iter().find(|p| summarise(&model, &p.orbit).theta_amplitude_deg > 1.0).map(side_of);
    if let Some(path) = options.out.as_ref() {
        write_branch_chart(std::path::Path::new(path), name, parameter.unit(), hopf.param, hopf.omega, &rows).map_err(|e| format!("chart {path}: {e}"))?;
    }
    if options.json {
        let json = serde_json::json!({
            "params": {"u": params.u, "kp": params.kp, "kv": params.kv, "kf": params.kf, "tau": params.tau, "a_min": params.a_min},
            "parameters": parameter_map(&params),
            "parameter": name,
            "hopf": {"value": hopf.param, "omega": hopf.omega, "frequency_hz": hopf.omega / (2.0 * std::f64::consts::PI)},
            "criticality": {"local": local_criticality, "effective": criticality, "lyapunov": lyapunov_json},
            "events": branch.events,
            "stop_reason": branch.stop_reason,
            "orbits": rows,
        });
        return emit(&(serde_json::to_string_pretty(&json).map_err(|e| e.to_string())? + "\n"));
    }
    let mut out = String::new();
    let _ = writeln!(out, "Hopf point {name} = {:.6} {} ({:.4} rad/s, {:.4} Hz); {} orbits, {}", hopf.param, parameter.unit(), hopf.omega, hopf.omega / (2.0 * std::f64::consts::PI), branch.points.len(), branch.stop_reason);
    let _ = writeln!(out, "criticality: {lyapunov_text}; branch: local (first orbits) {}, effective (first orbit beyond 1 deg) {}; the verdict is the effective one", local_criticality.unwrap_or("undecided"), criticality.unwrap_or("undecided (no orbit beyond 1 deg)"));
    let _ = writeln!(out, "{:>12} {:>9} {:>8} {:>11} {:>9} {:>9} {:>9} {:>9}  stable", name, "T [s]", "f [Hz]", "theta [deg]", "F_ta [N]", "F_sol [N]", "|mu|max", "|mu0-1|");
    for (p, r) in branch.points.iter().zip(&rows) {
        let s = summarise(&model, &p.orbit);
        let f = p.floquet.as_ref();
        let verdict = match r["stable"].as_bool() {
            Some(true) => "yes",
            Some(false) => "no",
            None => "?",
        };
        let _ = writeln!(out, "{:>12.5} {:>9.5} {:>8.4} {:>11.4e} {:>9.1} {:>9.1} {:>9.5} {:>9.1e}  {verdict}", p.param, s.period, s.frequency_hz, s.theta_amplitude_deg, s.peak_force_ta, s.peak_force_sol, f.map_or(0.0, |f| f.dominant_modulus()), f.map_or(f64::NAN, |f| f.trivial_distance));
    }
    for e in &branch.events {
        let _ = writeln!(out, "event: {:?} between {name} = {:.5} and {:.5} (multiplier {:.4} {:+.4}j)", e.kind, e.param_before, e.param_after, e.multiplier.re, e.multiplier.im);
    }
    emit(&out)
}

fn write_branch_chart(path: &std::path::Path, name: &str, unit: &str, hopf_value: f64, hopf_omega: f64, rows: &[serde_json::Value]) -> Result<(), String> {
    let get = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    let xs: Vec<f64> = rows.iter().map(|r| get(r, name)).chain([hopf_value]).collect();
    let fs: Vec<f64> = rows.iter().map(|r| get(r, "frequency_hz")).chain([hopf_omega / (2.0 * std::f64::consts::PI)]).collect();
    let amps: Vec<f64> = rows.iter().map(|r| get(r, "theta_amplitude_deg")).chain([0.0]).collect();
    let range = |v: &[f64]| {
        let (lo, hi) = v.iter().filter(|x| x.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(*x), hi.max(*x)));
        let pad = 0.05 * (hi - lo).max(1e-9);
        (lo - pad)..(hi + pad)
    };
    let root = SVGBackend::new(path, (900, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (top, bottom) = root.split_vertically(350);
    let colour = |r: &serde_json::Value| match r["stable"].as_bool() {
        Some(true) => GREEN.mix(0.9),
        Some(false) => RED.mix(0.9),
        None => RGBColor(120, 120, 120).mix(0.9),
    };
    for (area, values, label) in [(&top, &fs, "clonus frequency [Hz]"), (&bottom, &amps, "theta amplitude [deg]")] {
        let mut chart = ChartBuilder::on(area)
            .caption(if label.starts_with("clonus") { "Limit cycles beyond the Hopf point (green stable, red unstable, grey undecided; cross: Hopf point)" } else { "" }, ("sans-serif", 16))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(range(&xs), range(values))
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc(format!("{name} [{unit}]")).y_desc(label).draw().map_err(|e| e.to_string())?;
        let n = rows.len();
        chart
            .draw_series(LineSeries::new((0..n).map(|i| (xs[i], values[i])).filter(|p| p.0.is_finite() && p.1.is_finite()), BLACK.mix(0.3)))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(rows.iter().enumerate().filter(|(i, _)| xs[*i].is_finite() && values[*i].is_finite()).map(|(i, r)| Circle::new((xs[i], values[i]), 3, colour(r).filled())))
            .map_err(|e| e.to_string())?;
        chart.draw_series(std::iter::once(Cross::new((hopf_value, values[n]), 6, BLUE.stroke_width(2)))).map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}

pub fn run_cycle_map(options: &MapArgs) -> Result<(), String> {
    options.parameters.refuse_assignments_to(&["kp", "kv"], "kp and kv are the map's axes (--kp-to, --kv-from, --kv-to set its window)")?;
    let params = params_from(&options.parameters, options.a_min.as_deref(), BRANCH_A_MIN)?;
    let kv_from = number("--kv-from", options.kv_from.as_deref())?.unwrap_or(10.0);
    let kv_to = number("--kv-to", options.kv_to.as_deref())?.unwrap_or(50.0);
    let kv_steps = count("--kv-steps", options.kv_steps.as_deref(), 5, 1, 50)?;
    let kp_to = number("--kp-to", options.kp_to.as_deref())?.unwrap_or(400.0);
    let kp_steps = count("--kp-steps", options.kp_steps.as_deref(), 5, 1, 50)?;
    let intervals = count("--intervals", options.intervals.as_deref(), 150, 20, 1000)?;
    if !(kv_from >= 0.0 && kv_to > kv_from) {
        return Err(format!("--kv-from {kv_from} --kv-to {kv_to}: need 0 <= kv-from < kv-to"));
    }
    if !(kp_to > 0.0 && kp_to < 1e5) {
        return Err(format!("--kp-to {kp_to} must be positive (and below 1e5)"));
    }
    let kv_values: Vec<f64> = if kv_steps == 1 { vec![kv_from] } else { (0..kv_steps).map(|i| kv_from + (kv_to - kv_from) * i as f64 / (kv_steps - 1) as f64).collect() };
    let orbit = reflex_analysis::cycles::stance::OrbitOptions { intervals, ..Default::default() };
    let map_options = reflex_analysis::cycles::stance::MapOptions { kv_values, kp_to, kp_steps, orbit };
    let points = reflex_analysis::cycles::stance::cycle_map(&params, &map_options).map_err(|e| e.to_string())?;
    let curve = reflex_analysis::hopf::hopf_branch(&params, &reflex_analysis::hopf::SweepOptions::default()).map_err(|e| e.to_string())?;
    let hopf_curve: Vec<serde_json::Value> = curve
        .hopf
        .iter()
        .filter(|h| h.kp >= curve.fold_kp.min(0.0) && h.kp <= kp_to && h.kv >= 0.0 && h.kv <= kv_to * 1.1)
        .map(|h| serde_json::json!({"kp": h.kp, "kv": h.kv, "frequency_hz": h.omega / (2.0 * std::f64::consts::PI)}))
        .collect();
    let rows: Vec<serde_json::Value> = points
        .iter()
        .map(|p| {
            serde_json::json!({
                "kp": p.kp,
                "kv": p.kv,
                "start": p.start,
                "failure": p.failure,
                "period_s": p.summary.as_ref().map(|s| s.period),
                "frequency_hz": p.summary.as_ref().map(|s| s.frequency_hz),
                "theta_amplitude_deg": p.summary.as_ref().map(|s| s.theta_amplitude_deg),
                "trivial_distance": p.floquet.as_ref().map(|f| f.trivial_distance),
                "dominant_multiplier": p.floquet.as_ref().and_then(|f| f.multipliers.first().copied()),
                "stable": p.floquet.as_ref().and_then(stability_verdict),
            })
        })
        .collect();
    if let Some(path) = options.out.as_ref() {
        write_map_chart(std::path::Path::new(path), &params, curve.fold_kp, kp_to, kv_from, kv_to, &hopf_curve, &rows).map_err(|e| format!("chart {path}: {e}"))?;
    }
    if options.json {
        let json = serde_json::json!({
            "params": {"u": params.u, "kf": params.kf, "tau": params.tau, "a_min": params.a_min},
            "parameters": parameter_map(&params),
            "fold_kp": curve.fold_kp,
            "hopf_curve": hopf_curve,
            "points": rows,
        });
        return emit(&(serde_json::to_string_pretty(&json).map_err(|e| e.to_string())? + "\n"));
    }
    let mut out = String::new();
    let _ = writeln!(out, "limit cycles over region IV (u = {}, kf = {}, tau = {} s, a_min = {}); fold line kp = {:.3}", show(params.u), show(params.kf), show(params.tau), show(params.a_min), curve.fold_kp);
    let _ = writeln!(out, "{:>9} {:>7} {:>9} {:>8} {:>11} {:>9} {:>9}  stable  start", "kp", "kv", "T [s]", "f [Hz]", "theta [deg]", "|mu|max", "|mu0-1|");
    for (p, r) in points.iter().zip(&rows) {
        match (&p.summary, &p.floquet) {
            (Some(s), Some(f)) => {
                let verdict = match r["stable"].as_bool() {
                    Some(true) => "yes",
                    Some(false) => "no",
                    None => "?",
                };
                let _ = writeln!(out, "{:>9.2} {:>7.2} {:>9.5} {:>8.4} {:>11.4} {:>9.5} {:>9.1e}  {verdict:<6}  {}", p.kp, p.kv, s.period, s.frequency_hz, s.theta_amplitude_deg, f.dominant_modulus(), f.trivial_distance, p.start.unwrap_or("-"));
            }
            _ => {
                let _ = writeln!(out, "{:>9.2} {:>7.2}  no cycle: {}", p.kp, p.kv, p.failure.as_deref().unwrap_or("?"));
            }
        }
    }
    // Rows without a Hopf point (or without region-IV points) have no points: say so rather
    // than leave the reader to count rows.
    let empty: Vec<String> = map_options.kv_values.iter().filter(|&&kv| !points.iter().any(|p| p.kv == kv)).map(|kv| format!("{kv}")).collect();
    if !empty.is_empty() {
        let _ = writeln!(out, "no points at kv = {} s/m: no Hopf point for kp in ({:.3}, {kp_to}], or no region-IV point on the row", empty.join(", "), curve.fold_kp);
    }
    emit(&out)
}

/// Colour of a frequency on a blue (low) to red (high) ramp.
fn frequency_colour(f: f64, lo: f64, hi: f64) -> HSLColor {
    let x = if hi > lo { ((f - lo) / (hi - lo)).clamp(0.0, 1.0) } else { 0.5 };
    HSLColor(0.66 * (1.0 - x), 0.85, 0.45)
}

#[allow(clippy::too_many_arguments)]
fn write_map_chart(path: &std::path::Path, params: &Params, fold_kp: f64, kp_to: f64, kv_from: f64, kv_to: f64, hopf: &[serde_json::Value], rows: &[serde_json::Value]) -> Result<(), String> {
    let get = |r: &serde_json::Value, k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    let freqs: Vec<f64> = rows.iter().map(|r| get(r, "frequency_hz")).filter(|f| f.is_finite()).collect();
    let (f_lo, f_hi) = freqs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), f| (lo.min(*f), hi.max(*f)));
    let root = SVGBackend::new(path, (900, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let caption = format!(
        "Clonus over region IV (tau = {} s, u = {}), frequency in Hz: {:.2} (blue) .. {:.2} (red); filled stable, cross unstable, hollow undecided; grey x no cycle",
        params.tau, params.u, f_lo, f_hi
    );
    let kv_pad = 0.05 * (kv_to - kv_from);
    let mut chart = ChartBuilder::on(&root)
        .caption(caption, ("sans-serif", 14))
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(fold_kp.min(0.0)..kp_to * 1.03, 0.0..kv_to + kv_pad)
        .map_err(|e| e.to_string())?;
    chart.configure_mesh().x_desc("kp [1/m]").y_desc("kv [s/m]").draw().map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(hopf.iter().map(|h| (get(h, "kp"), get(h, "kv"))).filter(|p| p.0.is_finite() && p.1.is_finite()), BLACK.stroke_width(2)))
        .map_err(|e| e.to_string())?
        .label("Hopf curve");
    chart
        .draw_series(LineSeries::new([(fold_kp, (kv_from - kv_pad).max(0.0)), (fold_kp, kv_to + kv_pad)], BLACK.mix(0.5)))
        .map_err(|e| e.to_string())?;
    for r in rows {
        let (kp, kv, f) = (get(r, "kp"), get(r, "kv"), get(r, "frequency_hz"));
        if !f.is_finite() {
            chart.draw_series(std::iter::once(Cross::new((kp, kv), 4, RGBColor(150, 150, 150).stroke_width(1)))).map_err(|e| e.to_string())?;
            continue;
        }
        let colour = frequency_colour(f, f_lo, f_hi);
        match r["stable"].as_bool() {
            Some(true) => chart.draw_series(std::iter::once(Circle::new((kp, kv), 7, colour.filled()))),
            Some(false) => chart.draw_series(std::iter::once(Cross::new((kp, kv), 7, colour.stroke_width(3)))),
            None => chart.draw_series(std::iter::once(Circle::new((kp, kv), 7, colour.stroke_width(2)))),
        }
        .map_err(|e| e.to_string())?;
        // The frequency just below the marker (offset in pixels from the data point).
        let label = EmptyElement::at((kp, kv))
            + Text::new(
                format!("{f:.2}"),
                (0, 9),
                ("sans-serif", 12).into_font().color(&BLACK).pos(plotters::style::text_anchor::Pos::new(
                    plotters::style::text_anchor::HPos::Center,
                    plotters::style::text_anchor::VPos::Top,
                )),
            );
        chart.draw_series(std::iter::once(label)).map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}
