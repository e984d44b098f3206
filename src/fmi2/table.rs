//! The one table of legal calls: for each of the 34 FMI 2.0 Co-Simulation functions, the
//! set of instance states in which the standard allows it (FMI 2.0.4, section 4.2.4, the
//! co-simulation state machine; laid out as the Modelica Reference FMUs'
//! `src/fmi2Functions.c` does, as one bit mask per function). The states are the engine's
//! lifecycle ([`crate::engine::Phase`]), which is this state machine.
//!
//! The guard checks this table before any work is done; an illegal call is logged as
//! "`<function>`: illegal call sequence in state `<state>`" and returns fmi2Error without
//! touching the instance.

use crate::engine::phase::mask;
use crate::engine::table::functions;

pub use crate::engine::phase::{Phase as State, StateMask};
use State::*;

/// Every state an instance can be in: functions legal whenever an instance exists.
const ANY: StateMask =
    mask(&[Instantiated, InitializationMode, StepComplete, StepInProgress, StepFailed, StepCanceled, Terminated, Error, Fatal]);
/// Every state but fatal (and the never-entered step in progress).
const ALIVE: StateMask =
    mask(&[Instantiated, InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error]);
/// Where values can be read: once initialization has begun, until the instance is freed.
const READABLE: StateMask = mask(&[InitializationMode, StepComplete, StepFailed, StepCanceled, Terminated, Error]);
/// Where parameters and inputs can be written.
const WRITABLE: StateMask = mask(&[Instantiated, InitializationMode, StepComplete]);
/// Where the fmi2Get*Status functions answer.
const STATUS: StateMask = mask(&[StepComplete, StepInProgress, StepFailed, Terminated]);

functions! {
    State;
    /// The 34 functions of FMI 2.0 for Co-Simulation (the common ones and the co-simulation
    /// ones), in the order of `fmi2Functions.h`.
    GetTypesPlatform => "fmi2GetTypesPlatform",
    GetVersion => "fmi2GetVersion",
    SetDebugLogging => "fmi2SetDebugLogging",
    Instantiate => "fmi2Instantiate",
    FreeInstance => "fmi2FreeInstance",
    SetupExperiment => "fmi2SetupExperiment",
    EnterInitializationMode => "fmi2EnterInitializationMode",
    ExitInitializationMode => "fmi2ExitInitializationMode",
    Terminate => "fmi2Terminate",
    Reset => "fmi2Reset",
    GetReal => "fmi2GetReal",
    GetInteger => "fmi2GetInteger",
    GetBoolean => "fmi2GetBoolean",
    GetString => "fmi2GetString",
    SetReal => "fmi2SetReal",
    SetInteger => "fmi2SetInteger",
    SetBoolean => "fmi2SetBoolean",
    SetString => "fmi2SetString",
    GetFMUstate => "fmi2GetFMUstate",
    SetFMUstate => "fmi2SetFMUstate",
    FreeFMUstate => "fmi2FreeFMUstate",
    SerializedFMUstateSize => "fmi2SerializedFMUstateSize",
    SerializeFMUstate => "fmi2SerializeFMUstate",
    DeSerializeFMUstate => "fmi2DeSerializeFMUstate",
    GetDirectionalDerivative => "fmi2GetDirectionalDerivative",
    SetRealInputDerivatives => "fmi2SetRealInputDerivatives",
    GetRealOutputDerivatives => "fmi2GetRealOutputDerivatives",
    DoStep => "fmi2DoStep",
    CancelStep => "fmi2CancelStep",
    GetStatus => "fmi2GetStatus",
    GetRealStatus => "fmi2GetRealStatus",
    GetIntegerStatus => "fmi2GetIntegerStatus",
    GetBooleanStatus => "fmi2GetBooleanStatus",
    GetStringStatus => "fmi2GetStringStatus",
}

impl Function {
    /// The states in which the standard allows the call. fmi2GetTypesPlatform,
    /// fmi2GetVersion and fmi2Instantiate take no instance and are always legal.
    pub fn legal_states(self) -> StateMask {
        use Function::*;
        match self {
            GetTypesPlatform | GetVersion | Instantiate => ANY,
            FreeInstance => ANY,
            SetDebugLogging | Reset => ALIVE,
            SetupExperiment | EnterInitializationMode => mask(&[State::Instantiated]),
            ExitInitializationMode => mask(&[State::InitializationMode]),
            Terminate => mask(&[State::StepComplete, State::StepFailed, State::StepCanceled]),
            GetReal | GetInteger | GetBoolean | GetString => READABLE,
            SetReal | SetInteger | SetBoolean | SetString => WRITABLE,
            GetFMUstate | SetFMUstate | FreeFMUstate | SerializedFMUstateSize | SerializeFMUstate
            | DeSerializeFMUstate => ALIVE,
            GetDirectionalDerivative => READABLE,
            SetRealInputDerivatives => WRITABLE,
            GetRealOutputDerivatives => mask(&[State::StepComplete, State::StepFailed, State::StepCanceled, State::Terminated, State::Error]),
            DoStep => mask(&[State::StepComplete]),
            CancelStep => mask(&[State::StepInProgress]),
            GetStatus | GetRealStatus | GetIntegerStatus | GetBooleanStatus | GetStringStatus => STATUS,
        }
    }

    /// Added to the illegal-call message where the bare state would puzzle the reader.
    pub fn illegal_call_hint(self) -> &'static str {
        match self {
            Function::CancelStep => {
                " (fmi2DoStep never returns fmi2Pending: this FMU steps synchronously, so there is never a step to cancel)"
            }
            Function::DoStep => " (fmi2DoStep is legal only after fmi2ExitInitializationMode or a successful step)",
            _ => "",
        }
    }
}
