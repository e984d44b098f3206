//! Periodic orbits of `x'(t) = f(x(t), x(t - tau))` by orthogonal collocation
//! (Engelborghs, Luzyanina, in 't Hout and Roose 2000, the method of DDE-BIFTOOL).
//!
//! # Discretisation
//! Time is scaled by the period: `t = T s`, `s in [0, 1]`, so the profile `p(s) = x(T s)`
//! satisfies `p'(s) = T f(p(s), p(s - tau / T))`, with `s - tau/T` taken modulo 1 (the
//! orbit is periodic, so the delayed argument is read off the same profile). On a mesh
//! `0 = s_0 < s_1 < ... < s_L = 1`, `p` is a continuous piecewise polynomial of degree `m`,
//! stored by its values at the `m + 1` equidistant nodes of each interval (shared at the
//! interval ends: `L m + 1` nodes). The equations are
//!
//! ```text
//! p'(c) - T f(p(c), p((c - tau/T) mod 1)) = 0      at the m Gauss-Legendre points c of every interval
//! p(0) - p(1) = 0                                  periodicity
//! sum_c w_c h_i <p(c) - p_ref(c), p_ref'(c)> = 0   integral phase condition
//! ```
//! `n (L m + 1) + 1` equations for the node values and `T`. The phase condition, against a
//! reference orbit (the previous one on a branch, or the initial guess), removes the freedom
//! of time shifts: it asks the new orbit to be the shift closest to the reference in `L2`.
//!
//! # Newton
//! The Jacobian is exact: it is assembled from `df/dx` and `df/dxd` at the collocation points
//! (the system supplies them; the stance model through num-dual), with the derivative of the
//! delayed argument with respect to `T`, `d p(c - tau/T) / dT = p'(c - tau/T) tau / T^2`.
//! Only the derivative with respect to a continuation parameter is a finite difference
//! (see `continuation.rs`). The linear systems are solved by sparse LU (faer, `sparse.rs`):
//! `n (L m + 1) + 1` unknowns, each row coupling `2 n (m + 1) + 1` of them.

use super::sparse::{split_dense_row, BorderedLu, SparseMatrix};
use super::system::DelaySystem;
use super::CycleError;
use nalgebra::{DMatrix, DVector};

