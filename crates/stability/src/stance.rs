//! The stance model's linearisation seen as a reflex loop.
//!
//! The length and velocity reflexes enter only the excitations of the two activation
//! equations, `e = u + s (kp r theta(t - tau) + kv r omega(t - tau)) + kf F_se(t - tau)`, with
//! `s = -1` for the tibialis and `+1` for the soleus (Appendix A, `crates/model/src/rhs.rs`). At the
//! upright equilibrium `da'/de = 1/tau_act` with `tau_act = (tau_ac + tau_da)/2` (docs/model.md
//! §6), so the delayed Jacobian is
//!
//! ```text
//! A1(kp, kv) = A1_0 + b (kp e_theta + kv e_omega)^T,   b = (r / tau_act) (e_sol - e_ta)
//! ```
//! where `A1_0` holds the force feedback only. `b` is read off the model (the difference of
//! the delayed Jacobians at `kp = 1` and `kp = 0`), not re-derived, and the rank-one
//! structure is checked each time. The equilibrium depends on `u` and `kf` only, so one
//! equilibrium serves every `(kp, kv)`.
//!
//! With `M(lambda) = lambda I - A0 - A1_0 exp(-lambda tau)` (the loop opened at the reflex
//! gains) and the loop transfer functions `g_theta = e_theta^T M^-1 b`,
//! `g_omega = e_omega^T M^-1 b` (`= lambda g_theta`, since `theta' = omega`), the matrix
//! determinant lemma gives
//!
//! ```text
//! det Delta(lambda; kp, kv) = det M(lambda) (1 - exp(-lambda tau) (kp g_theta + kv g_omega))
//! ```
//! which is affine in `(kp, kv)`. At `lambda = 0` (`g_omega(0) = 0`) the fold line is
//! `kp_min = 1 / g_theta(0)`; on `lambda = i w` it gives the Hopf curve (see `hopf.rs`).
//!
//! # Static ankle stiffness
//! Under a constant perturbation moment `M_p` the linearised equilibrium shifts by
//! `x = -(A0 + A1)^-1 b_M M_p` (`b_M = e_omega / I`), so the total static ankle stiffness is
//! `K_ankle = M_p / theta = -1 / [(A0 + A1)^-1 b_M]_theta`, in N.m/rad: muscles plus gravity
//! `K_g = -m g l_com`. By Cramer's rule `K_ankle = -det(A0 + A1) / det((A0 + A1) with column
//! theta replaced by b_M)`; the denominator does not involve kp, so `K_ankle` is affine in kp
//! and vanishes exactly on the fold line.

use super::linear_dde::{LinearDde, C64};
use super::AnalysisError;
use reflex_model::linearization::Matrix6;
use reflex_model::rhs::{A_SOL, A_TA, L_SOL, L_TA, OMEGA, THETA};
use reflex_model::{Equilibrium, Inputs, Params, StanceModel, N_STATES};
use nalgebra::{DMatrix, DVector, SVector};

/// Relative size of a violation of the rank-one gain structure that we accept (rounding).
const STRUCTURE_TOLERANCE: f64 = 1e-9;

/// The linearised stance model at one `(u, kf, tau, ...)`, for any `(kp, kv)`.
#[derive(Clone, Debug)]
pub struct ReflexLoop {
    pub params: Params,
    pub equilibrium: Equilibrium,
    /// `df/dx(t)`, independent of kp and kv.
    pub a0: Matrix6,
    /// `df/dx(t - tau)` at `kp = kv = 0` (force feedback only).
    pub a1_open: Matrix6,
    /// Column through which the length and velocity reflexes act, [per unit of kp theta].
    pub reflex_input: SVector<f64, N_STATES>,
    /// `df/dM_p`.
    pub moment_input: SVector<f64, N_STATES>,
    pub tau: f64,
}

/// Intrinsic and reflexive stiffness terms of Sect. 2.3, per muscle and along the muscle
/// (N/m), and the ankle stiffness they add up to (N.m/rad). Derived by hand from the
/// static equations (`Fv = 1`) as an independent check of the linearisation.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StiffnessBreakdown {
    /// SE stiffness `dF/dl_se`, [N/m].
    pub k_se: f64,
    /// Intrinsic CE stiffness `F_max a dFl/dl_ce`, [N/m].
    pub k_ce: f64,
    /// Reflexive CE stiffness `F_max Fl kp`, [N/m].
    pub k_reflex: f64,
    /// Muscle stiffness along the muscle, `K_SE (K_CE + K_R) / (K_SE + K_CE - K_SE F_max Fl kf)`
    /// (the paper's formula for kf = 0), [N/m].
    pub k_muscle: f64,
    /// Both muscles of all legs about the ankle, `2 n_legs r^2 K_mus`, [N.m/rad].
    pub k_muscles_ankle: f64,
    /// Gravity, `-m g l_com`, [N.m/rad].
    pub k_gravity: f64,
    /// Total, [N.m/rad].
    pub k_total: f64,
}

