//! Status and errors of the FMI layer.
//!
//! Every function's work returns `Result<Status, FmiError>`: `Ok` carries fmi2OK or
//! fmi2Warning, `Err` a reason that the guard logs and turns into fmi2Discard, fmi2Error
//! or fmi2Fatal (following rust-fmi's split of the status into a success and an error part).
//!
//! Two kinds of error are told apart, because the FMI 2.0 standard only says that after
//! fmi2Error "the simulation cannot be continued" without saying what a refused argument
//! does to the instance:
//! * a *refused call* (illegal call sequence, unknown value reference, NaN, a fixed
//!   parameter set after initialization, a corrupt serialized state, ...) is detected
//!   before anything changed: the instance stays in its state with its old values;
//! * a *failed computation* (no equilibrium at fmi2ExitInitializationMode, an integrator
//!   failure classed as an error, a panic) moves the instance to the `error` state, which
//!   fmi2SetFMUstate, fmi2Reset or fmi2FreeInstance leave.
//!
//! fmi2Discard from fmi2DoStep (the body fell, the integrator gave up) moves the instance
//! to `stepFailed`: it is consistent at the last successful time.

use super::ffi::fmi2Status;
use super::table::State;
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

    pub fn to_c(self) -> fmi2Status {
        match self {
            Status::Ok => fmi2Status::fmi2OK,
            Status::Warning => fmi2Status::fmi2Warning,
            Status::Discard => fmi2Status::fmi2Discard,
            Status::Error => fmi2Status::fmi2Error,
            Status::Fatal => fmi2Status::fmi2Fatal,
        }
    }
}

/// Why an FMI call did not succeed. The `Display` text is what the importer's logger
/// receives, prefixed by the function name.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FmiError {
    #[error("illegal call sequence in state {state}{hint}")]
    IllegalCall { state: State, hint: &'static str },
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
    #[error("the step to t = {} s ends past the stop time {} s given to fmi2SetupExperiment", show_number(*.target), show_number(*.stop))]
    BeyondStopTime { target: f64, stop: f64 },
    #[error("step to t = {} s discarded: the body fell (|theta| reached theta_fall = {} rad) at t = {} s; fmi2GetBooleanStatus(fmi2Terminated) is true", show_number(*.target), show_number(*.theta_fall), show_number(*.time))]
    Fell { time: f64, theta_fall: f64, target: f64 },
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
    #[error("unknown log category '{}'; known: {known}", super::text::printable(.category))]
    UnknownLogCategory { category: String, known: &'static str },
    #[error("the FMU state {0}")]
    ForeignState(&'static str),
    #[error("serialized FMU state refused: {0}; nothing was changed")]
    BadSerializedState(super::state::BlobError),
    #[error("buffer of {given} bytes is too small for the serialized FMU state of {needed} bytes (see fmi2SerializedFMUstateSize)")]
    BufferTooSmall { given: usize, needed: usize },
    #[error("internal error (a panic, caught): {0}")]
    Panic(String),
    /// FMI 3: a typed getter or setter other than Float64 named a variable.
    #[error("{name} (value reference {vr}) is a Float64 variable, not {type_name}: every variable of this FMU is Float64")]
    WrongType { name: &'static str, vr: u32, type_name: &'static str },
    /// FMI 3: `nValues` does not match the value references (every variable is a scalar).
    #[error("nValues = {given}, but {n_vr} scalar value references need {n_vr} values")]
    ValueCount { given: usize, n_vr: usize },
    /// FMI 3: fmi3DoStep after it returned terminateSimulation = true (the body fell).
    #[error("the body fell at t = {} s and fmi3DoStep returned terminateSimulation = true: the run cannot go on; call fmi3Terminate (or go back with fmi3SetFMUState, or fmi3Reset)", show_number(*.time))]
    TerminateRequested { time: f64 },
    /// FMI 3: a call its state machine does not allow (the state named as FMI 3 does).
    #[error("illegal call sequence in state {state}{hint}")]
    IllegalCallIn { state: &'static str, hint: &'static str },
    /// FMI 3: the independent variable `time` cannot be set.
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

    /// The state the instance moves to, or `None` where the call was refused before
    /// anything changed.
    pub fn next_state(&self) -> Option<State> {
        match self {
            FmiError::Fell { .. } | FmiError::StepDiscarded { .. } => Some(State::StepFailed),
            FmiError::Initialization(_) | FmiError::StepFailed { .. } | FmiError::Panic(_) => Some(State::Error),
            _ => None,
        }
    }
}

/// Why fmi2Instantiate returned NULL.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InstantiateError {
    #[error("argument instanceName is NULL or empty")]
    MissingInstanceName,
    #[error("argument fmuGUID is NULL")]
    MissingGuid,
    #[error("fmuGUID '{}' does not match the GUID of this FMU, {expected} (modelDescription.xml and binary from different builds?)", super::text::printable(.given))]
    GuidMismatch { given: String, expected: &'static str },
    #[error("fmuType = {0} is not supported: this FMU implements Co-Simulation (fmi2CoSimulation = 1) only")]
    UnsupportedFmuType(i32),
    #[error("fmuResourceLocation '{}' cannot be a location: {reason}", super::text::printable(.location))]
    BadResourceLocation { location: String, reason: &'static str },
    #[error("internal error (a panic, caught): {0}")]
    Panic(String),
}