/// Gauss-Legendre points and weights on `[0, 1]` for `m` points (Newton on `P_m`).
pub fn gauss_legendre(m: usize) -> (Vec<f64>, Vec<f64>) {
    let mut points = Vec::with_capacity(m);
    let mut weights = Vec::with_capacity(m);
    for i in 0..m {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (m as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=m {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            let pm = if m == 0 { 1.0 } else { p1 };
            let pm1 = if m == 1 { 1.0 } else { p0 };
            dp = m as f64 * (x * pm - pm1) / (x * x - 1.0);
            let dx = pm / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        points.push(0.5 * (1.0 - x));
        weights.push(1.0 / ((1.0 - x * x) * dp * dp));
    }
    let mut pairs: Vec<(f64, f64)> = points.into_iter().zip(weights).collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    pairs.into_iter().unzip()
}

/// Values and derivatives of the Lagrange basis on the equidistant nodes `j/m` at `xi`.
pub fn lagrange_basis(m: usize, xi: f64, values: &mut [f64], derivatives: &mut [f64]) {
    for j in 0..=m {
        let xj = j as f64 / m as f64;
        let mut v = 1.0;
        let mut d = 0.0;
        for k in 0..=m {
            if k == j {
                continue;
            }
            let xk = k as f64 / m as f64;
            let factor = (xi - xk) / (xj - xk);
            d = d * factor + v / (xj - xk);
            v *= factor;
        }
        values[j] = v;
        derivatives[j] = d;
    }
}

/// A periodic orbit: the profile on its mesh and the period.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PeriodicOrbit {
    /// States.
    pub dim: usize,
    /// Polynomial degree per interval.
    pub degree: usize,
    /// Mesh `0 = s_0 < ... < s_L = 1`.
    pub mesh: Vec<f64>,
    /// Node values, node-major: node `k` (of `L m + 1`) occupies `[k n, (k + 1) n)`.
    pub values: Vec<f64>,
    /// Period, in the system's time unit.
    pub period: f64,
}

impl PeriodicOrbit {
    pub fn intervals(&self) -> usize {
        self.mesh.len() - 1
    }
    pub fn nodes(&self) -> usize {
        self.intervals() * self.degree + 1
    }
    /// `s` of node `k`.
    pub fn node_time(&self, k: usize) -> f64 {
        let m = self.degree;
        let (i, j) = (k / m, k % m);
        if i == self.intervals() {
            return 1.0;
        }
        self.mesh[i] + (self.mesh[i + 1] - self.mesh[i]) * j as f64 / m as f64
    }
    pub fn node(&self, k: usize) -> &[f64] {
        &self.values[k * self.dim..(k + 1) * self.dim]
    }

    /// Interval containing `s in [0, 1]` and the local coordinate in `[0, 1]`.
    pub fn locate(&self, s: f64) -> (usize, f64) {
        locate(&self.mesh, s)
    }

    /// `p(s)` and `p'(s)` (derivative with respect to `s`), `s` taken modulo 1.
    pub fn eval(&self, s: f64, value: &mut [f64], derivative: &mut [f64]) {
        let s = s.rem_euclid(1.0);
        let (i, xi) = self.locate(s);
        let m = self.degree;
        let h = self.mesh[i + 1] - self.mesh[i];
        let mut l = vec![0.0; m + 1];
        let mut dl = vec![0.0; m + 1];
        lagrange_basis(m, xi, &mut l, &mut dl);
        value.iter_mut().for_each(|v| *v = 0.0);
        derivative.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..=m {
            let node = self.node(i * m + j);
            for k in 0..self.dim {
                value[k] += l[j] * node[k];
                derivative[k] += dl[j] / h * node[k];
            }
        }
    }

    /// Component `k` sampled at `count` equidistant `s` in `[0, 1)`.
    pub fn sample(&self, component: usize, count: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.dim];
        let mut d = vec![0.0; self.dim];
        (0..count)
            .map(|i| {
                self.eval(i as f64 / count as f64, &mut v, &mut d);
                v[component]
            })
            .collect()
    }

    /// Max and min of component `k` over the orbit (dense sampling of the polynomials).
    pub fn range(&self, component: usize) -> (f64, f64) {
        let samples = self.sample(component, 8 * self.nodes());
        let nodes = (0..self.nodes()).map(|k| self.node(k)[component]);
        samples.into_iter().chain(nodes).fold((f64::NEG_INFINITY, f64::INFINITY), |(hi, lo), v| (hi.max(v), lo.min(v)))
    }

    /// The same orbit on another mesh and degree (interpolation).
    pub fn remeshed(&self, mesh: Vec<f64>, degree: usize) -> PeriodicOrbit {
        let mut out = PeriodicOrbit { dim: self.dim, degree, mesh, values: Vec::new(), period: self.period };
        let mut v = vec![0.0; self.dim];
        let mut d = vec![0.0; self.dim];
        let mut values = Vec::with_capacity(out.nodes() * self.dim);
        for k in 0..out.nodes() {
            let s = out.node_time(k);
            self.eval(if k + 1 == out.nodes() { 0.0 } else { s }, &mut v, &mut d);
            values.extend_from_slice(&v);
        }
        out.values = values;
        out
    }

    /// The same orbit started at mesh point `start` (its phase shifted by `-mesh[start]`):
    /// the mesh and the node values rotate, the piecewise polynomial is unchanged (no
    /// interpolation).
    pub fn rotated(&self, start: usize) -> PeriodicOrbit {
        let intervals = self.intervals();
        let start = start % intervals;
        let origin = self.mesh[start];
        let mut mesh: Vec<f64> = (0..intervals).map(|i| (self.mesh[(start + i) % intervals] - origin).rem_euclid(1.0)).collect();
        mesh[0] = 0.0;
        mesh.push(1.0);
        let (n, m) = (self.dim, self.degree);
        let mut values = Vec::with_capacity(self.values.len());
        for k in 0..intervals * m {
            values.extend_from_slice(self.node((start * m + k) % (intervals * m)));
        }
        values.extend_from_slice(self.node(start * m));
        debug_assert_eq!(values.len(), n * self.nodes());
        PeriodicOrbit { dim: n, degree: m, mesh, values, period: self.period }
    }

    /// An orbit from samples `x(s_i)` of one period at `count` equidistant `s_i = i / count`
    /// (periodic linear interpolation onto the nodes).
    pub fn from_samples(dim: usize, samples: &[Vec<f64>], period: f64, intervals: usize, degree: usize) -> PeriodicOrbit {
        let mesh: Vec<f64> = (0..=intervals).map(|i| i as f64 / intervals as f64).collect();
        let mut orbit = PeriodicOrbit { dim, degree, mesh, values: Vec::new(), period };
        let count = samples.len();
        for k in 0..orbit.nodes() {
            let s = orbit.node_time(k).rem_euclid(1.0) * count as f64;
            let i0 = (s.floor() as usize).min(count - 1);
            let frac = s - i0 as f64;
            let i1 = (i0 + 1) % count;
            for c in 0..dim {
                orbit.values.push((1.0 - frac) * samples[i0][c] + frac * samples[i1][c]);
            }
        }
        orbit
    }
}

