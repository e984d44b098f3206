//! The one guard every exported function of both standards goes through, generic over the
//! standard ([`Standard`]) and the hosted model ([`Hosted`]).
//!
//! [`guard`] does, in order: null check of the instance; tag check (its first word says its
//! standard and model: a freed or foreign handle is refused without being read further);
//! `catch_unwind` around all that follows, so nothing unwinds into the importer; the
//! legal-call check against the standard's table ([`CallTable`]); the work, returning
//! `Result<Status, FmiError>`; then, at its single cold exit, logging of the reason of a
//! failure and the state the standard says the error leads to ([`Standard::fail`]). A
//! panic is logged and returns Error.

use super::error::{FmiError, Status};
use super::instance::Engine;
use super::model::{Hosted, Identity};
use super::table::{CallTable, StateName};
use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::simulation::Simulation;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::any::Any;
use std::os::raw::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// What differs between FMI 2.0 and FMI 3.0 around the shared engine.
pub trait Standard: Sized + 'static {
    /// `fmi2Status` / `fmi3Status`.
    type Status: Copy + PartialEq;
    /// The standard's function list and call table.
    type Function: CallTable;
    /// What the standard's instance handle points to (`#[repr(C)]`, its tag first).
    type Instance<S: Hosted>;
    /// What an FMU state of the standard keeps.
    type Saved<S: Hosted>: Clone + Serialize + DeserializeOwned;
    /// The status of a call on NULL or on a handle that is no live instance: nothing to log
    /// with.
    const UNUSABLE: Self::Status;
    const FREE_INSTANCE: Self::Function;
    /// The name of the FMU-state argument, and of the function that gives a serialized
    /// state's size, as messages name them.
    const STATE_ARGUMENT: &'static str;
    const SERIALIZED_SIZE: &'static str;

    fn to_c(status: Status) -> Self::Status;
    fn identity<S: Hosted>() -> Identity;
    fn state<S: Hosted>(instance: &Self::Instance<S>) -> <Self::Function as CallTable>::State;
    fn engine<S: Hosted>(instance: &Self::Instance<S>) -> &Engine<S>;
    /// Moves the instance after `error` to the state the standard says it leads to, and
    /// gives the status the importer receives.
    fn fail<S: Hosted>(instance: &mut Self::Instance<S>, error: &FmiError) -> Status;
    fn save<S: Hosted>(instance: &Self::Instance<S>) -> Self::Saved<S>;
    fn restore<S: Hosted>(instance: &mut Self::Instance<S>, saved: &Self::Saved<S>) -> Result<Status, FmiError>;
    /// Whether a decoded state makes sense (its checksum already proved its bytes).
    fn check_saved<S: Hosted>(saved: &Self::Saved<S>) -> Result<(), String>;
}

