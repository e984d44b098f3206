//! Sweep rows made where the runs are made: each experiment is simulated (held steps, theta
//! recorded) and summarised by `reflex_sim::push_summary` in the same worker thread, so that
//! a sweep hands Python one row per experiment instead of a recorded run to summarise.

use crate::experiment::{self, Experiment, ExperimentError, InputTable, Run, Stepping};
use reflex_sim::push_summary::{summarise_push, Calculated, Outcome, Push, Reflexes, Response};

/// The floats of a sweep row, in the order of `ROW_FIELDS`.
pub const ROW_FIELDS: [&str; 10] = [
    "peak_sway_rad",
    "settling_time_s",
    "late_amplitude_rad",
    "sigma_fit",
    "omega_fit",
    "lambda_re",
    "lambda_im",
    "kp_min",
    "K_ankle",
    "fell_at",
];

pub type Row = (&'static str, [f64; 10]);

/// The calculated parameters as `_native.stability` gives them (NaN where none).
pub fn calculated_of(start_values: &[(String, f64)]) -> Result<Calculated, ExperimentError> {
    let params = experiment::params_of(start_values)?;
    Ok(match reflex_stability::stability_report(&params) {
        Ok(r) => Calculated { lambda_re: r.lambda_re, lambda_im: r.lambda_im, kp_min: r.kp_min.unwrap_or(f64::NAN), k_ankle: r.k_ankle },
        Err(_) => Calculated { lambda_re: f64::NAN, lambda_im: f64::NAN, kp_min: f64::NAN, k_ankle: f64::NAN },
    })
}

/// The sweep row (`reflexstance.sweep.row_of`) of a response after `push`.
pub fn row_of(response: &Response<'_>, push: &Push, reflexes: &Reflexes, calc: &Calculated) -> Row {
    let fell_at = response.fell_at;
    let s = summarise_push(response, push, reflexes, calc);
    let (sigma, omega) = match &s.fit {
        Some(Ok(fit)) => (fit.sigma, fit.omega),
        _ => (f64::NAN, f64::NAN),
    };
    let settling = if s.outcome == Outcome::Settled { s.settling_time } else { f64::NAN };
    (
        s.outcome.name(),
        [s.peak_sway, settling, s.late_amplitude, sigma, omega, calc.lambda_re, calc.lambda_im, calc.kp_min, calc.k_ankle, fell_at.unwrap_or(f64::NAN)],
    )
}

/// One pulse experiment of a sweep: its parameters, its run and its row.
pub struct PulseExperiment {
    pub experiment: Experiment,
    pub reflexes: Reflexes,
    pub calculated: Calculated,
}

impl PulseExperiment {
    /// `n` held steps of `h` with the per-step input columns, theta recorded at `tolerance`.
    pub fn new(start_values: &[(String, f64)], n: usize, h: f64, columns: &[(String, Vec<f64>)], tolerance: Option<f64>) -> Result<Self, ExperimentError> {
        let value = |name: &str, default: f64| start_values.iter().rev().find(|(n, _)| n == name).map_or(default, |(_, v)| *v);
        let time: Vec<f64> = (0..n).map(|k| k as f64 * h).collect();
        let input = if columns.is_empty() { None } else { Some(InputTable::new(time, columns.to_vec())?) };
        let (experiment, _warnings) = Experiment::new(start_values, n as f64 * h, h, input, &["theta".to_string()], tolerance, 0.0, Stepping::HeldSteps)?;
        let calculated = calculated_of(start_values)?;
        let reflexes = Reflexes { kp: value("kp", 50.0), kv: value("kv", 10.0), tau: value("tau", 0.05) };
        Ok(PulseExperiment { experiment, reflexes, calculated })
    }

    /// Simulates and summarises; theta laid on the n + 1 points k h with NaN after a fall, and
    /// the fall at the start of the step in which it happened (as `native._as_run` does).
    pub fn row(&self, n: usize, h: f64, push: &Push) -> Result<Row, ExperimentError> {
        let Run { values, rows, fell_at } = self.experiment.run()?;
        let grid = if fell_at.is_some() { rows - 1 } else { rows };
        let mut theta = vec![f64::NAN; n + 1];
        for (k, value) in theta.iter_mut().enumerate().take(grid) {
            *value = values[2 * k + 1];
        }
        let fell_step = fell_at.map(|_| (grid - 1) as f64 * h);
        Ok(row_of(&Response { theta: &theta, h, fell_at: fell_step }, push, &self.reflexes, &self.calculated))
    }
}
