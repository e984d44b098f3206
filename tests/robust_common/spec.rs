//! The FMI 2.0 co-simulation calling-sequence table, written from the standard (FMI 2.0.4,
//! section 4.2.4, "State Machine of Calling Sequence from Master to Slave") for the six
//! states an importer can reach, independently of `src/fmi2/table.rs` (which the tests do
//! not import): two readings of the standard that must agree.

/// The instance states of the co-simulation state machine that an importer can reach.
/// (stepInProgress and stepCanceled need an asynchronous fmi2DoStep, which this FMU does
/// not have; fatal needs an fmi2Fatal, which it never returns.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum St {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
}

impl St {
    /// The state of the given name, if it is one of the six.
    pub fn from_name(name: &str) -> Option<St> {
        STATES.into_iter().find(|s| s.name() == name)
    }
}

pub const STATES: [St; 6] = [St::Instantiated, St::InitializationMode, St::StepComplete, St::StepFailed, St::Terminated, St::Error];

impl St {
    /// The state's name as the standard writes it (and as the FMU must log it).
    pub fn name(self) -> &'static str {
        match self {
            St::Instantiated => "instantiated",
            St::InitializationMode => "initializationMode",
            St::StepComplete => "stepComplete",
            St::StepFailed => "stepFailed",
            St::Terminated => "terminated",
            St::Error => "error",
        }
    }
}

/// What a legal call is documented to return.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Legal {
    /// fmi2OK or fmi2Warning.
    Succeeds,
    /// fmi2Discard: a status kind this synchronous FMU does not provide (standard: "fmi2Discard
    /// if the status is not available").
    Discard,
    /// fmi2Error naming a capability that modelDescription.xml declares false.
    NotProvided(&'static str),
    /// fmi2Error naming why the value does not exist in this state (legal, not an illegal
    /// call sequence): output derivatives after a failed fmi2ExitInitializationMode, where
    /// there is no simulation to differentiate.
    Unavailable(&'static str),
}

/// The standard's table, read for the six reachable states: `Some(outcome)` where the
/// function may be called, `None` where it may not.
pub fn expected(function: &str, state: St) -> Option<Legal> {
    use St::*;
    let any = true;
    // Where values can be read: from initialization mode on, also after a failure.
    let readable = state != Instantiated;
    // Where variables can be set: before and during initialization and between steps.
    let writable = matches!(state, Instantiated | InitializationMode | StepComplete);
    // Where the fmi2Get*Status functions may be called.
    let status_query = matches!(state, StepComplete | StepFailed | Terminated);
    let (legal, outcome) = match function {
        "fmi2GetTypesPlatform" | "fmi2GetVersion" | "fmi2Instantiate" => (any, Legal::Succeeds),
        "fmi2SetDebugLogging" | "fmi2FreeInstance" | "fmi2Reset" => (any, Legal::Succeeds),
        "fmi2SetupExperiment" | "fmi2EnterInitializationMode" => (state == Instantiated, Legal::Succeeds),
        "fmi2ExitInitializationMode" => (state == InitializationMode, Legal::Succeeds),
        "fmi2Terminate" => (matches!(state, StepComplete | StepFailed), Legal::Succeeds),
        "fmi2GetReal" | "fmi2GetInteger" | "fmi2GetBoolean" | "fmi2GetString" => (readable, Legal::Succeeds),
        "fmi2SetReal" | "fmi2SetInteger" | "fmi2SetBoolean" | "fmi2SetString" => (writable, Legal::Succeeds),
        "fmi2GetFMUstate" | "fmi2SetFMUstate" | "fmi2FreeFMUstate" | "fmi2SerializedFMUstateSize"
        | "fmi2SerializeFMUstate" | "fmi2DeSerializeFMUstate" => (any, Legal::Succeeds),
        "fmi2GetDirectionalDerivative" => (readable, Legal::NotProvided("providesDirectionalDerivative is false")),
        // canInterpolateInputs="true": "Restrictions on using the function are the same as
        // for the fmi2SetReal function" (FMI 2.0.4, 4.2.1).
        "fmi2SetRealInputDerivatives" => (writable, Legal::Succeeds),
        // maxOutputDerivativeOrder="2": the standard's table allows it in stepComplete,
        // stepFailed, stepCanceled, terminated and error ("the same as for fmi2GetReal",
        // except that there are no derivatives before the first step).
        "fmi2GetRealOutputDerivatives" => (
            matches!(state, StepComplete | StepFailed | Terminated | Error),
            if state == Error { Legal::Unavailable("there is no simulation") } else { Legal::Succeeds },
        ),
        "fmi2DoStep" => (state == StepComplete, Legal::Succeeds),
        // Only in stepInProgress, which a synchronous FMU never enters.
        "fmi2CancelStep" => (false, Legal::Succeeds),
        "fmi2GetRealStatus" | "fmi2GetBooleanStatus" => (status_query, Legal::Succeeds),
        "fmi2GetStatus" | "fmi2GetIntegerStatus" | "fmi2GetStringStatus" => (status_query, Legal::Discard),
        other => panic!("unknown function {other}"),
    };
    legal.then_some(outcome)
}

/// [`expected`] for one of the two models of the library: ReflexAnkle declares
/// providesDirectionalDerivative="true", so there fmi2GetDirectionalDerivative answers where
/// it is legal, except in the error state this table reaches (an instance whose parameters
/// were refused at initialization: no state to differentiate at).
#[allow(dead_code)]
pub fn expected_for(function: &str, state: St, ankle: bool) -> Option<Legal> {
    match function {
        "fmi2GetDirectionalDerivative" if ankle => expected(function, state)
            .map(|_| if state == St::Error { Legal::Unavailable("could not be computed") } else { Legal::Succeeds }),
        _ => expected(function, state),
    }
}

/// The 34 functions of FMI 2.0 for Co-Simulation, spelled out here (not taken from the
/// crate): the common functions and the co-simulation functions of `fmi2Functions.h`.
pub const FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

