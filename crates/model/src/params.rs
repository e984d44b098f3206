//! Parameters of the stance model, declared once in [`PARAMETERS`]: name, symbol in the
//! paper, SI unit, default, valid range, description, tunable or fixed. [`Params`], its
//! `Default`, [`Params::validate`], the FMU's variable table, the command line's `--set` and
//! docs/parameters.md are all derived from that one declaration.
//!
//! Body and muscle constants are those of Appendix A of Verdaasdonk et al.,
//! "Bifurcation and stability analysis in musculoskeletal systems: a study in human stance".
//! Lengths of the contractile element (CE) and the series elastic element (SE) are
//! normalised on the muscle rest length `l_m0` inside the equations (docs/model.md §4);
//! everything a user sees is SI.

use serde::{Deserialize, Serialize};

/// The values a parameter may take (besides being finite).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Range {
    /// Any finite number.
    Any,
    /// `value >= min`.
    AtLeast(f64),
    /// `value > min`.
    Above(f64),
    /// `min < value <= max`, or `min <= value` where `min_inclusive`, and `< max` unless
    /// `max_inclusive`.
    Between { min: f64, min_inclusive: bool, max: f64, max_inclusive: bool },
}

impl Range {
    pub const fn closed(min: f64, max: f64) -> Range {
        Range::Between { min, min_inclusive: true, max, max_inclusive: true }
    }

    pub fn contains(&self, value: f64) -> bool {
        match *self {
            Range::Any => true,
            Range::AtLeast(min) => value >= min,
            Range::Above(min) => value > min,
            Range::Between { min, min_inclusive, max, max_inclusive } => {
                (if min_inclusive { value >= min } else { value > min }) && (if max_inclusive { value <= max } else { value < max })
            }
        }
    }

    /// The range as people write it, e.g. `0 <= u <= 1`, `tau >= 0 s`.
    pub fn describe(&self, name: &str, unit: &str) -> String {
        let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
        let bound = |value: f64| if value == std::f64::consts::FRAC_PI_2 { "pi/2".to_string() } else { show_number(value) };
        match *self {
            Range::Any => "any finite number".to_string(),
            Range::AtLeast(min) => format!("{name} >= {}{unit}", bound(min)),
            Range::Above(min) => format!("{name} > {}{unit}", bound(min)),
            Range::Between { min, min_inclusive, max, max_inclusive } => format!(
                "{} {} {name} {} {}{unit}",
                bound(min),
                if min_inclusive { "<=" } else { "<" },
                if max_inclusive { "<=" } else { "<" },
                bound(max)
            ),
        }
    }
}

/// One parameter, as [`PARAMETERS`] declares it.
#[derive(Clone, Copy)]
pub struct ParamSpec {
    /// The name everywhere a user meets it: FMI variable, `--set NAME=VALUE`, JSON key.
    pub name: &'static str,
    /// The symbol in the paper (Appendix A), or "" where the paper has none (model variants
    /// and numerics of docs/model.md).
    pub symbol: &'static str,
    /// SI unit, as declared in modelDescription.xml's UnitDefinitions; "" if dimensionless.
    pub unit: &'static str,
    /// Display unit (FMI displayUnit), or "".
    pub display_unit: &'static str,
    pub default: f64,
    pub range: Range,
    /// Whether it may change during a simulation (FMI variability tunable) or only before
    /// initialization (fixed).
    pub tunable: bool,
    /// One line, for modelDescription.xml, `--help` and docs/parameters.md.
    pub description: &'static str,
    /// The field of [`Params`] that holds it.
    pub field: fn(&mut Params) -> &mut f64,
    pub value: fn(&Params) -> f64,
}

