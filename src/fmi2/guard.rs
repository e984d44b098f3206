//! The one guard every exported function goes through, and the checked reading of C
//! arguments.
//!
//! [`guard`] does, in order: null check of the component; `catch_unwind` around all that
//! follows, so nothing unwinds into the importer; the legal-call check against
//! [`Function::legal_states`]; the work, returning `Result<Status, FmiError>`; then, at
//! its single exit, logging of the reason of a failure and the state transition the
//! error calls for. A panic is logged and returns fmi2Error.
//!
//! Safety of the pointer arguments rests on the importer keeping the standard's promises
//! (valid component from fmi2Instantiate, arrays of the stated length); what can be
//! checked (NULL, absurd lengths, a freed or foreign component or FMU state, by a tag)
//! is checked.

use super::error::{FmiError, InstantiateError, Status};
use super::ffi::*;
use super::instance::{self, Hosted, Instance};
use super::instance::{InstanceData, Snapshot};
use reflex_sim::ankle::AnkleSimulation;
use super::table::Function;
use std::any::Any;
use std::ffi::CStr;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// The text of a caught panic (shared with the FMI 3 guard).
pub(crate) fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(text) = payload.downcast_ref::<&str>() {
        (*text).to_string()
    } else if let Some(text) = payload.downcast_ref::<String>() {
        text.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// Runs `work` on the instance behind `c` if `function` is legal in its state.
///
/// # Safety
/// `c` is NULL or a component returned by fmi2Instantiate and not yet freed.
// Inlined into each exported function (whose body is this call): left to the heuristics,
// the choice changed from build to build and with it the benchmark's instruction count
// (see BENCHMARKS.md, 'Figures formerly quoted in code comments').
#[inline(always)]
pub unsafe fn guard<S: Hosted>(
    c: fmi2Component,
    function: Function,
    work: impl FnOnce(&mut Instance<S>) -> Result<Status, FmiError>,
) -> fmi2Status {
    if c.is_null() {
        // No instance, so no logger to say why.
        return fmi2Status::fmi2Error;
    }
    let instance = &mut *(c as *mut Instance<S>);
    if instance.tag != S::LIVE_TAG {
        return fmi2Status::fmi2Error;
    }
    // The error leaves catch_unwind boxed: its result passes through memory, and copying a
    // whole Result<Status, FmiError> out of it after the work had written only its tag
    // and status stalled the CPU on the stores (most of an empty call's time: see
    // BENCHMARKS.md, 'Third round', 'Where the time went (before)').
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<Status, Box<FmiError>> {
        let state = instance.data.state;
        if !function.legal_states().contains(state) {
            return Err(Box::new(FmiError::IllegalCall { state, hint: function.illegal_call_hint() }));
        }
        work(&mut *instance).map_err(Box::new)
    }));
    let result = match outcome {
        // The common case leaves at once: nothing to log, no state change.
        Ok(Ok(status)) => return status.to_c(),
        Ok(Err(error)) => Err(*error),
        Err(payload) => Err(FmiError::Panic(panic_message(&*payload))),
    };
    // Logging calls back into the importer: guarded too, in case it panics here.
    catch_unwind(AssertUnwindSafe(|| conclude(instance, function, result))).unwrap_or(fmi2Status::fmi2Error)
}

/// The single exit of a failure: log, move the state machine, hand back the status.
#[cold]
#[inline(never)]
fn conclude<S: Hosted>(instance: &mut Instance<S>, function: Function, result: Result<Status, FmiError>) -> fmi2Status {
    match result {
        Ok(status) => status.to_c(),
        Err(error) => {
            let status = error.status();
            instance.logger.log(status, &format!("{}: {error}", function.name()));
            if let Some(next) = error.next_state() {
                instance.data.state = next;
            }
            status.to_c()
        }
    }
}

/// fmi2Instantiate behind the same `catch_unwind`; a refusal is logged and gives NULL.
///
/// # Safety
/// The strings are NULL or NUL-terminated; `functions` is NULL or valid for the call (its
/// logger for the life of the instance).
pub unsafe fn instantiate_guarded(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    let callbacks = *functions;
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let name = c_string(instance_name);
        match instance::instantiate(name, fmu_type, c_string(guid), c_string(resource_location), &callbacks, logging_on != 0) {
            Ok(instance) => instance,
            Err((logger, error)) => {
                logger.log(Status::Error, &format!("fmi2Instantiate: {error}"));
                std::ptr::null_mut()
            }
        }
    }));
    outcome.unwrap_or_else(|payload| {
        let error = InstantiateError::Panic(panic_message(&*payload));
        let _ = catch_unwind(AssertUnwindSafe(|| {
            super::logger::Logger::new(callbacks.logger, callbacks.componentEnvironment, "?", false)
                .log(Status::Error, &format!("fmi2Instantiate: {error}"))
        }));
        std::ptr::null_mut()
    })
}

