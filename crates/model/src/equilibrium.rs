//! The upright equilibrium (Sect. 2.3): theta = omega = 0, equal activations `a_co` and CE
//! lengths in both muscles, set by `u` and `kf` only (length and velocity feedback vanish
//! at theta = omega = 0).
//!
//! At rest the CE velocity is zero, so `Fv = 1`: the SE spring carries `c5 a Fl(l)`, and the
//! activation equals its clipped excitation `a = clamp(u + kf F_se, a_min, 1)`. Eliminating
//! `a` leaves one equation in the normalised CE length `l`,
//!
//! ```text
//! g(l) = spring(l) / (c5 Fl(l)) - clamp(u + kf spring(l), a_min, 1) = 0,   0 < l < 1 - c1,
//! ```
//! where `spring(l) > 0` requires `l < 1 - c1` (taut tendon). `g` is negative at the slack
//! limit and, for physiological constants, hugely positive at `l = 0`. With positive force
//! feedback `g` can have several roots; we take the one at the largest `l` (lowest force and
//! co-contraction), which is the branch that continues from `kf = 0`.
//! Solved by a grid scan for the bracket, then safeguarded Newton (exact derivative from a
//! dual number) with bisection fallback.

use super::rhs::{Muscle, StanceModel, A_SOL, A_TA, L_SOL, L_TA, N_STATES, OMEGA, THETA};
use num_dual::Dual64;

/// Why no upright equilibrium was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EquilibriumError {
    #[error("no upright equilibrium: no root of the CE length equation found in (0, {l_slack:.6}) l_m0 for u = {}, kf = {} 1/N", super::show_number(*.u), super::show_number(*.kf))]
    NoRoot { u: f64, kf: f64, l_slack: f64 },
    #[error("no upright equilibrium: the tendon slack length l_t >= l_m0 leaves no room for the CE")]
    NoRoom,
}

/// The upright equilibrium of the muscles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Equilibrium {
    /// Co-contraction level: activation of both muscles, [-].
    pub activation: f64,
    /// CE length normalised on l_m0, [-] (the paper's equations use this).
    pub l_ce_normalised: f64,
    /// CE length, \[m\].
    pub l_ce: f64,
    /// SE force of each muscle (per leg), \[N\].
    pub force: f64,
}

impl Equilibrium {
    /// The full state with the muscles at this equilibrium and the given angle and velocity.
    pub fn state(&self, theta: f64, omega: f64) -> [f64; N_STATES] {
        let mut x = [0.0; N_STATES];
        x[A_TA] = self.activation;
        x[A_SOL] = self.activation;
        x[L_TA] = self.l_ce_normalised;
        x[L_SOL] = self.l_ce_normalised;
        x[THETA] = theta;
        x[OMEGA] = omega;
        x
    }
}

const SCAN_POINTS: usize = 512;

/// One muscle at rest (isometric, `Fv = 1`) at a fixed ankle angle with the reflexes
/// seeing that angle and zero velocity: [`StanceModel::isometric_rest`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MuscleRest {
    /// Activation, equal to its clipped excitation, [-].
    pub activation: f64,
    /// CE length normalised on l_m0, [-].
    pub l_ce_normalised: f64,
    /// SE force (one leg), \[N\].
    pub force: f64,
}

impl StanceModel {
    /// `g(l)` of the module text for `muscle` at the fixed angle `theta`: the length reflex
    /// `s kp r theta` joins the drive (the velocity reflex is zero at rest). At `theta = 0`
    /// the reflex term is not added at all, so the upright equilibrium keeps its bits.
    fn equilibrium_residual(&self, muscle: Muscle, theta: f64, l: Dual64) -> Dual64 {
        let p = &self.params;
        let spring = self.se_spring(muscle, l, Dual64::from(theta));
        let a_needed = spring / (self.force_length(l) * self.c.c5);
        let drive = spring * p.kf + p.u;
        let drive = if theta == 0.0 { drive } else { drive + muscle.stretch_sign() * p.kp * self.c.c16 * theta };
        let a_clipped = if drive.re < p.a_min {
            Dual64::from(p.a_min)
        } else if drive.re > 1.0 {
            Dual64::from(1.0)
        } else {
            drive
        };
        a_needed - a_clipped
    }

