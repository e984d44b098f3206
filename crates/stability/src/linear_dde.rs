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
//! root is its relative backward error ([`LinearDde::residual`]): of the order of the unit
//! roundoff once converged (measured, so never exactly 0 unless `Delta` has an exactly
//! zero null vector), large at a point that is no root.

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
    /// exact root (Frobenius norms). 1 if it cannot be computed, so it never claims a root.
    ///
    /// `sigma_min` is measured, not thresholded: an SVD sets singular values below
    /// `eps * max|Delta_ij|` to exactly 0, which at every converged root reported a residual
    /// of 0 (the reference root's is ~4e-16). So it is `|Delta v| / |v|` for the SVD's
    /// smallest right singular vector `v`, polished by inverse iteration on `Delta^H Delta`
    /// (each iterate's value is an upper bound of `sigma_min`; the smallest is kept).
    pub fn residual(&self, lambda: C64) -> f64 {
        let delta = self.characteristic_matrix(lambda);
        let scale = lambda.norm() + self.a0.norm() + self.a1.norm() * (-lambda.re * self.tau).exp();
        match smallest_singular_value(&delta) {
            Some(smallest) if scale > 0.0 && scale.is_finite() && smallest.is_finite() => (smallest / scale).min(1.0),
            _ => 1.0,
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

/// Inverse-iteration rounds after the SVD: its singular vector is accurate to rounding
/// already; two rounds recover the last digits near an exactly singular `Delta`.
const INVERSE_ITERATIONS: usize = 2;

/// `min |Delta v| / |v|` over the SVD's smallest right singular vector and its
/// inverse-iteration refinements: the smallest singular value of `delta`, measured to
/// rounding (`|Delta v|` carries an absolute error of ~`n eps |Delta|`), not set to 0 below
/// a threshold. `None` if the SVD fails or `delta` is not finite.
pub(crate) fn smallest_singular_value(delta: &DMatrix<C64>) -> Option<f64> {
    if delta.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return None;
    }
    let n = delta.nrows();
    let svd = nalgebra::SVD::try_new(delta.clone(), false, true, f64::EPSILON, 200 * n.max(4))?;
    let v_t = svd.v_t.as_ref()?;
    let (k, _) = svd.singular_values.argmin();
    let mut v = v_t.row(k).adjoint();
    let measure = |v: &nalgebra::DVector<C64>| {
        let norm = v.norm();
        if norm > 0.0 && norm.is_finite() { Some((delta * v).norm() / norm) } else { None }
    };
    let mut smallest = measure(&v)?;
    let (lu, lu_adjoint) = (delta.clone().lu(), delta.adjoint().lu());
    for _ in 0..INVERSE_ITERATIONS {
        // v <- (Delta^H Delta)^-1 v, normalised; an exactly singular factor ends the polish.
        let Some(w) = lu_adjoint.solve(&v).and_then(|y| lu.solve(&y)) else { break };
        let norm = w.norm();
        if !(norm > 0.0 && norm.is_finite()) {
            break;
        }
        v = w / C64::from(norm);
        if let Some(value) = measure(&v) {
            smallest = smallest.min(value);
        }
    }
    Some(smallest)
}
