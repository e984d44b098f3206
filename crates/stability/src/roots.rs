//! Rightmost characteristic roots of `x'(t) = A0 x(t) + A1 x(t - tau)`.
//!
//! # Method
//! 1. **Pseudospectral discretisation of the infinitesimal generator** (Breda, Maset,
//!    Vermiglio, SIAM J. Sci. Comput. 27 (2005) 482-495). The state of the DDE is the history
//!    segment on `[-tau, 0]`; the generator differentiates it, with the DDE itself as the
//!    boundary condition at `0`. Collocating at the Chebyshev extremal nodes
//!    `theta_j = tau (cos(j pi / N) - 1) / 2`, `j = 0..N` (`theta_0 = 0`, `theta_N = -tau`)
//!    gives a real matrix whose rightmost eigenvalues converge spectrally to the rightmost
//!    roots.
//!
//!    Only the delayed *combinations* of states need a history: write `A1 = U V` with `U`
//!    the unit columns of the nonzero rows of `A1` and `V` those rows (`q` of them; `q = 2`
//!    for the stance model, whose delayed terms enter only the two activation equations).
//!    With `z = V x` the DDE is `x' = A0 x + U z(t - tau)`, and the unknowns are `x(0)`
//!    (`n`) and `z(theta_j)`, `j = 1..N` (`q N`), with `z(theta_0) = V x(0)`:
//!    ```text
//!    x'        = A0 x(0) + U z_N
//!    z_j'      = D_j0 V x(0) + sum_{k>=1} D_jk z_k,        j = 1..N
//!    ```
//!    so the matrix is `(n + q N)` square instead of `n (N + 1)`: 46 instead of 126 for the
//!    stance model at N = 20. The spectrum is that of the same DDE.
//! 2. The matrix is balanced (diagonal similarity, powers of 2, Parlett-Reinsch) and its
//!    eigenvalues computed by the Francis double-shift QR iteration (`eigen.rs`).
//! 3. Each eigenvalue with `im >= 0`, rightmost first, is refined by Newton on
//!    `det Delta(lambda)` ([`LinearDde::refine`]); duplicates are merged.
//!
//! With `tau = 0` the DDE is the ODE `x' = (A0 + A1) x`: plain eigenvalues, then the same
//! Newton (which then acts on the characteristic polynomial).

use super::linear_dde::{LinearDde, RefinedRoot, C64};
use super::AnalysisError;
use nalgebra::DMatrix;
use serde::Serialize;

/// A characteristic root; one per conjugate pair (`im >= 0`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CharacteristicRoot {
    /// Real part, [1/s].
    pub re: f64,
    /// Imaginary part (>= 0), [rad/s].
    pub im: f64,
    /// Relative backward error of the root (`LinearDde::residual`), [-].
    pub residual: f64,
}

impl CharacteristicRoot {
    pub fn lambda(&self) -> C64 {
        C64::new(self.re, self.im)
    }
}

/// Options of [`rightmost_roots`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootOptions {
    /// Chebyshev polynomial degree `N` of the discretised history.
    pub nodes: usize,
}

impl Default for RootOptions {
    fn default() -> Self {
        RootOptions { nodes: DEFAULT_NODES }
    }
}

/// Degree of the history polynomial for the rightmost root. Over kp in [-50, 3000] 1/m,
/// kv in [-5, 200] s/m, tau in [0.005, 0.3] s and u in {0.1, 0.4}, N = 8 already finds the
/// same rightmost root as N = 60 (to 1e-14 after Newton); 12 leaves a margin
/// (crates/analysis/tests/analysis_roots.rs checks a grid). Ask for more nodes to see roots further left.
pub const DEFAULT_NODES: usize = 12;

