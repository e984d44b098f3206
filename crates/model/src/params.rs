//! Parameters of the stance model with their units, defaults and sources.
//!
//! Body and muscle constants are those of Appendix A of Verdaasdonk et al.,
//! "Bifurcation and stability analysis in musculoskeletal systems: a study in human stance".
//! Lengths of the contractile element (CE) and the series elastic element (SE) are
//! normalised on the muscle rest length `l_m0` inside the equations (docs/model.md §4);
//! everything a user sees is SI.

use serde::{Deserialize, Serialize};

/// Every parameter of the model. Field names are the FMI variable names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Params {
    // --- neural drive and reflexes (Sect. 2.2; tunable) ---
    /// Equal supraspinal neural input of both muscles (co-contraction level), [-], in [0, 1]. Default: 0.1.
    pub u: f64,
    /// Length (position) feedback gain, [1/m]. Default: 50.
    pub kp: f64,
    /// Velocity feedback gain, [s/m]. Default: 10.
    pub kv: f64,
    /// Force feedback gain (Golgi tendon organs, ipsilateral), [1/N]. Default: 0.
    pub kf: f64,
    /// Reflex time delay, \[s\]. Default: 0.05.
    pub tau: f64,

    // --- model variants and numerics ---
    /// Steepness of the tanh smoothing of the step functions (Appendix B), [-]. Default: 1000.
    pub sc: f64,
    /// Number of legs whose muscles act on the pendulum (docs/model.md §2), [-]. Default: 2.
    pub n_legs: f64,
    /// Floor of the activation and excitation that keeps the CE equation finite as a -> 0
    /// (docs/model.md §7), [-]. Default: 1e-5.
    pub a_min: f64,

    // --- initial state and limits (simulation) ---
    /// Initial ankle angle, forward positive, \[rad\]. The muscles start at their upright
    /// equilibrium; the constant initial function (docs/model.md §9) uses this state. Default: 0.
    pub theta_0: f64,
    /// Initial angular velocity, [rad/s]. Default: 0.
    pub omega_0: f64,
    /// |theta| beyond which the body counts as fallen, \[rad\], in (0, pi/2]. Default: 0.5
    /// (28.6 deg): a person has lost balance long before; the model is only integrated up to here.
    pub theta_fall: f64,

    // --- segment (Appendix A) ---
    /// Body mass, \[kg\]. Default: 80.
    pub mass: f64,
    /// Mass moment of inertia about the ankles, [kg.m2]. Default: 121.6.
    pub inertia: f64,
    /// Distance from the ankles to the centre of mass, \[m\]. Default: 1.0.
    pub l_com: f64,
    /// Gravitational acceleration, [m/s2]. Default: 9.81.
    pub g: f64,
    /// Moment arm of both muscles about the ankle, \[m\]. Default: 0.04.
    pub r: f64,

    // --- muscle (Appendix A, per leg; both muscles parameterised as soleus) ---
    /// Rest length of the muscle (CE + SE), \[m\]. Default: 0.305.
    pub l_m0: f64,
    /// Tendon (SE slack) length, \[m\]. Default: 0.27.
    pub l_t: f64,
    /// Optimum CE length normalised on l_m0, [-]. Default: 0.1.
    pub l_ce0: f64,
    /// Width of the CE force-length curve normalised on l_m0, [-]. Default: 0.03.
    pub l_cesh: f64,
    /// Maximum isometric force, \[N\]. Default: 8792.
    pub f_max: f64,
    /// Scaling of the maximum contraction velocity with activation, [-]. Default: 0.5.
    pub mv_er: f64,
    /// Maximum contraction velocity of the unloaded CE, [l_m0/s]. Default: 2.
    pub mv_vm: f64,
    /// Curvature of the force-velocity relation, [-]. Default: 0.2.
    pub mv_sh: f64,
    /// Shape of the lengthening part of the force-velocity relation, [-]. Default: 0.5.
    pub mv_shl: f64,
    /// Maximum force gain of a lengthening muscle, [-]. Default: 1.3.
    pub mv_ml: f64,
    /// Curvature of the exponential SE spring, [-]. Default: 4.4.
    pub se_sh: f64,
    /// SE extension at F_max normalised on l_m0, [-]. Default: 0.043.
    pub se_xm: f64,
    /// Activation time constant (rising activation), \[s\]. Default: 0.01133.
    pub tau_ac: f64,
    /// Deactivation time constant (falling activation), \[s\]. Default: 0.03158.
    pub tau_da: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            u: 0.1,
            kp: 50.0,
            kv: 10.0,
            kf: 0.0,
            tau: 0.05,
            sc: 1000.0,
            n_legs: 2.0,
            a_min: 1e-5,
            theta_0: 0.0,
            omega_0: 0.0,
            theta_fall: 0.5,
            mass: 80.0,
            inertia: 121.6,
            l_com: 1.0,
            g: 9.81,
            r: 0.04,
            l_m0: 0.305,
            l_t: 0.27,
            l_ce0: 0.1,
            l_cesh: 0.03,
            f_max: 8792.0,
            mv_er: 0.5,
            mv_vm: 2.0,
            mv_sh: 0.2,
            mv_shl: 0.5,
            mv_ml: 1.3,
            se_sh: 4.4,
            se_xm: 0.043,
            tau_ac: 0.01133,
            tau_da: 0.03158,
        }
    }
}

