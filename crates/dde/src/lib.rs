//! A delay differential equation integrator that knows nothing of muscles.
//!
//! # Problem
//! `x'(t) = f(t, x(t), x(t - tau))` for `t > t0`, one constant delay `tau >= 0` \[s\] (from
//! [`DdeSystem::delay`]), and the **constant initial function** `x(t) = x0` for `t <= t0`
//! (the paper states no initial function; docs/model.md §9: a model started at an
//! equilibrium then stays there exactly until it is perturbed).
//!
//! # Method: ROS34PW2, a linearly implicit Rosenbrock-W method
//! The stance model is mildly stiff near its equilibrium and far stiffer when a muscle switches
//! off during clonus: the activation falls to its floor `a_min` (1e-5), the contractile element
//! stiffness grows like `1/a`, and the `tanh` switches (steepness 1000) sharpen. An explicit
//! method is then limited by stability, not accuracy, and needs thousands of steps per simulated
//! second; a fully implicit method needs Newton iterations. A Rosenbrock method is implicit
//! through one linear solve per stage with the same matrix `I - h gamma J`, with no iteration,
//! so its cost per step is fixed and its step size is set by accuracy alone.
//!
//! ROS34PW2 (Rang & Angermann 2005; `rosenbrock`) is
//! * **L-stable and stiffly accurate**: very stiff components are damped, not left ringing;
//! * **a W-method of order 3**: it keeps its order with *any* matrix `W` in place of the exact
//!   Jacobian. That is what lets the integrator (a) reuse a Jacobian for several steps
//!   ([`SolverOptions::jacobian_max_age`]; refreshed on a rejected step, after a discontinuity,
//!   and at that age), (b) reuse the LU factorisation of `I - h gamma W` while the step size
//!   stays within a few percent, (c) use `df/dx` with the delayed argument held fixed (the
//!   `x(t - tau)` and explicit `t` dependence are left out of `W`), and (d) still converge with
//!   order 3 when `tau = 0`, where `x(t - tau) = x(t)` and the true Jacobian would be
//!   `df/dx + df/dx_delayed`. The tests show order 3 with a deliberately wrong Jacobian;
//! * embedded order 2 for the error estimate (4 stages, 4 right-hand sides per step, plus one
//!   at the step end for the dense output, which is the next step's first stage).
//!
//! # Method: DOPRI5 while the problem is not stiff ([`Method::Auto`])
//! A stiff-capable method pays for its stability with order and linear algebra. Where the
//! step that accuracy asks for lies well inside an explicit method's stability region, the
//! explicit Dormand-Prince 5(4) pair (`explicit`; order 5, 6 right-hand sides per step,
//! FSAL, its own order-4 dense output kept in the history) needs far fewer steps and no
//! LU at all. [`Method::Auto`] switches between the two: DOPRI5 hands over to ROS34PW2 after
//! `STIFF_VOTES` consecutive steps whose stiffness indicator `h rho` (Hairer & Wanner's,
//! from the two stages at the step end) is near its stability boundary, i.e. whose size
//! was set by stability; ROS34PW2 hands back after `NONSTIFF_VOTES` consecutive steps
//! with `h rho(W)` well inside DOPRI5's region (`rho(W)` estimated from `||W^8||^(1/8)`
//! with each Jacobian). Each switch restarts the PI controller's memory. The default is
//! [`Method::Rosenbrock`]; [`Method::Explicit`] is DOPRI5 alone.
//!
//! # Delays: method of steps, and overlapping steps for short delays
//! For `tau > 0` the step is restricted to `h <= tau`, so every delayed argument
//! `t_n + c_i h - tau <= t_n` lies in the stored, accepted history and each step is an ODE step
//! (no iteration). The communication step of a caller is independent of this: it may be shorter
//! or longer than `tau`. The price is at most `1/tau` steps per second (20/s at the stance
//! model's 50 ms), which for a short delay is far more than the solution needs (1e7 steps per
//! second at 1e-7 s). So delays below [`SolverOptions::overlap_below`] do not cap the step: a
//! step longer than the delay ("overlapping") reads its delayed arguments after `t_n` from its
//! own dense output, a fixed-point iteration started from the tangent at `t_n` and repeated
//! until the step end moves by less than a twentieth of the tolerance (the iteration contracts
//! like `h` times the delayed coupling; a step whose iteration does not settle in 6 rounds is
//! halved). `tau = 0` is an ODE: the delayed argument is the current (stage) state.
//!
//! # History and breaking points
//! Accepted steps are kept as `(t, x, x')` in a ring buffer spanning at least `max_delay`
//! behind the current time (`history`); values in between come from the cubic Hermite
//! interpolant (local error `O(h^4)`), found by binary search. The solver lands exactly on the
//! derivative breaking points `t0 + k tau` and, after [`Solver::mark_discontinuity`]`(s)`, on
//! `s + k tau`, `k <= 4` (`breakpoints`), and exactly on the stop time
//! ([`Solver::set_stop_time`]) -- or, for callers that want the solution at closely spaced
//! times while the right-hand side stays the same, past it ([`Solver::set_stop_time_passing`]:
//! values up to the current time from the dense output), returning to an earlier time
//! with [`Solver::rollback_to`] if the right-hand side changes there after all.
//!
//! # Error control
//! Weighted RMS norm of the embedded error with weights `atol + rtol*max(|x_n|, |x_n+1|)`, or,
//! with per-component [`ErrorScales`] (for states whose motion is far smaller than their
//! value), `rtol*(nominal + max|x - centre|) + 64 eps |x|` ([`Solver::set_error_scales`]); a PI
//! step-size controller (Gustafsson; exponents 0.7/(q+1) and 0.4/(q+1) for an embedded order
//! q: 2 for ROS34PW2, 4 for DOPRI5), step change bounded to [0.2, 5] (no growth right after a
//! rejection), Hairer & Wanner's initial step estimate. A step shortened to land on a limit
//! is judged by the error the proposed step would have had (`err (h_proposed/h)^(q+1)`), and a
//! landing sliver (< 1 % of the proposal) leaves the controller alone: their near-zero errors
//! once shrank the next real step to a fifth through the PI memory.
//! On any error the solver stays at its last accepted step, and the call can be repeated.
//!
//! # State
//! [`Solver`] is `Clone + Serialize + Deserialize`; a restored solver continues bit-identically
//! (the LU factorisation is not stored: it is recomputed from the stored `W` and step, which
//! gives the same bits). No randomness, no hash maps.

