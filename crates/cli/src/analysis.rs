//! `roots`, `chart`, `figures`: the stability analysis from the command line. clap parses
//! the options; every value is checked before use and bad input is an error message, never
//! a panic.

use reflex_analysis::figures::{gain_chart, GainChartRequest};
use reflex_analysis::roots::{rightmost_roots, RootOptions};
use reflex_analysis::ReflexLoop;
use reflex_model::Params;
use super::error::CliError;
use super::options::{list, non_default_parameters, parameter_map, range, Gains, ParameterOptions, SetOnly};
use super::progress::Ui;
use super::{emit, emit_json};
use reflex_model::show_number as show;
use std::fmt::Write as _;
use std::path::PathBuf;

/// History nodes for `roots`: more than the library default, since it lists several roots
/// and those further left need a finer discretisation to be found at all.
const CLI_NODES: usize = 24;

/// Parameters from `--set` and the command's `--NAME X` options, validated.
fn params_from<S>(options: &ParameterOptions<S>) -> Result<Params, CliError> {
    let mut p = Params::default();
    options.apply(&mut p)?;
    p.validate()?;
    Ok(p)
}

/// Rightmost characteristic roots of the upright equilibrium,
/// det(lambda I - A0 - A1 exp(-lambda tau)) = 0.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct RootsArgs {
    #[command(flatten)]
    parameters: ParameterOptions<Gains>,
    /// number of roots (conjugate pairs count once)
    #[arg(long, value_name = "N", default_value_t = 6, value_parser = clap::value_parser!(u32).range(1..=100))]
    count: u32,
    /// Chebyshev degree of the history discretisation
    #[arg(long, value_name = "N", default_value_t = CLI_NODES as u32, value_parser = clap::value_parser!(u32).range(1..=400))]
    nodes: u32,
    /// also the rightmost root of the Padé models of Appendix C ([2/3] and [3/3])
    #[arg(long)]
    pade: bool,
    /// one JSON object: {"params": {...}, "roots": [{"re", "im", "residual"}, ...]}
    #[arg(long)]
    json: bool,
}

/// Fold line and Hopf curves in the (kp, kv) plane, their special points and regions I-IV.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct ChartArgs {
    /// comma-separated delays [s] (default 0.05)
    #[arg(long, value_name = "LIST")]
    tau: Option<String>,
    /// comma-separated neural inputs (default 0.1)
    #[arg(long, value_name = "LIST")]
    u: Option<String>,
    /// comma-separated force feedback gains [1/N] (default 0)
    #[arg(long, value_name = "LIST")]
    kf: Option<String>,
    /// write the chart as SVG
    #[arg(short = 'o', value_name = "FILE")]
    out: Option<String>,
    /// write every curve as CSV
    #[arg(long, value_name = "FILE")]
    csv: Option<String>,
    /// do not shade / label regions I-IV
    #[arg(long)]
    no_regions: bool,
    /// axis window in kp (default: fits every branch)
    #[arg(long, value_name = "A,B")]
    kp_range: Option<String>,
    /// axis window in kv (default: fits every branch)
    #[arg(long, value_name = "A,B")]
    kv_range: Option<String>,
    #[command(flatten)]
    parameters: ParameterOptions<SetOnly>,
    /// one JSON object: {"fold_kp", "branches": [{"tau", "u", "kf", "fold_kp", "bogdanov_takens", "turning_point", "fold_hopf", "hopf": [...]}], "regions": [...]}
    #[arg(long)]
    json: bool,
}

/// Regenerates the paper's figures (Figs. 3-14) as SVG, with CSV of every curve and a JSON
/// summary (figures.json) of the special points.
#[derive(clap::Args)]
pub struct FiguresArgs {
    /// the directory to write into
    #[arg(short = 'o', value_name = "DIR", required = true)]
    out: PathBuf,
}

#[derive(serde::Serialize)]
struct ParamsJson {
    u: f64,
    kp: f64,
    kv: f64,
    kf: f64,
    tau: f64,
}

