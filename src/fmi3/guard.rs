//! The guard of every FMI 3 function, the shape of the FMI 2 one ([`crate::fmi2::guard`]):
//! null check -> tag check -> `catch_unwind` -> legality table -> work -> one cold exit
//! that logs the reason and, for fmi3Error, moves the instance to Terminated (FMI 3.0,
//! 2.3.1: "If any function called in super state FMU State Setable returns fmi3Error, the
//! FMU enters state Terminated"). The checked reading of C arrays is the FMI 2 glue's
//! ([`crate::fmi2::guard::slice`] and its siblings).
//!
//! Generic over the hosted model like the FMI 2 guard: [`on_instance3!`] reads the tag in
//! the instance's first word and runs the export's one body for that model; an FMU state's
//! tag is read before it is taken as one of the instance's model, so a state of the other
//! model is refused with the reason, never misread.

use super::ffi::*;
use super::instance::{self, Arguments, Data, Hosted3, Instance, InstantiateError, Snapshot};
use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::simulation::Simulation;
use super::table::{Function, State};
use crate::fmi2::error::{FmiError, Status};
use crate::fmi2::guard::{c_string, panic_message, slice, slice_mut};
use crate::fmi2::state::{decode_for, BlobError, FmuState};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub fn to_c(status: Status) -> fmi3Status {
    match status {
        Status::Ok => fmi3Status::fmi3OK,
        Status::Warning => fmi3Status::fmi3Warning,
        Status::Discard => fmi3Status::fmi3Discard,
        Status::Error => fmi3Status::fmi3Error,
        Status::Fatal => fmi3Status::fmi3Fatal,
    }
}

/// Runs `work` on the instance behind `c` if `function` is legal in its state.
///
/// # Safety
/// `c` is NULL or an instance returned by fmi3InstantiateCoSimulation and not yet freed.
#[inline(always)]
pub unsafe fn guard<S: Hosted3>(c: fmi3Instance, function: Function, work: impl FnOnce(&mut Instance<S>) -> Result<Status, FmiError>) -> fmi3Status {
    if c.is_null() {
        return fmi3Status::fmi3Error;
    }
    let instance = &mut *(c as *mut Instance<S>);
    if instance.tag != S::LIVE_TAG3 {
        return fmi3Status::fmi3Error;
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<Status, Box<FmiError>> {
        let state = instance.state;
        if !function.legal_states().contains(state) {
            return Err(Box::new(FmiError::IllegalCallIn { state: state.name(), hint: function.illegal_call_hint() }));
        }
        work(&mut *instance).map_err(Box::new)
    }));
    let result = match outcome {
        Ok(Ok(status)) => return to_c(status),
        Ok(Err(error)) => Err(*error),
        Err(payload) => Err(FmiError::Panic(panic_message(&*payload))),
    };
    catch_unwind(AssertUnwindSafe(|| conclude(instance, function, result))).unwrap_or(fmi3Status::fmi3Error)
}

#[cold]
#[inline(never)]
fn conclude<S: Hosted3>(instance: &mut Instance<S>, function: Function, result: Result<Status, FmiError>) -> fmi3Status {
    match result {
        Ok(status) => to_c(status),
        Err(error) => {
            // FMI 3 knows no discarded step that leaves the FMU where it was before the call:
            // a step the integrator gave up is an error (the instance is at the time reached).
            let status = error.status().rise(Status::Error);
            instance.engine.logger.log(status, &format!("{}: {error}", function.name()));
            instance.state = State::Terminated;
            to_c(status)
        }
    }
}

/// fmi3InstantiateCoSimulation behind `catch_unwind`; a refusal is logged and gives NULL.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `log_message` is valid for the instance's life.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_guarded(
    name: fmi3String,
    token: fmi3String,
    resource_path: fmi3String,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    n_required_intermediate: usize,
    environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let args = Arguments {
            name: c_string(name),
            token: c_string(token),
            resource_path: c_string(resource_path),
            logging_on,
            event_mode_used,
            early_return_allowed,
            n_required_intermediate,
            environment,
            log_message,
        };
        match instance::instantiate(args) {
            Ok(instance) => instance,
            Err((logger, error)) => {
                logger.log(Status::Error, &format!("fmi3InstantiateCoSimulation: {error}"));
                std::ptr::null_mut()
            }
        }
    }));
    outcome.unwrap_or_else(|payload| {
        refuse_instantiation(environment, log_message, "fmi3InstantiateCoSimulation", InstantiateError::Panic(panic_message(&*payload)));
        std::ptr::null_mut()
    })
}

/// Logs why an instantiation gave NULL, through the importer's logger if it gave one.
pub fn refuse_instantiation(environment: fmi3InstanceEnvironment, log_message: fmi3LogMessageCallback, function: &str, error: InstantiateError) {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        crate::fmi2::logger::Logger::new_fmi3(log_message, environment, "?", false, instance::reword)
            .log(Status::Error, &format!("{function}: {error}"))
    }));
}

/// fmi3FreeInstance: NULL is ignored (FMI 3.0, 2.3.1); otherwise the guard's checks, then
/// the instance is dropped.
///
/// # Safety
/// As for [`guard`]; `c` is not used afterwards.
pub unsafe fn free_instance(c: fmi3Instance) {
    if hosts_ankle3(c) {
        free_instance_of::<AnkleSimulation>(c)
    } else {
        free_instance_of::<Simulation>(c)
    }
}

unsafe fn free_instance_of<S: Hosted3>(c: fmi3Instance) {
    if !c.is_null() && guard::<S>(c, Function::FreeInstance, |_| Ok(Status::Ok)) == fmi3Status::fmi3OK {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(c as *mut Instance<S>))));
    }
}

