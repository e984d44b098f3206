//! The one table of legal calls of FMI 3.0 Co-Simulation: for each exported function, the
//! states in which the standard allows it (FMI 3.0, 2.3 "State Machine and Semantics" and
//! 4.2 "State Machine for Co-Simulation"), one bit mask per function as in FMI 2's table.
//!
//! States this FMU never enters are kept so the table reads like the standard:
//! configuration and reconfiguration mode (no structural parameters), event mode
//! (`hasEventMode = false`), intermediate update mode (`providesIntermediateUpdate =
//! false`). The guard checks this table before any work; an illegal call is logged and
//! returns fmi3Error, which (FMI 3.0, 2.3.1) moves the instance to terminated.

use crate::engine::table::{functions, state_machine};

state_machine! {
    /// State of an instance in the FMI 3.0 co-simulation state machine.
    pub enum State {
        Instantiated => "Instantiated",
        ConfigurationMode => "Configuration Mode",
        InitializationMode => "Initialization Mode",
        EventMode => "Event Mode",
        StepMode => "Step Mode",
        IntermediateUpdateMode => "Intermediate Update Mode",
        ReconfigurationMode => "Reconfiguration Mode",
        Terminated => "Terminated",
    }
}

use State::*;

const ANY: StateMask = mask(State::ALL);
/// The super state "FMU State Setable" (2.3.1) without the intermediate update mode, which
/// lasts only while the FMU is inside its callback.
const SETABLE: StateMask = mask(&[
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    StepMode,
    ReconfigurationMode,
    Terminated,
]);
/// fmi3Get{VariableType}: start values in Instantiated, then every state.
const GETTABLE: StateMask = ANY;
/// fmi3Set{VariableType}: every state but Terminated (the variables the state permits).
const SETTABLE: StateMask = mask(&[
    Instantiated,
    ConfigurationMode,
    InitializationMode,
    EventMode,
    StepMode,
    IntermediateUpdateMode,
    ReconfigurationMode,
]);

functions! {
    State;
    /// The exported FMI 3.0 functions: the common ones and those of Co-Simulation in the
    /// order of `fmi3FunctionTypes.h`, then those of Model Exchange and Scheduled
    /// Execution, which importers such as fmpy load with the others: they exist, and are
    /// illegal in every state of a Co-Simulation instance.
    GetVersion => "fmi3GetVersion",
    SetDebugLogging => "fmi3SetDebugLogging",
    InstantiateModelExchange => "fmi3InstantiateModelExchange",
    InstantiateCoSimulation => "fmi3InstantiateCoSimulation",
    InstantiateScheduledExecution => "fmi3InstantiateScheduledExecution",
    FreeInstance => "fmi3FreeInstance",
    EnterInitializationMode => "fmi3EnterInitializationMode",
    ExitInitializationMode => "fmi3ExitInitializationMode",
    EnterEventMode => "fmi3EnterEventMode",
    Terminate => "fmi3Terminate",
    Reset => "fmi3Reset",
    GetFloat32 => "fmi3GetFloat32",
    GetFloat64 => "fmi3GetFloat64",
    GetInt8 => "fmi3GetInt8",
    GetUInt8 => "fmi3GetUInt8",
    GetInt16 => "fmi3GetInt16",
    GetUInt16 => "fmi3GetUInt16",
    GetInt32 => "fmi3GetInt32",
    GetUInt32 => "fmi3GetUInt32",
    GetInt64 => "fmi3GetInt64",
    GetUInt64 => "fmi3GetUInt64",
    GetBoolean => "fmi3GetBoolean",
    GetString => "fmi3GetString",
    GetBinary => "fmi3GetBinary",
    GetClock => "fmi3GetClock",
    SetFloat32 => "fmi3SetFloat32",
    SetFloat64 => "fmi3SetFloat64",
    SetInt8 => "fmi3SetInt8",
    SetUInt8 => "fmi3SetUInt8",
    SetInt16 => "fmi3SetInt16",
    SetUInt16 => "fmi3SetUInt16",
    SetInt32 => "fmi3SetInt32",
    SetUInt32 => "fmi3SetUInt32",
    SetInt64 => "fmi3SetInt64",
    SetUInt64 => "fmi3SetUInt64",
    SetBoolean => "fmi3SetBoolean",
    SetString => "fmi3SetString",
    SetBinary => "fmi3SetBinary",
    SetClock => "fmi3SetClock",
    GetNumberOfVariableDependencies => "fmi3GetNumberOfVariableDependencies",
    GetVariableDependencies => "fmi3GetVariableDependencies",
    GetFMUState => "fmi3GetFMUState",
    SetFMUState => "fmi3SetFMUState",
    FreeFMUState => "fmi3FreeFMUState",
    SerializedFMUStateSize => "fmi3SerializedFMUStateSize",
    SerializeFMUState => "fmi3SerializeFMUState",
    DeserializeFMUState => "fmi3DeserializeFMUState",
    GetDirectionalDerivative => "fmi3GetDirectionalDerivative",
    GetAdjointDerivative => "fmi3GetAdjointDerivative",
    EnterConfigurationMode => "fmi3EnterConfigurationMode",
    ExitConfigurationMode => "fmi3ExitConfigurationMode",
    GetIntervalDecimal => "fmi3GetIntervalDecimal",
    GetIntervalFraction => "fmi3GetIntervalFraction",
    GetShiftDecimal => "fmi3GetShiftDecimal",
    GetShiftFraction => "fmi3GetShiftFraction",
    SetIntervalDecimal => "fmi3SetIntervalDecimal",
    SetIntervalFraction => "fmi3SetIntervalFraction",
    SetShiftDecimal => "fmi3SetShiftDecimal",
    SetShiftFraction => "fmi3SetShiftFraction",
    EvaluateDiscreteStates => "fmi3EvaluateDiscreteStates",
    UpdateDiscreteStates => "fmi3UpdateDiscreteStates",
    EnterStepMode => "fmi3EnterStepMode",
    GetOutputDerivatives => "fmi3GetOutputDerivatives",
    DoStep => "fmi3DoStep",
    EnterContinuousTimeMode => "fmi3EnterContinuousTimeMode",
    CompletedIntegratorStep => "fmi3CompletedIntegratorStep",
    SetTime => "fmi3SetTime",
    SetContinuousStates => "fmi3SetContinuousStates",
    GetContinuousStateDerivatives => "fmi3GetContinuousStateDerivatives",
    GetEventIndicators => "fmi3GetEventIndicators",
    GetContinuousStates => "fmi3GetContinuousStates",
    GetNominalsOfContinuousStates => "fmi3GetNominalsOfContinuousStates",
    GetNumberOfEventIndicators => "fmi3GetNumberOfEventIndicators",
    GetNumberOfContinuousStates => "fmi3GetNumberOfContinuousStates",
    ActivateModelPartition => "fmi3ActivateModelPartition",
}