pub fn run_roots(options: &RootsArgs, ui: &Ui) -> Result<(), CliError> {
    let params = params_from(&options.parameters)?;
    let (count, nodes) = (options.count as usize, options.nodes as usize);
    let reflex_loop = ReflexLoop::new(&params)?;
    let dde = reflex_loop.dde_at_params()?;
    let roots = rightmost_roots(&dde, count, &RootOptions { nodes: nodes.max(count / 2) })?;
    let kp_min = reflex_loop.fold_kp().ok();
    let k_ankle = reflex_loop.ankle_stiffness(params.kp, params.kv);
    let eq = reflex_loop.equilibrium;
    let pade = if options.pade {
        let first = |order| {
            reflex_analysis::pade::pade_roots(&dde, order).map(|r| r.first().map(|l| serde_json::json!({"re": l.re, "im": l.im})))
        };
        Some(serde_json::json!({
            "2/3": first(reflex_analysis::pade::PadeOrder::TwoThree)?,
            "3/3": first(reflex_analysis::pade::PadeOrder::ThreeThree)?,
        }))
    } else {
        None
    };
    // Fewer roots than asked for: the others lie too far left to resolve.
    let missing = (roots.len() < count).then(|| format!("{} of the {count} roots asked for: the others lie too far left to resolve for tau = {} s", roots.len(), params.tau));
    if options.json {
        if let Some(note) = &missing {
            ui.warn(note);
        }
        let mut json = serde_json::json!({
            "params": ParamsJson { u: params.u, kp: params.kp, kv: params.kv, kf: params.kf, tau: params.tau },
            "parameters": parameter_map(&params),
            "roots": roots,
            "kp_min": kp_min,
            "k_ankle": k_ankle.is_finite().then_some(k_ankle),
            "equilibrium": {"activation": eq.activation, "l_ce": eq.l_ce, "force": eq.force},
        });
        if let Some(p) = &pade {
            json["pade"] = p.clone();
        }
        return emit_json(&json);
    }
    let mut out = String::new();
    let _ = writeln!(out, 
        "rightmost characteristic roots at u = {}, kp = {} 1/m, kv = {} s/m, kf = {} 1/N, tau = {} s",
        show(params.u), show(params.kp), show(params.kv), show(params.kf), show(params.tau)
    );
    let others = non_default_parameters(&params, &["u", "kp", "kv", "kf", "tau"]);
    if !others.is_empty() {
        let _ = writeln!(out, "other parameters (SI): {others}");
    }
    let _ = writeln!(out, 
        "equilibrium: activation {:.4}, l_ce = {:.3} mm, F_se = {:.2} N per muscle; kp_min = {}, K_ankle = {:.2} N.m/rad ({:.3} N.m/deg)",
        eq.activation,
        eq.l_ce * 1e3,
        eq.force,
        kp_min.map_or("none".into(), |k| format!("{k:.4} 1/m")),
        k_ankle,
        k_ankle * std::f64::consts::PI / 180.0
    );
    let _ = writeln!(out, "{:>14} {:>14} {:>10} {:>11}", "re [1/s]", "im [rad/s]", "f [Hz]", "residual");
    for r in &roots {
        let sign = if r.im > 0.0 { "±" } else { " " };
        let _ = writeln!(out, 
            "{:>14.6} {sign}{:>13.6} {:>10.4} {:>11.1e}",
            r.re,
            r.im,
            r.im / (2.0 * std::f64::consts::PI),
            r.residual
        );
    }
    if let Some(note) = missing {
        let _ = writeln!(out, "({note})");
    }
    if let Some(p) = pade {
        for order in ["2/3", "3/3"] {
            let root = &p[order];
            let _ = writeln!(out, "Padé [{order}] model (Appendix C): rightmost {:.6} ± {:.6}j", root["re"].as_f64().unwrap_or(f64::NAN), root["im"].as_f64().unwrap_or(f64::NAN));
        }
    }
    emit(&out)
}

