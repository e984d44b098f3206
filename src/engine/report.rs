//! The calculated parameters (lambda_re, lambda_im, kp_min, K_ankle): the stability
//! analysis of the parameters in force, cached for the parameter set it was computed for
//! (so it is recomputed after a tunable gain changes) and kept in FMU states. Where a value
//! does not exist for a valid parameter set (no fold gain at u = 0, an excitation on its
//! clip at u = a_min or u = 1, ...), it is answered as NaN with status OK and a warning
//! message saying why (see [`super::values`]): strict importers read every variable at
//! every output point and stop at the first status above OK; errors are kept for calls that
//! are wrong.

use super::error::FmiError;
use reflex_model::Params;
use reflex_sim::variables::Reported;
use reflex_stability::StabilityReport;
use serde::{Deserialize, Serialize};

/// The stability report as cached (a serde mirror of [`StabilityReport`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct ReportValues {
    lambda_re: f64,
    lambda_im: f64,
    kp_min: f64,
    k_ankle: f64,
}

impl From<StabilityReport> for ReportValues {
    fn from(r: StabilityReport) -> Self {
        // No fold gain (saturated reflexes) is kept as NaN, so that the state format stays
        // as it is; it is never handed back (see `unavailable_message`).
        ReportValues { lambda_re: r.lambda_re, lambda_im: r.lambda_im, kp_min: r.kp_min.unwrap_or(f64::NAN), k_ankle: r.k_ankle }
    }
}

/// The report for one parameter set, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CachedReport {
    params: Params,
    result: Result<ReportValues, String>,
}

fn as_reported(values: ReportValues) -> Reported {
    Reported {
        lambda_re: values.lambda_re,
        lambda_im: values.lambda_im,
        kp_min: values.kp_min,
        k_ankle: values.k_ankle,
        ..Reported::default()
    }
}

/// The calculated parameters for `params` (from `cache`, or computed and cached), or why
/// the analysis has none for them (`Err` inside), and whether they were computed now. Only
/// a parameter set the FMU would refuse is an error of the call (`name` is the variable
/// asked for).
pub fn calculated_parameters(cache: &mut Option<CachedReport>, params: &Params, name: &'static str) -> Result<(Result<Reported, String>, bool), FmiError> {
    if let Some(report) = cache.as_ref().filter(|r| r.params == *params) {
        return Ok((report.result.clone().map(as_reported), false));
    }
    params.validate().map_err(|e| FmiError::Analysis { name, reason: e.to_string() })?;
    let result = reflex_stability::stability_report(params).map(ReportValues::from).map_err(|e| e.to_string());
    *cache = Some(CachedReport { params: params.clone(), result: result.clone() });
    Ok((result.map(as_reported), true))
}

/// Why the calculated parameters in `names` are NaN, for `function`'s log: the analysis's
/// reason, or for kp_min alone, why there is no fold gain.
pub fn unavailable_message(function: &str, names: &[&'static str], analysis_failure: Option<&str>, params: &Params) -> Option<String> {
    let listed = match names {
        [one] => format!("{one} is"),
        [init @ .., last] => format!("{} and {last} are", init.join(", ")),
        [] => return None,
    };
    Some(match analysis_failure {
        Some(reason) => {
            format!("{function}: {listed} returned as NaN: the stability analysis has no answer for this parameter set, because {reason}.")
        }
        None => {
            let reason = reflex_stability::ReflexLoop::new(params)
                .and_then(|l| l.fold_kp())
                .err()
                .map_or_else(|| "the fold gain is not a finite number".to_string(), |e| e.to_string());
            format!("{function}: {listed} returned as NaN: {reason}; lambda_re, lambda_im and K_ankle are available.")
        }
    })
}
