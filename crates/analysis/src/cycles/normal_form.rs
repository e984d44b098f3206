//! The first Lyapunov coefficient of a Hopf point of `x' = f(x(t), x(t - tau))`: the
//! normal-form formula for DDEs (Kuznetsov's ODE formula with the characteristic matrix in
//! place of `lambda I - A`; Janssens 2010, DDE-BIFTOOL's `nmfm_hopf`).
//!
//! # Formula
//! With `A = df/dx`, `B = df/dxd` at the equilibrium and `Delta(lambda) = lambda I - A -
//! B e^{-lambda tau}`: `q` with `Delta(i omega) q = 0`, `p` with `p Delta(i omega) = 0` and
//! `p Delta'(i omega) q = 1`, `Delta'(lambda) = I + tau B e^{-lambda tau}`. A history
//! `e^{lambda theta} v` enters `f` as the pair `Y(v, lambda) = (v, e^{-lambda tau} v)`, and the
//! multilinear forms are the derivatives of `f` in those pairs:
//!
//! ```text
//! h20 = Delta(2 i omega)^{-1} B(Q, Q),   h11 = Delta(0)^{-1} B(Q, conj Q),   Q = Y(q, i omega)
//! c1  = 1/2 p [ C(Q, Q, conj Q) + B(conj Q, Y(h20, 2 i omega)) + 2 B(Q, Y(h11, 0)) ]
//! l1  = Re(c1) / omega
//! ```
//!
//! `l1 < 0`: supercritical (stable cycles on the side where the equilibrium is unstable),
//! `l1 > 0`: subcritical. The second and third derivatives are central differences of the
//! system's exact Jacobians (one and two levels, step `h` in the direction of the perturbation);
//! for the quadratic Hutchinson equation they are exact.

use super::system::DelaySystem;
use super::{critical_eigenvector, CycleError};
use crate::linear_dde::C64;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The cubic normal-form coefficient at a Hopf point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HopfNormalForm {
    /// Crossing frequency, [rad per time unit].
    pub omega: f64,
    /// `c1`, with the normalisation of the module docs (`q` scaled to largest entry 1).
    pub c1_re: f64,
    pub c1_im: f64,
    /// First Lyapunov coefficient `Re(c1) / omega`.
    pub l1: f64,
}

impl HopfNormalForm {
    pub fn supercritical(&self) -> bool {
        self.l1 < 0.0
    }
}

/// `(df/dx, df/dxd)`: `K(y) w = A(y) w_x + B(y) w_xd`.
type JacobianPair = (DMatrix<f64>, DMatrix<f64>);

/// The Jacobian pair at a real point `y = (x, xd)`.
fn jacobian_pair<S: DelaySystem>(system: &S, y: &[f64]) -> JacobianPair {
    let n = system.dim();
    let mut a = DMatrix::zeros(n, n);
    let mut b = DMatrix::zeros(n, n);
    system.jacobians(&y[..n], &y[n..], &mut a, &mut b);
    (a, b)
}

fn apply(k: &(DMatrix<C64>, DMatrix<C64>), w: &DVector<C64>, n: usize) -> DVector<C64> {
    let wx = w.rows(0, n).into_owned();
    let wd = w.rows(n, n).into_owned();
    &k.0 * wx + &k.1 * wd
}

fn complexify(k: &JacobianPair) -> (DMatrix<C64>, DMatrix<C64>) {
    (k.0.map(C64::from), k.1.map(C64::from))
}

fn combine(parts: &[(C64, &JacobianPair)]) -> (DMatrix<C64>, DMatrix<C64>) {
    let n = parts[0].1 .0.nrows();
    let mut out = (DMatrix::<C64>::zeros(n, n), DMatrix::<C64>::zeros(n, n));
    for (weight, k) in parts {
        let c = complexify(k);
        out.0 += c.0 * *weight;
        out.1 += c.1 * *weight;
    }
    out
}

