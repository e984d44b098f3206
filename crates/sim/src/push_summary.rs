//! The summary of a push experiment from its recorded sway, as `experiments.push_summary`
//! and the sweep's `row_of` (python/reflexstance) compute it: peak sway, settling time, the
//! decay fit of the free response (the window chosen where the model is linear) and the
//! classification of the outcome from the simulation itself (fell, clonus, settled).
//!
//! The push is M_p = amplitude on [onset, onset + duration) (a step for duration = inf). The
//! response is theta at t_k = k h, k = 0..=n, NaN after a fall.

use crate::measures::{fit_decay, linear_sway_limit, peak, settling_time, DecayFit, FitError, Samples};

/// The push and the run's length.
#[derive(Clone, Copy, Debug)]
pub struct Push {
    /// \[N.m\]
    pub amplitude: f64,
    /// \[s\]; infinite for a step.
    pub duration: f64,
    /// \[s\]
    pub onset: f64,
    /// \[s\] end of the run.
    pub t_end: f64,
}

impl Push {
    fn is_step(&self) -> bool {
        !self.duration.is_finite()
    }

    fn end(&self) -> f64 {
        if self.is_step() { self.onset } else { self.onset + self.duration }
    }
}

/// The recorded sway: theta \[rad\] at t_k = k h, NaN after a fall; `fell_at` the start of the
/// step in which it fell.
#[derive(Clone, Copy, Debug)]
pub struct Response<'a> {
    pub theta: &'a [f64],
    /// \[s\]
    pub h: f64,
    pub fell_at: Option<f64>,
}

/// The reflex gains and delay of the run: kp \[1/m\], kv \[s/m\], tau \[s\].
#[derive(Clone, Copy, Debug)]
pub struct Reflexes {
    pub kp: f64,
    pub kv: f64,
    pub tau: f64,
}

/// The model's calculated values at the run's parameters (NaN where the analysis has none).
#[derive(Clone, Copy, Debug)]
pub struct Calculated {
    /// \[1/s\]
    pub lambda_re: f64,
    /// \[rad/s\]
    pub lambda_im: f64,
    /// \[1/m\]
    pub kp_min: f64,
    /// \[N.m/rad\]
    pub k_ankle: f64,
}

/// Settling band: this fraction of the peak's distance from the final lean.
pub const SETTLE_BAND: f64 = 0.02;
/// The late window \[s\] before the end whose largest |theta| tells clonus from decay.
pub const LATE_WINDOW: f64 = 2.0;
/// Clonus: the late oscillation is at least this fraction of the peak.
pub const CLONUS_FRACTION: f64 = 0.5;
/// Moment arm r \[m\], activation switch steepness SC and the fraction of 1/SC that bounds
/// the excitation swing of [`linear_sway_limit`] (the model's r and SC).
pub const MOMENT_ARM: f64 = 0.04;
pub const SWITCH_STEEPNESS: f64 = 1000.0;
pub const LINEAR_FRACTION: f64 = 0.1;

/// What the simulation did after the push.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// |theta| reached theta_fall.
    Fell,
    /// The oscillation in the last [`LATE_WINDOW`] is at least [`CLONUS_FRACTION`] of the peak.
    Clonus,
    Settled,
}

impl Outcome {
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Fell => "fell",
            Outcome::Clonus => "clonus",
            Outcome::Settled => "settled",
        }
    }
}

/// The measures of one push response.
#[derive(Clone, Debug)]
pub struct PushSummary {
    pub outcome: Outcome,
    /// \[rad\] signed.
    pub peak_sway: f64,
    /// \[s\]
    pub peak_time: f64,
    /// \[s\] after the push ends; NaN if it fell or is still outside the band at the end.
    pub settling_time: f64,
    /// \[rad\] largest |theta| in the late window (NaN if it fell).
    pub late_amplitude: f64,
    /// \[rad\]
    pub linear_sway_limit: f64,
    /// Whether the fit window lies where the response is linear (None: no fit tried).
    pub fit_in_linear_range: Option<bool>,
    /// None where no fit is tried (fell, unstable or non-oscillating root).
    pub fit: Option<Result<DecayFit, FitError>>,
}

