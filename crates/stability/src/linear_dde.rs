//! A linear DDE with one discrete delay, `x'(t) = A0 x(t) + A1 x(t - tau)`, and its
//! characteristic matrix
//!
//! ```text
//! Delta(lambda) = lambda I - A0 - A1 exp(-lambda tau),      det Delta(lambda) = 0
//! ```
//! whose zeros are the characteristic roots (exponents `x = v exp(lambda t)` of solutions).
//! Units: `lambda` in 1/s (imaginary part in rad/s), `tau` in s.
//!
//! Newton refinement works on `f(lambda) = det Delta(lambda)` through its logarithmic
//! derivative, `f'/f = tr(Delta^-1 Delta')` with `Delta' = I + tau A1 exp(-lambda tau)`, so the
//! step `-1 / tr(Delta^-1 Delta')` is independent of how the states are scaled (the stance
//! model mixes activations, normalised lengths and radians). The residual reported with a
//! root is its relative backward error ([`LinearDde::residual`]): 0 at an exact root, of the
//! order of the unit roundoff once converged (it can come out exactly 0 when the
//! characteristic matrix is singular in floating point).

use super::AnalysisError;
use nalgebra::{Complex, DMatrix};

pub type C64 = Complex<f64>;

/// `x'(t) = A0 x(t) + A1 x(t - tau)` with `n` states.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearDde {
    pub a0: DMatrix<f64>,
    pub a1: DMatrix<f64>,
    /// Delay, \[s\], >= 0.
    pub tau: f64,
}

/// A root after Newton refinement.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefinedRoot {
    pub lambda: C64,
    /// Relative backward error, see [`LinearDde::residual`].
    pub residual: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// Whether the Newton step fell below its tolerance.
    pub converged: bool,
}

const NEWTON_MAX_ITERATIONS: usize = 40;
const NEWTON_STEP_TOLERANCE: f64 = 1e-13;

impl LinearDde {
    /// Checks shapes, finiteness and `tau >= 0`.
    pub fn new(a0: DMatrix<f64>, a1: DMatrix<f64>, tau: f64) -> Result<Self, AnalysisError> {
        let n = a0.nrows();
        if n == 0 || a0.ncols() != n || a1.nrows() != n || a1.ncols() != n {
            return Err(AnalysisError::Numerical(format!(
                "A0 ({}x{}) and A1 ({}x{}) must be square and of equal size",
                a0.nrows(),
                a0.ncols(),
                a1.nrows(),
                a1.ncols()
            )));
        }
        if !tau.is_finite() || tau < 0.0 {
            return Err(AnalysisError::InvalidInput(format!("delay tau = {tau} s must be finite and >= 0")));
        }
        if a0.iter().chain(a1.iter()).any(|v| !v.is_finite()) {
            return Err(AnalysisError::Numerical("A0 or A1 has a non-finite entry".into()));
        }
        Ok(LinearDde { a0, a1, tau })
    }

    pub fn dim(&self) -> usize {
        self.a0.nrows()
    }

    /// `Delta(lambda) = lambda I - A0 - A1 exp(-lambda tau)`.
    pub fn characteristic_matrix(&self, lambda: C64) -> DMatrix<C64> {
        let n = self.dim();
        let delay_factor = (-lambda * self.tau).exp();
        DMatrix::from_fn(n, n, |i, j| {
            let diagonal = if i == j { lambda } else { C64::new(0.0, 0.0) };
            diagonal - C64::from(self.a0[(i, j)]) - delay_factor * self.a1[(i, j)]
        })
    }

    /// `d Delta / d lambda = I + tau A1 exp(-lambda tau)`.
    pub fn characteristic_derivative(&self, lambda: C64) -> DMatrix<C64> {
        let n = self.dim();
        let delay_factor = (-lambda * self.tau).exp() * self.tau;
        DMatrix::from_fn(n, n, |i, j| {
            let diagonal = if i == j { 1.0 } else { 0.0 };
            C64::from(diagonal) + delay_factor * self.a1[(i, j)]
        })
    }

    /// `det Delta(lambda)`.
    pub fn characteristic_function(&self, lambda: C64) -> C64 {
        self.characteristic_matrix(lambda).lu().determinant()
    }

    /// Relative backward error of `lambda` as a root (Tisseur, Linear Algebra Appl. 309
    /// (2000)): `sigma_min(Delta(lambda)) / (|lambda| + |A0| + |A1| |exp(-lambda tau)|)`, the
    /// relative size of the smallest perturbation of the coefficients that makes `lambda` an
    /// exact root (Frobenius norms). 1 if the SVD fails, so it never claims a root.
    pub fn residual(&self, lambda: C64) -> f64 {
        let delta = self.characteristic_matrix(lambda);
        let n = self.dim();
        let scale = lambda.norm() + self.a0.norm() + self.a1.norm() * (-lambda.re * self.tau).exp();
        match nalgebra::SVD::try_new(delta, false, false, f64::EPSILON, 200 * n.max(4)) {
            Some(svd) => {
                let smallest = svd.singular_values.min();
                if scale > 0.0 && smallest.is_finite() { (smallest / scale).min(1.0) } else { 1.0 }
            }
            None => 1.0,
        }
    }

    /// Newton on `det Delta` from `start`.
    pub fn refine(&self, start: C64) -> RefinedRoot {
        let mut lambda = start;
        let mut converged = false;
        let mut iterations = 0;
        while iterations < NEWTON_MAX_ITERATIONS {
            iterations += 1;
            let lu = self.characteristic_matrix(lambda).lu();
            let mut solved = self.characteristic_derivative(lambda);
            if !lu.solve_mut(&mut solved) {
                // Delta is exactly singular: lambda is a root to working precision.
                converged = true;
                break;
            }
            let log_derivative = solved.trace();
            let step = -C64::from(1.0) / log_derivative;
            if !step.re.is_finite() || !step.im.is_finite() {
                converged = log_derivative.norm().is_infinite();
                break;
            }
            lambda += step;
            if step.norm() <= NEWTON_STEP_TOLERANCE * (1.0 + lambda.norm()) {
                converged = true;
                break;
            }
        }
        RefinedRoot { lambda, residual: self.residual(lambda), iterations, converged }
    }
}