impl Function {
    /// The states in which the standard allows the call. Functions without an instance
    /// (fmi3GetVersion, the fmi3Instantiate* functions) are always legal.
    pub fn legal_states(self) -> StateMask {
        use Function::*;
        match self {
            GetVersion | InstantiateModelExchange | InstantiateCoSimulation | InstantiateScheduledExecution => ANY,
            FreeInstance => ANY,
            SetDebugLogging | Reset => SETABLE,
            EnterInitializationMode => mask(&[Instantiated]),
            ExitInitializationMode => mask(&[InitializationMode]),
            // Co-Simulation: from Step Mode, and only if the importer said eventModeUsed.
            EnterEventMode => mask(&[StepMode]),
            Terminate => mask(&[EventMode, StepMode]),
            GetFloat32 | GetFloat64 | GetInt8 | GetUInt8 | GetInt16 | GetUInt16 | GetInt32 | GetUInt32 | GetInt64
            | GetUInt64 | GetBoolean | GetString | GetBinary => GETTABLE,
            SetFloat32 | SetFloat64 | SetInt8 | SetUInt8 | SetInt16 | SetUInt16 | SetInt32 | SetUInt32 | SetInt64
            | SetUInt64 | SetBoolean | SetString | SetBinary => SETTABLE,
            GetClock | SetClock => mask(&[EventMode]),
            GetNumberOfVariableDependencies | GetVariableDependencies => {
                mask(&[Instantiated, InitializationMode, EventMode, StepMode, Terminated])
            }
            GetFMUState | SetFMUState | FreeFMUState | SerializedFMUStateSize | SerializeFMUState
            | DeserializeFMUState => SETABLE,
            GetDirectionalDerivative | GetAdjointDerivative => mask(&[InitializationMode, EventMode, StepMode, Terminated]),
            EnterConfigurationMode => mask(&[Instantiated, EventMode, StepMode]),
            ExitConfigurationMode => mask(&[ConfigurationMode, ReconfigurationMode]),
            GetIntervalDecimal | GetIntervalFraction | GetShiftDecimal | GetShiftFraction => {
                mask(&[InitializationMode, EventMode])
            }
            SetIntervalDecimal | SetIntervalFraction | SetShiftDecimal | SetShiftFraction => {
                mask(&[ConfigurationMode, ReconfigurationMode, EventMode])
            }
            EvaluateDiscreteStates => mask(&[StepMode]),
            UpdateDiscreteStates => mask(&[EventMode]),
            EnterStepMode => mask(&[EventMode]),
            GetOutputDerivatives => mask(&[StepMode, Terminated]),
            DoStep => mask(&[StepMode]),
            // Model Exchange (Continuous-Time Mode) and Scheduled Execution (Clock
            // Activation Mode) states do not exist in Co-Simulation.
            EnterContinuousTimeMode | CompletedIntegratorStep | SetTime | SetContinuousStates
            | GetContinuousStateDerivatives | GetEventIndicators | GetContinuousStates
            | GetNominalsOfContinuousStates | GetNumberOfEventIndicators | GetNumberOfContinuousStates
            | ActivateModelPartition => mask(&[]),
        }
    }

    /// Added to the illegal-call message where the bare state would puzzle the reader.
    pub fn illegal_call_hint(self) -> &'static str {
        match self {
            Function::EnterStepMode => " (Event Mode is never entered: hasEventMode is false, so fmi3ExitInitializationMode goes straight to Step Mode)",
            Function::DoStep => " (fmi3DoStep is legal only in Step Mode, after fmi3ExitInitializationMode)",
            Function::ActivateModelPartition => " (a Scheduled Execution function: this instance is Co-Simulation)",
            f if f.legal_states() == mask(&[]) => " (a Model Exchange function: this instance is Co-Simulation)",
            _ => "",
        }
    }
}
