//! Step-size control: the weighted error norm, the PI controller (Gustafsson) and its
//! memory, the initial step estimate (Hairer & Wanner), and the step a rejection proposes.

use crate::attempt::RhsWork;
use crate::{DdeSystem, Solver};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};

/// With [`crate::ErrorScales`], the part of a component's error weight that rounding of its
/// value always allows (64 ulps): a weight far below the value's rounding error makes the
/// error estimate rounding noise that no step size reduces.
const ROUNDING_WEIGHT: f64 = 64.0 * f64::EPSILON;

/// Controller constants.
const SAFETY: f64 = 0.9;
const FACTOR_MIN: f64 = 0.2;
const FACTOR_MAX: f64 = 5.0;
/// PI exponents times (embedded order + 1).
const PI_BETA1: f64 = 0.7;
const PI_BETA2: f64 = 0.4;
/// A step shorter than this fraction of the proposal (a landing sliver) leaves the
/// controller as it was.
const SLIVER_FRACTION: f64 = 0.01;

/// The controller's memory. Serialized in this order, as four consecutive fields of the
/// solver were before (the FMU state blob's layout).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct StepController {
    /// Step size the controller proposes next (`None`: not yet estimated).
    pub h_next: Option<f64>,
    /// Last accepted step size.
    pub h_last: f64,
    /// Error norm of the last accepted step (PI controller memory).
    pub err_last: f64,
    /// The last step was rejected (no growth on the next one).
    pub rejected_last: bool,
}

impl StepController {
    pub fn new() -> Self {
        StepController { h_next: None, h_last: 0.0, err_last: 1.0, rejected_last: false }
    }

    /// After an attempt whose error norm `err` exceeds 1: the shorter step to try, for a
    /// method whose embedded solution has order `order_embedded`.
    #[inline]
    pub fn rejected_for_error(&mut self, h: f64, err: f64, order_embedded: u32) -> f64 {
        self.rejected_last = true;
        h * (SAFETY * err.powf(-1.0 / (order_embedded as f64 + 1.0))).max(FACTOR_MIN)
    }

    /// After an accepted step `h` (error norm `err`) that the controller proposed as
    /// `h_proposed` and that was shortened to land on a limit if `landed`: the next
    /// proposal. `keep_marginal`: keep the step when the change would be marginal (so that
    /// the Rosenbrock method keeps its LU).
    #[inline]
    pub fn accepted(&mut self, h: f64, h_proposed: f64, landed: bool, err: f64, order_embedded: u32, keep_marginal: bool) {
        let q1 = order_embedded as f64 + 1.0;
        let shortened = landed && h < h_proposed;
        if shortened && h < SLIVER_FRACTION * h_proposed {
            // A sliver landing on a limit says nothing about the proposal: keep it, and
            // keep the controller's memory (a near-zero error there once shrank the
            // next real step to a fifth).
        } else {
            // PI controller. For a step shortened to land on a limit it acts on the
            // error the proposed step would have had (the estimate scales as
            // h^(q + 1)): the tiny error of a short landing step must neither shrink
            // the next one through the PI memory nor hide a growing error.
            let (h_ref, err_ref) = if shortened { (h_proposed, err * (h_proposed / h).powf(q1)) } else { (h, err) };
            let err_floor = err_ref.max(1e-10);
            let mut factor = SAFETY * err_floor.powf(-PI_BETA1 / q1) * self.err_last.powf(PI_BETA2 / q1);
            factor = factor.clamp(FACTOR_MIN, if self.rejected_last { 1.0 } else { FACTOR_MAX });
            let mut h_new = h_ref * factor;
            // Keep the step (and its LU) when the change would be marginal.
            if (1.0..=1.2).contains(&(h_new / h)) && !landed && keep_marginal {
                h_new = h;
            }
            self.h_next = Some(h_new);
            self.err_last = err_floor;
        }
    }
}

impl<const N: usize> Solver<N> {
    /// Weighted RMS norm of the error estimate.
    pub(crate) fn error_norm(&self, err: &SVector<f64, N>, x_old: &SVector<f64, N>, x_new: &SVector<f64, N>) -> f64 {
        if N == 0 {
            return 0.0;
        }
        let rtol = self.options.rtol;
        let mut sum = 0.0;
        match &self.error_scales {
            None => {
                for i in 0..N {
                    let scale = self.options.atol + rtol * x_old[i].abs().max(x_new[i].abs());
                    let r = err[i] / scale;
                    sum += r * r;
                }
            }
            Some(s) => {
                for i in 0..N {
                    let c = s.centre[i];
                    let (a, b) = (x_old[i].abs(), x_new[i].abs());
                    let scale = rtol * (s.nominal[i] + (x_old[i] - c).abs().max((x_new[i] - c).abs())) + ROUNDING_WEIGHT * a.max(b);
                    let r = err[i] / scale;
                    sum += r * r;
                }
            }
        }
        (sum / N as f64).sqrt()
    }

    pub(crate) fn wrms(&self, v: &SVector<f64, N>, x: &SVector<f64, N>) -> f64 {
        self.error_norm(v, x, x)
    }

    /// Hairer & Wanner's initial step: an explicit Euler probe of the second derivative.
    pub(crate) fn initial_step<S: DdeSystem<N>>(&mut self, system: &S, tau: f64, f0: &SVector<f64, N>, h_cap: f64) -> f64 {
        let d0 = self.wrms(&self.x, &self.x);
        let d1 = self.wrms(f0, &self.x);
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        h0 = h0.min(h_cap);
        let x1 = self.x + f0 * h0;
        let mut work = RhsWork::new();
        let d2 = match self.eval_rhs(system, tau, self.t + h0, &x1, &mut work) {
            Ok(f1) => self.wrms(&(f1 - f0), &self.x) / h0,
            Err(_) => f64::INFINITY,
        };
        self.stats.rhs_evaluations += work.count;
        let h1 = if !d2.is_finite() {
            h0
        } else if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / (self.order() as f64 + 1.0))
        };
        (100.0 * h0).min(h1).min(h_cap).max(self.options.h_min)
    }


    /// The step the controller proposes from the current point: the fixed step, the PI
    /// controller's proposal or (on the first step) the initial estimate, capped by the
    /// method of steps and `h_max`.
    #[inline]
    pub(crate) fn proposed_step<S: DdeSystem<N>>(&mut self, system: &S, tau: f64, f0: &SVector<f64, N>) -> f64 {
        // Largest step the method of steps, h_max and (in fixed mode) the fixed step allow.
        let mut h_cap = self.options.h_max;
        if tau > 0.0 && tau >= self.options.overlap_below {
            h_cap = h_cap.min(tau);
        }
        if let Some(hf) = self.options.fixed_step {
            h_cap = h_cap.min(hf);
        }
        match (self.options.fixed_step, self.control.h_next) {
            (Some(hf), _) => hf.min(h_cap),
            (None, Some(h)) => h.min(h_cap),
            (None, None) => {
                let h = self.initial_step(system, tau, f0, h_cap);
                self.control.h_next = Some(h);
                h
            }
        }
    }
}
