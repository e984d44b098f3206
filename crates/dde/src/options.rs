//! Solver settings and their validation: [`SolverOptions`], the integration [`Method`], the
//! per-component [`ErrorScales`], and the check every setting passes before the first step
//! (and again after loading: a stored solver may have been damaged).

use crate::{DdeSystem, Solver, SolverError};
use nalgebra::SVector;
use serde::{Deserialize, Serialize};
/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverOptions {
    /// Relative tolerance of the local error estimate.
    pub rtol: f64,
    /// Absolute tolerance of the local error estimate (state units), `> 0`.
    pub atol: f64,
    /// Largest internal step, \[s\]. `f64::INFINITY` means unlimited (stored as `f64::MAX`).
    pub h_max: f64,
    /// Smallest internal step before giving up, \[s\]. Steps shortened to land on a breaking
    /// point or the stop time may be shorter.
    pub h_min: f64,
    /// Largest number of internal steps towards one stop time (one `solve_to` call, or the
    /// `step` calls after one `set_stop_time`).
    pub max_steps: usize,
    /// Accepted steps one Jacobian is used for before it is re-evaluated (1 = every step).
    #[serde(default = "default_jacobian_max_age")]
    pub jacobian_max_age: u32,
    /// Fixed step size \[s\] without error control (convergence tests). Steps are still
    /// shortened to land on breaking points and the stop time, and limited to `tau` (unless
    /// the delay is below [`Self::overlap_below`]).
    #[serde(default)]
    pub fixed_step: Option<f64>,
    /// Which method takes the steps.
    #[serde(default)]
    pub method: Method,
    /// Delays shorter than this \[s\] do not cap the step. The method of steps keeps
    /// `h <= tau`, so that every delayed argument is already in the history; for a short
    /// delay that costs `1/tau` steps per unit of time whatever the solution does. Below
    /// this bound a step may be longer than the delay: its delayed arguments that fall
    /// inside the step are taken from the step's own dense output, iterated to convergence
    /// ("overlapping" steps). 0 (the default) keeps the method of steps for every delay.
    #[serde(default)]
    pub overlap_below: f64,
}

/// Per-component error weights, for states whose values are far larger than their motion
/// (a muscle length of 0.09 that moves by 3e-4) or far smaller than one unit (a sway of
/// 1e-3 rad). Component `i`'s local error is measured against
/// `rtol * (nominal[i] + max(|x_old[i] - centre[i]|, |x_new[i] - centre[i]|))`: errors of
/// the order of `rtol` of the motion about `centre`, with `nominal` the size of motion
/// below which absolute accuracy suffices. Without them ([`Solver::new`]) the weights are
/// `atol + rtol * max(|x_old|, |x_new|)`, relative to the values themselves.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorScales<const N: usize> {
    /// Size of motion that counts as one unit of error weight, state units, each `> 0`.
    pub nominal: SVector<f64, N>,
    /// The point motion is measured from (e.g. an equilibrium), state units.
    pub centre: SVector<f64, N>,
}

impl<const N: usize> ErrorScales<N> {
    pub fn new(nominal: [f64; N], centre: [f64; N]) -> Self {
        ErrorScales { nominal: SVector::from(nominal), centre: SVector::from(centre) }
    }
}

/// The integration method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    /// ROS34PW2 always (linearly implicit, L-stable, order 3).
    #[default]
    Rosenbrock,
    /// DOPRI5 always (explicit, order 5): for non-stiff problems only.
    Explicit,
    /// DOPRI5 while the problem is not stiff, ROS34PW2 while it is, switched by DOPRI5's
    /// stiffness indicator and by the spectral radius of the Jacobian (`explicit`).
    Auto,
}

fn default_jacobian_max_age() -> u32 {
    8
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            rtol: 1e-6,
            atol: 1e-9,
            h_max: f64::INFINITY,
            h_min: 1e-12,
            max_steps: 1_000_000,
            jacobian_max_age: default_jacobian_max_age(),
            fixed_step: None,
            method: Method::Rosenbrock,
            overlap_below: 0.0,
        }
    }
}

impl<const N: usize> Solver<N> {
    /// The delay of `system`, after checking it and (on the first call) the settings.
    pub(crate) fn validate<S: DdeSystem<N>>(&mut self, system: &S) -> Result<f64, SolverError> {
        if !self.settings_checked {
            self.check_settings()?;
            self.settings_checked = true;
        }
        let tau = system.delay();
        if !(tau.is_finite() && tau >= 0.0) {
            return Err(SolverError::InvalidSetting { name: "delay", value: tau, expected: "a non-negative finite delay" });
        }
        if tau > self.max_delay {
            return Err(SolverError::DelayTooLarge { delay: tau, span: self.max_delay });
        }
        Ok(tau)
    }

    fn check_settings(&self) -> Result<(), SolverError> {
        let o = &self.options;
        let bad = |name, value, expected| Err(SolverError::InvalidSetting { name, value, expected });
        if !(o.rtol.is_finite() && o.rtol > 0.0) {
            return bad("rtol", o.rtol, "a positive finite number");
        }
        if !(o.atol.is_finite() && o.atol > 0.0) {
            return bad("atol", o.atol, "a positive finite number");
        }
        if let Some(s) = &self.error_scales {
            if let Some(v) = s.nominal.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
                return bad("error_scales.nominal", *v, "positive finite scales");
            }
            if let Some(v) = s.centre.iter().find(|v| !v.is_finite()) {
                return bad("error_scales.centre", *v, "a finite centre");
            }
        }
        if !(o.h_max > 0.0) {
            return bad("h_max", o.h_max, "a positive number");
        }
        if !(o.h_min >= 0.0 && o.h_min < o.h_max) {
            return bad("h_min", o.h_min, "a non-negative number below h_max");
        }
        if let Some(h) = o.fixed_step {
            if !(h.is_finite() && h > 0.0) {
                return bad("fixed_step", h, "a positive finite step");
            }
        }
        if !(o.overlap_below.is_finite() && o.overlap_below >= 0.0) {
            return bad("overlap_below", o.overlap_below, "a non-negative finite delay");
        }
        if !(self.max_delay.is_finite() && self.max_delay >= 0.0) {
            return bad("max_delay", self.max_delay, "a non-negative finite span");
        }
        Ok(())
    }

}