/// Chebyshev extremal nodes `x_j = cos(j pi / N)` on `[-1, 1]` and the differentiation
/// matrix `D` with `(D p)(x_j) = p'(x_j)` for polynomials of degree `<= N` (Trefethen,
/// Spectral Methods in MATLAB, `cheb.m`; diagonal by the negative-sum trick).
pub fn chebyshev(n: usize) -> (Vec<f64>, DMatrix<f64>) {
    let x: Vec<f64> = (0..=n).map(|j| (std::f64::consts::PI * j as f64 / n as f64).cos()).collect();
    let weight = |j: usize| if j == 0 || j == n { 2.0 } else { 1.0 };
    let mut d = DMatrix::zeros(n + 1, n + 1);
    for i in 0..=n {
        let mut row_sum = 0.0;
        for j in 0..=n {
            if i != j {
                let sign = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
                let v = weight(i) / weight(j) * sign / (x[i] - x[j]);
                d[(i, j)] = v;
                row_sum += v;
            }
        }
        d[(i, i)] = -row_sum;
    }
    (x, d)
}

// Below this `tau * max(|A0|, |A1|)` the delay shifts the rightmost roots by less than
// ~1e-10 relative, and the generator's `2/tau` scaling would overflow the QR iteration
// (tau = 1e-300 s): the roots are then started from the tau = 0 eigenvalues and refined
// by Newton on the true characteristic equation (the delay's other roots lie near
// Re lambda ~ ln(tau)/tau, far to the left).
const NEGLIGIBLE_DELAY_SCALE: f64 = 1e-10;

/// Whether the delay is too short to discretise: `tau * max(|A0|, |A1|) < 1e-10`, where it
/// shifts the rightmost roots by less than ~1e-10 relative and the generator's `2/tau`
/// scaling would overflow the QR iteration. The roots then start from the `tau = 0`
/// eigenvalues and are refined by Newton on the true characteristic equation.
pub fn delay_is_negligible(dde: &LinearDde) -> bool {
    dde.tau * dde.a0.norm().max(dde.a1.norm()) < NEGLIGIBLE_DELAY_SCALE
}

/// The discretised generator (see the module docs) of size `n + q N`.
pub fn generator_matrix(dde: &LinearDde, nodes: usize) -> DMatrix<f64> {
    let n = dde.dim();
    let delayed_rows: Vec<usize> =
        (0..n).filter(|&i| (0..n).any(|j| dde.a1[(i, j)] != 0.0)).collect();
    let q = delayed_rows.len();
    if q == 0 || delay_is_negligible(dde) {
        return &dde.a0 + &dde.a1;
    }
    let nodes = nodes.max(2);
    let (_, d_unit) = chebyshev(nodes);
    let d = d_unit * (2.0 / dde.tau);
    let size = n + q * nodes;
    let mut g = DMatrix::zeros(size, size);
    g.view_mut((0, 0), (n, n)).copy_from(&dde.a0);
    let z_block = |node: usize| n + q * (node - 1);
    for (k, &row) in delayed_rows.iter().enumerate() {
        // x' gets A1 x(-tau) = U z(-tau) = U z_N.
        g[(row, z_block(nodes) + k)] = 1.0;
    }
    for j in 1..=nodes {
        for k in 0..q {
            let r = z_block(j) + k;
            // z_k(theta_0) = (V x(0))_k.
            for col in 0..n {
                g[(r, col)] = d[(j, 0)] * dde.a1[(delayed_rows[k], col)];
            }
            for m in 1..=nodes {
                g[(r, z_block(m) + k)] = d[(j, m)];
            }
        }
    }
    g
}

/// Parlett-Reinsch balancing by powers of 2 (exact in floating point): a diagonal similarity
/// that equalises row and column norms, so that the Schur iteration sees a matrix whose
/// eigenvalues are well conditioned in absolute terms.
pub fn balance(m: &mut DMatrix<f64>) {
    let n = m.nrows();
    const RADIX: f64 = 2.0;
    for _sweep in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += m[(j, i)].abs();
                    r += m[(i, j)].abs();
                }
            }
            // Norms that overflow (entries near f64::MAX, e.g. absurd gains or a delay of
            // 1e-300 s) cannot be balanced: scaling an infinite norm never terminates.
            if c == 0.0 || r == 0.0 || !(c + r).is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                converged = false;
                let inv = 1.0 / f;
                for j in 0..n {
                    m[(i, j)] *= inv;
                }
                for j in 0..n {
                    m[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
}

/// Eigenvalues of a real matrix: balanced, then Hessenberg QR (`eigen.rs`).
pub fn eigenvalues(mut m: DMatrix<f64>) -> Result<Vec<C64>, AnalysisError> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(AnalysisError::Numerical("matrix with non-finite entries".into()));
    }
    balance(&mut m);
    super::eigen::hessenberg_qr_eigenvalues(&m)
}

