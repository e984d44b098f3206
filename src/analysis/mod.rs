//! Stability and bifurcation analysis of the stance DDE: rightmost characteristic roots,
//! fold and Hopf curves, charts. Uses the model, never the FMI layer.

use crate::model::Params;

/// What the FMU reports about the stability of its upright equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityReport {
    /// Real part of the rightmost characteristic root, [1/s].
    pub lambda_re: f64,
    /// Imaginary part (>= 0) of the rightmost characteristic root, [rad/s].
    pub lambda_im: f64,
    /// Fold gain: smallest kp with positive total ankle stiffness at the current u, kf, [1/m].
    pub kp_min: f64,
    /// Total static ankle stiffness, muscles plus gravity, [N.m/rad].
    pub k_ankle: f64,
}

/// Why an analysis could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    #[error(transparent)]
    Params(#[from] crate::model::ParamError),
    #[error(transparent)]
    Equilibrium(#[from] crate::model::EquilibriumError),
    #[error("{0}")]
    Numerical(String),
}

/// Stability of the upright equilibrium for `params`.
pub fn stability_report(params: &Params) -> Result<StabilityReport, AnalysisError> {
    params.validate()?;
    let _ = crate::model::StanceModel::new(params.clone()).linearize()?;
    Err(AnalysisError::Numerical("stability analysis is not implemented yet".into()))
}
