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
//!
//! # Where things are
//! This file: the [`DdeSystem`] trait and the [`Solver`]'s public API, with [`Solver::step`].
//! `options` (settings and their check), `error` ([`SolverError`]), `control` (error norm,
//! PI controller, initial step), `jacobian` (when `W` and its LU are reused), `switching`
//! ([`Method::Auto`]'s votes), `attempt` (one attempt by either method, then the one
//! accept / reject / non-finite path), the methods `explicit` and `rosenbrock`, `history`
//! (dense output) and `breakpoints`.

mod attempt;
mod breakpoints;
mod control;
mod error;
pub(crate) mod explicit;
pub(crate) mod history;
mod jacobian;
mod options;
pub(crate) mod rosenbrock;
mod switching;
pub mod test_problems;

pub use error::SolverError;
pub use options::{ErrorScales, Method, SolverOptions};

use attempt::{Limit, RhsWork};
use breakpoints::Breakpoints;
use control::StepController;
use history::{History, Lookup, SegmentPolynomial};
use jacobian::JacobianState;
use nalgebra::{SMatrix, SVector};
use rosenbrock::Factorization;
use serde::{Deserialize, Serialize};
use switching::MethodSwitch;


/// A DDE with one constant delay and `N` states.
pub trait DdeSystem<const N: usize> {
    /// The delay `tau` \[s\], `>= 0`.
    fn delay(&self) -> f64;
    /// `f(t, x, x(t - tau))`.
    fn rhs(&self, t: f64, x: &[f64; N], x_delayed: &[f64; N]) -> [f64; N];
    /// `df/dx` at the current state, the delayed argument held fixed.
    fn jacobian(&self, t: f64, x: &[f64; N], x_delayed: &[f64; N]) -> SMatrix<f64, N, N>;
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

/// Integrator state: current point, dense history and step-size controller. (The order of
/// the serialized fields is the FMU state blob's layout.)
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
    /// The step-size controller's memory (`control`).
    control: StepController,
    /// The step `h_w` of the LU of `I - h_w*gamma*W` in use. Stored so that a restored solver
    /// refactorises with the same `h_w` (same bits) instead of the step it happens to take.
    lu_step: Option<f64>,
    /// That LU; not serialised (recomputed from `W` and `lu_step`).
    #[serde(skip)]
    factorization: Option<Factorization<N>>,
    stats: SolverStats,
    /// The method in use in [`Method::Auto`] and the votes to switch (`switching`).
    #[serde(default)]
    switching: MethodSwitch,
    /// During an overlapping attempt (a step longer than the delay): the dense output of
    /// the previous iterate of the step, where delayed arguments after `t` are read.
    #[serde(skip)]
    overlap: Option<SegmentPolynomial<N>>,
    /// The settings (options and history span, fixed for the solver's life) passed
    /// [`Solver::validate`] once; not stored, so a loaded solver checks them again.
    #[serde(skip)]
    settings_checked: bool,
}

/// Times closer than this are the same time (a few ulps of their magnitude).
fn time_tolerance(a: f64, b: f64) -> f64 {
    4.0 * f64::EPSILON * a.abs().max(b.abs())
}

fn to_array<const N: usize>(v: &SVector<f64, N>) -> [f64; N] {
    let mut a = [0.0; N];
    a.copy_from_slice(v.as_slice());
    a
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
/// 'Figures behind code comments').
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
            control: StepController::new(),
            lu_step: None,
            factorization: None,
            stats: SolverStats::default(),
            switching: MethodSwitch::default(),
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
        self.control.h_last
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
        self.control.h_last = 0.0;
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
        self.drop_jacobian();
        self.control.err_last = 1.0;
    }

    /// Work counters.
    pub fn stats(&self) -> SolverStats {
        self.stats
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
            let f = f?;
            self.history.set_newest_right_derivative(f);
            self.derivative_current = true;
            f
        };
        let h_proposed = self.proposed_step(system, tau, &f0);

        // Where the step must not go past: the next breaking point and the stop time.
        let tol = time_tolerance(self.t, self.t);
        let next_break = self.breakpoints.next_after(self.t, tau, tol);
        let limit = match (next_break, self.stop_limit()) {
            (Some(b), Some(s)) if s <= b.time => Limit { time: s, is_source: false },
            (Some(b), _) => Limit { time: b.time, is_source: b.is_source },
            (None, Some(s)) => Limit { time: s, is_source: false },
            (None, None) => Limit { time: f64::INFINITY, is_source: false },
        };
        self.attempt_until_accepted(system, tau, &f0, h_proposed, limit)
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
