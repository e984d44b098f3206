//! One step: an attempt by either method from the current point, then one accept / reject /
//! non-finite path for both. The methods differ only in what [`Solver::attempt`] runs
//! (DOPRI5, or ROS34PW2 with `W` and its LU) and in the hooks after the verdict (method
//! switching votes; a stale `W` refreshed after a rejection); both are chosen by a branch
//! on the method in force, not by dynamic dispatch.

use crate::error::{AttemptFailure, SolverError};
use crate::history::{HistoryPoint, Lookup, SegmentPolynomial};
use crate::{all_finite, as_array, explicit, rosenbrock, DdeSystem, Solver, StopReason};
use nalgebra::SVector;

/// Overlapping steps: iterations before the step is halved, and the change of the step end
/// between two iterates (in the error norm) below which the iteration has settled.
const MAX_OVERLAP_ITERATIONS: usize = 6;
const OVERLAP_TOLERANCE: f64 = 0.05;
/// Consecutive non-finite attempts (each with a step a quarter of the last) before giving up.
const MAX_NON_FINITE_RETRIES: u32 = 8;

/// The right-hand sides evaluated by one attempt (or probe), and the last delayed value it
/// looked up: stages at the same time (DOPRI5's last two, both at the step end) search the
/// history once. Made afresh for each attempt, so that the value is that of the history
/// and dense output the attempt sees.
pub(crate) struct RhsWork<const N: usize> {
    pub count: u64,
    delayed_time: f64,
    delayed: SVector<f64, N>,
}

impl<const N: usize> RhsWork<N> {
    pub fn new() -> Self {
        // NaN equals no time: the first lookup always searches.
        RhsWork { count: 0, delayed_time: f64::NAN, delayed: SVector::zeros() }
    }
}

/// What one attempt of either method proposes for the step end.
pub(crate) struct Proposal<const N: usize> {
    x_new: SVector<f64, N>,
    /// `f` at the step end: the dense output's derivative and the next step's first stage.
    f_new: SVector<f64, N>,
    /// The dense output's quartic correction (zero for ROS34PW2).
    quartic: SVector<f64, N>,
    /// The embedded error estimate.
    error: SVector<f64, N>,
    /// DOPRI5's stiffness indicator `h rho` (0 for ROS34PW2, which votes by `W`).
    h_rho: f64,
}

/// The time a step must not go past.
#[derive(Clone, Copy)]
pub(crate) struct Limit {
    /// The next breaking point or stop time the step must not pass.
    pub time: f64,
    /// The right-hand side jumps there (a marked discontinuity).
    pub is_source: bool,
}