/// The summary of a response after `push` for these reflexes.
pub fn summarise_push(response: &Response<'_>, push: &Push, reflexes: &Reflexes, calculated: &Calculated) -> PushSummary {
    let Response { theta, h, fell_at } = *response;
    let Reflexes { kp, kv, tau } = *reflexes;
    let s = Samples { t0: 0.0, h, y: theta };
    let push_end = push.end();
    let final_lean = if push.is_step() { push.amplitude / calculated.k_ankle } else { 0.0 };
    let (peak_sway, peak_time) = peak(s, push.onset).unwrap_or((f64::NAN, f64::NAN));
    let band = if push.is_step() { SETTLE_BAND * final_lean.abs() } else { SETTLE_BAND * (peak_sway - final_lean).abs() };
    let fell = fell_at.is_some();
    let settled_after = if fell { f64::NAN } else { settling_time(s, push_end, band, final_lean) };
    let late_amplitude = if fell {
        f64::NAN
    } else {
        let from = push.t_end - LATE_WINDOW;
        (0..theta.len()).filter(|&k| s.time(k) >= from).map(|k| theta[k].abs()).filter(|v| !v.is_nan()).fold(f64::NAN, f64::max)
    };
    let outcome = if fell {
        Outcome::Fell
    } else if late_amplitude >= CLONUS_FRACTION * peak_sway.abs() {
        Outcome::Clonus
    } else {
        Outcome::Settled
    };
    let omega = if calculated.lambda_im.is_finite() { calculated.lambda_im } else { 0.0 };
    let limit = linear_sway_limit(kp, kv, omega, MOMENT_ARM, SWITCH_STEEPNESS, LINEAR_FRACTION);
    let (mut fit, mut fit_in_linear_range) = (None, None);
    if !fell && calculated.lambda_re < 0.0 && calculated.lambda_im > 0.0 {
        let mut start = push_end + 3.0 * tau;
        if let Some(last) = (0..theta.len()).rev().find(|&k| s.time(k) >= start && (theta[k] - final_lean).abs() > limit) {
            start = s.time(last) + h;
        }
        let linear = push.t_end - start >= 3.0 * std::f64::consts::PI / calculated.lambda_im;
        if !linear {
            start = push_end + 0.5 * (push.t_end - push_end);
        }
        fit_in_linear_range = Some(linear);
        fit = Some(fit_decay(s, start, push.t_end, push.is_step()));
    }
    PushSummary {
        outcome,
        peak_sway,
        peak_time,
        settling_time: settled_after,
        late_amplitude,
        linear_sway_limit: limit,
        fit_in_linear_range,
        fit,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PULSE: Push = Push { amplitude: 1.0, duration: 0.1, onset: 1.0, t_end: 8.0 };
    const REFLEXES: Reflexes = Reflexes { kp: 50.0, kv: 10.0, tau: 0.05 };

    fn calculated(lambda_re: f64, lambda_im: f64) -> Calculated {
        Calculated { lambda_re, lambda_im, kp_min: 20.0, k_ankle: 500.0 }
    }

    /// A free response e^{sigma (t - 1.1)} sin(w (t - 1.1)) after the push.
    fn response(sigma: f64, omega: f64, h: f64) -> Vec<f64> {
        (0..=(8.0 / h).round() as usize)
            .map(|k| {
                let t = k as f64 * h - 1.1;
                if t <= 0.0 { 0.0 } else { 1e-6 * (sigma * t).exp() * (omega * t).sin() }
            })
            .collect()
    }

    #[test]
    fn a_decaying_response_settles_and_its_root_is_fitted() {
        let theta = response(-0.8, 3.0, 2e-3);
        let s = summarise_push(&Response { theta: &theta, h: 2e-3, fell_at: None }, &PULSE, &REFLEXES, &calculated(-0.8, 3.0));
        assert_eq!(s.outcome, Outcome::Settled);
        assert_eq!(s.fit_in_linear_range, Some(true));
        let fit = s.fit.unwrap().unwrap();
        assert!((fit.sigma + 0.8).abs() < 1e-9 && (fit.omega - 3.0).abs() < 1e-9, "{fit:?}");
        // The 2 % band of the peak is left for good about ln(50)/0.8 s after the push.
        assert!((s.settling_time - 50f64.ln() / 0.8).abs() < 0.5, "{}", s.settling_time);
    }

    #[test]
    fn a_growing_response_is_clonus_without_a_fit_and_a_fall_is_a_fall() {
        let theta = response(0.1, 3.0, 2e-3);
        let s = summarise_push(&Response { theta: &theta, h: 2e-3, fell_at: None }, &PULSE, &REFLEXES, &calculated(0.1, 3.0));
        assert_eq!(s.outcome, Outcome::Clonus);
        assert!(s.fit.is_none() && s.fit_in_linear_range.is_none());
        let mut fallen = theta.clone();
        fallen[2000..].fill(f64::NAN);
        let s = summarise_push(&Response { theta: &fallen, h: 2e-3, fell_at: Some(3.998) }, &PULSE, &REFLEXES, &calculated(0.1, 3.0));
        assert_eq!(s.outcome, Outcome::Fell);
        assert!(s.settling_time.is_nan() && s.late_amplitude.is_nan() && s.peak_sway.is_finite());
    }
}