mod breakpoints;
pub(crate) mod explicit;
pub(crate) mod history;
pub(crate) mod rosenbrock;
pub mod test_problems;

use breakpoints::Breakpoints;
use history::{History, HistoryPoint, Lookup, SegmentPolynomial};
use nalgebra::{SMatrix, SVector};
use rosenbrock::{AttemptFailure, Factorization};
use serde::{Deserialize, Serialize};

/// A DDE with one constant delay and `N` states.
pub trait DdeSystem<const N: usize> {
    /// The delay `tau` \[s\], `>= 0`.
    fn delay(&self) -> f64;
    /// `f(t, x, x(t - tau))`.
    fn rhs(&self, t: f64, x: &[f64; N], x_delayed: &[f64; N]) -> [f64; N];
    /// `df/dx` at the current state, the delayed argument held fixed.
    fn jacobian(&self, t: f64, x: &[f64; N], x_delayed: &[f64; N]) -> SMatrix<f64, N, N>;
}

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
    /// Jacobians replaced by forward differences because the system's had non-finite entries.
    #[serde(default)]
    pub finite_difference_jacobians: u64,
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
    #[error("solver setting {name} = {value} is invalid: expected {expected}")]
    InvalidSetting { name: &'static str, value: f64, expected: &'static str },
}

/// The approximate Jacobian `W` in use and how many accepted steps it has served.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct JacobianState<const N: usize> {
    w: SMatrix<f64, N, N>,
    age: u32,
}

/// Integrator state: current point, dense history and step-size controller.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Solver<const N: usize> {
    t: f64,
    x: SVector<f64, N>,
    options: SolverOptions,
    /// Per-component error weights ([`Solver::set_error_scales`]); `None`: `atol + rtol |x|`.
    error_scales: Option<ErrorScales<N>>,
    max_delay: f64,
    history: History<N>,
    breakpoints: Breakpoints,
    t_stop: Option<f64>,
    /// Steps pass the stop time instead of landing on it ([`Solver::set_stop_time_passing`]).
    #[serde(default)]
    pass_stop: bool,
    /// Accepted steps since the stop time was set (bounded by `max_steps`).
    steps_towards_stop: usize,
    /// Whether the newest history point's right derivative is `f` at the current point for the
    /// current system (false at the start and after a discontinuity).
    derivative_current: bool,
    jacobian: Option<JacobianState<N>>,
    /// Step size the controller proposes next (`None`: not yet estimated).
    h_next: Option<f64>,
    /// Last accepted step size.
    h_last: f64,
    /// Error norm of the last accepted step (PI controller memory).
    err_last: f64,
    /// The last step was rejected (no growth on the next one).
    rejected_last: bool,
    /// The step `h_w` of the LU of `I - h_w*gamma*W` in use. Stored so that a restored solver
    /// refactorises with the same `h_w` (same bits) instead of the step it happens to take.
    lu_step: Option<f64>,
    /// That LU; not serialised (recomputed from `W` and `lu_step`).
    #[serde(skip)]
    factorization: Option<Factorization<N>>,
    stats: SolverStats,
    /// In [`Method::Auto`]: the Rosenbrock method is in use (the problem was found stiff).
    #[serde(default)]
    stiff_mode: bool,
    /// Consecutive steps the current method found the other one preferable.
    #[serde(default)]
    switch_votes: u32,
    /// Spectral radius estimate of `W` (set with each Jacobian in auto mode).
    #[serde(default)]
    w_radius: f64,
    /// During an overlapping attempt (a step longer than the delay): the dense output of
    /// the previous iterate of the step, where delayed arguments after `t` are read.
    #[serde(skip)]
    overlap: Option<SegmentPolynomial<N>>,
    /// The settings (options and history span, fixed for the solver's life) passed
    /// [`Solver::validate`] once; not stored, so a loaded solver checks them again.
    #[serde(skip)]
    settings_checked: bool,
}

/// With [`ErrorScales`], the part of a component's error weight that rounding of its value
/// always allows (64 ulps): a weight far below the value's rounding error makes the error
/// estimate rounding noise that no step size reduces.
const ROUNDING_WEIGHT: f64 = 64.0 * f64::EPSILON;

/// Controller constants.
const SAFETY: f64 = 0.9;
const FACTOR_MIN: f64 = 0.2;
const FACTOR_MAX: f64 = 5.0;
/// PI exponents times (embedded order + 1).
const PI_BETA1: f64 = 0.7;
const PI_BETA2: f64 = 0.4;
/// Auto mode: DOPRI5 hands over to the Rosenbrock method after this many consecutive steps
/// with `h rho` above [`STIFF_H_RHO`] (its step set by stability, not accuracy) ... At the
/// stability limit the controller makes `h rho` oscillate around the boundary, and a
/// threshold at 0.9 of it missed whole stiff stretches of a clonus cycle depending on the
/// last ulp of an input time (10 s clonus push: 5,443 or 6,882 steps; at 0.6: 3,746 or
/// 3,740). At the reference gains DOPRI5's steps have `h rho ~ 0.5-0.7`.
const STIFF_VOTES: u32 = 3;
const STIFF_H_RHO: f64 = 0.6 * explicit::STABILITY_BOUNDARY;
/// ... and the Rosenbrock method back to DOPRI5 after this many steps whose size DOPRI5
/// could take stably with a margin (`h rho(W) <` [`NONSTIFF_H_RHO`]).
const NONSTIFF_VOTES: u32 = 10;
const NONSTIFF_H_RHO: f64 = 0.3 * explicit::STABILITY_BOUNDARY;
/// A step shorter than this fraction of the proposal (a landing sliver) leaves the
/// controller as it was.
const SLIVER_FRACTION: f64 = 0.01;
/// Overlapping steps: iterations before the step is halved, and the change of the step end
/// between two iterates (in the error norm) below which the iteration has settled.
const MAX_OVERLAP_ITERATIONS: usize = 6;
const OVERLAP_TOLERANCE: f64 = 0.05;
/// Reuse an LU while the step is within this ratio of the one it was factorised with.
const LU_REUSE_RATIO: f64 = 1.05;
/// Consecutive non-finite attempts (each with a step a quarter of the last) before giving up.
const MAX_NON_FINITE_RETRIES: u32 = 8;

