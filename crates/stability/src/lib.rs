//! Stability of the upright stance, the linear part of the paper's analysis: rightmost
//! characteristic roots, fold and Hopf curves, regions. Uses the model, never a solver or
//! the FMI layer; the FMU reports [`stability_report`] as calculated parameters.
//! Periodic orbits, figures and charts are in the `reflex-analysis` crate.
//!
//! * [`linear_dde`]: `x' = A0 x + A1 x(t - tau)`, its characteristic matrix, Newton refinement.
//! * [`roots`]: rightmost roots by the pseudospectral (Chebyshev) discretisation of the
//!   infinitesimal generator (Breda, Maset, Vermiglio 2005) plus Newton.
//! * [`stance`]: the stance linearisation as a reflex loop: the gains enter `A1` as a rank-one
//!   term affine in `(kp, kv)`; fold gain `kp_min`, static ankle stiffness.
//! * [`hopf`]: fold line and Hopf curves in the `(kp, kv)` plane by D-subdivision, special
//!   points (Bogdanov-Takens, turning point, fold-Hopf) and regions I-IV.
//!
//! Paper: Verdaasdonk et al., "Bifurcation and stability analysis in musculoskeletal systems:
//! a study in human stance", Sect. 2.3, 3 and Appendix C; the model readings are those of
//! docs/model.md. Units: SI, `lambda` in 1/s, imaginary parts and `omega` in rad/s,
//! kp in 1/m, kv in s/m, kf in 1/N, stiffness in N.m/rad.

pub mod eigen;
pub mod hopf;
pub mod linear_dde;
pub mod pade;
pub mod roots;
pub mod stance;

pub use hopf::{HopfBranch, HopfPoint, Region};
pub use linear_dde::{LinearDde, C64};
pub use roots::{rightmost_roots, CharacteristicRoot, RootOptions};
pub use stance::ReflexLoop;

use reflex_model::{show_number, Params};

/// What the FMU reports about the stability of its upright equilibrium.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StabilityReport {
    /// Real part of the rightmost characteristic root, [1/s].
    pub lambda_re: f64,
    /// Imaginary part (>= 0) of the rightmost characteristic root, [rad/s].
    pub lambda_im: f64,
    /// Fold gain: smallest kp with positive total ankle stiffness at the current u, kf, [1/m].
    /// `None` where the reflexes cannot act (the excitation is clipped at the equilibrium,
    /// e.g. u = 0): no gain changes the stiffness, yet the roots and the stiffness exist.
    pub kp_min: Option<f64>,
    /// Total static ankle stiffness, muscles plus gravity, [N.m/rad].
    pub k_ankle: f64,
}

/// Why an analysis could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    #[error(transparent)]
    Params(#[from] reflex_model::ParamError),
    #[error(transparent)]
    Equilibrium(#[from] reflex_model::EquilibriumError),
    #[error("the reflexes have no effect at the equilibrium (u = {}, kf = {} 1/N: the excitation is clipped, activation {}); there is no fold gain", show_number(*.u), show_number(*.kf), show_number(*.activation))]
    ReflexSaturated { u: f64, kf: f64, activation: f64 },
    #[error("the excitation u + kf F_se sits exactly on its {} at the equilibrium (u = {}, kf = {} 1/N): reflexes pushing it past the clip are cut and those pulling it back are not, so no linearisation describes the sway; take u just off the clip, e.g. u = {}", if *.lower { format!("lower clip a_min = {}", show_number(*.bound)) } else { format!("upper clip {}", show_number(*.bound)) }, show_number(*.u), show_number(*.kf), show_number(*.suggestion))]
    ExcitationOnClip { u: f64, kf: f64, bound: f64, lower: bool, suggestion: f64 },
    #[error("SC = {} amplifies the rounding of the equilibrium's force-velocity ratio (Fv - 1 = {:.1e} instead of 0) to SC (Fv - 1) = {:.1e} in the smoothed switch, and the roots drift with it (1e-6 at SC = 1e10, 3 % at 1e15); they are meaningful up to SC (Fv - 1) = 1e-6, here SC <= {:.1e}", show_number(*.sc), .rounding, .sc * .rounding, 1e-6 / .rounding)]
    SwitchBeyondRounding { sc: f64, rounding: f64 },
    #[error("invalid input: {0}")]
    InvalidInput(String),
    #[error("{0}")]
    Numerical(String),
    #[error("chart: {0}")]
    Chart(String),
}

/// Stability of the upright equilibrium for `params`: the rightmost characteristic root,
/// the fold gain (if the reflexes can act) and the static ankle stiffness. Its cost:
/// crates/analysis/benches/analysis.rs, BENCHMARKS.md, 'Analysis: roots, Hopf curves, figures'.
pub fn stability_report(params: &Params) -> Result<StabilityReport, AnalysisError> {
    let reflex_loop = ReflexLoop::new(params)?;
    let dde = reflex_loop.dde_at_params()?;
    let roots = rightmost_roots(&dde, 1, &RootOptions::default())?;
    let root = roots
        .first()
        .ok_or_else(|| AnalysisError::Numerical("no characteristic root found".into()))?;
    let kp_min = match reflex_loop.fold_kp() {
        Ok(kp) => Some(kp),
        Err(AnalysisError::ReflexSaturated { .. }) => None,
        Err(e) => return Err(e),
    };
    let k_ankle = reflex_loop.ankle_stiffness(params.kp, params.kv);
    if !k_ankle.is_finite() {
        return Err(AnalysisError::Numerical(format!("static ankle stiffness is not finite ({k_ankle})")));
    }
    Ok(StabilityReport { lambda_re: root.re, lambda_im: root.im, kp_min, k_ankle })
}
