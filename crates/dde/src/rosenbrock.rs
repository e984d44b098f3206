//! ROS34PW2: a 4-stage, order-3 Rosenbrock-W method with an embedded order-2 solution.
//!
//! Rang & Angermann, "New Rosenbrock W-methods of order 3 for partial differential algebraic
//! equations of index 1", BIT 45 (2005) 761-787, method ROS34PW2. Properties (all checked
//! numerically from the coefficients below, see the unit tests): order 3 *as a W-method*,
//! i.e. for any matrix `W` in place of the Jacobian; embedded solution of W-order 2; L-stable
//! (`R(inf) = 0`) and stiffly accurate (`b_i = alpha_4i + gamma_4i`, `b_4 = gamma`).
//!
//! One step from `(t, x)` with step `h` and an approximate Jacobian `W`:
//! ```text
//! (I - h*gamma*W) k_i = h f(t + c_i h, x + sum_{j<i} alpha_ij k_j) + h W sum_{j<i} gamma_ij k_j
//! x_new = x + sum b_i k_i,     error estimate  e = sum (b_i - b_hat_i) k_i
//! ```
//! The explicit time dependence (`df/dt`, including `d/dt x(t - tau)`) is left out. For a
//! W-method this is exact bookkeeping, not an approximation of the order: it is the
//! autonomised system `(x, t)` with the `t` column of `W` set to zero, and W-methods keep
//! their order for any `W`.

use crate::error::AttemptFailure;
use nalgebra::{SMatrix, SVector};

/// Number of stages.
pub(crate) const STAGES: usize = 4;
/// Classical order of the main solution.
pub(crate) const ORDER: u32 = 3;
/// Order of the embedded solution (the error estimate is `O(h^(ORDER_EMBEDDED + 1))`).
pub(crate) const ORDER_EMBEDDED: u32 = 2;

/// Diagonal `gamma_ii`.
pub(crate) const GAMMA: f64 = 4.358_665_215_084_590e-1;

