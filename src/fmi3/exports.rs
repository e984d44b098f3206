//! The exported FMI 3.0 functions: the common ones and those of Co-Simulation, with the
//! standard names and C signatures (`fmi3FunctionTypes.h`). Each is one line into
//! the engine's guard through `on_instance!`, which reads the instance's tag and runs the
//! same body for the model it was instantiated with (ReflexStance or ReflexAnkle:
//! [`crate::engine::Hosted`]); `name` is the function's own name, for the engine's
//! messages. The work is in [`super::instance::Instance`] and the engine below it. The typed
//! getters and setters of the types this FMU has no variables of are written by one macro:
//! they all refuse a value reference the same way. fmi3InstantiateModelExchange and fmi3InstantiateScheduledExecution exist so an
//! importer probing them gets NULL with the reason in its log, not a missing symbol.

#![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]

use super::ffi::*;
use super::instance::{Fmi3, StepOutcome};
use super::instantiate::{instantiate_guarded, refuse_instantiation, InstantiateError};
use super::table::Function as F;
use crate::engine::args::{out, slice, slice_mut, strings};
use crate::engine::guard::{free_instance, on_instance};
use crate::engine::states::{deserialize, free_state, get_state, serialize, serialized_size, set_state};
use crate::engine::{FmiError, Status};