/// Times closer than this are the same time (a few ulps of their magnitude).
fn time_tolerance(a: f64, b: f64) -> f64 {
    4.0 * f64::EPSILON * a.abs().max(b.abs())
}

fn to_array<const N: usize>(v: &SVector<f64, N>) -> [f64; N] {
    let mut a = [0.0; N];
    a.copy_from_slice(v.as_slice());
    a
}

/// The right-hand sides evaluated by one attempt (or probe), and the last delayed value it
/// looked up: stages at the same time (DOPRI5's last two, both at the step end) search the
/// history once. Made afresh for each attempt, so that the value is that of the history
/// and dense output the attempt sees.
struct RhsWork<const N: usize> {
    count: u64,
    delayed_time: f64,
    delayed: SVector<f64, N>,
}

impl<const N: usize> RhsWork<N> {
    fn new() -> Self {
        // NaN equals no time: the first lookup always searches.
        RhsWork { count: 0, delayed_time: f64::NAN, delayed: SVector::zeros() }
    }
}

/// The components of `v` as the array they are stored in (no copy: the right-hand side is
/// called with these six times per step).
#[inline(always)]
fn as_array<const N: usize>(v: &SVector<f64, N>) -> &[f64; N] {
    &v.data.0[0]
}

/// Whether every component is finite, without a branch per component: `|v| < inf` is
/// false for infinities and NaN, and the comparisons fold into one test (the checks of
/// each stage and each right-hand side had an early exit per component: BENCHMARKS.md,
/// 'Figures formerly quoted in code comments').
#[inline(always)]
pub(crate) fn all_finite<const N: usize>(v: &SVector<f64, N>) -> bool {
    v.iter().fold(true, |ok, c| ok & (c.abs() < f64::INFINITY))
}

impl<const N: usize> Solver<N> {
    /// A solver at `(t0, x0)` with the constant initial function `x(t) = x0` for `t <= t0`,
    /// keeping `max_delay` \[s\] of history. Invalid settings are reported by the first `step`.
    pub fn new(t0: f64, x0: [f64; N], max_delay: f64, options: SolverOptions) -> Self {
        let mut options = options;
        if options.h_max == f64::INFINITY {
            options.h_max = f64::MAX; // serialisable, same meaning
        }
        let x = SVector::<f64, N>::from(x0);
        let mut breakpoints = Breakpoints::default();
        breakpoints.add(t0);
        Solver {
            t: t0,
            x,
            options,
            error_scales: None,
            max_delay,
            history: History::new(t0, x, max_delay.max(0.0)),
            breakpoints,
            t_stop: None,
            pass_stop: false,
            steps_towards_stop: 0,
            derivative_current: false,
            jacobian: None,
            h_next: None,
            h_last: 0.0,
            err_last: 1.0,
            rejected_last: false,
            lu_step: None,
            factorization: None,
            stats: SolverStats::default(),
            stiff_mode: false,
            switch_votes: 0,
            w_radius: 0.0,
            overlap: None,
            settings_checked: false,
        }
    }

    /// Measures the local error of component `i` against `rtol * (nominal[i] + |x[i] -
    /// centre[i]|)` from the next step on ([`ErrorScales`]); `None` goes back to `atol +
    /// rtol |x|`. Checked (finite, `nominal > 0`) on the next step.
    pub fn set_error_scales(&mut self, scales: Option<ErrorScales<N>>) {
        self.error_scales = scales;
        self.settings_checked = false;
    }

    /// The per-component error weights in use, if any.
    pub fn error_scales(&self) -> Option<&ErrorScales<N>> {
        self.error_scales.as_ref()
    }

    /// Current time \[s\] (the last accepted step).
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state.
    pub fn x(&self) -> [f64; N] {
        to_array(&self.x)
    }

    /// The settings in use.
    pub fn options(&self) -> &SolverOptions {
        &self.options
    }

    /// Size of the last accepted step \[s\] (0 before the first).
    pub fn h_last(&self) -> f64 {
        self.h_last
    }

    /// Number of points held in the dense history.
    pub fn history_len(&self) -> usize {
        self.history.len()
    }

    /// Sets the time `step` stops at exactly. A stop time within a few ulps of the current time
    /// counts as reached; one before it is an error (nothing changes).
    pub fn set_stop_time(&mut self, t_stop: f64) -> Result<(), SolverError> {
        if !t_stop.is_finite() {
            return Err(SolverError::InvalidSetting { name: "stop time", value: t_stop, expected: "a finite time" });
        }
        if t_stop < self.t - time_tolerance(self.t, t_stop) {
            return Err(SolverError::StopTimeInPast { time: self.t, stop: t_stop });
        }
        self.t_stop = Some(t_stop);
        self.pass_stop = false;
        self.steps_towards_stop = 0;
        Ok(())
    }

    /// Like [`Self::set_stop_time`], but the step that reaches `t_stop` is not shortened to
    /// land on it: it is taken at the size the error control chose, its end beyond `t_stop`,
    /// and `step` reports [`StopReason::StopTime`] once the current time is at or past
    /// `t_stop`. Values up to the current time come from [`Self::interpolate`] (the cubic
    /// Hermite dense output, local error `O(h^4)` like the step itself). For callers that
    /// need the solution at closely spaced times (communication points) while the
    /// right-hand side stays the same: the step size is then set by accuracy, not by the
    /// spacing of those times. If the right-hand side does change at such a time after all,
    /// [`Self::rollback_to`] returns there first. A stop time before the current time is
    /// already reached (not an error, unlike `set_stop_time`).
    pub fn set_stop_time_passing(&mut self, t_stop: f64) -> Result<(), SolverError> {
        if !t_stop.is_finite() {
            return Err(SolverError::InvalidSetting { name: "stop time", value: t_stop, expected: "a finite time" });
        }
        self.t_stop = Some(t_stop);
        self.pass_stop = true;
        self.steps_towards_stop = 0;
        Ok(())
    }

