//! A delay differential equation integrator that knows nothing of muscles.
//!
//! Solves `x'(t) = f(t, x(t), x(t - tau))` for a constant delay `tau >= 0` with a constant
//! initial function `x(t) = x0` for `t <= t0`.
//!
//! (Implementation lands with the integrator work: see the module's README in the crate docs
//! once it is there.)

use nalgebra::SMatrix;

/// A DDE with one constant delay and `N` states.
pub trait DdeSystem<const N: usize> {
    /// The delay `tau` [s], `>= 0`.
    fn delay(&self) -> f64;
    /// `f(t, x, x(t - tau))`.
    fn rhs(&self, t: f64, x: &[f64; N], x_delayed: &[f64; N]) -> [f64; N];
    /// `df/dx` at the current state, the delayed argument held fixed.
    fn jacobian(&self, t: f64, x: &[f64; N], x_delayed: &[f64; N]) -> SMatrix<f64, N, N>;
}

use serde::{Deserialize, Serialize};

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverOptions {
    /// Relative tolerance of the local error estimate.
    pub rtol: f64,
    /// Absolute tolerance of the local error estimate (state units).
    pub atol: f64,
    /// Largest internal step, [s].
    pub h_max: f64,
    /// Smallest internal step before giving up, [s].
    pub h_min: f64,
    /// Largest number of internal steps in one `solve_to` call.
    pub max_steps: usize,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions { rtol: 1e-6, atol: 1e-9, h_max: f64::INFINITY, h_min: 1e-12, max_steps: 1_000_000 }
    }
}

/// Why `step` returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// An internal step was accepted; the stop time is still ahead.
    InternalStep,
    /// The solver is exactly at the stop time.
    StopTime,
}

/// Counters of the work done.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverStats {
    pub steps: u64,
    pub rejected_steps: u64,
    pub rhs_evaluations: u64,
    pub jacobian_evaluations: u64,
    pub lu_decompositions: u64,
}

/// Why the solver stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolverError {
    #[error("step size {step:e} s fell below the minimum at t = {time} s")]
    StepSizeTooSmall { time: f64, step: f64 },
    #[error("the right-hand side is not finite at t = {time} s")]
    NonFinite { time: f64 },
    #[error("more than {steps} steps without reaching t = {target} s (at t = {time} s)")]
    TooManySteps { time: f64, target: f64, steps: usize },
    #[error("stop time {stop} s lies before the current time {time} s")]
    StopTimeInPast { time: f64, stop: f64 },
    #[error("delay {delay} s exceeds the history span {span} s")]
    DelayTooLarge { delay: f64, span: f64 },
    #[error("t = {t} s is outside the stored history [{oldest}, {newest}] s")]
    OutsideHistory { t: f64, oldest: f64, newest: f64 },
}

/// Integrator state: current point, dense history and step-size controller.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Solver<const N: usize> {
    t: f64,
}

impl<const N: usize> Solver<N> {
    pub fn new(_t0: f64, _x0: [f64; N], _max_delay: f64, _options: SolverOptions) -> Self {
        unimplemented!("integrator lands with the DDE integrator work")
    }
    pub fn t(&self) -> f64 {
        self.t
    }
    pub fn x(&self) -> [f64; N] {
        unimplemented!()
    }
    pub fn set_stop_time(&mut self, _t_stop: f64) -> Result<(), SolverError> {
        unimplemented!()
    }
    pub fn step<S: DdeSystem<N>>(&mut self, _system: &S) -> Result<StopReason, SolverError> {
        unimplemented!()
    }
    pub fn solve_to<S: DdeSystem<N>>(&mut self, _system: &S, _t_end: f64) -> Result<(), SolverError> {
        unimplemented!()
    }
    pub fn interpolate(&self, _t: f64) -> Result<[f64; N], SolverError> {
        unimplemented!()
    }
    pub fn mark_discontinuity(&mut self, _t: f64) {
        unimplemented!()
    }
    pub fn stats(&self) -> SolverStats {
        unimplemented!()
    }
}