fn to_dmatrix(m: &Matrix6) -> DMatrix<f64> {
    DMatrix::from_fn(N_STATES, N_STATES, |i, j| m[(i, j)])
}

impl ReflexLoop {
    /// Equilibrium and Jacobians for `params` (its kp, kv are ignored).
    pub fn new(params: &Params) -> Result<Self, AnalysisError> {
        params.validate()?;
        let open = Params { kp: 0.0, kv: 0.0, ..params.clone() };
        let model_open = StanceModel::new(open.clone());
        let equilibrium = model_open.equilibrium()?;
        // At a clip bound the excitation's derivative is one-sided: the Jacobians would be
        // those of the active side only (the simulation at u = 1 decays at -0.78 1/s where
        // that side's root says -1.04).
        let drive = params.u + params.kf * equilibrium.force;
        for (bound, lower, off_the_clip) in [(1.0, false, -1e-3), (params.a_min, true, params.a_min)] {
            if (drive - bound).abs() <= 4.0 * f64::EPSILON * bound {
                let suggestion = params.u + off_the_clip;
                return Err(AnalysisError::ExcitationOnClip { u: params.u, kf: params.kf, bound, lower, suggestion });
            }
        }
        // At rest Fv = 1 exactly, where the smoothed force-velocity switch w(Fv - 1) is 1/2
        // and the linearisation does not depend on SC; but the solved equilibrium has
        // Fv - 1 ~ 1e-16 of rounding, which a huge SC turns into a switch off 1/2.
        let l = equilibrium.l_ce_normalised;
        let fv = model_open.se_spring(reflex_model::Muscle::Soleus, l, 0.0)
            / (equilibrium.activation * model_open.force_length(l) * params.f_max);
        let rounding = (fv - 1.0).abs();
        // 1e-6 moves the roots by ~1e-7 of themselves (the drift is ~0.15 SC (Fv - 1)).
        if params.sc * rounding > 1e-6 {
            return Err(AnalysisError::SwitchBeyondRounding { sc: params.sc, rounding });
        }
        let x = equilibrium.state(0.0, 0.0);
        let inputs = Inputs::default();
        let a0 = model_open.jacobian_current(&x, &x, &inputs);
        let a1_open = model_open.jacobian_delayed(&x, &x, &inputs);
        let unit = |kp: f64, kv: f64| {
            StanceModel::new(Params { kp, kv, ..open.clone() }).jacobian_delayed(&x, &x, &inputs) - a1_open
        };
        let d_kp = unit(1.0, 0.0);
        let d_kv = unit(0.0, 1.0);
        let reflex_input: SVector<f64, N_STATES> = d_kp.column(THETA).into_owned();
        // Check the rank-one structure the fold and Hopf formulas rely on.
        let mut expected_kp = Matrix6::zeros();
        expected_kp.set_column(THETA, &reflex_input);
        let mut expected_kv = Matrix6::zeros();
        expected_kv.set_column(OMEGA, &reflex_input);
        let scale = reflex_input.amax().max(f64::MIN_POSITIVE);
        let deviation = (d_kp - expected_kp).amax().max((d_kv - expected_kv).amax());
        if deviation > STRUCTURE_TOLERANCE * scale {
            return Err(AnalysisError::Numerical(format!(
                "the reflex gains do not enter the delayed Jacobian as b (kp e_theta + kv e_omega)^T (deviation {deviation:e})"
            )));
        }
        // reflex_input = 0 (excitation clipped at the equilibrium) is a valid DDE whose
        // reflexes do nothing; fold_kp reports it as ReflexSaturated.
        let mut moment_input = SVector::zeros();
        moment_input[OMEGA] = model_open.c.c11;
        Ok(ReflexLoop { params: params.clone(), equilibrium, a0, a1_open, reflex_input, moment_input, tau: params.tau })
    }

    /// `A1` at the given gains.
    pub fn a1(&self, kp: f64, kv: f64) -> Matrix6 {
        let mut a1 = self.a1_open;
        for i in 0..N_STATES {
            a1[(i, THETA)] += kp * self.reflex_input[i];
            a1[(i, OMEGA)] += kv * self.reflex_input[i];
        }
        a1
    }

    /// The linear DDE at the given gains.
    pub fn dde(&self, kp: f64, kv: f64) -> Result<LinearDde, AnalysisError> {
        if !kp.is_finite() || !kv.is_finite() {
            return Err(AnalysisError::InvalidInput(format!("gains kp = {kp}, kv = {kv} must be finite")));
        }
        LinearDde::new(to_dmatrix(&self.a0), to_dmatrix(&self.a1(kp, kv)), self.tau)
    }

    /// The linear DDE at the gains of `params`.
    pub fn dde_at_params(&self) -> Result<LinearDde, AnalysisError> {
        self.dde(self.params.kp, self.params.kv)
    }

    fn open_matrix(&self, lambda: C64) -> DMatrix<C64> {
        let delay = (-lambda * self.tau).exp();
        DMatrix::from_fn(N_STATES, N_STATES, |i, j| {
            let diagonal = if i == j { lambda } else { C64::new(0.0, 0.0) };
            diagonal - self.a0[(i, j)] - delay * self.a1_open[(i, j)]
        })
    }

