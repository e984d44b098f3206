//! The approximate Jacobian `W` and the LU of `I - h gamma W`, and when each is reused: a
//! W-method keeps its order with any `W`, so one `W` serves up to
//! [`crate::SolverOptions::jacobian_max_age`] accepted steps (refreshed sooner on a rejected
//! step and after a discontinuity), and one LU serves while the step stays within
//! [`LU_REUSE_RATIO`] of the step it was made for.

use crate::error::SolverError;
use crate::{rosenbrock, to_array, DdeSystem, Method, Solver};
use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

/// Reuse an LU while the step is within this ratio of the one it was factorised with.
const LU_REUSE_RATIO: f64 = 1.05;

/// The approximate Jacobian `W` in use and how many accepted steps it has served.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct JacobianState<const N: usize> {
    pub w: SMatrix<f64, N, N>,
    pub age: u32,
}

impl<const N: usize> Solver<N> {
    /// Whether the next Rosenbrock attempt needs a new `W`: none yet, or the one in use has
    /// served its accepted steps (unless it was made at this very point).
    #[inline]
    pub(crate) fn needs_jacobian(&self, fresh_for_this_point: bool) -> bool {
        match &self.jacobian {
            None => true,
            Some(j) => j.age >= self.options.jacobian_max_age.max(1) && !fresh_for_this_point,
        }
    }

    /// After a rejected Rosenbrock attempt: a stale `W` is refreshed, once per point.
    #[inline]
    pub(crate) fn refresh_jacobian_once<S: DdeSystem<N>>(
        &mut self,
        system: &S,
        tau: f64,
        f0: &SVector<f64, N>,
        fresh_for_this_point: &mut bool,
    ) -> Result<(), SolverError> {
        if !*fresh_for_this_point {
            self.refresh_jacobian(system, tau, f0)?;
            *fresh_for_this_point = true;
        }
        Ok(())
    }

    /// Forgets `W` and its LU (after a discontinuity or a switch of method).
    pub(crate) fn drop_jacobian(&mut self) {
        self.jacobian = None;
        self.lu_step = None;
        self.factorization = None;
    }

    /// Evaluates `W = df/dx` at the current point. A Jacobian with non-finite entries (a
    /// system's derivative can fail where its value does not, e.g. at a kink or a saturated
    /// switch) is replaced by forward differences: any finite `W` keeps a W-method's order.
    pub(crate) fn refresh_jacobian<S: DdeSystem<N>>(&mut self, system: &S, tau: f64, f0: &SVector<f64, N>) -> Result<(), SolverError> {
        let xd = if tau > 0.0 { self.delayed(self.t - tau).map_err(SolverError::from)? } else { self.x };
        let mut w = system.jacobian(self.t, &to_array(&self.x), &to_array(&xd));
        self.stats.jacobian_evaluations += 1;
        if !w.iter().all(|v| v.is_finite()) {
            w = self.finite_difference_jacobian(system, tau, &xd, f0)?;
        }
        if self.options.method == Method::Auto {
            self.switching.w_radius = spectral_radius_estimate(&w);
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
    pub(crate) fn factorization_for(&mut self, h: f64) -> Result<f64, SolverError> {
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