macro_rules! parameters {
    ($(
        $(#[doc = $note:literal])*
        $field:ident: $name:literal, symbol $symbol:literal, unit $unit:literal, display $display:literal,
            default $default:expr, range $range:expr, $variability:ident, $description:literal;
    )*) => {
        /// Every parameter of the model (see [`PARAMETERS`]). Field names are the FMI variable
        /// names in lower case; the field order is the serialized order of an FMU state.
        #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Params {
            $(
                #[doc = concat!($description, ", [", $unit, "]. Default: ", stringify!($default), ".")]
                $(#[doc = $note])*
                pub $field: f64,
            )*
        }

        impl Default for Params {
            fn default() -> Self {
                Params { $($field: $default,)* }
            }
        }

        /// The parameters, in the order of their value references in the FMU.
        pub const PARAMETERS: &[ParamSpec] = &[$(
            ParamSpec {
                name: $name,
                symbol: $symbol,
                unit: $unit,
                display_unit: $display,
                default: $default,
                range: $range,
                tunable: parameters!(@tunable $variability),
                description: $description,
                field: |p| &mut p.$field,
                value: |p| p.$field,
            },
        )*];
    };
    (@tunable tunable) => { true };
    (@tunable fixed) => { false };
}

const POSITIVE: Range = Range::Above(0.0);

parameters! {
    // --- neural drive and reflexes (Sect. 2.2) ---
    u: "u", symbol "u", unit "", display "", default 0.1, range Range::closed(0.0, 1.0), tunable,
        "Neural input of both muscles (co-contraction level), 0..1";
    /// Any sign: a negative gain is merely destabilising.
    kp: "kp", symbol "k_p", unit "1/m", display "", default 50.0, range Range::Any, tunable,
        "Reflex gain on muscle length (stretch reflex)";
    kv: "kv", symbol "k_v", unit "s/m", display "", default 10.0, range Range::Any, tunable,
        "Reflex gain on muscle velocity";
    /// Negative force feedback (Golgi tendon organs, ipsilateral) is physiological.
    kf: "kf", symbol "k_f", unit "1/N", display "", default 0.0, range Range::Any, tunable,
        "Reflex gain on muscle (SE) force, positive = positive feedback";
    tau: "tau", symbol "tau", unit "s", display "", default 0.05, range Range::AtLeast(0.0), fixed,
        "Reflex time delay; history before the start time is the initial state";

    // --- model variants and numerics (docs/model.md) ---
    sc: "SC", symbol "SC", unit "", display "", default 1000.0, range POSITIVE, fixed,
        "Steepness of the tanh smoothing of the activation and force-velocity switches (Appendix B)";
    /// The paper's results need both legs (docs/model.md §2); 1 is Appendix A as printed.
    n_legs: "n_legs", symbol "", unit "", display "", default 2.0, range POSITIVE, fixed,
        "Number of legs whose muscle pair acts on the pendulum";
    /// As a -> 0 the CE equation is singular (docs/model.md §7); results converge as the floor shrinks.
    a_min: "a_min", symbol "", unit "", display "", default 1e-5,
        range Range::Between { min: 0.0, min_inclusive: false, max: 0.5, max_inclusive: false }, fixed,
        "Floor of activation and excitation that keeps the CE equation finite";

    // --- initial state and limits (simulation) ---
    /// Must lie inside theta_fall. The constant initial function (docs/model.md §9) uses this state.
    theta_0: "theta_0", symbol "", unit "rad", display "deg", default 0.0, range Range::Any, fixed,
        "Initial ankle angle (forward positive), muscles at their upright equilibrium";
    omega_0: "omega_0", symbol "", unit "rad/s", display "deg/s", default 0.0, range Range::Any, fixed,
        "Initial angular velocity of the body about the ankle";
    /// 0.5 rad is 28.6 deg: a person has lost balance long before; the model is only
    /// integrated up to here. Beyond pi/2 the body would swing through the floor.
    theta_fall: "theta_fall", symbol "", unit "rad", display "deg", default 0.5,
        range Range::Between { min: 0.0, min_inclusive: false, max: std::f64::consts::FRAC_PI_2, max_inclusive: true }, fixed,
        "Angle beyond which the body counts as fallen: the step ends with fmi2Discard";

    // --- segment (Appendix A) ---
    mass: "mass", symbol "m", unit "kg", display "", default 80.0, range POSITIVE, fixed, "Body mass";
    inertia: "inertia", symbol "I", unit "kg.m2", display "", default 121.6, range POSITIVE, fixed,
        "Mass moment of inertia of the body about the ankles";
    l_com: "l_com", symbol "l_com", unit "m", display "", default 1.0, range Range::AtLeast(0.0), fixed,
        "Distance from the ankles to the centre of mass";
    g: "g", symbol "g", unit "m/s2", display "", default 9.81, range Range::AtLeast(0.0), fixed, "Gravitational acceleration";
    r: "r", symbol "r", unit "m", display "", default 0.04, range POSITIVE, fixed, "Moment arm of both muscles about the ankle";

    // --- muscle (Appendix A, per leg; both muscles parameterised as soleus) ---
    l_m0: "l_m0", symbol "l_m0", unit "m", display "", default 0.305, range POSITIVE, fixed, "Rest length of the muscle (CE plus SE)";
    /// Must be shorter than l_m0: the CE needs room.
    l_t: "l_t", symbol "l_t", unit "m", display "", default 0.27, range POSITIVE, fixed, "Tendon (SE slack) length";
    l_ce0: "l_ce0", symbol "l_ce0", unit "", display "", default 0.1, range POSITIVE, fixed, "Optimum CE length, normalised on l_m0";
    l_cesh: "l_cesh", symbol "l_cesh", unit "", display "", default 0.03, range POSITIVE, fixed,
        "Width of the CE force-length curve, normalised on l_m0";
    f_max: "F_max", symbol "F_max", unit "N", display "", default 8792.0, range POSITIVE, fixed, "Maximum isometric force of one muscle";
    mv_er: "mv_er", symbol "mv_er", unit "", display "", default 0.5,
        range Range::Between { min: 0.0, min_inclusive: true, max: 1.0, max_inclusive: false }, fixed,
        "Scaling of the maximum contraction velocity with activation";
    mv_vm: "mv_vm", symbol "mv_vm", unit "1/s", display "", default 2.0, range POSITIVE, fixed,
        "Maximum contraction velocity of the unloaded CE, in l_m0 per second";
    mv_sh: "mv_sh", symbol "mv_sh", unit "", display "", default 0.2, range POSITIVE, fixed, "Curvature of the force-velocity relation";
    mv_shl: "mv_shl", symbol "mv_shl", unit "", display "", default 0.5, range POSITIVE, fixed,
        "Shape of the lengthening part of the force-velocity relation";
    mv_ml: "mv_ml", symbol "mv_ml", unit "", display "", default 1.3, range Range::Above(1.0), fixed,
        "Maximum force gain of a lengthening muscle";
    /// The SE spring is F_max (e^(se_sh x / se_xm) - 1) / (e^se_sh - 1): beyond ~709 the
    /// normalising e^se_sh overflows and every spring force is 0 * inf.
    se_sh: "se_sh", symbol "se_sh", unit "", display "", default 4.4,
        range Range::Between { min: 0.0, min_inclusive: false, max: 700.0, max_inclusive: true }, fixed,
        "Curvature of the exponential SE spring";
    se_xm: "se_xm", symbol "se_xm", unit "", display "", default 0.043, range POSITIVE, fixed, "SE extension at F_max, normalised on l_m0";
    tau_ac: "tau_ac", symbol "tau_ac", unit "s", display "", default 0.01133, range POSITIVE, fixed, "Activation time constant (rising activation)";
    tau_da: "tau_da", symbol "tau_da", unit "s", display "", default 0.03158, range POSITIVE, fixed,
        "Deactivation time constant (falling activation)";
}

/// The declaration of the parameter named `name` (its FMI name, e.g. "F_max").
pub fn parameter(name: &str) -> Option<&'static ParamSpec> {
    PARAMETERS.iter().find(|spec| spec.name == name)
}