/// Always "3.0".
#[no_mangle]
pub unsafe extern "C" fn fmi3GetVersion() -> *const ::std::os::raw::c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(c: fmi3Instance, loggingOn: fmi3Boolean, nCategories: usize, categories: *const fmi3String) -> fmi3Status {
    on_instance!(Fmi3, c, F::SetDebugLogging, |i, name| i.engine.set_debug_logging(name, loggingOn, &strings(categories, nCategories)?))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String, visible: fmi3Boolean, loggingOn: fmi3Boolean, instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback) -> fmi3Instance {
    let _ = (instanceName, instantiationToken, resourcePath, visible, loggingOn);
    refuse_instantiation(instanceEnvironment, logMessage, "fmi3InstantiateModelExchange", InstantiateError::NotCoSimulation { what: "Model Exchange" });
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String, visible: fmi3Boolean, loggingOn: fmi3Boolean, eventModeUsed: fmi3Boolean, earlyReturnAllowed: fmi3Boolean, requiredIntermediateVariables: *const fmi3ValueReference, nRequiredIntermediateVariables: usize, instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback, intermediateUpdate: fmi3IntermediateUpdateCallback) -> fmi3Instance {
    let _ = (visible, requiredIntermediateVariables, intermediateUpdate);
    instantiate_guarded(instanceName, instantiationToken, resourcePath, loggingOn, eventModeUsed, earlyReturnAllowed, nRequiredIntermediateVariables, instanceEnvironment, logMessage)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(instanceName: fmi3String, instantiationToken: fmi3String, resourcePath: fmi3String, visible: fmi3Boolean, loggingOn: fmi3Boolean, instanceEnvironment: fmi3InstanceEnvironment, logMessage: fmi3LogMessageCallback, clockUpdate: *const std::os::raw::c_void, lockPreemption: *const std::os::raw::c_void, unlockPreemption: *const std::os::raw::c_void) -> fmi3Instance {
    let _ = (instanceName, instantiationToken, resourcePath, visible, loggingOn, clockUpdate, lockPreemption, unlockPreemption);
    refuse_instantiation(instanceEnvironment, logMessage, "fmi3InstantiateScheduledExecution", InstantiateError::NotCoSimulation { what: "Scheduled Execution" });
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(c: fmi3Instance) {
    free_instance::<Fmi3>(c)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(c: fmi3Instance, toleranceDefined: fmi3Boolean, tolerance: fmi3Float64, startTime: fmi3Float64, stopTimeDefined: fmi3Boolean, stopTime: fmi3Float64) -> fmi3Status {
    on_instance!(Fmi3, c, F::EnterInitializationMode, |i, name| i.enter_initialization_mode(name, toleranceDefined.then_some(tolerance), startTime, stopTimeDefined.then_some(stopTime)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(c: fmi3Instance) -> fmi3Status {
    on_instance!(Fmi3, c, F::ExitInitializationMode, |i, name| i.exit_initialization_mode(name))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(c: fmi3Instance) -> fmi3Status {
    on_instance!(Fmi3, c, F::EnterEventMode, |_| unsupported("hasEventMode is false (eventModeUsed must be false): there is no Event Mode to enter", ()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(c: fmi3Instance) -> fmi3Status {
    on_instance!(Fmi3, c, F::Terminate, |i, name| i.terminate(name))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(c: fmi3Instance) -> fmi3Status {
    on_instance!(Fmi3, c, F::Reset, |i, name| i.reset(name))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Float64, nValues: usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetFloat64, |i, name| i.get_float64(name, slice(valueReferences, nValueReferences, "valueReferences[]")?, slice_mut(values, nValueReferences.min(nValues), "values[]")?, nValues))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Float64, nValues: usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::SetFloat64, |i, name| i.set_float64(name, slice(valueReferences, nValueReferences, "valueReferences[]")?, slice(values, nValueReferences.min(nValues), "values[]")?, nValues))
}

/// Getters and setters of a type without variables here: fmi3OK for no value references,
/// otherwise fmi3Error naming the variable's true type.
macro_rules! no_variables_of_type {
    ($($get:ident, $set:ident, $fget:ident, $fset:ident, $t:ty, $name:literal;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $get(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut $t, nValues: usize) -> fmi3Status {
            let _ = values;
            on_instance!(Fmi3, c, F::$fget, |i| i.wrong_type(slice(valueReferences, nValueReferences, "valueReferences[]")?, nValues, $name))
        }

        #[no_mangle]
        pub unsafe extern "C" fn $set(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const $t, nValues: usize) -> fmi3Status {
            let _ = values;
            on_instance!(Fmi3, c, F::$fset, |i| i.wrong_type(slice(valueReferences, nValueReferences, "valueReferences[]")?, nValues, $name))
        }
    )*};
}

no_variables_of_type! {
    fmi3GetFloat32, fmi3SetFloat32, GetFloat32, SetFloat32, fmi3Float32, "Float32";
    fmi3GetInt8, fmi3SetInt8, GetInt8, SetInt8, fmi3Int8, "Int8";
    fmi3GetUInt8, fmi3SetUInt8, GetUInt8, SetUInt8, fmi3UInt8, "UInt8";
    fmi3GetInt16, fmi3SetInt16, GetInt16, SetInt16, fmi3Int16, "Int16";
    fmi3GetUInt16, fmi3SetUInt16, GetUInt16, SetUInt16, fmi3UInt16, "UInt16";
    fmi3GetInt32, fmi3SetInt32, GetInt32, SetInt32, fmi3Int32, "Int32";
    fmi3GetUInt32, fmi3SetUInt32, GetUInt32, SetUInt32, fmi3UInt32, "UInt32";
    fmi3GetInt64, fmi3SetInt64, GetInt64, SetInt64, fmi3Int64, "Int64";
    fmi3GetUInt64, fmi3SetUInt64, GetUInt64, SetUInt64, fmi3UInt64, "UInt64";
    fmi3GetBoolean, fmi3SetBoolean, GetBoolean, SetBoolean, fmi3Boolean, "Boolean";
    fmi3GetString, fmi3SetString, GetString, SetString, fmi3String, "String";
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, valueSizes: *mut usize, values: *mut fmi3Binary, nValues: usize) -> fmi3Status {
    let _ = (valueSizes, values);
    on_instance!(Fmi3, c, F::GetBinary, |i| i.wrong_type(slice(valueReferences, nValueReferences, "valueReferences[]")?, nValues, "Binary"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, valueSizes: *const usize, values: *const fmi3Binary, nValues: usize) -> fmi3Status {
    let _ = (valueSizes, values);
    on_instance!(Fmi3, c, F::SetBinary, |i| i.wrong_type(slice(valueReferences, nValueReferences, "valueReferences[]")?, nValues, "Binary"))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *mut fmi3Clock) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetClock, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, values)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, values: *const fmi3Clock) -> fmi3Status {
    on_instance!(Fmi3, c, F::SetClock, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, values)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(c: fmi3Instance, valueReference: fmi3ValueReference, nDependencies: *mut usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetNumberOfVariableDependencies, |_| unsupported(NO_DEPENDENCIES, (valueReference, nDependencies)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(c: fmi3Instance, dependent: fmi3ValueReference, elementIndicesOfDependent: *mut usize, independents: *mut fmi3ValueReference, elementIndicesOfIndependents: *mut usize, dependencyKinds: *mut std::os::raw::c_int, nDependencies: usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetVariableDependencies, |_| unsupported(NO_DEPENDENCIES, (dependent, elementIndicesOfDependent, independents, elementIndicesOfIndependents, dependencyKinds, nDependencies)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(c: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetFMUState, |i| get_state::<Fmi3, Model>(i, FMUState))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(c: fmi3Instance, FMUState: fmi3FMUState) -> fmi3Status {
    on_instance!(Fmi3, c, F::SetFMUState, |i| set_state::<Fmi3, Model>(i, FMUState))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(c: fmi3Instance, FMUState: *mut fmi3FMUState) -> fmi3Status {
    on_instance!(Fmi3, c, F::FreeFMUState, |i, name| free_state::<Fmi3, Model>(i, name, FMUState))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(c: fmi3Instance, FMUState: fmi3FMUState, size: *mut usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::SerializedFMUStateSize, |_| serialized_size::<Fmi3, Model>(FMUState, out(size, "size")?))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(c: fmi3Instance, FMUState: fmi3FMUState, serializedState: *mut fmi3Byte, size: usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::SerializeFMUState, |_| serialize::<Fmi3, Model>(FMUState, serializedState, size))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(c: fmi3Instance, serializedState: *const fmi3Byte, size: usize, FMUState: *mut fmi3FMUState) -> fmi3Status {
    on_instance!(Fmi3, c, F::DeserializeFMUState, |_| deserialize::<Fmi3, Model>(serializedState, size, FMUState))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(c: fmi3Instance, unknowns: *const fmi3ValueReference, nUnknowns: usize, knowns: *const fmi3ValueReference, nKnowns: usize, seed: *const fmi3Float64, nSeed: usize, sensitivity: *mut fmi3Float64, nSensitivity: usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetDirectionalDerivative, |_| unsupported("providesDirectionalDerivatives is false: this FMU provides no directional derivatives", (unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(c: fmi3Instance, unknowns: *const fmi3ValueReference, nUnknowns: usize, knowns: *const fmi3ValueReference, nKnowns: usize, seed: *const fmi3Float64, nSeed: usize, sensitivity: *mut fmi3Float64, nSensitivity: usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetAdjointDerivative, |_| unsupported("providesAdjointDerivatives is false: this FMU provides no adjoint derivatives", (unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, sensitivity, nSensitivity)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: fmi3Instance) -> fmi3Status {
    on_instance!(Fmi3, c, F::EnterConfigurationMode, |_| unsupported("this FMU has no structural parameters: there is nothing to configure", ()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: fmi3Instance) -> fmi3Status {
    on_instance!(Fmi3, c, F::ExitConfigurationMode, |_| unsupported("this FMU has no structural parameters: Configuration Mode is never entered", ()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetIntervalDecimal(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, intervals: *mut fmi3Float64, qualifiers: *mut fmi3IntervalQualifier) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetIntervalDecimal, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, intervals, qualifiers)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetIntervalFraction(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64, qualifiers: *mut fmi3IntervalQualifier) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetIntervalFraction, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, counters, resolutions, qualifiers)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetShiftDecimal(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, shifts: *mut fmi3Float64) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetShiftDecimal, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, shifts)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetShiftFraction(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *mut fmi3UInt64, resolutions: *mut fmi3UInt64) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetShiftFraction, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, counters, resolutions)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetIntervalDecimal(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, intervals: *const fmi3Float64) -> fmi3Status {
    on_instance!(Fmi3, c, F::SetIntervalDecimal, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, intervals)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetIntervalFraction(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *const fmi3UInt64, resolutions: *const fmi3UInt64) -> fmi3Status {
    on_instance!(Fmi3, c, F::SetIntervalFraction, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, counters, resolutions)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetShiftDecimal(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, shifts: *const fmi3Float64) -> fmi3Status {
    on_instance!(Fmi3, c, F::SetShiftDecimal, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, shifts)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetShiftFraction(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, counters: *const fmi3UInt64, resolutions: *const fmi3UInt64) -> fmi3Status {
    on_instance!(Fmi3, c, F::SetShiftFraction, |_| unsupported(NO_CLOCKS, (valueReferences, nValueReferences, counters, resolutions)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: fmi3Instance) -> fmi3Status {
    on_instance!(Fmi3, c, F::EvaluateDiscreteStates, |_| unsupported("providesEvaluateDiscreteStates is false: this FMU has no clocked discrete states", ()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(c: fmi3Instance, discreteStatesNeedUpdate: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean, nominalsOfContinuousStatesChanged: *mut fmi3Boolean, valuesOfContinuousStatesChanged: *mut fmi3Boolean, nextEventTimeDefined: *mut fmi3Boolean, nextEventTime: *mut fmi3Float64) -> fmi3Status {
    on_instance!(Fmi3, c, F::UpdateDiscreteStates, |_| unsupported("hasEventMode is false: Event Mode, where discrete states are updated, is never entered", (discreteStatesNeedUpdate, terminateSimulation, nominalsOfContinuousStatesChanged, valuesOfContinuousStatesChanged, nextEventTimeDefined, nextEventTime)))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(c: fmi3Instance) -> fmi3Status {
    on_instance!(Fmi3, c, F::EnterStepMode, |_| unsupported("hasEventMode is false: fmi3ExitInitializationMode enters Step Mode", ()))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(c: fmi3Instance, valueReferences: *const fmi3ValueReference, nValueReferences: usize, orders: *const fmi3Int32, values: *mut fmi3Float64, nValues: usize) -> fmi3Status {
    on_instance!(Fmi3, c, F::GetOutputDerivatives, |i| i.get_output_derivatives(slice(valueReferences, nValueReferences, "valueReferences[]")?, slice(orders, nValueReferences, "orders[]")?, slice_mut(values, nValueReferences.min(nValues), "values[]")?, nValues))
}

/// `noSetFMUStatePriorToCurrentPoint` is not used: the history kept is the same either way.
#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(c: fmi3Instance, currentCommunicationPoint: fmi3Float64, communicationStepSize: fmi3Float64, noSetFMUStatePriorToCurrentPoint: fmi3Boolean, eventHandlingNeeded: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean, earlyReturn: *mut fmi3Boolean, lastSuccessfulTime: *mut fmi3Float64) -> fmi3Status {
    let _ = noSetFMUStatePriorToCurrentPoint;
    on_instance!(Fmi3, c, F::DoStep, |i| {
        let (event, terminate, early, last) = (out(eventHandlingNeeded, "eventHandlingNeeded")?, out(terminateSimulation, "terminateSimulation")?, out(earlyReturn, "earlyReturn")?, out(lastSuccessfulTime, "lastSuccessfulTime")?);
        let mut outcome = StepOutcome::default();
        let status = i.do_step(currentCommunicationPoint, communicationStepSize, &mut outcome);
        // Written whatever the status, so that an importer reading them after an error reads
        // the time the instance is at, not what was in its memory.
        (*event, *terminate, *early, *last) = (false, outcome.terminate_simulation, outcome.early_return, if status.is_ok() { outcome.last_successful_time } else { i.engine.data.time });
        status
    })
}

/// The Model Exchange and Scheduled Execution functions: the table refuses them in every
/// state, so the work below is never reached.
macro_rules! not_co_simulation {
    ($($name:ident ( $($arg:ident : $t:ty),* ) => $f:ident;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: fmi3Instance $(, $arg: $t)*) -> fmi3Status {
            on_instance!(Fmi3, c, F::$f, |_| unsupported("not a Co-Simulation function", ($($arg,)*)))
        }
    )*};
}

not_co_simulation! {
    fmi3EnterContinuousTimeMode() => EnterContinuousTimeMode;
    fmi3CompletedIntegratorStep(noSetFMUStatePriorToCurrentPoint: fmi3Boolean, enterEventMode: *mut fmi3Boolean, terminateSimulation: *mut fmi3Boolean) => CompletedIntegratorStep;
    fmi3SetTime(time: fmi3Float64) => SetTime;
    fmi3SetContinuousStates(continuousStates: *const fmi3Float64, nContinuousStates: usize) => SetContinuousStates;
    fmi3GetContinuousStateDerivatives(derivatives: *mut fmi3Float64, nContinuousStates: usize) => GetContinuousStateDerivatives;
    fmi3GetEventIndicators(eventIndicators: *mut fmi3Float64, nEventIndicators: usize) => GetEventIndicators;
    fmi3GetContinuousStates(continuousStates: *mut fmi3Float64, nContinuousStates: usize) => GetContinuousStates;
    fmi3GetNominalsOfContinuousStates(nominals: *mut fmi3Float64, nContinuousStates: usize) => GetNominalsOfContinuousStates;
    fmi3GetNumberOfEventIndicators(nEventIndicators: *mut usize) => GetNumberOfEventIndicators;
    fmi3GetNumberOfContinuousStates(nContinuousStates: *mut usize) => GetNumberOfContinuousStates;
    fmi3ActivateModelPartition(clockReference: fmi3ValueReference, activationTime: fmi3Float64) => ActivateModelPartition;
}

const NO_CLOCKS: &str = "this FMU has no clocks";
const NO_DEPENDENCIES: &str = "providesPerElementDependencies is false: the dependencies are those of modelDescription.xml";

/// A capability this FMU does not declare; the arguments are deliberately unused.
fn unsupported<A>(what: &'static str, _arguments: A) -> Result<Status, FmiError> {
    Err(FmiError::Unsupported { what })
}