    /// Moves the solver back to an earlier time `t` within its history: later history is
    /// dropped and, unless `t` is a stored point, the point at `t` is the Hermite dense
    /// output (value and derivative of the segment containing it). The derivative there is
    /// recomputed by the next step, the Jacobian and step size are kept (a W-method takes
    /// any `W`). The work counters are not rolled back: the dropped steps were done. At or
    /// after the current time nothing changes.
    pub fn rollback_to(&mut self, t: f64) -> Result<(), SolverError> {
        if t >= self.t - time_tolerance(self.t, t) {
            return Ok(());
        }
        // Checked before the history is cut, so that a refusal changes nothing (only a
        // damaged restored history interpolates to a non-finite value).
        if !self.interpolate(t)?.iter().all(|v| v.is_finite()) {
            return Err(SolverError::NonFinite { time: t });
        }
        let x = self.history.truncate_to(t).ok_or(SolverError::OutsideHistory {
            t,
            oldest: self.history.oldest_time(),
            newest: self.t,
        })?;
        self.t = t;
        self.x = x;
        self.derivative_current = false;
        self.h_last = 0.0;
        Ok(())
    }

    fn at_stop(&self) -> bool {
        self.t_stop.is_some_and(|s| (s - self.t).abs() <= time_tolerance(s, self.t) || s <= self.t)
    }

    /// The stop time as a limit on the next step (none when steps may pass it).
    fn stop_limit(&self) -> Option<f64> {
        if self.pass_stop { None } else { self.t_stop }
    }

    /// Integrates to `t_end` exactly.
    pub fn solve_to<S: DdeSystem<N>>(&mut self, system: &S, t_end: f64) -> Result<(), SolverError> {
        self.set_stop_time(t_end)?;
        while self.step(system)? == StopReason::InternalStep {}
        Ok(())
    }

    /// The solution at `t` within the stored history (`t <= t0` gives `x0`).
    pub fn interpolate(&self, t: f64) -> Result<[f64; N], SolverError> {
        match self.history.value(t) {
            Lookup::Value(v) => Ok(to_array(&v)),
            Lookup::TooOld { oldest } => Err(SolverError::OutsideHistory { t, oldest, newest: self.t }),
            Lookup::TooNew { newest } => {
                Err(SolverError::OutsideHistory { t, oldest: self.history.oldest_time(), newest })
            }
        }
    }

    /// Whether `t` lies inside the last step (before its end): the state at `t` may be read
    /// later from its dense output, until the solver is rolled back.
    #[inline]
    pub fn last_step_holds(&self, t: f64) -> bool {
        self.history.newest_segment_holds(t)
    }

    /// Whether every number of the stored history is finite: checked for a restored solver.
    pub fn history_is_finite(&self) -> bool {
        self.history.is_finite()
    }

    /// Component `index` of [`Self::interpolate`] (bit for bit), evaluating only that
    /// component where it can: a caller reading one output per communication point.
    /// `None` outside the stored history (where `interpolate` says why); `index < N`.
    #[inline]
    pub fn interpolate_component(&self, t: f64, index: usize) -> Option<f64> {
        self.history.component(t, index)
    }

    /// `x'(t)` of the dense output within the stored history (`t <= t0` gives 0, the
    /// constant initial function): the exact derivative of the delayed argument the
    /// integrator itself uses, for callers that need `d/dt x(t - tau)`.
    pub fn interpolate_derivative(&self, t: f64) -> Result<[f64; N], SolverError> {
        match self.history.derivative(t) {
            Lookup::Value(v) => Ok(to_array(&v)),
            Lookup::TooOld { oldest } => Err(SolverError::OutsideHistory { t, oldest, newest: self.t }),
            Lookup::TooNew { newest } => {
                Err(SolverError::OutsideHistory { t, oldest: self.history.oldest_time(), newest })
            }
        }
    }

    /// Declares that the right-hand side jumps at `t` (inputs or gains change there). At or
    /// before the current time the next step starts afresh (new `f`, new Jacobian); later
    /// times become breaking points; `t + k tau` are breaking points in every case.
    pub fn mark_discontinuity(&mut self, t: f64) {
        if !t.is_finite() {
            return;
        }
        self.breakpoints.add(t);
        if t <= self.t + time_tolerance(t, self.t) {
            self.invalidate_derivative();
        }
    }

    fn invalidate_derivative(&mut self) {
        self.derivative_current = false;
        self.jacobian = None;
        self.lu_step = None;
        self.factorization = None;
        self.err_last = 1.0;
    }

    /// Work counters.
    pub fn stats(&self) -> SolverStats {
        self.stats
    }