impl<const N: usize> Solver<N> {
    /// `x(s)` from the history, `s` clamped to the current time (rounding of `t + h - tau`).
    #[inline]
    pub(crate) fn delayed(&self, s: f64) -> Result<SVector<f64, N>, AttemptFailure> {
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
    pub(crate) fn eval_rhs<S: DdeSystem<N>>(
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

    /// Runs one attempt of a step of size `h` from the current point: once if its delayed
    /// arguments all lie in the history (`h <= tau`), else as a fixed-point iteration
    /// whose delayed values inside the step come from the previous iterate's dense output
    /// (the first from the tangent at the current point), until the step end moves by less
    /// than [`OVERLAP_TOLERANCE`] in the error norm; `None` if it does not settle in
    /// [`MAX_OVERLAP_ITERATIONS`].
    #[inline(always)]
    fn overlapping(
        &mut self,
        tau: f64,
        h: f64,
        f0: &SVector<f64, N>,
        mut attempt: impl FnMut(&Self) -> Result<Proposal<N>, AttemptFailure>,
    ) -> Result<Option<Proposal<N>>, AttemptFailure> {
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
            let (x_end, f_end, quartic) = (a.x_new, a.f_new, a.quartic);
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
        self.control.rejected_last = true;
        0.5 * h
    }

    /// An attempt whose error norm `err` exceeds 1: counted, and the shorter step the
    /// controller proposes for a method whose embedded solution has order `order_embedded`.
    fn reject_for_error(&mut self, h: f64, err: f64, order_embedded: u32) -> f64 {
        self.stats.rejected_steps += 1;
        self.control.rejected_for_error(h, err, order_embedded)
    }

    /// An attempt that met a non-finite stage at `time`: counted, and a quarter of the step
    /// to try instead; an error once the retries are used up (or with a fixed step, which
    /// cannot shrink).
    fn reject_non_finite(&mut self, h: f64, time: f64, retries: &mut u32) -> Result<f64, SolverError> {
        self.stats.rejected_steps += 1;
        self.control.rejected_last = true;
        *retries += 1;
        if self.options.fixed_step.is_some() || *retries > MAX_NON_FINITE_RETRIES {
            return Err(SolverError::NonFinite { time });
        }
        Ok(0.25 * h)
    }

    /// One attempt of the method in force (`explicit`: DOPRI5) of a step `h` to `t_new`,
    /// its right-hand sides counted; `Ok(None)` if an overlapping step did not settle.
    /// ROS34PW2 uses the LU made for the step `h_w` ([`Self::factorization_for`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn attempt<S: DdeSystem<N>>(
        &mut self,
        system: &S,
        tau: f64,
        f0: &SVector<f64, N>,
        h: f64,
        t_new: f64,
        explicit: bool,
        h_w: f64,
    ) -> Result<Option<Proposal<N>>, AttemptFailure> {
        let mut count = 0;
        let outcome = if explicit {
            self.overlapping(tau, h, f0, |this| {
                let mut work = RhsWork::new();
                let a = explicit::attempt(this.t, &this.x, f0, h, |ts, xs| this.eval_rhs(system, tau, ts, xs, &mut work));
                count += work.count;
                a.map(|a| Proposal {
                    h_rho: if a.stiffness_den > 0.0 { h * a.stiffness_num / a.stiffness_den } else { 0.0 },
                    x_new: a.x_new,
                    f_new: a.f_new,
                    quartic: a.quartic,
                    error: a.error,
                })
            })
        } else {
            self.overlapping(tau, h, f0, |this| {
                let w = &this.jacobian.as_ref().expect("Jacobian set before the attempt").w;
                let lu = this.factorization.as_ref().expect("factorised before the attempt");
                let mut work = RhsWork::new();
                let outcome = rosenbrock::attempt(this.t, &this.x, f0, h, w, lu, h_w, |ts, xs| {
                    this.eval_rhs(system, tau, ts, xs, &mut work)
                })
                .and_then(|a| {
                    // With the step end's derivative (dense output, next step's first stage).
                    let f_new = this.eval_rhs(system, tau, t_new, &a.x_new, &mut work)?;
                    Ok(Proposal { x_new: a.x_new, f_new, quartic: SVector::zeros(), error: a.error, h_rho: 0.0 })
                });
                count += work.count;
                outcome
            })
        };
        self.stats.rhs_evaluations += count;
        outcome
    }

    /// Attempts steps from the current point, whose right derivative is `f0`, starting with
    /// the proposal `h_proposed`, until one is accepted: each attempt is accepted (error
    /// norm <= 1), or rejected for its error, for a non-finite stage, or for an overlapping
    /// iteration that did not settle, and the next tries a shorter step. The step lands
    /// exactly on `limit` when it reaches it.
    #[inline(always)]
    pub(crate) fn attempt_until_accepted<S: DdeSystem<N>>(
        &mut self,
        system: &S,
        tau: f64,
        f0: &SVector<f64, N>,
        mut h_proposed: f64,
        limit: Limit,
    ) -> Result<StopReason, SolverError> {
        let mut fresh_jacobian_for_this_point = false;
        let mut non_finite_retries = 0;
        // Time of the last non-finite attempt: if the step then shrinks below h_min, the
        // right-hand side is the problem, not the step size.
        let mut non_finite_at: Option<f64> = None;
        let explicit = self.explicit_active();
        let order_embedded = if explicit { explicit::ORDER_EMBEDDED } else { rosenbrock::ORDER_EMBEDDED };
        loop {
            // The approximate Jacobian W.
            if !explicit && self.needs_jacobian(fresh_jacobian_for_this_point) {
                self.refresh_jacobian(system, tau, f0)?;
                fresh_jacobian_for_this_point = true;
            }

            // Step size: land exactly on the limit; avoid a sliver step just before it.
            let remaining = limit.time - self.t;
            let (h, t_new, lands) = if remaining <= h_proposed * (1.0 + 1e-10) {
                (remaining, limit.time, true)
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

            let h_w = if explicit { 0.0 } else { self.factorization_for(h)? };
            match self.attempt(system, tau, f0, h, t_new, explicit, h_w) {
                Ok(None) => h_proposed = self.reject_overlap(h),
                Ok(Some(p)) => {
                    let err = if self.options.fixed_step.is_some() { 0.0 } else { self.error_norm(&p.error, &self.x, &p.x_new) };
                    if err <= 1.0 {
                        let h_rho = p.h_rho;
                        // (As before the split: a step towards a source that does not reach it also
                        // starts the next one afresh.)
                        self.accept(tau, t_new, h, h_proposed, lands, limit.is_source, p, err);
                        if explicit {
                            self.vote_explicit(h_rho, false);
                        } else {
                            self.vote_rosenbrock();
                        }
                        return Ok(if self.at_stop() { StopReason::StopTime } else { StopReason::InternalStep });
                    }
                    non_finite_at = None;
                    h_proposed = self.reject_for_error(h, err, order_embedded);
                    if explicit {
                        if self.vote_explicit(p.h_rho, true) {
                            // Switched to the Rosenbrock method: start this point again.
                            return self.step(system);
                        }
                    } else {
                        // Rejected: refresh a stale Jacobian once for this point.
                        self.refresh_jacobian_once(system, tau, f0, &mut fresh_jacobian_for_this_point)?;
                    }
                }
                Err(AttemptFailure::NonFinite { time }) => {
                    non_finite_at = Some(time);
                    h_proposed = self.reject_non_finite(h, time, &mut non_finite_retries)?;
                    if !explicit {
                        self.refresh_jacobian_once(system, tau, f0, &mut fresh_jacobian_for_this_point)?;
                    }
                }
                Err(other) => return Err(other.into()),
            }
        }
    }

    /// Makes the attempt `p` of a step `h` to `t_new` the current point. `landed`: the
    /// step was shortened to land on a limit, where the right-hand side jumps if
    /// `landed_on_source`.
    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        tau: f64,
        t_new: f64,
        h: f64,
        h_proposed: f64,
        landed: bool,
        landed_on_source: bool,
        p: Proposal<N>,
        err: f64,
    ) {
        // With the step's quartic correction (zero for ROS34PW2): its segment polynomial is
        // built once, here (setting the quartic afterwards built it twice per step).
        self.history.push(HistoryPoint::new(t_new, p.x_new, p.f_new, p.f_new, p.quartic));
        self.overlap = None;
        self.t = t_new;
        self.x = p.x_new;
        self.control.h_last = h;
        self.stats.steps += 1;
        self.steps_towards_stop += 1;
        if let Some(j) = &mut self.jacobian {
            j.age += 1;
        }
        self.breakpoints.prune(self.t, tau);

        if self.options.fixed_step.is_none() {
            let keep_marginal = !self.explicit_active();
            self.control.accepted(h, h_proposed, landed, err, self.embedded_order(), keep_marginal);
        }
        self.control.rejected_last = false;

        if landed_on_source {
            // The right-hand side jumps here: the next step needs f and W from the right.
            self.invalidate_derivative();
        }
    }
}
