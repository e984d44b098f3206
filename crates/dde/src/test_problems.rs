//! DDEs with known solutions, shared by the integrator's unit tests, the integration tests
//! (`crates/dde/tests/dde_integrator.rs`) and the benchmarks (`crates/dde/benches/dde.rs`), so that what is
//! benchmarked is what is verified (the pattern of diffsol's test problems).

use super::DdeSystem;
use nalgebra::SMatrix;

/// `y'(t) = -y(t - 1)` with `y = 1` for `t <= 0` (Bellman and Cooke; Hairer, Norsett and
/// Wanner, Sect. II.17): the method of steps gives a polynomial on each `[k - 1, k]`,
/// see [`NegativeFeedback::exact`]. Its derivative jumps at `t = 0` and the jump moves
/// to the `k`-th derivative at `t = k - 1`, which is what breaking points are for.
#[derive(Clone, Copy, Debug, Default)]
pub struct NegativeFeedback;

impl NegativeFeedback {
    /// The constant initial function.
    pub const HISTORY: f64 = 1.0;

    /// `y(t) = sum_{k=0}^{floor(t)+1} (-1)^k (t - k + 1)^k / k!` for `t >= 0`, where only
    /// terms with `t - k + 1 > 0` count (`1 - t` on [0, 1], `+ (t - 1)^2/2` on [1, 2],
    /// `- (t - 2)^3/6` on [2, 3], ...). Accurate to rounding for the `t` of a test (tens).
    pub fn exact(t: f64) -> f64 {
        if t <= 0.0 {
            return Self::HISTORY;
        }
        let terms = t.floor() as i32 + 1;
        let mut sum = 0.0;
        let mut factorial = 1.0;
        for k in 0..=terms {
            if k > 0 {
                factorial *= k as f64;
            }
            let shifted = t - k as f64 + 1.0;
            if shifted > 0.0 {
                sum += (-1f64).powi(k) * shifted.powi(k) / factorial;
            }
        }
        sum
    }
}

impl DdeSystem<1> for NegativeFeedback {
    fn delay(&self) -> f64 {
        1.0
    }
    fn rhs(&self, _t: f64, _x: &[f64; 1], xd: &[f64; 1]) -> [f64; 1] {
        [-xd[0]]
    }
    /// With respect to the current state: zero (the only dependence is delayed).
    fn jacobian(&self, _t: f64, _x: &[f64; 1], _xd: &[f64; 1]) -> SMatrix<f64, 1, 1> {
        SMatrix::zeros()
    }
}

/// A DDE given by closures for its right-hand side and its Jacobian with respect to the
/// current state: the manufactured and stiff test problems of the integration tests.
pub struct ClosureDde<const N: usize, F, J> {
    /// \[s\]
    pub tau: f64,
    pub f: F,
    pub jac: J,
}

impl<const N: usize, F, J> DdeSystem<N> for ClosureDde<N, F, J>
where
    F: Fn(f64, &[f64; N], &[f64; N]) -> [f64; N],
    J: Fn(f64, &[f64; N], &[f64; N]) -> SMatrix<f64, N, N>,
{
    fn delay(&self) -> f64 {
        self.tau
    }
    fn rhs(&self, t: f64, x: &[f64; N], xd: &[f64; N]) -> [f64; N] {
        (self.f)(t, x, xd)
    }
    fn jacobian(&self, t: f64, x: &[f64; N], xd: &[f64; N]) -> SMatrix<f64, N, N> {
        (self.jac)(t, x, xd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_general_formula_is_the_printed_pieces() {
        for i in 0..=300 {
            let t = i as f64 * 0.01;
            let printed = if t <= 1.0 {
                1.0 - t
            } else if t <= 2.0 {
                1.0 - t + (t - 1.0).powi(2) / 2.0
            } else {
                1.0 - t + (t - 1.0).powi(2) / 2.0 - (t - 2.0).powi(3) / 6.0
            };
            assert!((NegativeFeedback::exact(t) - printed).abs() < 1e-14, "t = {t}");
        }
    }
}
