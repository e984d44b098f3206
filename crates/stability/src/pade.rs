//! The Padé model of Appendix C: the delay `exp(-s tau)` replaced by a rational transfer
//! function, giving an ODE whose eigenvalues approximate the rightmost DDE roots. It is a
//! second method, independent of the pseudospectral discretisation (the tests use it), and
//! what the paper's "linearized model" did.
//!
//! Appendix C prints the **[2/3]** approximant (docs/model.md §8)
//! `H(s) = (3 tau^2 s^2 - 24 tau s + 60) / (tau^3 s^3 + 9 tau^2 s^2 + 36 tau s + 60)`;
//! the diagonal **[3/3]** is
//! `(-tau^3 s^3 + 12 tau^2 s^2 - 60 tau s + 120) / (tau^3 s^3 + 12 tau^2 s^2 + 60 tau s + 120)`.
//!
//! Each delayed channel `z = V x` (a nonzero row of `A1`) passes through `H` realised in
//! controllable canonical form (3 states per channel):
//! `xi' = C xi + e_3 z`, `z_delayed = c^T xi + d z`.

use super::linear_dde::{LinearDde, C64};
use super::roots::eigenvalues;
use super::AnalysisError;
use nalgebra::DMatrix;

/// Which Padé approximant of `exp(-s tau)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PadeOrder {
    /// Numerator degree 2, denominator 3: Appendix C as printed.
    TwoThree,
    /// Diagonal, degree 3 over 3.
    ThreeThree,
}

/// Coefficients `(num, den)` in increasing powers of `s`, `den` monic.
fn coefficients(order: PadeOrder, tau: f64) -> ([f64; 4], [f64; 4]) {
    let t = tau;
    let (num, den) = match order {
        PadeOrder::TwoThree => ([60.0, -24.0 * t, 3.0 * t * t, 0.0], [60.0, 36.0 * t, 9.0 * t * t, t * t * t]),
        PadeOrder::ThreeThree => (
            [120.0, -60.0 * t, 12.0 * t * t, -t * t * t],
            [120.0, 60.0 * t, 12.0 * t * t, t * t * t],
        ),
    };
    let lead = den[3];
    (num.map(|v| v / lead), den.map(|v| v / lead))
}

/// The ODE matrix of the Padé model of `dde` (size `n + 3 q`).
pub fn pade_matrix(dde: &LinearDde, order: PadeOrder) -> DMatrix<f64> {
    let n = dde.dim();
    let rows: Vec<usize> = (0..n).filter(|&i| (0..n).any(|j| dde.a1[(i, j)] != 0.0)).collect();
    if dde.tau == 0.0 || rows.is_empty() {
        return &dde.a0 + &dde.a1;
    }
    let (num, den) = coefficients(order, dde.tau);
    // Strictly proper part: num = d den + r, d = num[3] (den monic).
    let d = num[3];
    let r = [num[0] - d * den[0], num[1] - d * den[1], num[2] - d * den[2]];
    let q = rows.len();
    let size = n + 3 * q;
    let mut m = DMatrix::zeros(size, size);
    m.view_mut((0, 0), (n, n)).copy_from(&dde.a0);
    for (k, &row) in rows.iter().enumerate() {
        let base = n + 3 * k;
        // xi' = companion xi + e_3 (V_k x)
        m[(base, base + 1)] = 1.0;
        m[(base + 1, base + 2)] = 1.0;
        for i in 0..3 {
            m[(base + 2, base + i)] = -den[i];
        }
        for col in 0..n {
            m[(base + 2, col)] += dde.a1[(row, col)];
            // x_row' += d (V_k x) + r . xi
            m[(row, col)] += d * dde.a1[(row, col)];
        }
        for i in 0..3 {
            m[(row, base + i)] += r[i];
        }
    }
    m
}

/// Eigenvalues of the Padé model with `im >= 0`, sorted by decreasing real part.
pub fn pade_roots(dde: &LinearDde, order: PadeOrder) -> Result<Vec<C64>, AnalysisError> {
    let mut values: Vec<C64> = eigenvalues(pade_matrix(dde, order))?.into_iter().filter(|l| l.im >= 0.0).collect();
    values.sort_by(|a, b| b.re.total_cmp(&a.re));
    Ok(values)
}