/// The text of a caught panic.
pub(crate) fn panic_message(payload: &(dyn Any + Send)) -> String {
    if let Some(text) = payload.downcast_ref::<&str>() {
        (*text).to_string()
    } else if let Some(text) = payload.downcast_ref::<String>() {
        text.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// Whether `c` is a live instance of standard `Std` and model `S` (its first word says so).
///
/// # Safety
/// `c` is NULL or a handle the standard's instantiation returned, not yet freed.
#[inline(always)]
pub unsafe fn is_live<Std: Standard, S: Hosted>(c: *mut c_void) -> bool {
    !c.is_null() && *(c as *const u64) == Std::identity::<S>().instance_tag
}

/// Runs `work` on the instance behind `c` if `function` is legal in its state.
///
/// # Safety
/// `c` is NULL or a handle the standard's instantiation returned, not yet freed.
// Inlined into each exported function (whose body is this call): left to the heuristics,
// the choice changed from build to build and with it the 60 s C-API benchmark's instruction
// count.
#[inline(always)]
pub unsafe fn guard<Std: Standard, S: Hosted>(
    c: *mut c_void,
    function: Std::Function,
    work: impl FnOnce(&mut Std::Instance<S>) -> Result<Status, FmiError>,
) -> Std::Status {
    if !is_live::<Std, S>(c) {
        // No instance, so no logger to say why.
        return Std::UNUSABLE;
    }
    let instance = &mut *(c as *mut Std::Instance<S>);
    // The error leaves catch_unwind boxed: its result passes through memory, and copying a
    // whole Result<Status, FmiError> out of it after the work had written only its tag and
    // status stalled the CPU on the stores (most of an empty call's time in the 60 s C-API
    // benchmark).
    let outcome = catch_unwind(AssertUnwindSafe(|| -> Result<Status, Box<FmiError>> {
        let state = Std::state(instance);
        if !function.is_legal_in(state) {
            return Err(Box::new(FmiError::IllegalCall { state: state.name(), hint: function.illegal_call_hint() }));
        }
        work(&mut *instance).map_err(Box::new)
    }));
    let error = match outcome {
        // The common case leaves at once: nothing to log, no state change.
        Ok(Ok(status)) => return Std::to_c(status),
        Ok(Err(error)) => *error,
        Err(payload) => FmiError::Panic(panic_message(&*payload)),
    };
    // Logging calls back into the importer: guarded too, in case it panics here.
    catch_unwind(AssertUnwindSafe(|| conclude::<Std, S>(instance, function, error))).unwrap_or(Std::to_c(Status::Error))
}

/// The single exit of a failure: the state the error leads to, the log, the status.
#[cold]
#[inline(never)]
fn conclude<Std: Standard, S: Hosted>(instance: &mut Std::Instance<S>, function: Std::Function, error: FmiError) -> Std::Status {
    let status = Std::fail(instance, &error);
    Std::engine(instance).logger.log(status, &format!("{}: {error}", function.name()));
    Std::to_c(status)
}

/// FreeInstance: the guard's checks (NULL and foreign handles are ignored), then the
/// instance is dropped with its tag cleared (its FMU states live on: they belong to the FMU).
///
/// # Safety
/// As for [`guard`]; `c` is not used afterwards.
pub unsafe fn free_instance<Std: Standard>(c: *mut c_void) {
    if is_live::<Std, AnkleSimulation>(c) {
        free_instance_of::<Std, AnkleSimulation>(c)
    } else {
        free_instance_of::<Std, Simulation>(c)
    }
}

unsafe fn free_instance_of<Std: Standard, S: Hosted>(c: *mut c_void) {
    if guard::<Std, S>(c, Std::FREE_INSTANCE, |_| Ok(Status::Ok)) == Std::to_c(Status::Ok) {
        // A freed instance must not look live if the importer passes its handle again.
        *(c as *mut u64) = 0;
        let _ = catch_unwind(AssertUnwindSafe(|| drop(Box::from_raw(c as *mut Std::Instance<S>))));
    }
}

/// Runs an export's work on the instance behind `$c` with the model it was instantiated
/// with: the body is written once and compiled for each hosted model, where `Model` names
/// it; `$name`, where given, is the exported function's name for the engine's messages.
macro_rules! on_instance {
    ($std:ty, $c:expr, $function:expr, |$i:tt, $name:ident| $body:expr) => {{
        let function = $function;
        $crate::engine::guard::on_instance!($std, $c, function, |$i| {
            let $name = $crate::engine::table::CallTable::name(function);
            $body
        })
    }};
    ($std:ty, $c:expr, $function:expr, |$i:tt| $body:expr) => {{
        let c = $c;
        if $crate::engine::guard::is_live::<$std, reflex_sim::ankle::AnkleSimulation>(c) {
            #[allow(dead_code)]
            type Model = reflex_sim::ankle::AnkleSimulation;
            $crate::engine::guard::guard::<$std, Model>(c, $function, |$i| $body)
        } else {
            #[allow(dead_code)]
            type Model = reflex_sim::simulation::Simulation;
            $crate::engine::guard::guard::<$std, Model>(c, $function, |$i| $body)
        }
    }};
}

pub(crate) use on_instance;