/// Interval of `mesh` containing `s` and the local coordinate.
pub fn locate(mesh: &[f64], s: f64) -> (usize, f64) {
    let intervals = mesh.len() - 1;
    let i = match mesh.binary_search_by(|t| t.total_cmp(&s)) {
        Ok(i) => i.min(intervals - 1),
        Err(i) => i.saturating_sub(1).min(intervals - 1),
    };
    let h = mesh[i + 1] - mesh[i];
    (i, ((s - mesh[i]) / h).clamp(0.0, 1.0))
}

/// What one collocation point contributes: indices and basis weights of the current and
/// delayed arguments.
pub(super) struct PointStencil {
    pub(super) interval: usize,
    /// Local coordinate of the collocation point in its interval.
    pub(super) xi: f64,
    pub(super) basis: Vec<f64>,
    pub(super) basis_derivative: Vec<f64>,
    pub(super) delayed_interval: usize,
    pub(super) delayed_basis: Vec<f64>,
    pub(super) delayed_basis_derivative: Vec<f64>,
    pub(super) h: f64,
    pub(super) delayed_h: f64,
    pub(super) weight: f64,
}

impl PointStencil {
    /// The rows of this collocation point for node `j` of its own interval: `d/ds` of the
    /// basis minus `period * a` times the basis value (`a = df/dx` there). Shared by the
    /// orbit's Newton matrix and the variational equation's `M_Y`.
    pub(super) fn add_current_block(&self, matrix: &mut SparseMatrix, row0: usize, j: usize, a: &DMatrix<f64>, period: f64, m: usize) {
        let n = a.nrows();
        let col0 = (self.interval * m + j) * n;
        for r in 0..n {
            for c in 0..n {
                matrix.add(row0 + r, col0 + c, -period * a[(r, c)] * self.basis[j]);
            }
            matrix.add(row0 + r, col0 + r, self.basis_derivative[j] / self.h);
        }
    }
}

