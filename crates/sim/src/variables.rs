//! The one table of model variables. Value references, names, causality, units, start
//! values and descriptions are declared here once; the FMI getters and setters and
//! `modelDescription.xml` (see [`crate::model_description`]) are derived from it.
//!
//! All variables are `Real`. Value references are the index in [`VARIABLES`].

use reflex_model::params::{ParamSpec, Params, PARAMETERS};
use reflex_model::rhs::{Inputs, A_SOL, A_TA, L_SOL, L_TA, OMEGA, THETA};
use reflex_model::InputSet;

/// FMI causality of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
}

/// FMI variability of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Tunable,
    /// Constant between communication points (FMI 2.0.4, 2.2.7): such an input is held
    /// (zero-order hold) and takes no derivatives, since it could not follow the
    /// polynomial that fmi2SetRealInputDerivatives gives. M_p is discrete: an importer
    /// that samples a table of pushes hands over steps, not ramps.
    Discrete,
    Continuous,
}

pub use crate::simulation::Reported;

/// Where a variable's value lives. `I` is the model's input set: the stance model's
/// [`Inputs`], the ankle actuator's [`reflex_model::JointInputs`].
pub enum Binding<I = Inputs> {
    Param(fn(&mut Params) -> &mut f64),
    Input(fn(&mut I) -> &mut f64),
    Reported(fn(&Reported) -> f64),
}

// Written out: derived, they would require `I: Clone`, which the function pointers do not need.
impl<I> Clone for Binding<I> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<I> Copy for Binding<I> {}

/// An output that is a component of the model's state: `x[index]`, times `l_m0` for the
/// CE lengths (normalised on l_m0 in the state, reported in m). Such outputs are read
/// without computing any other (one component of the solver's dense output).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateComponent {
    pub index: usize,
    pub times_l_m0: bool,
}

impl StateComponent {
    /// The output's value, in SI units, from the state component `x_index`.
    pub fn in_si(&self, x_index: f64, l_m0: f64) -> f64 {
        if self.times_l_m0 {
            x_index * l_m0
        } else {
            x_index
        }
    }
}

/// One row of a table (`I`: as for [`Binding`]).
pub struct Variable<I: 'static = Inputs> {
    pub name: &'static str,
    pub causality: Causality,
    pub variability: Variability,
    /// Unit name from [`UNITS`], or "" for dimensionless.
    pub unit: &'static str,
    pub display_unit: &'static str,
    pub description: &'static str,
    pub binding: Binding<I>,
    /// Highest time derivative supported: for an input, the highest order
    /// fmi2SetRealInputDerivatives accepts; for an output, the highest order
    /// fmi2GetRealOutputDerivatives provides; 0 for all others. `canInterpolateInputs` and
    /// `maxOutputDerivativeOrder` of modelDescription.xml are derived from these.
    pub derivative_order: usize,
    /// For an output that is a state component, which one; `None` for all others (the
    /// outputs computed from the muscle forces among them).
    pub state_component: Option<StateComponent>,
    /// For an output, the inputs (by name) it depends on directly, at the same
    /// communication point (ModelStructure `dependencies`); empty for all others.
    pub depends_on: &'static [&'static str],
}

impl<I> Clone for Variable<I> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<I> Copy for Variable<I> {}

impl Variable {
    /// Value reference of this row.
    pub fn value_reference(&self) -> u32 {
        VARIABLES.iter().position(|v| v.name == self.name).expect("row is in the table") as u32
    }
}

impl<I: InputSet> Variable<I> {
    /// Start value for parameters and inputs, from [`Params::default`] and the input set's
    /// default.
    pub fn start(&self) -> Option<f64> {
        match self.binding {
            Binding::Param(field) => Some(*field(&mut Params::default())),
            Binding::Input(field) => Some(*field(&mut I::default())),
            Binding::Reported(_) => None,
        }
    }

    /// Whether the value may be set in the given phase.
    pub fn settable_before_init(&self) -> bool {
        matches!(self.causality, Causality::Parameter | Causality::Input)
    }

    pub fn settable_after_init(&self) -> bool {
        self.causality == Causality::Input || self.variability == Variability::Tunable
    }
}

/// Whether some input accepts derivatives (`canInterpolateInputs`).
pub fn can_interpolate_inputs() -> bool {
    can_interpolate_inputs_of(VARIABLES)
}

/// [`can_interpolate_inputs`] of any table.
pub fn can_interpolate_inputs_of<I>(table: &[Variable<I>]) -> bool {
    table.iter().any(|v| v.causality == Causality::Input && v.derivative_order > 0)
}

/// The highest output derivative order provided (`maxOutputDerivativeOrder`). The standard
/// has one number for all outputs, so every output provides it (a test checks).
pub fn max_output_derivative_order() -> usize {
    max_output_derivative_order_of(VARIABLES)
}

