//! Floquet multipliers of a periodic orbit from its collocation system (the discretised
//! monodromy operator, as DDE-BIFTOOL computes it: Engelborghs et al. 2000, Sect. 4).
//!
//! # Method
//! The variational equation along the orbit, in scaled time, is
//! `y'(s) = T (A(s) y(s) + B(s) y(s - tau/T))` with `A = df/dx`, `B = df/dxd` on the orbit.
//! Its state is the segment of `y` on `[-tau/T, 0]`. It is represented by the node values
//! of the mesh intervals that cover `[1 - tau/T, 1]` (shifted by one period), `H`. The same
//! collocation equations as for the orbit (same mesh, degree and Gauss points), now linear,
//! on one period `[0, 1]` with `y(0) = H(end)` and delayed arguments before `s = 0` read off
//! `H`, give `M_Y Y = -M_H H` for the node values `Y` on `[0, 1]`. The new segment is the
//! restriction of `Y` to the same intervals, so the monodromy matrix is
//! `Phi = S (-M_Y^-1 M_H)` with `S` that selection. Its eigenvalues approximate the
//! multipliers; one of them, the trivial multiplier (the orbit's own time shift `p'`), is 1
//! exactly for the continuous problem, and its distance from 1 measures the discretisation
//! error.
//!
//! `tau < T` is required (one period of the orbit holds the whole history segment), which
//! holds for the stance model's clonus (`T > 0.16 s`, `tau <= 0.15 s`) and the Hutchinson
//! test (`T = 4`, `tau = 1`).

use super::collocation::{stencils, Collocation, PeriodicOrbit};
use super::sparse::SparseMatrix;
use super::system::DelaySystem;
use super::CycleError;
use crate::eigen::hessenberg_qr_eigenvalues;
use crate::linear_dde::C64;
use nalgebra::DMatrix;
use serde::Serialize;

/// Multipliers with modulus within this of 1 count as on the unit circle (not unstable).
pub const UNIT_CIRCLE_MARGIN: f64 = 1e-6;

/// A multiplier, serialisable.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Multiplier {
    pub re: f64,
    pub im: f64,
    pub modulus: f64,
}

impl From<C64> for Multiplier {
    fn from(z: C64) -> Self {
        Multiplier { re: z.re, im: z.im, modulus: z.norm() }
    }
}

/// The Floquet multipliers of an orbit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Floquet {
    /// The nontrivial multipliers by decreasing modulus, at most `keep` of them.
    pub multipliers: Vec<Multiplier>,
    /// The multiplier taken as the trivial one (closest to 1).
    pub trivial: Multiplier,
    /// `|trivial - 1|`: the accuracy check.
    pub trivial_distance: f64,
    /// Nontrivial multipliers outside the unit circle (by more than [`UNIT_CIRCLE_MARGIN`]).
    pub unstable_count: usize,
    /// Size of the discretised monodromy matrix.
    pub matrix_size: usize,
}

impl Floquet {
    pub fn stable(&self) -> bool {
        self.unstable_count == 0
    }
    /// Largest nontrivial multiplier modulus (0 if none).
    pub fn dominant_modulus(&self) -> f64 {
        self.multipliers.first().map_or(0.0, |m| m.modulus)
    }
}

/// The discretised monodromy matrix of `orbit` (a solution of `system`).
pub fn monodromy_matrix<S: DelaySystem>(system: &S, orbit: &PeriodicOrbit) -> Result<DMatrix<f64>, CycleError> {
    let (solution, history_start) = variational_solutions(system, orbit)?;
    let columns = solution.ncols();
    Ok(DMatrix::from_fn(columns, columns, |i, j| solution[(history_start * orbit.dim + i, j)]))
}

