//! Status and errors of a call, for both standards.
//!
//! Every function's work returns `Result<Status, FmiError>`: `Ok` carries OK or Warning,
//! `Err` a reason that the guard ([`super::guard`]) logs and turns into Discard, Error or
//! Fatal (following rust-fmi's split of the status into a success and an error part).
//! Which state an error leads to is each standard's rule ([`super::guard::Standard::fail`]).
//!
//! Two kinds of error are told apart:
//! * a *refused call* (illegal call sequence, unknown value reference, NaN, a fixed
//!   parameter set after initialization, a corrupt serialized state, ...) is detected
//!   before anything changed: the instance keeps its state and its values;
//! * a *failed computation* (no equilibrium at the end of initialization, an integrator
//!   failure classed as an error, a panic) leaves the instance in a state the standard
//!   names ([`FmiError::is_failed_computation`]).
//!
//! Where a message names another function of the standard (where the stop time was given,
//! how to ask whether the run ended), the name is a field filled by the caller from the
//! standard's [`super::instance::Vocabulary`], so each standard's importer reads its own names.

use super::state::BlobError;
use super::text::printable;
use reflex_model::{show_number, ParamError};
use reflex_sim::simulation::SimulationError;
use reflex_dde::SolverError;

/// Status of a call, ordered so that the status of a call can only rise as it goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
}

impl Status {
    /// The status raised to at least `other`.
    pub fn rise(self, other: Status) -> Status {
        self.max(other)
    }

}