/// First Lyapunov coefficient of `system` at the equilibrium `equilibrium` with a pair
/// `+- i omega`; `step` is the finite-difference step of the directional derivatives (in the
/// units of the perturbation, whose largest entry is 1).
pub fn first_lyapunov_coefficient<S: DelaySystem>(system: &S, equilibrium: &[f64], omega: f64, step: f64) -> Result<HopfNormalForm, CycleError> {
    let n = system.dim();
    if equilibrium.len() != n || !(omega.is_finite() && omega > 0.0) || !(step.is_finite() && step > 0.0) {
        return Err(CycleError::InvalidInput(format!("normal form: {} equilibrium entries for {n} states, omega {omega}, step {step}", equilibrium.len())));
    }
    let tau = system.delay();
    let star: Vec<f64> = equilibrium.iter().chain(equilibrium).copied().collect();
    let (a, b) = jacobian_pair(system, &star);
    let lambda = C64::new(0.0, omega);
    let delta = |l: C64| DMatrix::from_fn(n, n, |i, j| if i == j { l } else { C64::new(0.0, 0.0) } - C64::from(a[(i, j)]) - C64::from(b[(i, j)]) * (-l * tau).exp());
    let q = DVector::from_vec(critical_eigenvector(&a, &b, tau, omega)?);
    let defect = (delta(lambda) * &q).norm();
    let size = 1.0 + omega + a.norm() + b.norm();
    if !(defect <= 1e-8 * size) {
        return Err(CycleError::InvalidInput(format!("normal form: i {omega} is not a characteristic root (|Delta q| = {defect:.2e})")));
    }
    let p_raw = DVector::from_vec(critical_eigenvector(&a.transpose(), &b.transpose(), tau, omega)?);
    let delta_prime = DMatrix::from_fn(n, n, |i, j| if i == j { C64::new(1.0, 0.0) } else { C64::new(0.0, 0.0) } + C64::from(b[(i, j)]) * tau * (-lambda * tau).exp());
    let scale = (p_raw.transpose() * &delta_prime * &q)[(0, 0)];
    if !(scale.norm() > 1e-300) {
        return Err(CycleError::Numerical("normal form: p Delta'(i omega) q = 0 (not a simple Hopf pair)".into()));
    }
    let p = p_raw / scale;
    let pair = |v: &DVector<C64>, l: C64| -> DVector<C64> {
        let shift = (-l * tau).exp();
        DVector::from_iterator(2 * n, v.iter().copied().chain(v.iter().map(|z| *z * shift)))
    };
    let at = |offset: &[f64]| jacobian_pair(system, &star.iter().zip(offset).map(|(s, o)| s + o).collect::<Vec<_>>());
    let real_part = |w: &DVector<C64>| w.iter().map(|z| z.re).collect::<Vec<f64>>();
    let imag_part = |w: &DVector<C64>| w.iter().map(|z| z.im).collect::<Vec<f64>>();
    let scaled = |v: &[f64], s: f64| v.iter().map(|x| x * s).collect::<Vec<f64>>();
    let sum = |u: &[f64], v: &[f64], su: f64, sv: f64| u.iter().zip(v).map(|(x, y)| su * x + sv * y).collect::<Vec<f64>>();
    let h = step;
    // D K [u] for real u (central difference), then complex by linearity.
    let first = |u: &[f64]| {
        let plus = at(&scaled(u, h));
        let minus = at(&scaled(u, -h));
        ((plus.0 - minus.0) / (2.0 * h), (plus.1 - minus.1) / (2.0 * h))
    };
    let d_k = |w: &DVector<C64>| {
        let (re, im) = (first(&real_part(w)), first(&imag_part(w)));
        combine(&[(C64::new(1.0, 0.0), &re), (C64::new(0.0, 1.0), &im)])
    };
    // D^2 K [u, v] for real u, v, then complex by bilinearity.
    let second = |u: &[f64], v: &[f64]| {
        let pp = at(&sum(u, v, h, h));
        let pm = at(&sum(u, v, h, -h));
        let mp = at(&sum(u, v, -h, h));
        let mm = at(&sum(u, v, -h, -h));
        let d = 4.0 * h * h;
        ((pp.0 - pm.0 - mp.0 + mm.0) / d, (pp.1 - pm.1 - mp.1 + mm.1) / d)
    };
    let d2_k = |w1: &DVector<C64>, w2: &DVector<C64>| {
        let (r1, i1, r2, i2) = (real_part(w1), imag_part(w1), real_part(w2), imag_part(w2));
        let rr = second(&r1, &r2);
        let ii = second(&i1, &i2);
        let ri = second(&r1, &i2);
        let ir = second(&i1, &r2);
        combine(&[(C64::new(1.0, 0.0), &rr), (C64::new(-1.0, 0.0), &ii), (C64::new(0.0, 1.0), &ri), (C64::new(0.0, 1.0), &ir)])
    };
    let bilinear = |w1: &DVector<C64>, w2: &DVector<C64>| apply(&d_k(w1), w2, n);
    let trilinear = |w1: &DVector<C64>, w2: &DVector<C64>, w3: &DVector<C64>| apply(&d2_k(w1, w2), w3, n);
    let solve = |m: DMatrix<C64>, rhs: DVector<C64>, what: &str| -> Result<DVector<C64>, CycleError> {
        m.lu().solve(&rhs).ok_or_else(|| CycleError::Numerical(format!("normal form: Delta({what}) is singular")))
    };
    let big_q = pair(&q, lambda);
    let big_q_bar = pair(&q.map(|z| z.conj()), lambda.conj());
    let h20 = solve(delta(2.0 * lambda), bilinear(&big_q, &big_q), "2 i omega")?;
    let h11 = solve(delta(C64::new(0.0, 0.0)), bilinear(&big_q, &big_q_bar), "0")?;
    let bracket = trilinear(&big_q, &big_q, &big_q_bar) + bilinear(&big_q_bar, &pair(&h20, 2.0 * lambda)) + bilinear(&big_q, &pair(&h11, C64::new(0.0, 0.0))) * C64::new(2.0, 0.0);
    let c1 = (p.transpose() * bracket)[(0, 0)] * 0.5;
    if !(c1.re.is_finite() && c1.im.is_finite()) {
        return Err(CycleError::Numerical("normal form: c1 is not finite".into()));
    }
    Ok(HopfNormalForm { omega, c1_re: c1.re, c1_im: c1.im, l1: c1.re / omega })
}