/// `alpha_ij`, strictly lower triangular.
pub(crate) const ALPHA: [[f64; STAGES]; STAGES] = [
    [0.0, 0.0, 0.0, 0.0],
    [8.717_330_430_169_180_1e-1, 0.0, 0.0, 0.0],
    [8.445_706_001_536_942_3e-1, -1.129_906_423_648_418_5e-1, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
];

/// `gamma_ij` below the diagonal.
pub(crate) const GAMMA_OFF: [[f64; STAGES]; STAGES] = [
    [0.0, 0.0, 0.0, 0.0],
    [-8.717_330_430_169_180_1e-1, 0.0, 0.0, 0.0],
    [-9.033_805_701_304_408_2e-1, 5.418_067_238_809_532_6e-2, 0.0, 0.0],
    [2.421_238_070_609_534_6e-1, -1.223_250_583_904_514_7, 5.452_602_553_351_021_4e-1, 0.0],
];

/// Stage times `c_i = sum_j alpha_ij`.
pub(crate) const C: [f64; STAGES] =
    [0.0, ALPHA[1][0], ALPHA[2][0] + ALPHA[2][1], ALPHA[3][0] + ALPHA[3][1] + ALPHA[3][2]];

/// Weights of the order-3 solution.
pub(crate) const B: [f64; STAGES] =
    [2.421_238_070_609_534_6e-1, -1.223_250_583_904_514_7, 1.545_260_255_335_102_0, 4.358_665_215_084_590e-1];

/// Weights of the embedded order-2 solution.
pub(crate) const B_HAT: [f64; STAGES] =
    [3.781_090_314_581_936_9e-1, -9.604_229_221_242_317_8e-2, 5.0e-1, 2.179_332_607_542_295_0e-1];

/// LU factorisation with partial pivoting of a fixed-size matrix, written out because
/// nalgebra's `LU` needs type-level dimensions that a generic `const N` cannot provide.
/// Deterministic: the same matrix always gives the same bits.
#[derive(Clone, Debug)]
pub(crate) struct Factorization<const N: usize> {
    /// `L` (unit diagonal, below) and `U` (on and above the diagonal) packed together.
    lu: SMatrix<f64, N, N>,
    /// Row `i` of the factorised matrix is row `perm[i]` of the original.
    perm: [usize; N],
    /// `1 / U_ii`: the back substitution multiplies (a chain of six dependent divisions
    /// was a large share of the integrator's own time: BENCHMARKS.md, 'Figures behind code
    /// comments').
    inv_diag: [f64; N],
}

impl<const N: usize> Factorization<N> {
    /// `None` if the matrix is singular (a zero pivot) or not finite.
    pub fn new(mut a: SMatrix<f64, N, N>) -> Option<Self> {
        let mut perm = [0usize; N];
        for (i, p) in perm.iter_mut().enumerate() {
            *p = i;
        }
        for col in 0..N {
            let mut pivot_row = col;
            let mut pivot_abs = a[(col, col)].abs();
            for row in col + 1..N {
                let v = a[(row, col)].abs();
                if v > pivot_abs {
                    pivot_abs = v;
                    pivot_row = row;
                }
            }
            if !(pivot_abs > 0.0 && pivot_abs.is_finite()) {
                return None;
            }
            if pivot_row != col {
                a.swap_rows(col, pivot_row);
                perm.swap(col, pivot_row);
            }
            let pivot = a[(col, col)];
            for row in col + 1..N {
                let m = a[(row, col)] / pivot;
                a[(row, col)] = m;
                for k in col + 1..N {
                    a[(row, k)] -= m * a[(col, k)];
                }
            }
        }
        let inv_diag = std::array::from_fn(|i| 1.0 / a[(i, i)]);
        if a.iter().all(|v| v.is_finite()) {
            Some(Factorization { lu: a, perm, inv_diag })
        } else {
            None
        }
    }

    /// Solves `A y = b` in place.
    pub fn solve_mut(&self, b: &mut SVector<f64, N>) {
        let mut y = SVector::<f64, N>::zeros();
        for i in 0..N {
            let mut v = b[self.perm[i]];
            for k in 0..i {
                v -= self.lu[(i, k)] * y[k];
            }
            y[i] = v;
        }
        for i in (0..N).rev() {
            let mut v = y[i];
            for k in i + 1..N {
                v -= self.lu[(i, k)] * y[k];
            }
            y[i] = v * self.inv_diag[i];
        }
        *b = y;
    }
}

/// Factorises `I - h_w*gamma*W`. `None` if it is singular or not finite.
pub(crate) fn factorize<const N: usize>(w: &SMatrix<f64, N, N>, h_w: f64) -> Option<Factorization<N>> {
    Factorization::new(SMatrix::<f64, N, N>::identity() - w * (h_w * GAMMA))
}

/// Result of one step attempt.
pub(crate) struct Attempt<const N: usize> {
    pub x_new: SVector<f64, N>,
    pub error: SVector<f64, N>,
}

/// One ROS34PW2 step of size `h` from `(t, x)` with `f0 = f(t, x, x(t - tau))`.
///
/// `lu` factorises `I - h_w*gamma*W`; `h_w` may differ slightly from `h` when a factorisation
/// is reused, and the method then uses `W_eff = (h_w/h) W` consistently in both places, which
/// a W-method allows. `rhs(t, x)` evaluates `f` with the delayed argument taken from the
/// history.
pub(crate) fn attempt<const N: usize>(
    t: f64,
    x: &SVector<f64, N>,
    f0: &SVector<f64, N>,
    h: f64,
    w: &SMatrix<f64, N, N>,
    lu: &Factorization<N>,
    h_w: f64,
    mut rhs: impl FnMut(f64, &SVector<f64, N>) -> Result<SVector<f64, N>, AttemptFailure>,
) -> Result<Attempt<N>, AttemptFailure> {
    let mut k = [SVector::<f64, N>::zeros(); STAGES];
    for i in 0..STAGES {
        let stage_time = t + C[i] * h;
        let f_i = if i == 0 {
            *f0
        } else {
            let mut x_i = *x;
            for j in 0..i {
                x_i.axpy(ALPHA[i][j], &k[j], 1.0);
            }
            rhs(stage_time, &x_i)?
        };
        let mut rhs_i = f_i * h;
        if i > 0 {
            let mut coupling = SVector::<f64, N>::zeros();
            for j in 0..i {
                coupling.axpy(GAMMA_OFF[i][j], &k[j], 1.0);
            }
            rhs_i += (w * coupling) * h_w;
        }
        lu.solve_mut(&mut rhs_i);
        if !rhs_i.iter().all(|v| v.is_finite()) {
            return Err(AttemptFailure::NonFinite { time: stage_time });
        }
        k[i] = rhs_i;
    }
    let mut x_new = *x;
    let mut error = SVector::<f64, N>::zeros();
    for i in 0..STAGES {
        x_new.axpy(B[i], &k[i], 1.0);
        error.axpy(B[i] - B_HAT[i], &k[i], 1.0);
    }
    Ok(Attempt { x_new, error })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Row sums of the off-diagonal gamma, `gamma'_i`.
    fn gamma_sums() -> [f64; STAGES] {
        let mut g = [0.0; STAGES];
        for i in 0..STAGES {
            g[i] = GAMMA_OFF[i].iter().sum();
        }
        g
    }

    fn dot(a: &[f64; STAGES], b: &[f64; STAGES]) -> f64 {
        a.iter().zip(b).map(|(x, y)| x * y).sum()
    }

    fn mat_vec(m: &[[f64; STAGES]; STAGES], v: &[f64; STAGES]) -> [f64; STAGES] {
        let mut r = [0.0; STAGES];
        for i in 0..STAGES {
            r[i] = dot(&m[i], v);
        }
        r
    }

    /// The W-method order conditions up to order 3 (Hairer & Wanner II, Sect. IV.7, Table 7.3
    /// in the split alpha/gamma form) hold for the main weights; up to order 2 for the
    /// embedded ones.
    #[test]
    fn w_method_order_conditions() {
        let g = GAMMA;
        let gs = gamma_sums();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-14;
        for weights in [&B, &B_HAT] {
            assert!(close(weights.iter().sum(), 1.0));
            assert!(close(dot(weights, &C), 0.5));
            assert!(close(dot(weights, &gs), -g));
        }
        assert!(close(dot(&B, &C.map(|c| c * c)), 1.0 / 3.0));
        assert!(close(dot(&B, &mat_vec(&ALPHA, &C)), 1.0 / 6.0));
        assert!(close(dot(&B, &mat_vec(&ALPHA, &gs)), -g / 2.0));
        assert!(close(dot(&B, &mat_vec(&GAMMA_OFF, &C)), -g / 2.0));
        assert!(close(dot(&B, &mat_vec(&GAMMA_OFF, &gs)), g * g));
        // The embedded solution is genuinely of lower order (else the estimate would be void).
        assert!(!close(dot(&B_HAT, &C.map(|c| c * c)), 1.0 / 3.0));
    }

    #[test]
    fn lu_solves_a_pivoting_system() {
        let a = SMatrix::<f64, 3, 3>::new(0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 4.0);
        let x = SVector::<f64, 3>::new(1.0, -2.0, 0.5);
        let mut b = a * x;
        Factorization::new(a).expect("regular").solve_mut(&mut b);
        assert!((b - x).norm() < 1e-14);
        assert!(Factorization::new(SMatrix::<f64, 2, 2>::new(1.0, 2.0, 2.0, 4.0)).is_none());
    }

    /// L-stability: the stability function `R(z) = 1 + z b^T (I - z(alpha + gamma))^{-1} 1`
    /// vanishes at infinity (stiffly accurate), and |R| <= 1 on the imaginary axis.
    #[test]
    fn l_stable() {
        let r = |z: nalgebra::Complex<f64>| {
            let mut m = SMatrix::<nalgebra::Complex<f64>, STAGES, STAGES>::identity();
            for i in 0..STAGES {
                for j in 0..STAGES {
                    let a = ALPHA[i][j] + GAMMA_OFF[i][j] + if i == j { GAMMA } else { 0.0 };
                    m[(i, j)] -= z * a;
                }
            }
            let ones = SVector::<nalgebra::Complex<f64>, STAGES>::repeat(nalgebra::Complex::new(1.0, 0.0));
            let y = m.lu().solve(&ones).expect("regular");
            let b = SVector::<nalgebra::Complex<f64>, STAGES>::from_fn(|i, _| nalgebra::Complex::new(B[i], 0.0));
            nalgebra::Complex::new(1.0, 0.0) + z * b.dot(&y)
        };
        assert!(r(nalgebra::Complex::new(-1e12, 0.0)).norm() < 1e-6);
        for k in 0..200 {
            let y = 10f64.powf(-3.0 + 0.04 * k as f64);
            assert!(r(nalgebra::Complex::new(0.0, y)).norm() <= 1.0 + 1e-12, "|R({y}i)| > 1");
        }
    }
}