    /// The upright equilibrium for the current `u` and `kf`.
    pub fn equilibrium(&self) -> Result<Equilibrium, EquilibriumError> {
        let rest = self.isometric_rest(Muscle::Soleus, 0.0)?;
        Ok(Equilibrium {
            activation: rest.activation,
            l_ce_normalised: rest.l_ce_normalised,
            l_ce: rest.l_ce_normalised * self.params.l_m0,
            force: rest.force,
        })
    }

    /// `muscle` at rest at the fixed ankle angle `theta` [rad], its reflexes seeing `theta`
    /// and zero velocity through a constant history (the ankle actuator's initial state).
    /// At `theta = 0` both muscles rest at the upright equilibrium.
    pub fn isometric_rest(&self, muscle: Muscle, theta: f64) -> Result<MuscleRest, EquilibriumError> {
        // The tendon is taut below this CE length (the SE stretch of rhs.rs is positive).
        let l_slack = if theta == 0.0 { 1.0 - self.c.c1 } else { 1.0 - self.c.c1 + muscle.stretch_sign() * self.c.c9 * theta / self.c.c8 };
        if 1.0 - self.c.c1 <= 0.0 {
            return Err(EquilibriumError::NoRoom);
        }
        if l_slack <= 0.0 {
            return Err(EquilibriumError::NoRoot { u: self.params.u, kf: self.params.kf, l_slack });
        }
        let g = |l: f64| self.equilibrium_residual(muscle, theta, Dual64::from(l).derivative());
        let no_root = EquilibriumError::NoRoot { u: self.params.u, kf: self.params.kf, l_slack };

        // Scan from the slack end towards l = 0 for the first sign change.
        let mut hi = l_slack;
        let mut g_hi = g(hi).re;
        let mut bracket = None;
        for k in 1..=SCAN_POINTS {
            let lo = l_slack * (1.0 - k as f64 / SCAN_POINTS as f64);
            let g_lo = g(lo).re;
            if !g_lo.is_finite() {
                break;
            }
            if g_lo == 0.0 {
                bracket = Some((lo, lo));
                break;
            }
            if g_lo.signum() != g_hi.signum() {
                bracket = Some((lo, hi));
                break;
            }
            hi = lo;
            g_hi = g_lo;
        }
        let (mut lo, mut hi) = bracket.ok_or(no_root.clone())?;
        let sign_lo = g(lo).re.signum();

        let mut l = 0.5 * (lo + hi);
        for _ in 0..200 {
            let r = g(l);
            if r.re == 0.0 {
                break;
            }
            if r.re.signum() == sign_lo { lo = l } else { hi = l }
            let newton = l - r.re / r.eps;
            let converged = (newton - l).abs() <= 1e-15 * l_slack;
            l = if newton.is_finite() && newton >= lo && newton <= hi { newton } else { 0.5 * (lo + hi) };
            if converged || hi - lo <= 2.0 * f64::EPSILON * l_slack {
                break;
            }
        }
        let residual = g(l).re;
        // Not relaxed where g is too steep to meet 1e-8 (a force-length curve so narrow that
        // the root next to the slack length has a Fl = 3e-12, l_cesh = 3e-3): there a Fl is
        // below the floor a_min FL_FLOOR = 1e-11 that keeps the CE equation finite, so the
        // root of this equation (which has no floor) is no rest point of the model.
        if !residual.is_finite() || residual.abs() > 1e-8 {
            return Err(no_root);
        }
        let p = &self.params;
        let spring = self.se_spring(muscle, l, theta);
        let drive = p.u + p.kf * spring;
        let drive = if theta == 0.0 { drive } else { drive + muscle.stretch_sign() * p.kp * self.c.c16 * theta };
        Ok(MuscleRest { activation: drive.clamp(p.a_min, 1.0), l_ce_normalised: l, force: spring })
    }
}