    /// `(g_theta, g_omega)(lambda)` and their derivatives in lambda, or `None` where the
    /// open loop `M(lambda)` is singular.
    pub fn loop_transfer(&self, lambda: C64) -> Option<LoopTransfer> {
        let lu = self.open_matrix(lambda).lu();
        let b = DVector::from_fn(N_STATES, |i, _| C64::from(self.reflex_input[i]));
        let y = lu.solve(&b)?;
        // d/dlambda M^-1 b = -M^-1 M' M^-1 b, M' = I + tau A1_0 exp(-lambda tau).
        let delay = (-lambda * self.tau).exp() * self.tau;
        let m_prime_y = DVector::from_fn(N_STATES, |i, _| {
            let mut s = y[i];
            for j in 0..N_STATES {
                s += delay * self.a1_open[(i, j)] * y[j];
            }
            s
        });
        let dy = -lu.solve(&m_prime_y)?;
        let finite = |c: C64| c.re.is_finite() && c.im.is_finite();
        if !(finite(y[THETA]) && finite(y[OMEGA]) && finite(dy[THETA]) && finite(dy[OMEGA])) {
            return None;
        }
        Some(LoopTransfer { theta: y[THETA], omega: y[OMEGA], d_theta: dy[THETA], d_omega: dy[OMEGA] })
    }

    /// Fold gain `kp_min = 1 / g_theta(0)`, [1/m]: zero total static ankle stiffness.
    /// Computed as the zero of the affine `det(A0 + A1(kp))` (no inverse of the open loop,
    /// which is itself singular where `kp_min = 0`, e.g. at u = 0.23).
    pub fn fold_kp(&self) -> Result<f64, AnalysisError> {
        let d0 = (self.a0 + self.a1(0.0, 0.0)).determinant();
        let d1 = (self.a0 + self.a1(1.0, 0.0)).determinant() - d0;
        let kp = -d0 / d1;
        if !kp.is_finite() || d1 == 0.0 {
            return Err(AnalysisError::ReflexSaturated {
                u: self.params.u,
                kf: self.params.kf,
                activation: self.equilibrium.activation,
            });
        }
        Ok(kp)
    }

    /// Total static ankle stiffness at gains `(kp, kv)` from the linearisation, [N.m/rad].
    pub fn ankle_stiffness(&self, kp: f64, kv: f64) -> f64 {
        let a = self.a0 + self.a1(kp, kv);
        let mut replaced = a;
        replaced.set_column(THETA, &self.moment_input);
        -a.determinant() / replaced.determinant()
    }

    /// The Sect. 2.3 stiffness terms from the static muscle equations (independent of the
    /// Jacobians; the tests compare the two).
    pub fn stiffness_breakdown(&self, kp: f64) -> StiffnessBreakdown {
        let p = &self.params;
        let model = StanceModel::new(p.clone());
        let c = &model.c;
        let l = self.equilibrium.l_ce_normalised;
        let a = self.equilibrium.activation;
        let force = self.equilibrium.force;
        // Spring F = c7 (exp(c8 x_se) - 1) in the normalised SE stretch x_se: dF/dx_se = c8 (F + c7).
        let k_se = c.c8 * (force + c.c7) / p.l_m0;
        let z = c.c2 * l - c.c3;
        let fl = (-z * z).exp();
        let dfl_dl = -2.0 * z * c.c2 * fl;
        let k_ce = c.c5 * a * dfl_dl / p.l_m0;
        // Excitation stays inside (a_min, 1): the reflexes act (otherwise both terms vanish).
        let drive = p.u + p.kf * force;
        let active = drive > p.a_min && drive < 1.0;
        let (k_reflex, force_feedback) = if active { (c.c5 * fl * kp, c.c5 * fl * p.kf) } else { (0.0, 0.0) };
        let k_muscle = k_se * (k_ce + k_reflex) / (k_se + k_ce - k_se * force_feedback);
        let k_muscles_ankle = 2.0 * p.n_legs * p.r * p.r * k_muscle;
        let k_gravity = p.gravity_stiffness();
        StiffnessBreakdown { k_se, k_ce, k_reflex, k_muscle, k_muscles_ankle, k_gravity, k_total: k_muscles_ankle + k_gravity }
    }

    /// Indices of the states, for callers that print them.
    pub const STATE_NAMES: [(&'static str, usize); 6] =
        [("a_ta", A_TA), ("a_sol", A_SOL), ("l_ce_ta", L_TA), ("l_ce_sol", L_SOL), ("theta", THETA), ("omega", OMEGA)];
}

/// Loop transfer functions from the reflex drive to theta and omega, and their
/// lambda-derivatives.
#[derive(Clone, Copy, Debug)]
pub struct LoopTransfer {
    pub theta: C64,
    pub omega: C64,
    pub d_theta: C64,
    pub d_omega: C64,
}