    /// The delay of `system`, after checking it and (on the first call) the settings.
    fn validate<S: DdeSystem<N>>(&mut self, system: &S) -> Result<f64, SolverError> {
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

    /// `x(s)` from the history, `s` clamped to the current time (rounding of `t + h - tau`).
    #[inline]
    fn delayed(&self, s: f64) -> Result<SVector<f64, N>, AttemptFailure> {
        if s > self.t {
            if let Some(segment) = &self.overlap {
                return Ok(segment.value(s));
            }
        }
        match self.history.value(s.min(self.t)) {
            Lookup::Value(v) => Ok(v),
            Lookup::TooOld { oldest } => Err(AttemptFailure::OutsideHistory { t: s, oldest, newest: self.t }),
            Lookup::TooNew { newest } => Err(AttemptFailure::OutsideHistory { t: s, oldest: self.history.oldest_time(), newest }),
        }
    }

    /// `f(t, x, x(t - tau))`, with the delayed value from the history (or `x` when `tau = 0`),
    /// counted in `work`.
    fn eval_rhs<S: DdeSystem<N>>(
        &self,
        system: &S,
        tau: f64,
        t: f64,
        x: &SVector<f64, N>,
        work: &mut RhsWork<N>,
    ) -> Result<SVector<f64, N>, AttemptFailure> {
        let xd = if tau > 0.0 {
            let s = t - tau;
            if s != work.delayed_time {
                work.delayed = self.delayed(s)?;
                work.delayed_time = s;
            }
            work.delayed
        } else {
            *x
        };
        work.count += 1;
        let f = SVector::<f64, N>::from(system.rhs(t, as_array(x), as_array(&xd)));
        if all_finite(&f) {
            Ok(f)
        } else {
            Err(AttemptFailure::NonFinite { time: t })
        }
    }

    /// An attempt whose error norm `err` exceeds 1: counted, and the shorter step the
    /// controller proposes for a method whose embedded solution has order `order_embedded`.
    fn reject_for_error(&mut self, h: f64, err: f64, order_embedded: u32) -> f64 {
        self.stats.rejected_steps += 1;
        self.rejected_last = true;
        h * (SAFETY * err.powf(-1.0 / (order_embedded as f64 + 1.0))).max(FACTOR_MIN)
    }

    /// An attempt that met a non-finite stage at `time`: counted, and a quarter of the step
    /// to try instead; an error once the retries are used up (or with a fixed step, which
    /// cannot shrink).
    fn reject_non_finite(&mut self, h: f64, time: f64, retries: &mut u32) -> Result<f64, SolverError> {
        self.stats.rejected_steps += 1;
        self.rejected_last = true;
        *retries += 1;
        if self.options.fixed_step.is_some() || *retries > MAX_NON_FINITE_RETRIES {
            return Err(SolverError::NonFinite { time });
        }
        Ok(0.25 * h)
    }

    fn failure_to_error(f: AttemptFailure) -> SolverError {
        match f {
            AttemptFailure::NonFinite { time } => SolverError::NonFinite { time },
            AttemptFailure::OutsideHistory { t, oldest, newest } => SolverError::OutsideHistory { t, oldest, newest },
        }
    }

    /// Runs one attempt of a step of size `h` from the current point: once if its delayed
    /// arguments all lie in the history (`h <= tau`), else as a fixed-point iteration
    /// whose delayed values inside the step come from the previous iterate's dense output
    /// (the first from the tangent at the current point), until the step end moves by less
    /// than [`OVERLAP_TOLERANCE`] in the error norm; `None` if it does not settle in
    /// [`MAX_OVERLAP_ITERATIONS`]. `end` gives the step end `(x, x', quartic correction)` of
    /// an attempt's result, which its dense output is built from.
    #[inline(always)]
    fn overlapping<A>(
        &mut self,
        tau: f64,
        h: f64,
        f0: &SVector<f64, N>,
        mut attempt: impl FnMut(&Self) -> Result<A, AttemptFailure>,
        end: impl Fn(&A) -> (SVector<f64, N>, SVector<f64, N>, SVector<f64, N>),
    ) -> Result<Option<A>, AttemptFailure> {
        if !(tau > 0.0 && h > tau) {
            self.overlap = None;
            return attempt(self).map(Some);
        }
        let (t0, x0, t_end) = (self.t, self.x, self.t + h);
        let tangent_end = x0 + f0 * h;
        self.overlap = Some(SegmentPolynomial::hermite(t0, &x0, f0, t_end, &tangent_end, f0, &SVector::zeros()));
        let mut previous_end: Option<SVector<f64, N>> = None;
        for _ in 0..MAX_OVERLAP_ITERATIONS {
            let a = attempt(self)?;
            let (x_end, f_end, quartic) = end(&a);
            let moved = previous_end.map(|p| self.error_norm(&(x_end - p), &x0, &x_end));
            self.overlap = Some(SegmentPolynomial::hermite(t0, &x0, f0, t_end, &x_end, &f_end, &quartic));
            if moved.is_some_and(|m| m <= OVERLAP_TOLERANCE) {
                return Ok(Some(a));
            }
            previous_end = Some(x_end);
        }
        Ok(None)
    }

    /// An overlapping attempt whose iteration did not settle: counted, and half the step
    /// (the iteration contracts like `h` times the delayed coupling).
    fn reject_overlap(&mut self, h: f64) -> f64 {
        self.stats.rejected_steps += 1;
        self.rejected_last = true;
        0.5 * h
    }

    /// Weighted RMS norm of the error estimate.
    fn error_norm(&self, err: &SVector<f64, N>, x_old: &SVector<f64, N>, x_new: &SVector<f64, N>) -> f64 {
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

    fn wrms(&self, v: &SVector<f64, N>, x: &SVector<f64, N>) -> f64 {
        self.error_norm(v, x, x)
    }

    /// Hairer & Wanner's initial step: an explicit Euler probe of the second derivative.
    fn initial_step<S: DdeSystem<N>>(&mut self, system: &S, tau: f64, f0: &SVector<f64, N>, h_cap: f64) -> f64 {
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

    /// Takes one accepted internal step, never past the stop time. On error the solver is
    /// left at its last accepted step.
    pub fn step<S: DdeSystem<N>>(&mut self, system: &S) -> Result<StopReason, SolverError> {
        let tau = self.validate(system)?;
        if self.at_stop() {
            return Ok(StopReason::StopTime);
        }
        if !self.x.iter().all(|v| v.is_finite()) || !self.t.is_finite() {
            return Err(SolverError::NonFinite { time: self.t });
        }
        if let Some(target) = self.t_stop {
            if self.steps_towards_stop >= self.options.max_steps {
                return Err(SolverError::TooManySteps { time: self.t, target, steps: self.options.max_steps });
            }
        }

        // f at the current point: the right derivative the step starts with.
        let f0 = if self.derivative_current {
            self.history.newest().dx_right
        } else {
            let mut work = RhsWork::new();
            let f = self.eval_rhs(system, tau, self.t, &self.x, &mut work);
            self.stats.rhs_evaluations += work.count;
            let f = f.map_err(Self::failure_to_error)?;
            self.history.set_newest_right_derivative(f);
            self.derivative_current = true;
            f
        };

        // Largest step the method of steps, h_max and (in fixed mode) the fixed step allow.
        let mut h_cap = self.options.h_max;
        if tau > 0.0 && tau >= self.options.overlap_below {
            h_cap = h_cap.min(tau);
        }
        if let Some(hf) = self.options.fixed_step {
            h_cap = h_cap.min(hf);
        }
        let mut h_proposed = match (self.options.fixed_step, self.h_next) {
            (Some(hf), _) => hf.min(h_cap),
            (None, Some(h)) => h.min(h_cap),
            (None, None) => {
                let h = self.initial_step(system, tau, &f0, h_cap);
                self.h_next = Some(h);
                h
            }
        };

        // Where the step must not go past: the next breaking point and the stop time.
        let tol = time_tolerance(self.t, self.t);
        let next_break = self.breakpoints.next_after(self.t, tau, tol);
        let (limit, limit_is_source) = match (next_break, self.stop_limit()) {
            (Some(b), Some(s)) if s <= b.time => (s, false),
            (Some(b), _) => (b.time, b.is_source),
            (None, Some(s)) => (s, false),
            (None, None) => (f64::INFINITY, false),
        };

        let mut fresh_jacobian_for_this_point = false;
        let mut non_finite_retries = 0;
        // Time of the last non-finite attempt: if the step then shrinks below h_min, the
        // right-hand side is the problem, not the step size.
        let mut non_finite_at: Option<f64> = None;
        let explicit = self.explicit_active();
        loop {
            // The approximate Jacobian W.
            let needs_jacobian = !explicit && match &self.jacobian {
                None => true,
                Some(j) => j.age >= self.options.jacobian_max_age.max(1) && !fresh_jacobian_for_this_point,
            };
            if needs_jacobian {
                self.refresh_jacobian(system, tau, &f0)?;
                fresh_jacobian_for_this_point = true;
            }

            // Step size: land exactly on the limit; avoid a sliver step just before it.
            let remaining = limit - self.t;
            let (h, t_new, lands) = if remaining <= h_proposed * (1.0 + 1e-10) {
                (remaining, limit, true)
            } else if self.options.fixed_step.is_none() && remaining < 2.0 * h_proposed {
                let h = 0.5 * remaining;
                (h, self.t + h, false)
            } else {
                (h_proposed, self.t + h_proposed, false)
            };
            if (!lands && h < self.options.h_min) || !(t_new > self.t) {
                return Err(match non_finite_at {
                    Some(time) => SolverError::NonFinite { time },
                    None => SolverError::StepSizeTooSmall { time: self.t, step: h },
                });
            }

            if explicit {
                let mut count = 0;
                let attempt = self.overlapping(
                    tau,
                    h,
                    &f0,
                    |this| {
                        let mut work = RhsWork::new();
                        let a = explicit::attempt(this.t, &this.x, &f0, h, |ts, xs| this.eval_rhs(system, tau, ts, xs, &mut work));
                        count += work.count;
                        a
                    },
                    |a| (a.x_new, a.f_new, a.quartic),
                );
                self.stats.rhs_evaluations += count;
                match attempt {
                    Ok(None) => h_proposed = self.reject_overlap(h),
                    Ok(Some(a)) => {
                        let err = if self.options.fixed_step.is_some() { 0.0 } else { self.error_norm(&a.error, &self.x, &a.x_new) };
                        let h_rho = if a.stiffness_den > 0.0 { h * a.stiffness_num / a.stiffness_den } else { 0.0 };
                        if err <= 1.0 {
                            self.accept(tau, t_new, h, h_proposed, lands, limit_is_source, a.x_new, a.f_new, a.quartic, err);
                            self.vote_explicit(h_rho, false);
                            return Ok(if self.at_stop() { StopReason::StopTime } else { StopReason::InternalStep });
                        }
                        non_finite_at = None;
                        h_proposed = self.reject_for_error(h, err, explicit::ORDER_EMBEDDED);
                        if self.vote_explicit(h_rho, true) {
                            // Switched to the Rosenbrock method: start this point again.
                            return self.step(system);
                        }
                    }
                    Err(AttemptFailure::NonFinite { time }) => {
                        non_finite_at = Some(time);
                        h_proposed = self.reject_non_finite(h, time, &mut non_finite_retries)?;
                    }
                    Err(other) => return Err(Self::failure_to_error(other)),
                }
                continue;
            }

            let h_w = self.factorization_for(h)?;
            let mut count = 0;
            // With the step end's derivative (dense output, next step's first stage).
            let outcome = self.overlapping(
                tau,
                h,
                &f0,
                |this| {
                    let w = &this.jacobian.as_ref().expect("Jacobian set above").w;
                    let lu = this.factorization.as_ref().expect("factorised above");
                    let mut work = RhsWork::new();
                    let outcome = rosenbrock::attempt(this.t, &this.x, &f0, h, w, lu, h_w, |ts, xs| {
                        this.eval_rhs(system, tau, ts, xs, &mut work)
                    })
                    .and_then(|a| {
                        let f_new = this.eval_rhs(system, tau, t_new, &a.x_new, &mut work)?;
                        Ok((a, f_new))
                    });
                    count += work.count;
                    outcome
                },
                |(a, f_new)| (a.x_new, *f_new, SVector::zeros()),
            );
            self.stats.rhs_evaluations += count;

            match outcome {
                Ok(None) => h_proposed = self.reject_overlap(h),
                Ok(Some((a, f_new))) => {
                    let err = if self.options.fixed_step.is_some() {
                        0.0
                    } else {
                        self.error_norm(&a.error, &self.x, &a.x_new)
                    };
                    if err <= 1.0 {
                        self.accept(tau, t_new, h, h_proposed, lands, limit_is_source, a.x_new, f_new, SVector::zeros(), err);
                        self.vote_rosenbrock();
                        return Ok(if self.at_stop() { StopReason::StopTime } else { StopReason::InternalStep });
                    }
                    // Rejected: shrink; refresh a stale Jacobian once for this point.
                    non_finite_at = None;
                    h_proposed = self.reject_for_error(h, err, rosenbrock::ORDER_EMBEDDED);
                    if !fresh_jacobian_for_this_point {
                        self.refresh_jacobian(system, tau, &f0)?;
                        fresh_jacobian_for_this_point = true;
                    }
                }
                Err(AttemptFailure::NonFinite { time }) => {
                    non_finite_at = Some(time);
                    h_proposed = self.reject_non_finite(h, time, &mut non_finite_retries)?;
                    if !fresh_jacobian_for_this_point {
                        self.refresh_jacobian(system, tau, &f0)?;
                        fresh_jacobian_for_this_point = true;
                    }
                }
                Err(other) => return Err(Self::failure_to_error(other)),
            }
        }
    }

    /// Whether DOPRI5 takes the next step.
    fn explicit_active(&self) -> bool {
        match self.options.method {
            Method::Rosenbrock => false,
            Method::Explicit => true,
            Method::Auto => !self.stiff_mode,
        }
    }

    fn order(&self) -> u32 {
        if self.explicit_active() { explicit::ORDER } else { rosenbrock::ORDER }
    }

    fn embedded_order(&self) -> u32 {
        if self.explicit_active() { explicit::ORDER_EMBEDDED } else { rosenbrock::ORDER_EMBEDDED }
    }

    /// After a DOPRI5 attempt in auto mode with stiffness indicator `h_rho`: counts the
    /// steps limited by stability and hands over to the Rosenbrock method after
    /// `STIFF_VOTES` in a row (a rejected attempt at the limit counts too). Returns whether
    /// it switched.
    fn vote_explicit(&mut self, h_rho: f64, rejected: bool) -> bool {
        if self.options.method != Method::Auto {
            return false;
        }
        if h_rho > STIFF_H_RHO {
            self.switch_votes += 1;
        } else if !rejected {
            self.switch_votes = 0;
        }
        if self.switch_votes >= STIFF_VOTES {
            self.stiff_mode = true;
            self.switch_votes = 0;
            self.err_last = 1.0;
            self.rejected_last = false;
            self.jacobian = None;
            self.lu_step = None;
            self.factorization = None;
            return true;
        }
        false
    }

    /// After an accepted Rosenbrock step in auto mode: hands back to DOPRI5 once the
    /// proposed steps lie well inside its stability region for `NONSTIFF_VOTES` steps.
    fn vote_rosenbrock(&mut self) {
        if self.options.method != Method::Auto || !self.stiff_mode {
            return;
        }
        let h = self.h_next.unwrap_or(self.h_last);
        if h * self.w_radius < NONSTIFF_H_RHO {
            self.switch_votes += 1;
        } else {
            self.switch_votes = 0;
        }
        if self.switch_votes >= NONSTIFF_VOTES {
            self.stiff_mode = false;
            self.switch_votes = 0;
            self.err_last = 1.0;
        }
    }

    /// Evaluates `W = df/dx` at the current point. A Jacobian with non-finite entries (a
    /// system's derivative can fail where its value does not, e.g. at a kink or a saturated
    /// switch) is replaced by forward differences: any finite `W` keeps a W-method's order.
    fn refresh_jacobian<S: DdeSystem<N>>(&mut self, system: &S, tau: f64, f0: &SVector<f64, N>) -> Result<(), SolverError> {
        let xd = if tau > 0.0 { self.delayed(self.t - tau).map_err(Self::failure_to_error)? } else { self.x };
        let mut w = system.jacobian(self.t, &to_array(&self.x), &to_array(&xd));
        self.stats.jacobian_evaluations += 1;
        if !w.iter().all(|v| v.is_finite()) {
            w = self.finite_difference_jacobian(system, tau, &xd, f0)?;
        }
        if self.options.method == Method::Auto {
            self.w_radius = spectral_radius_estimate(&w);
        }
        self.jacobian = Some(JacobianState { w, age: 0 });
        self.lu_step = None;
        self.factorization = None;
        Ok(())
    }

    fn finite_difference_jacobian<S: DdeSystem<N>>(
        &mut self,
        system: &S,
        tau: f64,
        xd: &SVector<f64, N>,
        f0: &SVector<f64, N>,
    ) -> Result<SMatrix<f64, N, N>, SolverError> {
        self.stats.finite_difference_jacobians += 1;
        let floor = (self.options.atol / self.options.rtol).max(1e-8);
        let mut w = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            let mut xp = self.x;
            let delta = f64::EPSILON.sqrt() * self.x[j].abs().max(floor);
            xp[j] += delta;
            let delta = xp[j] - self.x[j]; // the increment actually represented
            // With tau = 0 the delayed argument is the state itself and moves with it.
            let xdp = if tau > 0.0 { *xd } else { xp };
            self.stats.rhs_evaluations += 1;
            let fp = SVector::<f64, N>::from(system.rhs(self.t, &to_array(&xp), &to_array(&xdp)));
            w.set_column(j, &((fp - f0) / delta));
        }
        if w.iter().all(|v| v.is_finite()) {
            Ok(w)
        } else {
            Err(SolverError::NonFinite { time: self.t })
        }
    }

    /// The LU of `I - h_w*gamma*W` for a step `h`: the cached one if `h_w` is within
    /// [`LU_REUSE_RATIO`] of `h` (a W-method tolerates the implied `W_eff = (h_w/h) W`).
    /// Returns `h_w`; the factorisation is then `self.factorization` (borrowed by the step,
    /// not copied: a 6x6 LU per attempt was a visible memmove in the profile).
    fn factorization_for(&mut self, h: f64) -> Result<f64, SolverError> {
        let w = &self.jacobian.as_ref().expect("Jacobian evaluated before factorising").w;
        if let Some(h_w) = self.lu_step {
            let ratio = h / h_w;
            if ratio <= LU_REUSE_RATIO && ratio >= 1.0 / LU_REUSE_RATIO {
                if self.factorization.is_none() {
                    // Restored from a snapshot: the same matrix, so the same bits (not counted
                    // again; the original solver counted it when it was made).
                    self.factorization = rosenbrock::factorize(w, h_w);
                }
                if self.factorization.is_some() {
                    return Ok(h_w);
                }
            }
        }
        self.stats.lu_decompositions += 1;
        match rosenbrock::factorize(w, h) {
            Some(lu) => {
                self.lu_step = Some(h);
                self.factorization = Some(lu);
                Ok(h)
            }
            None => {
                self.lu_step = None;
                self.factorization = None;
                Err(SolverError::NonFinite { time: self.t })
            }
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        tau: f64,
        t_new: f64,
        h: f64,
        h_proposed: f64,
        landed: bool,
        landed_on_source: bool,
        x_new: SVector<f64, N>,
        f_new: SVector<f64, N>,
        quartic: SVector<f64, N>,
        err: f64,
    ) {
        // With the step's quartic correction (zero for ROS34PW2): its segment polynomial is
        // built once, here (setting the quartic afterwards built it twice per step).
        self.history.push(HistoryPoint::new(t_new, x_new, f_new, f_new, quartic));
        self.overlap = None;
        self.t = t_new;
        self.x = x_new;
        self.h_last = h;
        self.stats.steps += 1;
        self.steps_towards_stop += 1;
        if let Some(j) = &mut self.jacobian {
            j.age += 1;
        }
        self.breakpoints.prune(self.t, tau);

        if self.options.fixed_step.is_none() {
            let q1 = self.embedded_order() as f64 + 1.0;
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
                if (1.0..=1.2).contains(&(h_new / h)) && !landed && !self.explicit_active() {
                    h_new = h;
                }
                self.h_next = Some(h_new);
                self.err_last = err_floor;
            }
        }
        self.rejected_last = false;

        if landed_on_source {
            // The right-hand side jumps here: the next step needs f and W from the right.
            self.invalidate_derivative();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use test_problems::NegativeFeedback;

    fn exact(t: f64) -> f64 {
        NegativeFeedback::exact(t)
    }

    #[test]
    fn settings_are_checked_on_every_step_until_they_pass_and_again_after_loading() {
        let system = NegativeFeedback;
        let bad = SolverOptions { rtol: -1.0, ..SolverOptions::default() };
        let mut solver = Solver::new(0.0, [1.0], 1.0, bad);
        solver.set_stop_time(0.5).unwrap();
        for _ in 0..2 {
            assert!(matches!(solver.step(&system), Err(SolverError::InvalidSetting { name: "rtol", .. })));
        }
        // A valid solver steps; the same state loaded with a damaged setting is refused.
        let mut good = Solver::new(0.0, [1.0], 1.0, SolverOptions::default());
        good.set_stop_time(0.5).unwrap();
        good.step(&system).unwrap();
        let mut stored: serde_json::Value = serde_json::to_value(&good).unwrap();
        stored["options"]["atol"] = serde_json::json!(0.0);
        let mut loaded: Solver<1> = serde_json::from_value(stored).unwrap();
        assert!(matches!(loaded.step(&system), Err(SolverError::InvalidSetting { name: "atol", .. })));
        // And a delay beyond the history span is refused on any step, checked or not.
        struct LongDelay;
        impl DdeSystem<1> for LongDelay {
            fn delay(&self) -> f64 {
                2.0
            }
            fn rhs(&self, _: f64, x: &[f64; 1], _: &[f64; 1]) -> [f64; 1] {
                [-x[0]]
            }
            fn jacobian(&self, _: f64, _: &[f64; 1], _: &[f64; 1]) -> SMatrix<f64, 1, 1> {
                SMatrix::<f64, 1, 1>::new(-1.0)
            }
        }
        assert!(matches!(good.step(&LongDelay), Err(SolverError::DelayTooLarge { .. })));
    }

    #[test]
    fn error_scales_hold_a_small_motion_on_a_large_value_to_the_tolerance() {
        // x' = -(x - 1): x = 1 + 1e-4 e^-t, a motion 1e-4 on a value 1 (like a CE length).
        struct Offset;
        impl DdeSystem<1> for Offset {
            fn delay(&self) -> f64 {
                0.0
            }
            fn rhs(&self, _: f64, x: &[f64; 1], _: &[f64; 1]) -> [f64; 1] {
                [-(x[0] - 1.0)]
            }
            fn jacobian(&self, _: f64, _: &[f64; 1], _: &[f64; 1]) -> SMatrix<f64, 1, 1> {
                SMatrix::<f64, 1, 1>::new(-1.0)
            }
        }
        let motion = 1e-4;
        let rtol = 1e-4;
        let error = |scales: Option<ErrorScales<1>>| {
            let options = SolverOptions { rtol, atol: rtol * 1e-3, method: Method::Explicit, ..SolverOptions::default() };
            let mut solver = Solver::new(0.0, [1.0 + motion], 1.0, options);
            solver.set_error_scales(scales);
            solver.solve_to(&Offset, 3.0).unwrap();
            (solver.x()[0] - (1.0 + motion * (-3.0f64).exp())).abs() / motion
        };
        let by_value = error(None);
        let by_motion = error(Some(ErrorScales::new([motion], [1.0])));
        assert!(by_motion <= rtol, "error {by_motion:e} of the motion with scales");
        assert!(by_value > 10.0 * by_motion, "without scales {by_value:e}, with {by_motion:e}");
        // Scales that are not positive and finite are refused on the next step.
        let mut solver = Solver::new(0.0, [1.0], 1.0, SolverOptions::default());
        solver.set_error_scales(Some(ErrorScales::new([0.0], [1.0])));
        solver.set_stop_time(1.0).unwrap();
        assert!(matches!(solver.step(&Offset), Err(SolverError::InvalidSetting { name: "error_scales.nominal", .. })));
    }

    #[test]
    fn passing_the_stop_time_and_rolling_back_to_it() {
        let options = SolverOptions { rtol: 1e-10, atol: 1e-12, ..SolverOptions::default() };
        let mut solver = Solver::new(0.0, [1.0], 1.0, options);
        let system = NegativeFeedback;
        // Passing: the solver ends at or beyond 0.37 and the dense output gives the value there.
        solver.set_stop_time_passing(0.37).unwrap();
        while solver.step(&system).unwrap() == StopReason::InternalStep {}
        assert!(solver.t() >= 0.37);
        assert!((solver.interpolate(0.37).unwrap()[0] - exact(0.37)).abs() < 1e-12);
        // A stop time already passed is reached at once, without a step.
        let steps = solver.stats().steps;
        solver.set_stop_time_passing(0.2).unwrap();
        assert_eq!(solver.step(&system).unwrap(), StopReason::StopTime);
        assert_eq!(solver.stats().steps, steps);
        // Back to 0.37 (between stored points when the step passed it), then on to 1.5 exactly.
        solver.rollback_to(0.37).unwrap();
        assert_eq!(solver.t(), 0.37);
        assert!((solver.x()[0] - exact(0.37)).abs() < 1e-12);
        solver.solve_to(&system, 1.5).unwrap();
        assert_eq!(solver.t(), 1.5);
        assert!((solver.x()[0] - exact(1.5)).abs() < 1e-9, "{}", solver.x()[0] - exact(1.5));
        // Rolling back before the kept history is an error that changes nothing.
        assert!(matches!(solver.rollback_to(-0.5), Err(SolverError::OutsideHistory { .. })));
        assert_eq!(solver.t(), 1.5);
    }
}

/// `||W^8||_F^(1/8)`: an upper estimate of the spectral radius of `W` (Gelfand's formula,
/// within a factor `N^(1/8)` above it for a normal matrix), from three squarings.
fn spectral_radius_estimate<const N: usize>(w: &SMatrix<f64, N, N>) -> f64 {
    let scale = w.amax();
    if !(scale > 0.0 && scale.is_finite()) {
        return 0.0;
    }
    let mut m = w / scale;
    for _ in 0..3 {
        m = m * m;
    }
    scale * m.norm().powf(1.0 / 8.0)
}