/// [`max_output_derivative_order`] of any table.
pub fn max_output_derivative_order_of<I>(table: &[Variable<I>]) -> usize {
    table.iter().filter(|v| v.causality == Causality::Output).map(|v| v.derivative_order).max().unwrap_or(0)
}

/// A unit: name, SI base exponents (kg, m, s, rad), and display units `(name, factor)`
/// where display value = factor * value.
pub struct UnitDef {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub rad: i32,
    pub display: &'static [(&'static str, f64)],
}

const RAD_TO_DEG: f64 = 57.295_779_513_082_32;

pub const UNITS: &[UnitDef] = &[
    UnitDef { name: "rad", kg: 0, m: 0, s: 0, rad: 1, display: &[("deg", RAD_TO_DEG)] },
    UnitDef { name: "rad/s", kg: 0, m: 0, s: -1, rad: 1, display: &[("deg/s", RAD_TO_DEG)] },
    UnitDef { name: "m", kg: 0, m: 1, s: 0, rad: 0, display: &[("mm", 1000.0)] },
    UnitDef { name: "s", kg: 0, m: 0, s: 1, rad: 0, display: &[("ms", 1000.0)] },
    UnitDef { name: "N", kg: 1, m: 1, s: -2, rad: 0, display: &[] },
    UnitDef { name: "N.m", kg: 1, m: 2, s: -2, rad: 0, display: &[] },
    UnitDef { name: "N.m/rad", kg: 1, m: 2, s: -2, rad: -1, display: &[("N.m/deg", 1.0 / RAD_TO_DEG)] },
    UnitDef { name: "kg", kg: 1, m: 0, s: 0, rad: 0, display: &[] },
    UnitDef { name: "kg.m2", kg: 1, m: 2, s: 0, rad: 0, display: &[] },
    UnitDef { name: "m/s2", kg: 0, m: 1, s: -2, rad: 0, display: &[] },
    UnitDef { name: "1/m", kg: 0, m: -1, s: 0, rad: 0, display: &[] },
    UnitDef { name: "s/m", kg: 0, m: -1, s: 1, rad: 0, display: &[] },
    UnitDef { name: "1/N", kg: -1, m: -1, s: 2, rad: 0, display: &[] },
    UnitDef { name: "1/s", kg: 0, m: 0, s: -1, rad: 0, display: &[] },
];

/// An input: `Continuous` ones follow the Taylor polynomial of the derivatives a master
/// sets (fmi2SetRealInputDerivatives, up to [`reflex_model::MAX_INPUT_DERIVATIVE_ORDER`]);
/// `Discrete` ones are held between communication points and take no derivatives.
macro_rules! input {
    ($name:literal, $field:ident, $var:ident, $unit:literal, $desc:literal) => {
        Variable {
            name: $name,
            causality: Causality::Input,
            variability: Variability::$var,
            unit: $unit,
            display_unit: "",
            description: $desc,
            binding: Binding::Input(|i| &mut i.$field),
            derivative_order: match Variability::$var {
                Variability::Continuous => reflex_model::MAX_INPUT_DERIVATIVE_ORDER,
                _ => 0,
            },
            state_component: None,
            depends_on: &[],
        }
    };
}

/// A reported value; `$state` says which state component an output is (`None` if none).
macro_rules! reported {
    ($name:literal, $field:ident, $causality:ident, $var:ident, $unit:literal, $display:literal, $desc:literal) => {
        reported!($name, $field, $causality, $var, $unit, $display, $desc, None)
    };
    ($name:literal, $field:ident, $causality:ident, $var:ident, $unit:literal, $display:literal, $desc:literal, $state:expr) => {
        reported!($name, $field, $causality, $var, $unit, $display, $desc, $state, &[])
    };
    ($name:literal, $field:ident, $causality:ident, $var:ident, $unit:literal, $display:literal, $desc:literal, $state:expr, $depends:expr) => {
        Variable {
            name: $name,
            causality: Causality::$causality,
            variability: Variability::$var,
            unit: $unit,
            display_unit: $display,
            description: $desc,
            binding: Binding::Reported(|r| r.$field),
            // Continuous outputs are differentiable functions of the state (exact
            // derivatives: crate::simulation::Simulation::output_derivatives).
            derivative_order: match Variability::$var {
                Variability::Continuous => crate::simulation::MAX_OUTPUT_DERIVATIVE_ORDER,
                _ => 0,
            },
            state_component: $state,
            depends_on: $depends,
        }
    };
}
pub(crate) use {input, reported};