/// Stencils of every collocation point for the mesh, degree, and delay in `s` units.
pub(super) fn stencils(orbit: &PeriodicOrbit, delay_s: f64) -> Vec<PointStencil> {
    let m = orbit.degree;
    let (gauss, weights) = gauss_legendre(m);
    let mut out = Vec::with_capacity(orbit.intervals() * m);
    for i in 0..orbit.intervals() {
        let h = orbit.mesh[i + 1] - orbit.mesh[i];
        for (c, w) in gauss.iter().zip(&weights) {
            let mut basis = vec![0.0; m + 1];
            let mut basis_derivative = vec![0.0; m + 1];
            lagrange_basis(m, *c, &mut basis, &mut basis_derivative);
            let s = orbit.mesh[i] + h * c;
            let sd = (s - delay_s).rem_euclid(1.0);
            let (k, xid) = orbit.locate(sd);
            let mut delayed_basis = vec![0.0; m + 1];
            let mut delayed_basis_derivative = vec![0.0; m + 1];
            lagrange_basis(m, xid, &mut delayed_basis, &mut delayed_basis_derivative);
            out.push(PointStencil {
                interval: i,
                xi: *c,
                basis,
                basis_derivative,
                delayed_interval: k,
                delayed_basis,
                delayed_basis_derivative,
                h,
                delayed_h: orbit.mesh[k + 1] - orbit.mesh[k],
                weight: w * h,
            });
        }
    }
    out
}

/// The collocation system for a fixed system: residual and Jacobian.
pub struct Collocation<'a, S: DelaySystem> {
    pub system: &'a S,
}

/// Residual and Jacobian in the unknowns `[node values, T]`.
pub struct Linearised {
    pub residual: DVector<f64>,
    /// Rows: equations; columns: node values then `T` (empty unless asked for).
    pub jacobian: SparseMatrix,
}

/// Everything about the linearised variational equation along an orbit that Floquet
/// analysis needs: `df/dx`, `df/dxd` at every collocation point.
pub struct PointJacobians {
    pub a: Vec<DMatrix<f64>>,
    pub b: Vec<DMatrix<f64>>,
}

