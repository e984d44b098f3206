//! DOPRI5: the explicit Runge-Kutta pair of Dormand & Prince (order 5, embedded order 4).
//!
//! Dormand & Prince, "A family of embedded Runge-Kutta formulae", J. Comput. Appl. Math. 6
//! (1980) 19-26; Hairer, Norsett & Wanner I, Sect. II.5, Table 5.2. Seven stages, the last
//! at the step end with the new solution (FSAL: the step end's derivative is stage 7, which
//! is also the next step's first stage and the history's derivative there), so a step
//! costs six right-hand sides. The error estimate is `e = h sum (b_i - b_hat_i) k_i`,
//! `O(h^5)`; the solution kept is the order-5 one (local extrapolation).
//!
//! Stiffness indicator (Hairer & Wanner's DOPRI5 code): stages 6 and 7 are both at `t + h`,
//! so `rho = |k7 - k6| / |x7 - x6|` estimates the dominant eigenvalue modulus along the
//! step; `h rho` near the real stability boundary (~3.3) means the step size is set by
//! stability, not accuracy.

use crate::error::AttemptFailure;
use nalgebra::SVector;

/// Classical order of the solution kept.
pub(crate) const ORDER: u32 = 5;
/// Order of the embedded solution (the estimate is `O(h^(ORDER_EMBEDDED + 1))`).
pub(crate) const ORDER_EMBEDDED: u32 = 4;
/// Where the stability region of DOPRI5 meets the negative real axis, `h lambda ~ -3.3`.
pub(crate) const STABILITY_BOUNDARY: f64 = 3.3;

const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];

const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];

/// `b_i - b_hat_i` (the order-5 weights are the last row of `A`, `b_7 = 0`).
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Dense output weights (Hairer & Wanner's DOPRI5 code, Shampine's order-4 interpolant):
/// `h sum D_i k_i` is the quartic correction of the cubic Hermite interpolant through both
/// step ends and their derivatives (`k_1`, `k_7`).
const D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

/// Result of one attempt.
pub(crate) struct Attempt<const N: usize> {
    pub x_new: SVector<f64, N>,
    /// `f` at the step end (stage 7).
    pub f_new: SVector<f64, N>,
    pub error: SVector<f64, N>,
    /// The quartic correction of the dense output (`history::HistoryPoint::quartic`).
    pub quartic: SVector<f64, N>,
    /// `|k7 - k6|`, `|x7 - x6|` (Euclidean) for the stiffness indicator.
    pub stiffness_num: f64,
    pub stiffness_den: f64,
}

/// One DOPRI5 step of size `h` from `(t, x)` with `f0 = f(t, x, x(t - tau))`; `rhs(t, x)`
/// evaluates `f` with the delayed argument from the history.
pub(crate) fn attempt<const N: usize>(
    t: f64,
    x: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    h: f64,
    mut rhs: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, AttemptFailure>,
) -> Result<Attempt<N>, AttemptFailure> {
    // The stages written out, zero entries of `A`, `E` and `D` left out: a loop over the
    // rows of `A` with a test per entry was a large share of the instructions of a step
    // outside the right-hand side (BENCHMARKS.md, 'Figures behind code comments').
    // Sums are formed in the order of the rows (left to right).
    let mut stage = |i: usize, x_i: SVector<f64, N>| {
        if !super::all_finite(&x_i) {
            return Err(AttemptFailure::NonFinite { time: t + C[i] * h });
        }
        rhs(t + C[i] * h, &x_i).map(|k_i| (x_i, k_i))
    };
    let a = |i: usize, j: usize| h * A[i][j];
    let k1 = *f0;
    let (_, k2) = stage(1, x + k1 * a(1, 0))?;
    let (_, k3) = stage(2, x + k1 * a(2, 0) + k2 * a(2, 1))?;
    let (_, k4) = stage(3, x + k1 * a(3, 0) + k2 * a(3, 1) + k3 * a(3, 2))?;
    let (_, k5) = stage(4, x + k1 * a(4, 0) + k2 * a(4, 1) + k3 * a(4, 2) + k4 * a(4, 3))?;
    let (x6, k6) = stage(5, x + k1 * a(5, 0) + k2 * a(5, 1) + k3 * a(5, 2) + k4 * a(5, 3) + k5 * a(5, 4))?;
    // A[6][1] = 0.
    let (x_new, k7) = stage(6, x + k1 * a(6, 0) + k3 * a(6, 2) + k4 * a(6, 3) + k5 * a(6, 4) + k6 * a(6, 5))?;
    // E[1] = D[1] = 0.
    let e = |i: usize| h * E[i];
    let error = k1 * e(0) + k3 * e(2) + k4 * e(3) + k5 * e(4) + k6 * e(5) + k7 * e(6);
    let d = |i: usize| h * D[i];
    let quartic = k1 * d(0) + k3 * d(2) + k4 * d(3) + k5 * d(4) + k6 * d(5) + k7 * d(6);
    let stiffness_num = (k7 - k6).norm();
    let stiffness_den = (x_new - x6).norm();
    Ok(Attempt { x_new, f_new: k7, error, quartic, stiffness_num, stiffness_den })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Order conditions up to order 5 for the solution kept (the subset that fixes the
    /// order for quadrature and the tall trees), order 4 for the embedded one.
    #[test]
    fn order_conditions() {
        let b: [f64; 7] = std::array::from_fn(|i| if i < 6 { A[6][i] } else { 0.0 });
        let b_hat: [f64; 7] = std::array::from_fn(|i| b[i] - E[i]);
        let close = |a: f64, e: f64| (a - e).abs() < 1e-14;
        for (w, order) in [(&b, 5), (&b_hat, 4)] {
            for q in 1..=order {
                let s: f64 = (0..7).map(|i| w[i] * C[i].powi(q - 1)).sum();
                assert!(close(s, 1.0 / q as f64), "sum b c^{} = {s}", q - 1);
            }
        }
        for i in 0..7 {
            let row: f64 = A[i].iter().sum();
            assert!(close(row, C[i]), "row {i}");
        }
        // b^T A c^2 = 1/12 (a fourth-order tree) for both.
        for w in [&b, &b_hat] {
            let s: f64 = (0..7).map(|i| w[i] * (0..6).map(|j| A[i][j] * C[j] * C[j]).sum::<f64>()).sum();
            assert!(close(s, 1.0 / 12.0), "{s}");
        }
    }
}