/// Whether `c` is a live FMI 3 ankle-actuator instance (the tag in the first word of
/// `#[repr(C)] Instance` says so); everything else goes the stance model's way, whose guard
/// refuses NULL and anything without its tag.
///
/// # Safety
/// `c` is NULL or an instance returned by fmi3InstantiateCoSimulation and not yet freed.
#[inline(always)]
pub unsafe fn hosts_ankle3(c: fmi3Instance) -> bool {
    !c.is_null() && *(c as *const u64) == <AnkleSimulation as Hosted3>::LIVE_TAG3
}

/// Runs an FMI 3 export's work on the instance behind `c` with the model it was instantiated
/// with (the FMI 3 twin of `on_instance!`): the body is written once and compiled for each
/// hosted model, where `Model` names it.
#[macro_export]
#[doc(hidden)]
macro_rules! on_instance3 {
    ($c:expr, $function:expr, |$i:tt| $body:expr) => {{
        if $crate::fmi3::guard::hosts_ankle3($c) {
            #[allow(dead_code)]
            type Model = reflex_sim::ankle::AnkleSimulation;
            $crate::fmi3::guard::guard::<Model>($c, $function, |$i: &mut $crate::fmi3::instance::Instance<Model>| $body)
        } else {
            #[allow(dead_code)]
            type Model = reflex_sim::simulation::Simulation;
            $crate::fmi3::guard::guard::<Model>($c, $function, |$i: &mut $crate::fmi3::instance::Instance<Model>| $body)
        }
    }};
}

/// The FMU state behind a pointer this FMU handed out.
///
/// # Safety
/// `state` is NULL or a state from fmi3GetFMUState / fmi3DeserializeFMUState not yet freed.
pub unsafe fn state_ref<'a, S: Hosted3>(state: fmi3FMUState) -> Result<&'a mut Snapshot<S>, FmiError> {
    if state.is_null() {
        return Err(FmiError::NullArgument { argument: "FMUState" });
    }
    // The tag is read before the state is taken as one of model S: a state of the other
    // model (another layout) is refused by it, and named.
    let tag = *(state as *const u64);
    if tag != S::STATE_TAG3 && (tag == <Simulation as Hosted3>::STATE_TAG3 || tag == <AnkleSimulation as Hosted3>::STATE_TAG3) {
        return Err(FmiError::ForeignState(OTHER_MODELS_STATE));
    }
    if tag != S::STATE_TAG3 {
        return Err(FmiError::ForeignState("was not made by this FMU or was already freed"));
    }
    let state = &mut *(state as *mut Snapshot<S>);
    if !state.is_live(S::STATE_TAG3) {
        return Err(FmiError::ForeignState("was not made by this FMU or was already freed"));
    }
    Ok(state)
}

/// Stores a state in `*slot`: a new allocation, or the one already there (the standard lets
/// the importer pass a previous state to be overwritten).
///
/// # Safety
/// `*slot` is NULL or a live state of this FMU.
pub unsafe fn store_state<S: Hosted3>(slot: &mut fmi3FMUState, state: Snapshot<S>) -> Result<Status, FmiError> {
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(state)) as fmi3FMUState;
    } else {
        *state_ref::<S>(*slot)? = state;
    }
    Ok(Status::Ok)
}

/// # Safety
/// `*slot` is NULL or a live state of this FMU.
pub unsafe fn free_state<S: Hosted3>(slot: &mut fmi3FMUState) -> Result<Status, FmiError> {
    if !slot.is_null() {
        state_ref::<S>(*slot)?;
        drop(Box::from_raw(*slot as *mut Snapshot<S>));
        *slot = std::ptr::null_mut();
    }
    Ok(Status::Ok)
}

/// # Safety
/// As for [`state_ref`].
pub unsafe fn serialized_size<S: Hosted3>(state: fmi3FMUState, size: &mut usize) -> Result<Status, FmiError> {
    *size = state_ref::<S>(state)?.serialized().map_err(FmiError::BadSerializedState)?.len();
    Ok(Status::Ok)
}

/// # Safety
/// As for [`state_ref`]; `buffer` points to `size` writable bytes.
pub unsafe fn serialize<S: Hosted3>(state: fmi3FMUState, buffer: *mut fmi3Byte, size: usize) -> Result<Status, FmiError> {
    let bytes = state_ref::<S>(state)?.serialized().map_err(FmiError::BadSerializedState)?;
    if size < bytes.len() {
        return Err(FmiError::BufferTooSmall { given: size, needed: bytes.len() });
    }
    slice_mut(buffer, bytes.len(), "serializedState[]")?.copy_from_slice(bytes);
    Ok(Status::Ok)
}

/// fmi3DeserializeFMUState: a refused blob leaves `*slot` as it was.
///
/// # Safety
/// `bytes` points to `size` bytes; `*slot` is NULL or a live state of this FMU.
pub unsafe fn deserialize<S: Hosted3>(bytes: *const fmi3Byte, size: usize, slot: &mut fmi3FMUState) -> Result<Status, FmiError> {
    let bytes = slice(bytes, size, "serializedState[]")?;
    // A blob of the other model names its token: refused here as a foreign one.
    let data = decode_for::<Data<S>>(bytes, S::TOKEN).map_err(FmiError::BadSerializedState)?;
    data.check_consistent().map_err(|reason| FmiError::BadSerializedState(BlobError::Payload(reason)))?;
    store_state::<S>(slot, FmuState::new(data, S::TOKEN, S::STATE_TAG3))
}

/// Why a live FMU state of one hosted model is refused by an instance of the other.
const OTHER_MODELS_STATE: &str = "is an FMU state of the other model this library hosts (ReflexStance and ReflexAnkle): a state restores only into an instance of its own model";