/// fmi2FreeInstance: the guard's checks, then the instance is dropped.
///
/// # Safety
/// As for [`guard`]; `c` is not used afterwards.
pub unsafe fn free_instance(c: fmi2Component) {
    if hosts_ankle(c) {
        free_instance_of::<AnkleSimulation>(c)
    } else {
        free_instance_of::<reflex_sim::simulation::Simulation>(c)
    }
}

unsafe fn free_instance_of<S: Hosted>(c: fmi2Component) {
    if guard::<S>(c, Function::FreeInstance, |_| Ok(Status::Ok)) == fmi2Status::fmi2OK {
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(c as *mut Instance<S>))));
    }
}

/// Whether `c` is a live ankle-actuator instance (its first word, the tag of
/// `#[repr(C)] Instance`, says so); everything else goes the stance model's way, whose
/// guard refuses NULL and anything without its tag.
///
/// # Safety
/// `c` is NULL or a component returned by fmi2Instantiate and not yet freed.
#[inline(always)]
pub unsafe fn hosts_ankle(c: fmi2Component) -> bool {
    !c.is_null() && *(c as *const u64) == <AnkleSimulation as Hosted>::LIVE_TAG
}

/// Runs an export's work on the instance behind `c` with the model it was instantiated
/// with: the body is written once and compiled for each hosted model, where `Model` names
/// it (for the FMU-state functions, whose states are typed by model).
#[macro_export]
#[doc(hidden)]
macro_rules! on_instance {
    ($c:expr, $function:expr, |$i:tt| $body:expr) => {{
        if $crate::fmi2::guard::hosts_ankle($c) {
            #[allow(dead_code)]
            type Model = reflex_sim::ankle::AnkleSimulation;
            $crate::fmi2::guard::guard::<Model>($c, $function, |$i: &mut $crate::fmi2::instance::Instance<Model>| $body)
        } else {
            #[allow(dead_code)]
            type Model = reflex_sim::simulation::Simulation;
            $crate::fmi2::guard::guard::<Model>($c, $function, |$i: &mut $crate::fmi2::instance::Instance<Model>| $body)
        }
    }};
}

/// A C string as Rust text (invalid UTF-8 replaced), or None for NULL.
///
/// # Safety
/// `s` is NULL or NUL-terminated.
pub unsafe fn c_string(s: fmi2String) -> Option<String> {
    (!s.is_null()).then(|| CStr::from_ptr(s).to_string_lossy().into_owned())
}

fn check_length<T>(n: usize, argument: &'static str) -> Result<(), FmiError> {
    if n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(FmiError::InvalidExperiment(format!("{argument}: length {n} is impossible")));
    }
    Ok(())
}

/// An input array of `n` elements (NULL allowed when `n` is 0).
///
/// # Safety
/// `ptr` is NULL or points to `n` valid elements.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize, argument: &'static str) -> Result<&'a [T], FmiError> {
    if n == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(FmiError::NullArgument { argument });
    }
    check_length::<T>(n, argument)?;
    Ok(std::slice::from_raw_parts(ptr, n))
}

/// An output array of `n` elements (NULL allowed when `n` is 0).
///
/// # Safety
/// `ptr` is NULL or points to `n` writable elements.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, argument: &'static str) -> Result<&'a mut [T], FmiError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(FmiError::NullArgument { argument });
    }
    check_length::<T>(n, argument)?;
    Ok(std::slice::from_raw_parts_mut(ptr, n))
}

/// A single output value.
///
/// # Safety
/// `ptr` is NULL or writable.
pub unsafe fn out<'a, T>(ptr: *mut T, argument: &'static str) -> Result<&'a mut T, FmiError> {
    ptr.as_mut().ok_or(FmiError::NullArgument { argument })
}

/// The categories array of fmi2SetDebugLogging.
///
/// # Safety
/// `ptr` is NULL or points to `n` NULL-or-NUL-terminated strings.
pub unsafe fn strings(ptr: *const fmi2String, n: usize) -> Result<Vec<String>, FmiError> {
    slice(ptr, n, "categories[]")?
        .iter()
        .map(|&s| c_string(s).ok_or(FmiError::NullArgument { argument: "categories[i]" }))
        .collect()
}

/// The FMU state behind a pointer this FMU handed out.
///
/// # Safety
/// `state` is NULL or a state from fmi2GetFMUstate / fmi2DeSerializeFMUstate not yet freed.
pub unsafe fn state_ref<'a, S: Hosted>(state: fmi2FMUstate) -> Result<&'a mut Snapshot<S>, FmiError> {
    if state.is_null() {
        return Err(FmiError::NullArgument { argument: "FMUstate" });
    }
    // The tag is read before the state is taken as one of model S: a state of the other
    // model (another layout) is refused by it.
    if *(state as *const u64) != S::STATE_TAG {
        return Err(FmiError::ForeignState("was not made by this FMU or was already freed"));
    }
    let state = &mut *(state as *mut Snapshot<S>);
    if !state.is_live(S::STATE_TAG) {
        return Err(FmiError::ForeignState("was not made by this FMU or was already freed"));
    }
    Ok(state)
}