/// A number for messages and headers: as `{}` writes it when ordinary, in exponent form
/// when very large or small (`{}` writes 1e308 with 309 digits and 1e-300 with 300).
pub fn show_number(value: f64) -> String {
    if value == 0.0 || !value.is_finite() || (1e-4..1e9).contains(&value.abs()) { format!("{value}") } else { format!("{value:e}") }
}

/// Why a parameter set cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("parameter {name} = {value} is not a finite number")]
    NotFinite { name: &'static str, value: f64 },
    #[error("parameter {name} = {} is out of range: {expected}", show_number(*.value))]
    OutOfRange { name: &'static str, value: f64, expected: &'static str },
}

impl Params {
    /// Checks every parameter for finiteness and physical range. Gains may have any sign
    /// (negative force feedback is physiological; negative kp or kv is merely destabilising).
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, value) in self.named_values() {
            if !value.is_finite() {
                return Err(ParamError::NotFinite { name, value });
            }
        }
        let check = |name: &'static str, value: f64, ok: bool, expected: &'static str| {
            if ok { Ok(()) } else { Err(ParamError::OutOfRange { name, value, expected }) }
        };
        check("u", self.u, (0.0..=1.0).contains(&self.u), "0 <= u <= 1")?;
        check("tau", self.tau, self.tau >= 0.0, "tau >= 0 s")?;
        check("SC", self.sc, self.sc > 0.0, "SC > 0")?;
        check("n_legs", self.n_legs, self.n_legs > 0.0, "n_legs > 0")?;
        check("a_min", self.a_min, self.a_min > 0.0 && self.a_min < 0.5, "0 < a_min < 0.5")?;
        for (name, value) in [
            ("mass", self.mass),
            ("inertia", self.inertia),
            ("r", self.r),
            ("l_m0", self.l_m0),
            ("l_t", self.l_t),
            ("l_ce0", self.l_ce0),
            ("l_cesh", self.l_cesh),
            ("F_max", self.f_max),
            ("mv_vm", self.mv_vm),
            ("mv_sh", self.mv_sh),
            ("mv_shl", self.mv_shl),
            ("se_sh", self.se_sh),
            ("se_xm", self.se_xm),
            ("tau_ac", self.tau_ac),
            ("tau_da", self.tau_da),
        ] {
            check(name, value, value > 0.0, "must be > 0")?;
        }
        // Beyond pi/2 the body would swing through the floor (and the muscles wrap round).
        check(
            "theta_fall",
            self.theta_fall,
            self.theta_fall > 0.0 && self.theta_fall <= std::f64::consts::FRAC_PI_2,
            "0 < theta_fall <= pi/2 rad (lying on the ground)",
        )?;
        check(
            "theta_0",
            self.theta_0,
            self.theta_0.abs() < self.theta_fall,
            "|theta_0| < theta_fall",
        )?;
        check("l_com", self.l_com, self.l_com >= 0.0, "l_com >= 0 m")?;
        check("g", self.g, self.g >= 0.0, "g >= 0 m/s2")?;
        check("l_t", self.l_t, self.l_t < self.l_m0, "l_t < l_m0 (the CE needs room)")?;
        check("mv_er", self.mv_er, (0.0..1.0).contains(&self.mv_er), "0 <= mv_er < 1")?;
        check("mv_ml", self.mv_ml, self.mv_ml > 1.0, "mv_ml > 1")?;
        // The SE spring is F_max (e^(se_sh x / se_xm) - 1) / (e^se_sh - 1): beyond ~709 the
        // normalising e^se_sh overflows and every spring force is 0 * inf.
        check("se_sh", self.se_sh, self.se_sh <= 700.0, "se_sh <= 700 (e^se_sh must be a finite number)")?;
        Ok(())
    }

    fn named_values(&self) -> [(&'static str, f64); 30] {
        [
            ("theta_0", self.theta_0),
            ("omega_0", self.omega_0),
            ("theta_fall", self.theta_fall),
            ("u", self.u),
            ("kp", self.kp),
            ("kv", self.kv),
            ("kf", self.kf),
            ("tau", self.tau),
            ("SC", self.sc),
            ("n_legs", self.n_legs),
            ("a_min", self.a_min),
            ("mass", self.mass),
            ("inertia", self.inertia),
            ("l_com", self.l_com),
            ("g", self.g),
            ("r", self.r),
            ("l_m0", self.l_m0),
            ("l_t", self.l_t),
            ("l_ce0", self.l_ce0),
            ("l_cesh", self.l_cesh),
            ("F_max", self.f_max),
            ("mv_er", self.mv_er),
            ("mv_vm", self.mv_vm),
            ("mv_sh", self.mv_sh),
            ("mv_shl", self.mv_shl),
            ("mv_ml", self.mv_ml),
            ("se_sh", self.se_sh),
            ("se_xm", self.se_xm),
            ("tau_ac", self.tau_ac),
            ("tau_da", self.tau_da),
        ]
    }

    /// The constants c1..c17 of Appendix A, with the OCR readings of docs/model.md §5.
    pub fn constants(&self) -> Constants {
        Constants {
            c1: self.l_t / self.l_m0,
            c2: 1.0 / self.l_cesh,
            c3: self.l_ce0 / self.l_cesh,
            c4: self.mv_sh,
            c5: self.f_max,
            c6: self.mv_sh * self.mv_shl,
            c7: self.f_max / self.se_sh.exp_m1(),
            c8: self.se_sh / self.se_xm,
            c9: self.r * self.se_sh / (self.l_m0 * self.se_xm),
            c10: self.f_max * self.mv_ml,
            c11: 1.0 / self.inertia,
            c12: self.r / self.inertia,
            c13: self.mass * self.g * self.l_com / self.inertia,
            c14: self.mv_vm,
            c15: self.mv_er,
            c16: self.r,
            c17: (1.0 + self.mv_sh * self.mv_shl) * (self.mv_ml - 1.0) + 1.0,
        }
    }

    /// Gravitational stiffness about the ankle, K_g = -m g l_com, [N.m/rad] (Sect. 2.3).
    pub fn gravity_stiffness(&self) -> f64 {
        -self.mass * self.g * self.l_com
    }
}

/// The derived constants of Appendix A. Lengths in them are normalised on l_m0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constants {
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub c4: f64,
    pub c5: f64,
    pub c6: f64,
    pub c7: f64,
    pub c8: f64,
    pub c9: f64,
    pub c10: f64,
    pub c11: f64,
    pub c12: f64,
    pub c13: f64,
    pub c14: f64,
    pub c15: f64,
    pub c16: f64,
    pub c17: f64,
}