impl<S: DelaySystem> Collocation<'_, S> {
    /// Number of equations = unknowns `n (L m + 1) + 1`.
    pub fn size(orbit: &PeriodicOrbit) -> usize {
        orbit.dim * orbit.nodes() + 1
    }

    fn check(&self, orbit: &PeriodicOrbit) -> Result<(), CycleError> {
        if orbit.dim != self.system.dim() {
            return Err(CycleError::InvalidInput(format!("orbit has {} states, the system {}", orbit.dim, self.system.dim())));
        }
        if !(orbit.period.is_finite() && orbit.period > 0.0) {
            return Err(CycleError::Numerical(format!("period {} is not positive and finite", orbit.period)));
        }
        if orbit.values.iter().any(|v| !v.is_finite()) {
            return Err(CycleError::Numerical("orbit profile has non-finite values".into()));
        }
        Ok(())
    }

    /// Residual and exact Jacobian at `orbit` with phase reference `reference` (same mesh).
    pub fn linearise(&self, orbit: &PeriodicOrbit, reference: &PeriodicOrbit, with_jacobian: bool) -> Result<Linearised, CycleError> {
        self.check(orbit)?;
        let n = orbit.dim;
        let m = orbit.degree;
        let nodes = orbit.nodes();
        let size = Self::size(orbit);
        let t_col = n * nodes;
        let period = orbit.period;
        let tau = self.system.delay();
        let delay_s = tau / period;
        let mut residual = DVector::zeros(size);
        let mut jacobian = SparseMatrix::new(if with_jacobian { size } else { 0 });
        let mut x = vec![0.0; n];
        let mut dx = vec![0.0; n];
        let mut xd = vec![0.0; n];
        let mut dxd = vec![0.0; n];
        let mut f = vec![0.0; n];
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, n);
        let mut ref_x = vec![0.0; n];
        let mut ref_dx = vec![0.0; n];
        let mut phase = 0.0;
        for (row_point, st) in stencils(orbit, delay_s).iter().enumerate() {
            combine(orbit, st.interval, &st.basis, &st.basis_derivative, st.h, &mut x, &mut dx);
            combine(orbit, st.delayed_interval, &st.delayed_basis, &st.delayed_basis_derivative, st.delayed_h, &mut xd, &mut dxd);
            self.system.rhs(&x, &xd, &mut f);
            let row0 = row_point * n;
            for k in 0..n {
                residual[row0 + k] = dx[k] - period * f[k];
            }
            // Phase condition, with the same quadrature (Gauss points, weights w h).
            let s = orbit.mesh[st.interval] + st.h * st.xi;
            reference.eval(s, &mut ref_x, &mut ref_dx);
            for k in 0..n {
                phase += st.weight * (x[k] - ref_x[k]) * ref_dx[k];
            }
            if !with_jacobian {
                continue;
            }
            self.system.jacobians(&x, &xd, &mut a, &mut b);
            for j in 0..=m {
                let col0 = (st.interval * m + j) * n;
                st.add_current_block(&mut jacobian, row0, j, &a, period, m);
                let dcol0 = (st.delayed_interval * m + j) * n;
                for r in 0..n {
                    for c in 0..n {
                        jacobian.add(row0 + r, dcol0 + c, -period * b[(r, c)] * st.delayed_basis[j]);
                    }
                }
                // Phase row.
                for k in 0..n {
                    jacobian.add(size - 1, col0 + k, st.weight * st.basis[j] * ref_dx[k]);
                }
            }
            for r in 0..n {
                let mut bdxd = 0.0;
                for c in 0..n {
                    bdxd += b[(r, c)] * dxd[c];
                }
                jacobian.add(row0 + r, t_col, -f[r] - period * bdxd * tau / (period * period));
            }
        }
        // Periodicity.
        let row0 = n * orbit.intervals() * m;
        for k in 0..n {
            residual[row0 + k] = orbit.values[k] - orbit.values[(nodes - 1) * n + k];
            if with_jacobian {
                jacobian.add(row0 + k, k, 1.0);
                jacobian.add(row0 + k, (nodes - 1) * n + k, -1.0);
            }
        }
        residual[size - 1] = phase;
        if residual.iter().any(|v| !v.is_finite()) {
            return Err(CycleError::Numerical("collocation residual is not finite (the orbit left the domain of the model)".into()));
        }
        if with_jacobian && !jacobian.is_finite() {
            return Err(CycleError::Numerical("collocation Jacobian is not finite".into()));
        }
        Ok(Linearised { residual, jacobian })
    }

    /// `df/dx`, `df/dxd` at the collocation points of `orbit`, in the order of the equations.
    pub fn point_jacobians(&self, orbit: &PeriodicOrbit) -> Result<PointJacobians, CycleError> {
        self.check(orbit)?;
        let n = orbit.dim;
        let delay_s = self.system.delay() / orbit.period;
        let mut x = vec![0.0; n];
        let mut dx = vec![0.0; n];
        let mut xd = vec![0.0; n];
        let mut dxd = vec![0.0; n];
        let mut out = PointJacobians { a: Vec::new(), b: Vec::new() };
        for st in stencils(orbit, delay_s) {
            combine(orbit, st.interval, &st.basis, &st.basis_derivative, st.h, &mut x, &mut dx);
            combine(orbit, st.delayed_interval, &st.delayed_basis, &st.delayed_basis_derivative, st.delayed_h, &mut xd, &mut dxd);
            let mut a = DMatrix::zeros(n, n);
            let mut b = DMatrix::zeros(n, n);
            self.system.jacobians(&x, &xd, &mut a, &mut b);
            out.a.push(a);
            out.b.push(b);
        }
        Ok(out)
    }
}

fn combine(orbit: &PeriodicOrbit, interval: usize, basis: &[f64], basis_derivative: &[f64], h: f64, x: &mut [f64], dx: &mut [f64]) {
    let n = orbit.dim;
    let m = orbit.degree;
    x.iter_mut().for_each(|v| *v = 0.0);
    dx.iter_mut().for_each(|v| *v = 0.0);
    for j in 0..=m {
        let node = orbit.node(interval * m + j);
        for k in 0..n {
            x[k] += basis[j] * node[k];
            dx[k] += basis_derivative[j] / h * node[k];
        }
    }
}