pub fn run_chart(options: &ChartArgs) -> Result<(), CliError> {
    options.parameters.refuse_assignments_to(&["kp", "kv"], "kp and kv are the chart's axes (--kp-range, --kv-range set its window)")?;
    let base = params_from(&options.parameters)?;
    let mut request = GainChartRequest::new(base.clone());
    if let Some(t) = list("--tau", options.tau.as_deref())? {
        request.taus = t;
    }
    if let Some(u) = list("--u", options.u.as_deref())? {
        request.us = u;
    }
    if let Some(k) = list("--kf", options.kf.as_deref())? {
        request.kfs = k;
    }
    request.check().map_err(|e| match e {
        reflex_analysis::AnalysisError::InvalidInput(reason) => CliError::Usage(reason),
        other => other.into(),
    })?;
    request.regions = !options.no_regions;
    let kp_range = range("--kp-range", options.kp_range.as_deref())?;
    let kv_range = range("--kv-range", options.kv_range.as_deref())?;
    let chart_probe = if kp_range.is_some() || kv_range.is_some() {
        // Fill the missing axis from the automatic window.
        let probe = gain_chart(&GainChartRequest { regions: false, ..request.clone() })?;
        Some((kp_range.unwrap_or(probe.spec.x_range), kv_range.unwrap_or(probe.spec.y_range)))
    } else {
        None
    };
    request.window = chart_probe;
    request.title = request.default_title();
    let chart = gain_chart(&request)?;
    if let Some(path) = options.out.as_ref() {
        chart.spec.write_svg(&PathBuf::from(path))?;
    }
    if let Some(path) = options.csv.as_ref() {
        std::fs::write(path, chart.spec.to_csv()).map_err(|source| CliError::Io { action: "write", path: path.into(), source })?;
    }
    if options.json {
        return emit_json(&chart);
    }
    let mut out = String::new();
    let first = &chart.branches[0];
    let _ = writeln!(out, "fold line kp_min = {:.4} 1/m (u = {}, kf = {})", chart.fold_kp, first.u, first.kf);
    let _ = writeln!(out, 
        "{:>7} {:>6} {:>9} | {:>9} {:>8} | {:>9} {:>8} {:>8} | {:>8} {:>8} {:>6}",
        "tau[s]", "u", "kf[1/N]", "BT kp", "BT kv", "turn kp", "turn kv", "turn w", "FH kv", "FH w", "FH Hz"
    );
    for b in &chart.branches {
        let (fh_kv, fh_w, fh_hz) = b.fold_hopf.map_or(("-".into(), "-".into(), "-".into()), |f| {
            (format!("{:.3}", f.kv), format!("{:.3}", f.omega), format!("{:.3}", f.omega / (2.0 * std::f64::consts::PI)))
        });
        let _ = writeln!(out, 
            "{:>7} {:>6} {:>9.1e} | {:>9.3} {:>8.4} | {:>9.3} {:>8.3} {:>8.3} | {:>8} {:>8} {:>6}",
            b.tau, b.u, b.kf, b.bogdanov_takens.kp, b.bogdanov_takens.kv, b.turning_point.kp, b.turning_point.kv,
            b.turning_point.omega, fh_kv, fh_w, fh_hz
        );
    }
    for w in &chart.without_curves {
        let verdict = match (w.lambda_re, w.lambda_im) {
            (Some(re), Some(im)) => {
                let (root, verdict) = super::rightmost_root_and_verdict(re, im);
                format!("; its rightmost root {root} 1/s does not depend on the gains: {verdict} for every kp, kv (linearised: a lean that lifts the excitation off its clip engages the reflexes, docs/analysis.md)")
            }
            _ => String::new(),
        };
        let _ = writeln!(out, "tau = {} s, u = {}, kf = {:e} 1/N: no fold or Hopf curve: {}{verdict}", w.tau, w.u, w.kf, w.reason);
    }
    if let Some(path) = options.out.as_ref() {
        let _ = writeln!(out, "wrote {path}");
    }
    emit(&out)
}

pub fn run_figures(options: &FiguresArgs, ui: &Ui) -> Result<(), CliError> {
    let dir = &options.out;
    std::fs::create_dir_all(dir).map_err(|source| CliError::Io { action: "create", path: dir.clone(), source })?;
    let figures = reflex_analysis::figures::FIGURES;
    let progress = ui.bar(figures.len() as u64, "figures");
    let written = reflex_analysis::figures::write_all_reporting(dir, &mut |index, figure| progress.set(index as u64 + 1, figure.name))?;
    drop(progress);
    let mut out = String::new();
    for f in written {
        let _ = writeln!(out, "wrote {}", f.display());
    }
    emit(&out)
}
