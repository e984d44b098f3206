//! The interface the collocation machinery needs from a DDE with one constant delay,
//! `x'(t) = f(x(t), x(t - tau))`: values and both Jacobians. It knows nothing of muscles.

use nalgebra::DMatrix;

/// An autonomous DDE `x'(t) = f(x(t), x(t - tau))` with `dim()` states and delay `delay()`
/// (in the system's own time unit; the stance model uses seconds).
pub trait DelaySystem {
    fn dim(&self) -> usize;
    /// The delay `tau >= 0`.
    fn delay(&self) -> f64;
    /// `out = f(x, xd)`.
    fn rhs(&self, x: &[f64], xd: &[f64], out: &mut [f64]);
    /// `a = df/dx(t)`, `b = df/dx(t - tau)` at `(x, xd)`; both `dim x dim`.
    fn jacobians(&self, x: &[f64], xd: &[f64], a: &mut DMatrix<f64>, b: &mut DMatrix<f64>);
    /// Switching functions of a piecewise smooth `f`: values at `(x, xd)` whose sign changes
    /// mark where `f` (or its Jacobian) has a kink or a near-step (a `min`/`max`, a clip, a
    /// steep `tanh`). The mesh adaptation puts mesh points there (`mesh.rs`), so that each
    /// collocation polynomial sees a smooth piece. None for a smooth `f` (the default).
    fn switching_functions(&self, _x: &[f64], _xd: &[f64], _out: &mut Vec<f64>) {}
}

/// The delayed logistic (Hutchinson) equation `x' = r x(t) (1 - x(t - 1))`, a test case with
/// a known Hopf normal form: the equilibrium `x = 1` loses stability at `r = pi/2` with
/// frequency `pi/2` (period 4), and the emerging orbit is `1 + A cos(pi t / 2) + O(eps)`
/// with `A^2 = 40 eps / (3 pi - 2)`, `eps = r - pi/2` (Wright's equation
/// `y' = -r y(t-1)(1 + y)` for `y = x - 1`; Hassard, Kazarinoff and Wan 1981, Ch. 4; Kakutani
/// and Markus 1958).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hutchinson {
    pub r: f64,
}

impl DelaySystem for Hutchinson {
    fn dim(&self) -> usize {
        1
    }
    fn delay(&self) -> f64 {
        1.0
    }
    fn rhs(&self, x: &[f64], xd: &[f64], out: &mut [f64]) {
        out[0] = self.r * x[0] * (1.0 - xd[0]);
    }
    fn jacobians(&self, x: &[f64], xd: &[f64], a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        a[(0, 0)] = self.r * (1.0 - xd[0]);
        b[(0, 0)] = -self.r * x[0];
    }
}