/// The collocated solutions of the variational equation over one period for each unit
/// history (columns: the node values of the history intervals), and the first history node.
/// Row `k n + c` of a column is component `c` at node `k` of `[0, 1]`.
pub fn variational_solutions<S: DelaySystem>(system: &S, orbit: &PeriodicOrbit) -> Result<(DMatrix<f64>, usize), CycleError> {
    let n = orbit.dim;
    let m = orbit.degree;
    let period = orbit.period;
    let delay_s = system.delay() / period;
    if !(delay_s < 1.0) {
        return Err(CycleError::Unsupported(format!(
            "Floquet multipliers need the delay shorter than the period (tau = {}, T = {period})",
            system.delay()
        )));
    }
    let last = orbit.intervals() * m;
    let history_start = if delay_s <= 0.0 { last } else { orbit.locate(1.0 - delay_s).0 * m };
    let history_nodes = last - history_start + 1;
    let nodes = last + 1;
    let jac = Collocation { system }.point_jacobians(orbit)?;
    let mut m_y = SparseMatrix::new(n * nodes);
    let mut m_h = DMatrix::zeros(n * nodes, n * history_nodes);
    for k in 0..n {
        m_y.add(k, k, 1.0);
        m_h[(k, (history_nodes - 1) * n + k)] = -1.0;
    }
    for (point, st) in stencils(orbit, delay_s).iter().enumerate() {
        let row0 = n + point * n;
        let (a, b) = (&jac.a[point], &jac.b[point]);
        let s = orbit.mesh[st.interval] + st.h * st.xi;
        let delayed_in_history = s - delay_s < 0.0;
        for j in 0..=m {
            st.add_current_block(&mut m_y, row0, j, a, period, m);
            let node = st.delayed_interval * m + j;
            for r in 0..n {
                for c in 0..n {
                    let v = period * b[(r, c)] * st.delayed_basis[j];
                    if delayed_in_history {
                        m_h[(row0 + r, (node - history_start) * n + c)] -= v;
                    } else {
                        m_y.add(row0 + r, node * n + c, -v);
                    }
                }
            }
        }
    }
    let columns = n * history_nodes;
    let negative: Vec<f64> = m_h.as_slice().iter().map(|v| -v).collect();
    let solution = m_y.factor()?.solve_columns(&negative, columns)?;
    let rows = n * nodes;
    Ok((DMatrix::from_fn(rows, columns, |i, j| solution[j * rows + i]), history_start))
}

/// `orbit` rotated to start at the mesh point whose preceding delay window `[s - tau/T, s]`
/// holds the fewest mesh points. The multipliers do not depend on the phase, but the size of
/// the monodromy matrix is the number of nodes in that window, and an adapted mesh crowds
/// points at the kinks: on the stance clonus orbits a window on a kink cluster made the
/// dense eigenvalue problem 6x larger (and its cost with it: BENCHMARKS.md, 'Figures
/// behind code comments').
pub fn sparse_history_start<S: DelaySystem>(system: &S, orbit: &PeriodicOrbit) -> PeriodicOrbit {
    let delay_s = system.delay() / orbit.period;
    let intervals = orbit.intervals();
    if !(delay_s > 0.0 && delay_s < 1.0) {
        return orbit.clone();
    }
    let count = |j: usize| {
        let s = orbit.mesh[j];
        orbit.mesh[..intervals].iter().filter(|&&t| (s - t).rem_euclid(1.0) < delay_s && (s - t).rem_euclid(1.0) > 0.0).count()
    };
    let best = (0..intervals).min_by_key(|&j| count(j)).unwrap_or(0);
    if best == 0 { orbit.clone() } else { orbit.rotated(best) }
}

/// Floquet multipliers of `orbit`; `keep` bounds how many nontrivial ones are returned.
pub fn floquet_multipliers<S: DelaySystem>(system: &S, orbit: &PeriodicOrbit, keep: usize) -> Result<Floquet, CycleError> {
    let phi = monodromy_matrix(system, &sparse_history_start(system, orbit))?;
    let matrix_size = phi.nrows();
    // The monodromy matrix of a stance orbit whose reflexes saturate is close to nilpotent
    // (no dependence on the history while the excitation is clipped), where the Hessenberg QR
    // may stall; nalgebra's Schur decomposition is the fallback.
    let mut values = match hessenberg_qr_eigenvalues(&phi) {
        Ok(values) => values,
        Err(first) => nalgebra::linalg::Schur::try_new(phi.clone(), 1e-14, 100_000)
            .map(|schur| schur.complex_eigenvalues().iter().copied().collect::<Vec<C64>>())
            .ok_or_else(|| CycleError::Numerical(format!("monodromy eigenvalues: {first}; Schur decomposition did not converge either")))?,
    };
    if values.is_empty() {
        return Err(CycleError::Numerical("empty monodromy matrix".into()));
    }
    let trivial_index = values
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - 1.0).norm().total_cmp(&(b.1 - 1.0).norm()))
        .map(|(i, _)| i)
        .expect("non-empty");
    let trivial = values.remove(trivial_index);
    values.sort_by(|a, b| b.norm().total_cmp(&a.norm()));
    let unstable_count = values.iter().filter(|z| z.norm() > 1.0 + UNIT_CIRCLE_MARGIN).count();
    values.truncate(keep);
    Ok(Floquet {
        multipliers: values.into_iter().map(Multiplier::from).collect(),
        trivial: trivial.into(),
        trivial_distance: (trivial - 1.0).norm(),
        unstable_count,
        matrix_size,
    })
}