/// Stores a new state in `*slot`: a new allocation, or the one already there (the
/// standard lets the importer pass a previous state to be overwritten).
///
/// # Safety
/// `*slot` is NULL or a live state of this FMU.
pub unsafe fn store_state<S: Hosted>(slot: &mut fmi2FMUstate, state: Snapshot<S>) -> Result<Status, FmiError> {
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(state)) as fmi2FMUstate;
    } else {
        *state_ref::<S>(*slot)? = state;
    }
    Ok(Status::Ok)
}

/// fmi2FreeFMUstate: frees `*slot` (NULL is fine) and sets it to NULL.
///
/// # Safety
/// `*slot` is NULL or a live state of this FMU.
pub unsafe fn free_state<S: Hosted>(slot: &mut fmi2FMUstate) -> Result<Status, FmiError> {
    if !slot.is_null() {
        state_ref::<S>(*slot)?;
        drop(Box::from_raw(*slot as *mut Snapshot<S>));
        *slot = std::ptr::null_mut();
    }
    Ok(Status::Ok)
}

/// fmi2SerializedFMUstateSize.
///
/// # Safety
/// As for [`state_ref`].
pub unsafe fn serialized_size<S: Hosted>(state: fmi2FMUstate, size: &mut usize) -> Result<Status, FmiError> {
    *size = state_ref::<S>(state)?.serialized().map_err(FmiError::BadSerializedState)?.len();
    Ok(Status::Ok)
}

/// fmi2SerializeFMUstate: `buffer` must hold at least the size fmi2SerializedFMUstateSize gave.
///
/// # Safety
/// As for [`state_ref`]; `buffer` points to `size` writable bytes.
pub unsafe fn serialize<S: Hosted>(state: fmi2FMUstate, buffer: *mut fmi2Byte, size: usize) -> Result<Status, FmiError> {
    let bytes = state_ref::<S>(state)?.serialized().map_err(FmiError::BadSerializedState)?;
    if size < bytes.len() {
        return Err(FmiError::BufferTooSmall { given: size, needed: bytes.len() });
    }
    let target = slice_mut(buffer as *mut u8, bytes.len(), "serializedState[]")?;
    target.copy_from_slice(bytes);
    Ok(Status::Ok)
}

/// fmi2DeSerializeFMUstate: a refused blob leaves `*slot` as it was.
///
/// # Safety
/// `bytes` points to `size` bytes; `*slot` is NULL or a live state of this FMU.
pub unsafe fn deserialize<S: Hosted>(bytes: *const fmi2Byte, size: usize, slot: &mut fmi2FMUstate) -> Result<Status, FmiError> {
    let bytes = slice(bytes as *const u8, size, "serializedState[]")?;
    let data = super::state::decode_for::<InstanceData<S>>(bytes, S::GUID).map_err(FmiError::BadSerializedState)?;
    data.check_consistent()
        .map_err(|reason| FmiError::BadSerializedState(super::state::BlobError::Payload(reason)))?;
    store_state::<S>(slot, Snapshot::new(data, S::GUID, S::STATE_TAG))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::host::RecordingLog;
    use crate::fmi2::table::State;

    /// An instance made through fmi2Instantiate, with a recording logger.
    fn instance(log: &RecordingLog) -> fmi2Component {
        let functions = log.callbacks();
        let guid = std::ffi::CString::new(crate::fmi2::GUID).unwrap();
        let c = unsafe { instantiate_guarded(c"unit".as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), &functions, 0, 0) };
        assert!(!c.is_null());
        c
    }

    #[test]
    fn a_panic_in_the_work_is_caught_logged_and_an_error() {
        let log = RecordingLog::default();
        let c = instance(&log);
        let status = unsafe { guard::<reflex_sim::simulation::Simulation>(c, Function::SetReal, |_| panic!("boom {}", 42)) };
        assert_eq!(status, fmi2Status::fmi2Error);
        let entries: Vec<_> = log.entries().into_iter().map(|e| (e.status, e.message)).collect();
        assert_eq!(entries, vec![(fmi2Status::fmi2Error, "fmi2SetReal: internal error (a panic, caught): boom 42".to_string())]);
        let state = unsafe { (*(c as *mut Instance)).data.state };
        assert_eq!(state, State::Error, "after a panic the instance may be half-updated: error state");
        unsafe { free_instance(c) };
    }

    #[test]
    fn status_only_rises_and_refusals_keep_the_state() {
        assert_eq!(Status::Ok.rise(Status::Warning), Status::Warning);
        assert_eq!(Status::Error.rise(Status::Warning), Status::Error);
        let log = RecordingLog::default();
        let c = instance(&log);
        let status = unsafe { guard::<reflex_sim::simulation::Simulation>(c, Function::SetReal, |_| Err(FmiError::UnknownValueReference { vr: 9 })) };
        assert_eq!(status, fmi2Status::fmi2Error);
        assert_eq!(unsafe { (*(c as *mut Instance)).data.state }, State::Instantiated);
        unsafe { free_instance(c) };
    }
}