/// Eigenvalues of the discretised generator (approximate characteristic roots, both
/// members of each conjugate pair), sorted by decreasing real part.
pub fn generator_eigenvalues(dde: &LinearDde, options: &RootOptions) -> Result<Vec<C64>, AnalysisError> {
    let mut values = eigenvalues(generator_matrix(dde, options.nodes))?;
    values.sort_by(|a, b| b.re.total_cmp(&a.re));
    Ok(values)
}

/// Below this `tau (|A0| + |A1|)` (Frobenius norms) the delay is short: every root with
/// `Re lambda >= 0` is an eigenvalue of `A0 + A1 exp(-lambda tau)`, so `|lambda| <= |A0| +
/// |A1|` and `exp(-lambda tau) = 1 + O(1e-4)` there, and those roots are the continuations of
/// the eigenvalues of `A0 + A1`; the delay's own roots lie far to the left. The generator,
/// scaled by `2/tau`, loses accuracy long before (wrong regions from tau (|A0| + |A1|) ~ 2e-7).
pub const SHORT_DELAY_SCALE: f64 = 1e-4;

/// Whether the delay is short in the sense of [`SHORT_DELAY_SCALE`].
pub fn delay_is_short(dde: &LinearDde) -> bool {
    dde.tau * (dde.a0.norm() + dde.a1.norm()) < SHORT_DELAY_SCALE
}

/// The roots Newton reaches from the eigenvalues of `A0 + A1` (the undelayed system), one
/// per conjugate pair (`im >= 0`), converged and resolved only (the eigenvalues are starts,
/// not estimates of the DDE's roots), duplicates merged, in no particular order.
pub fn roots_from_undelayed(dde: &LinearDde) -> Result<Vec<RefinedRoot>, AnalysisError> {
    let mut roots: Vec<RefinedRoot> = Vec::new();
    for start in eigenvalues(&dde.a0 + &dde.a1)?.into_iter().filter(|l| l.im >= 0.0) {
        let mut root = dde.refine(start);
        if !root.converged || root.residual > RESOLVED_RESIDUAL || !root.lambda.re.is_finite() || !root.lambda.im.is_finite() {
            continue;
        }
        if root.lambda.im.abs() <= 1e-10 * (1.0 + root.lambda.re.abs()) {
            root.lambda.im = 0.0;
        }
        root.lambda.im = root.lambda.im.abs();
        if !roots.iter().any(|r| (r.lambda - root.lambda).norm() <= 1e-8 * (1.0 + root.lambda.norm())) {
            roots.push(root);
        }
    }
    Ok(roots)
}

/// Largest history degree tried when the roots at the requested degree do not converge.
pub const MAX_NODES: usize = 192;

/// Residual above which a root counts as not resolved (converged roots are ~1e-16).
pub const RESOLVED_RESIDUAL: f64 = 1e-9;