/// The parameters as a Markdown table (docs/parameters.md, `reflex-stance parameters`).
pub fn markdown_table() -> String {
    let mut out = String::from(
        "# Parameters\n\nGenerated from `PARAMETERS` in crates/model/src/params.rs by `reflex-stance parameters`\n\
         (a test keeps this file equal to it). SI units; gains in the paper's units. Tunable parameters\n\
         may change between communication points; fixed ones only before initialization.\n\n\
         | name | symbol | unit | default | valid range | variability | description |\n|---|---|---|---|---|---|---|\n",
    );
    for spec in PARAMETERS {
        let cell = |text: &str| if text.is_empty() { "-".to_string() } else { text.to_string() };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} | {} |\n",
            spec.name,
            cell(spec.symbol),
            cell(spec.unit),
            show_number(spec.default),
            spec.range.describe(spec.name, spec.unit),
            if spec.tunable { "tunable" } else { "fixed" },
            spec.description
        ));
    }
    out.push_str("\nBetween parameters: |theta_0| < theta_fall, l_t < l_m0.\n");
    out
}

/// A number for messages and headers: as `{}` writes it when ordinary, in exponent form
/// when very large or small (`{}` writes 1e308 with 309 digits and 1e-300 with 300).
pub fn show_number(value: f64) -> String {
    if value == 0.0 || !value.is_finite() || (1e-4..1e9).contains(&value.abs()) { format!("{value}") } else { format!("{value:e}") }
}

/// A number for chart labels: rounded to `decimals` places, trailing zeros (and a trailing
/// point) dropped: `show_rounded(50.000000000000004, 4)` is "50", `show_rounded(0.125, 1)` "0.1".
pub fn show_rounded(value: f64, decimals: usize) -> String {
    let s = format!("{value:.decimals$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// Why a parameter set cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("parameter {name} = {value} is not a finite number")]
    NotFinite { name: &'static str, value: f64 },
    #[error("parameter {name} = {} is out of range: {expected}", show_number(*.value))]
    OutOfRange { name: &'static str, value: f64, expected: String },
}

impl Params {
    /// Checks every parameter against its declaration ([`PARAMETERS`]: finite, in range),
    /// then the relations between parameters.
    pub fn validate(&self) -> Result<(), ParamError> {
        for spec in PARAMETERS {
            let value = (spec.value)(self);
            if !value.is_finite() {
                return Err(ParamError::NotFinite { name: spec.name, value });
            }
        }
        for spec in PARAMETERS {
            let value = (spec.value)(self);
            if !spec.range.contains(value) {
                return Err(ParamError::OutOfRange { name: spec.name, value, expected: spec.range.describe(spec.name, spec.unit) });
            }
        }
        let relation = |name: &'static str, value: f64, holds: bool, expected: &str| {
            if holds { Ok(()) } else { Err(ParamError::OutOfRange { name, value, expected: expected.to_string() }) }
        };
        relation("theta_0", self.theta_0, self.theta_0.abs() < self.theta_fall, "|theta_0| < theta_fall")?;
        relation("l_t", self.l_t, self.l_t < self.l_m0, "l_t < l_m0 (the CE needs room)")?;
        Ok(())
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
