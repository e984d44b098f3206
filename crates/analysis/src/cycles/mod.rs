//! Periodic orbits (limit cycles, ankle clonus) of the stance DDE beyond its Hopf curve:
//! orthogonal collocation, Floquet multipliers, continuation in one parameter.
//!
//! * [`system`]: the small trait [`DelaySystem`] (`f(x, xd)` and both Jacobians) the
//!   numerics need, and the Hutchinson equation as a test case. Nothing here knows muscles
//!   except [`stance`].
//! * [`collocation`]: piecewise polynomials of degree `m` on a mesh of one period, Gauss-Legendre
//!   collocation, periodicity, integral phase condition, Newton with the exact Jacobian.
//! * [`floquet`]: multipliers from the discretised monodromy operator (DDE-BIFTOOL's method).
//! * [`continuation`]: pseudo-arclength continuation from a Hopf point, with detection of
//!   folds of cycles, period doublings and tori.
//! * [`report`]: what is reported about orbits, branches and the region-IV map, typed
//!   and serialisable (the command line's JSON).
//! * [`stance`]: the stance model as a [`DelaySystem`], Hopf points in kp, kv, tau or u,
//!   orbits from a simulated trajectory, and what the CLI reports (period, Hz, amplitude,
//!   peak forces).
//!
//! Method and numbers against the paper: docs/cycles.md. References: Engelborghs,
//! Luzyanina, in 't Hout, Roose, "Collocation methods for the computation of periodic
//! solutions of delay differential equations", SIAM J. Sci. Comput. 22 (2000); DDE-BIFTOOL
//! (Engelborghs, Luzyanina, Roose 2002); Verdaasdonk et al., Sect. 3.1-3.4.

pub mod collocation;
pub mod continuation;
pub mod floquet;
pub mod mesh;
pub mod normal_form;
pub mod report;
pub mod sparse;
pub mod stance;
pub mod system;

pub use collocation::{correct, Corrected, NewtonOptions, PeriodicOrbit};
pub use mesh::correct_adaptive;
pub use continuation::{continue_from_hopf, continue_from_hopf_observed, Branch, BranchEvent, BranchPoint, ContinuationOptions, CycleBifurcation, HopfStart};
pub use floquet::{floquet_multipliers, Floquet, Multiplier};
pub use mesh::MeshAdaptation;
pub use system::{DelaySystem, Hutchinson};

use crate::linear_dde::C64;
use nalgebra::DMatrix;

/// Why a periodic orbit could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CycleError {
    #[error("invalid input: {0}")]
    InvalidInput(String),
    #[error("{0}")]
    Numerical(String),
    #[error("Newton did not converge after {iterations} iterations: {detail}")]
    NoConvergence { iterations: usize, detail: String },
    #[error("not supported: {0}")]
    Unsupported(String),
    #[error("no limit cycle: {0}")]
    NoCycle(String),
    #[error(transparent)]
    Analysis(#[from] crate::AnalysisError),
    #[error(transparent)]
    Params(#[from] reflex_model::ParamError),
    #[error(transparent)]
    Equilibrium(#[from] reflex_model::EquilibriumError),
    #[error("simulation: {0}")]
    Simulation(String),
}

/// A null vector of `Delta(i omega) = i omega I - A0 - A1 exp(-i omega tau)` (smallest right
/// singular vector), scaled so that its largest entry is real and 1.
pub fn critical_eigenvector(a0: &DMatrix<f64>, a1: &DMatrix<f64>, tau: f64, omega: f64) -> Result<Vec<C64>, CycleError> {
    let n = a0.nrows();
    let lambda = C64::new(0.0, omega);
    let delay = (-lambda * tau).exp();
    let delta = DMatrix::from_fn(n, n, |i, j| {
        let id = if i == j { lambda } else { C64::new(0.0, 0.0) };
        id - C64::from(a0[(i, j)]) - delay * a1[(i, j)]
    });
    let svd = delta.svd(false, true);
    let v_t = svd.v_t.ok_or_else(|| CycleError::Numerical("SVD of the characteristic matrix failed".into()))?;
    let (index, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .ok_or_else(|| CycleError::Numerical("empty characteristic matrix".into()))?;
    let v: Vec<C64> = (0..n).map(|j| v_t[(index, j)].conj()).collect();
    let big = v.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap_or(C64::new(1.0, 0.0));
    if !(big.norm() > 0.0) {
        return Err(CycleError::Numerical("zero null vector".into()));
    }
    Ok(v.into_iter().map(|z| z / big).collect())
}