/// The `count` rightmost characteristic roots, one per conjugate pair (`im >= 0`), sorted
/// by decreasing real part, each refined by Newton with its residual.
///
/// If Newton does not converge from some of the discretised estimates (the roots are too
/// far out, `|lambda tau| >> N`, e.g. for absurd gains), the degree is doubled up to
/// [`MAX_NODES`]; if the rightmost still does not converge this is an error, never a
/// silently wrong root. If only roots further left than the resolved ones stay unresolved
/// (a short delay, whose own roots lie near `Re ~ ln(tau)/tau`), the resolved rightmost
/// roots are returned: fewer than `count`.
pub fn rightmost_roots(
    dde: &LinearDde,
    count: usize,
    options: &RootOptions,
) -> Result<Vec<CharacteristicRoot>, AnalysisError> {
    let mut nodes = options.nodes.max(2);
    loop {
        let roots = rightmost_roots_at(dde, count, nodes)?;
        let resolved = roots.iter().all(|r| r.residual <= RESOLVED_RESIDUAL);
        if resolved || delay_is_negligible(dde) {
            return Ok(roots);
        }
        if nodes >= MAX_NODES {
            // The rightmost roots resolved, only those further left not (a short delay: the
            // delay's own roots lie near Re ~ ln(tau)/tau, beyond any degree): the resolved
            // ones are the rightmost roots, and fewer than asked is the honest answer.
            let resolved_prefix = roots.iter().take_while(|r| r.residual <= RESOLVED_RESIDUAL).count();
            if resolved_prefix > 0 {
                return Ok(roots[..resolved_prefix].to_vec());
            }
            let worst = roots.iter().map(|r| r.residual).fold(0.0, f64::max);
            return Err(AnalysisError::Numerical(format!(
                "characteristic roots not resolved with {nodes} history nodes (residual {worst:.1e}): the rightmost roots are too far from the origin for the delay tau = {} s",
                dde.tau
            )));
        }
        nodes = (2 * nodes).min(MAX_NODES);
    }
}

fn rightmost_roots_at(dde: &LinearDde, count: usize, nodes: usize) -> Result<Vec<CharacteristicRoot>, AnalysisError> {
    let approximations = generator_eigenvalues(dde, &RootOptions { nodes })?;
    let mut roots: Vec<RefinedRoot> = Vec::new();
    // Refine a few more than asked: Newton may merge two approximations into one root.
    let wanted = count + 2;
    for approx in approximations.iter().filter(|l| l.im >= 0.0) {
        if roots.len() >= wanted {
            break;
        }
        let refined = dde.refine(*approx);
        let mut root = refined;
        // A real root may come back with a rounding-level imaginary part.
        if root.lambda.im.abs() <= 1e-10 * (1.0 + root.lambda.re.abs()) {
            root.lambda.im = 0.0;
        }
        // Newton may leave the half-plane im >= 0 for the conjugate root.
        root.lambda.im = root.lambda.im.abs();
        if !root.lambda.re.is_finite() || !root.lambda.im.is_finite() {
            continue;
        }
        // Newton that wandered off (non-converged, far from its start) keeps the estimate.
        if !refined.converged && (root.lambda - approx).norm() > 1e-3 * (1.0 + approx.norm()) {
            root = RefinedRoot { lambda: *approx, residual: dde.residual(*approx), iterations: 0, converged: false };
        }
        let duplicate = roots
            .iter()
            .any(|r| (r.lambda - root.lambda).norm() <= 1e-8 * (1.0 + root.lambda.norm()));
        if !duplicate {
            roots.push(root);
        }
    }
    // The undelayed eigenvalues (of A0 + A1) as further Newton starts: for a short delay
    // they lie next to the rightmost roots, while the generator's eigenvalues, scaled by
    // 2/tau, can lose them (tau = 3e-10 s, kv = -10: the unstable pair became two real
    // estimates and Newton went to a stable root). Only there: elsewhere they are no
    // estimates of the roots, and they cost a large share of a stability report
    // (BENCHMARKS.md, 'Figures behind code comments').
    if dde.tau > 0.0 && delay_is_short(dde) {
        for root in roots_from_undelayed(dde)? {
            let duplicate = roots
                .iter()
                .any(|r| (r.lambda - root.lambda).norm() <= 1e-8 * (1.0 + root.lambda.norm()));
            if !duplicate {
                roots.push(root);
            }
        }
    }
    roots.sort_by(|a, b| b.lambda.re.total_cmp(&a.lambda.re));
    roots.truncate(count);
    Ok(roots
        .into_iter()
        .map(|r| CharacteristicRoot { re: r.lambda.re, im: r.lambda.im, residual: r.residual })
        .collect())
}