/// A parameter's row, from its one declaration in [`reflex_model::PARAMETERS`].
pub(crate) const fn parameter_row<I>(spec: &ParamSpec) -> Variable<I> {
    Variable {
        name: spec.name,
        causality: Causality::Parameter,
        variability: if spec.tunable { Variability::Tunable } else { Variability::Fixed },
        unit: spec.unit,
        display_unit: spec.display_unit,
        description: spec.description,
        binding: Binding::Param(spec.field),
        derivative_order: 0,
        state_component: None,
        depends_on: &[],
    }
}

/// The rows after the parameters: inputs, outputs, calculated parameters.
const NON_PARAMETER_ROWS: &[Variable] = &[
    // inputs. M_p stays discrete (held between communication points): pushes are given as
    // tables of steps, and an importer interpolates a continuous input linearly between
    // the rows (fmpy does), which would turn a three-row push table (0, 10 N.m at 1.0 s, 0 at
    // 1.1 s) into a ramp.
    // The continuous ones follow first and second derivatives (fmi2SetRealInputDerivatives);
    // M_ext (appended at the end) is the continuous moment input for coupled models.
    input!("M_p", m_p, Discrete, "N.m", "Perturbation moment about the ankle (Eq. 1), positive tilts forward; held between communication points (pushes)"),
    input!("du_ta", du_ta, Continuous, "", "Neural input fluctuation added to u of the tibialis anterior"),
    input!("du_sol", du_sol, Continuous, "", "Neural input fluctuation added to u of the soleus"),
    // outputs
    reported!("theta", theta, Output, Continuous, "rad", "deg", "Ankle angle of the body from vertical, forward positive", Some(StateComponent { index: THETA, times_l_m0: false })),
    reported!("omega", omega, Output, Continuous, "rad/s", "deg/s", "Angular velocity of the body about the ankle", Some(StateComponent { index: OMEGA, times_l_m0: false })),
    reported!("a_ta", a_ta, Output, Continuous, "", "", "Active state of the tibialis anterior", Some(StateComponent { index: A_TA, times_l_m0: false })),
    reported!("a_sol", a_sol, Output, Continuous, "", "", "Active state of the soleus", Some(StateComponent { index: A_SOL, times_l_m0: false })),
    reported!("l_ce_ta", l_ce_ta, Output, Continuous, "m", "mm", "CE length of the tibialis anterior", Some(StateComponent { index: L_TA, times_l_m0: true })),
    reported!("l_ce_sol", l_ce_sol, Output, Continuous, "m", "mm", "CE length of the soleus", Some(StateComponent { index: L_SOL, times_l_m0: true })),
    reported!("F_ta", f_ta, Output, Continuous, "N", "", "SE force of the tibialis anterior of one leg"),
    reported!("F_sol", f_sol, Output, Continuous, "N", "", "SE force of the soleus of one leg"),
    reported!("M_mus", m_mus, Output, Continuous, "N.m", "", "Net muscle moment of both legs about the ankle, positive tilts forward"),
    // stability of the upright equilibrium for the current parameters
    reported!("lambda_re", lambda_re, CalculatedParameter, Tunable, "1/s", "", "Real part of the rightmost characteristic root of the linearised DDE (negative = stable)"),
    reported!("lambda_im", lambda_im, CalculatedParameter, Tunable, "rad/s", "", "Imaginary part (>= 0) of the rightmost characteristic root"),
    reported!("kp_min", kp_min, CalculatedParameter, Tunable, "1/m", "", "Fold gain: the smallest kp giving positive ankle stiffness at the current u and kf"),
    reported!("K_ankle", k_ankle, CalculatedParameter, Tunable, "N.m/rad", "N.m/deg", "Total static ankle stiffness, muscles plus gravity"),
    // appended (value references are positions)
    input!("M_ext", m_ext, Continuous, "N.m", "External moment about the ankle from a coupled model (exoskeleton, platform controller), added to M_p, positive tilts forward; continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)"),
];

const N_VARIABLES: usize = PARAMETERS.len() + NON_PARAMETER_ROWS.len();

const fn table() -> [Variable; N_VARIABLES] {
    let mut rows = [NON_PARAMETER_ROWS[0]; N_VARIABLES];
    let mut i = 0;
    while i < PARAMETERS.len() {
        rows[i] = parameter_row(&PARAMETERS[i]);
        i += 1;
    }
    let mut j = 0;
    while j < NON_PARAMETER_ROWS.len() {
        rows[PARAMETERS.len() + j] = NON_PARAMETER_ROWS[j];
        j += 1;
    }
    rows
}

/// The variables, in value-reference order: the parameters first, in the order of
/// [`reflex_model::PARAMETERS`], then the others. Append only: a reordering changes the GUID.
pub const VARIABLES: &[Variable] = &table();

/// The row with the given value reference.
pub fn by_value_reference(vr: u32) -> Option<&'static Variable> {
    VARIABLES.get(vr as usize)
}

/// The row with the given name.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.name == name)
}