/// Why an FMI call did not succeed. The `Display` text is what the importer's logger
/// receives, prefixed by the function name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FmiError {
    #[error("illegal call sequence in state {state}{hint}")]
    IllegalCall { state: &'static str, hint: &'static str },
    #[error("illegal call sequence in state {state} (no simulation: {exit} did not succeed)")]
    NoSimulation { state: &'static str, exit: &'static str },
    #[error("argument {argument} is NULL")]
    NullArgument { argument: &'static str },
    #[error("unknown value reference {vr}")]
    UnknownValueReference { vr: u32 },
    #[error("{name} = {value} is not a finite number; the value is unchanged")]
    NotFinite { name: &'static str, value: f64 },
    #[error("{name} is a fixed parameter and cannot be changed after initialization; only u, kp, kv, kf are tunable")]
    NotTunable { name: &'static str },
    #[error("{name} (value reference {vr}) {what}")]
    NoDerivatives { name: &'static str, vr: u32, what: &'static str },
    #[error("derivative order {order} of {name} is out of range: 1 to {max} (0 is not allowed); nothing was changed")]
    DerivativeOrder { name: &'static str, order: i32, max: usize },
    #[error("{name} is {what} and cannot be set")]
    NotSettable { name: &'static str, what: &'static str },
    #[error("{}; the value is unchanged", with_unit(.0))]
    InvalidParameter(ParamError),
    #[error("tau = {} s exceeds the history this instance allocates ({max_delay} s); the value is unchanged", reflex_model::show_number(*.tau))]
    DelayTooLarge { tau: f64, max_delay: f64 },
    #[error("{0}")]
    InvalidExperiment(String),
    #[error("initialization failed: {}", match .0 { SimulationError::Params(p) => with_unit(p), other => other.to_string() })]
    Initialization(SimulationError),
    #[error("communication step size {} s is not a positive finite number", show_number(*.step))]
    InvalidStepSize { step: f64 },
    #[error("communication step size {step:e} s is below the resolution of the time {time:e} s (t + h rounds to t); the FMU stays at t")]
    StepBelowTimeResolution { step: f64, time: f64 },
    #[error("currentCommunicationPoint = {} s does not match the time of the FMU, {} s", show_number(*.given), show_number(*.expected))]
    CommunicationPointMismatch { given: f64, expected: f64 },
    #[error("the step to t = {} s ends past the stop time {} s given to {setup}", show_number(*.target), show_number(*.stop))]
    BeyondStopTime { target: f64, stop: f64, setup: &'static str },
    #[error("step to t = {} s discarded: the body fell (|theta| reached theta_fall = {} rad) at t = {} s; {terminated}", show_number(*.target), show_number(*.theta_fall), show_number(*.time))]
    Fell { time: f64, theta_fall: f64, target: f64, terminated: &'static str },
    #[error("step to t = {} s discarded at t = {} s: {reason}", show_number(*.target), show_number(*.time))]
    StepDiscarded { time: f64, target: f64, reason: SolverError },
    #[error("step to t = {} s failed at t = {} s: {reason}", show_number(*.target), show_number(*.time))]
    StepFailed { time: f64, target: f64, reason: SimulationError },
    #[error("{what}")]
    Unsupported { what: &'static str },
    #[error("{0}")]
    StatusNotAvailable(String),
    #[error("{name} cannot be computed for parameters this FMU would refuse: {reason}")]
    Analysis { name: &'static str, reason: String },
    #[error("{name} could not be computed: {reason}")]
    OutputUnavailable { name: &'static str, reason: String },
    #[error("{name} = {value} is not finite; a NaN is never handed back")]
    OutputNotFinite { name: &'static str, value: f64 },
    #[error("unknown log category '{}'; known: {known}", printable(.category))]
    UnknownLogCategory { category: String, known: &'static str },
    #[error("the FMU state {0}")]
    ForeignState(&'static str),
    #[error("argument {argument} is an FMU state itself, not a pointer to where one is to be stored; nothing was changed")]
    SlotIsState { argument: &'static str },
    #[error("serialized FMU state refused: {0}; nothing was changed")]
    BadSerializedState(BlobError),
    #[error("buffer of {given} bytes is too small for the serialized FMU state of {needed} bytes (see {size_function})")]
    BufferTooSmall { given: usize, needed: usize, size_function: &'static str },
    #[error("internal error (a panic, caught): {0}")]
    Panic(String),
    /// A typed getter or setter other than Float64 named a variable.
    #[error("{name} (value reference {vr}) is a Float64 variable, not {type_name}: every variable of this FMU is Float64")]
    WrongType { name: &'static str, vr: u32, type_name: &'static str },
    /// `nValues` does not match the value references (every variable is a scalar).
    #[error("nValues = {given}, but {n_vr} scalar value references need {n_vr} values")]
    ValueCount { given: usize, n_vr: usize },
    /// fmi3DoStep after it returned terminateSimulation = true (the body fell).
    #[error("the body fell at t = {} s and fmi3DoStep returned terminateSimulation = true: the run cannot go on; call fmi3Terminate (or go back with fmi3SetFMUState, or fmi3Reset)", show_number(*.time))]
    TerminateRequested { time: f64 },
    /// The independent variable `time` cannot be set.
    #[error("time (value reference {vr}) is the independent variable: only fmi3DoStep advances it")]
    TimeNotSettable { vr: u32 },
}

/// A parameter error as the model words it, with the parameter's unit from the variable
/// table after the value (the model itself knows no units).
fn with_unit(error: &ParamError) -> String {
    let (ParamError::NotFinite { name, .. } | ParamError::OutOfRange { name, .. }) = error;
    let unit = reflex_sim::variables::by_name(name).map_or("", |v| v.unit);
    match error {
        ParamError::OutOfRange { value, expected, .. } if !unit.is_empty() => {
            format!("parameter {name} = {} {unit} is out of range: {expected}", show_number(*value))
        }
        other => other.to_string(),
    }
}

impl FmiError {
    /// The status the importer receives.
    pub fn status(&self) -> Status {
        match self {
            FmiError::Fell { .. } | FmiError::StepDiscarded { .. } | FmiError::StatusNotAvailable(_) => Status::Discard,
            _ => Status::Error,
        }
    }

    /// Whether the step ended early and the instance is consistent at the time reached
    /// (the body fell, the integrator gave up).
    pub fn is_discarded_step(&self) -> bool {
        matches!(self, FmiError::Fell { .. } | FmiError::StepDiscarded { .. })
    }

    /// Whether a computation failed after it had begun to change the instance (which may
    /// be half-updated); every other error is a refused call that changed nothing.
    pub fn is_failed_computation(&self) -> bool {
        matches!(self, FmiError::Initialization(_) | FmiError::StepFailed { .. } | FmiError::Panic(_))
    }
}