/// Options of the Newton iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonOptions {
    pub max_iterations: usize,
    /// Converged when the max-norm of the step is below this (relative to 1 + |unknown|).
    pub step_tolerance: f64,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions { max_iterations: 16, step_tolerance: 1e-10 }
    }
}

/// A corrected orbit and how the correction went.
#[derive(Clone, Debug)]
pub struct Corrected {
    pub orbit: PeriodicOrbit,
    pub iterations: usize,
    /// Max-norm of the final residual.
    pub residual: f64,
}

/// Newton's method for the orbit of `system` near `guess`, with the phase condition
/// against `guess` itself.
pub fn correct<S: DelaySystem>(system: &S, guess: &PeriodicOrbit, options: &NewtonOptions) -> Result<Corrected, CycleError> {
    let collocation = Collocation { system };
    let reference = guess.clone();
    let mut orbit = guess.clone();
    for iteration in 1..=options.max_iterations {
        let lin = collocation.linearise(&orbit, &reference, true)?;
        
        let negative: Vec<f64> = lin.residual.iter().map(|v| -v).collect();
        let mut jacobian = lin.jacobian;
        let last_row = jacobian.size - 1;
        let phase_row = split_dense_row(&mut jacobian, last_row);
        let lu = BorderedLu::new(&jacobian, vec![phase_row])?;
        let step = lu.solve(&negative)?;
        let step_max = step.iter().fold(0.0_f64, |acc, v| acc.max(v.abs()));
        // Damped Newton with the natural monotonicity test (Deuflhard): accept the factor
        // when the simplified Newton correction at the trial point, with the same LU, is
        // smaller than the step. Unlike a residual norm this does not depend on how the
        // equations are scaled, which matters for the stance model: its CE equations are
        // stiff (rate ~ 1/a) when a muscle is switched off.
        let mut factor = 1.0;
        let mut trial = orbit.clone();
        for _ in 0..12 {
            trial = orbit.clone();
            apply_step(&mut trial, &step, factor);
            let acceptable = trial.period > 0.0
                && match collocation.linearise(&trial, &reference, false) {
                    Ok(l) => {
                        let neg: Vec<f64> = l.residual.iter().map(|v| -v).collect();
                        lu.solve(&neg).map(|simplified| simplified.iter().fold(0.0_f64, |acc, v| acc.max(v.abs())) <= (1.0 - 0.25 * factor) * step_max || step_max < 1e-9).unwrap_or(false)
                    }
                    Err(_) => false,
                };
            if acceptable {
                break;
            }
            factor *= 0.5;
        }
        if !(trial.period > 0.0) {
            return Err(CycleError::NoConvergence { iterations: iteration, detail: format!("period became {}", trial.period) });
        }
        orbit = trial;
        let scale = orbit.values.iter().fold(orbit.period.abs(), |acc, v| acc.max(v.abs()));
        let step_norm = factor * step.iter().fold(0.0_f64, |acc, v| acc.max(v.abs()));
        if factor == 1.0 && step_norm <= options.step_tolerance * (1.0 + scale) {
            let residual = collocation.linearise(&orbit, &reference, false)?.residual.amax();
            return Ok(Corrected { orbit, iterations: iteration, residual });
        }
    }
    Err(CycleError::NoConvergence { iterations: options.max_iterations, detail: "Newton step did not fall below tolerance".into() })
}

/// `orbit += factor * step` for a step laid out as `[node values, T, ...]`.
pub fn apply_step(orbit: &mut PeriodicOrbit, step: &[f64], factor: f64) {
    let len = orbit.values.len();
    for (v, d) in orbit.values.iter_mut().zip(&step[..len]) {
        *v += factor * d;
    }
    orbit.period += factor * step[len];
}

