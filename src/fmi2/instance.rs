//! An FMI 2 instance (what `fmi2Component` points to): the engine with its tag, and how FMI
//! 2.0 differs around it ([`Fmi2`], the guard's [`Standard`]): its status type, its call
//! table, that a discarded step leads to stepFailed and a failed computation to error,
//! its logger callback, and the status queries.

use super::ffi::{fmi2Boolean, fmi2CallbackLogger, fmi2False, fmi2Status, fmi2StatusKind, fmi2True};
use super::table::{Function, State};
use crate::engine::guard::Standard;
use crate::engine::instance::{Engine, InstanceData, Vocabulary};
use crate::engine::logger::Logger;
use crate::engine::model::{Hosted, Identity};
use crate::engine::{FmiError, Status};
use reflex_sim::simulation::Simulation;
use std::ffi::{CStr, CString};
use std::os::raw::c_void;

/// `repr(C)`: the tag ([`Identity::instance_tag`]) comes first, where the exports read it
/// to tell the models apart.
#[repr(C)]
pub struct Instance<S: Hosted = Simulation> {
    pub(crate) tag: u64,
    pub engine: Engine<S>,
}

/// The FMI 2.0 names of what the engine's messages refer to.
pub const VOCABULARY: Vocabulary = Vocabulary {
    setup_experiment: "fmi2SetupExperiment",
    exit_initialization_mode: "fmi2ExitInitializationMode",
    terminated: "fmi2GetBooleanStatus(fmi2Terminated) is true",
};

impl<S: Hosted> Instance<S> {
    pub fn new(engine: Engine<S>) -> Instance<S> {
        Instance { tag: S::FMI2.instance_tag, engine }
    }

    /// fmi2SetFMUstate's work: the engine's data back.
    fn restore(&mut self, data: &InstanceData<S>) -> Result<Status, FmiError> {
        self.engine.restore_data(data);
        let data = &self.engine.data;
        self.engine.logger.event(|| format!("fmi2SetFMUstate: restored to t = {} s in state {}", data.time, data.state));
        Ok(Status::Ok)
    }

    /// fmi2GetRealStatus: only fmi2LastSuccessfulTime is answered.
    pub fn real_status(&self, kind: fmi2StatusKind, value: &mut f64) -> Result<Status, FmiError> {
        if kind != fmi2StatusKind::fmi2LastSuccessfulTime {
            return Err(status_not_available(Function::GetRealStatus, kind));
        }
        *value = self.engine.data.last_successful_time;
        Ok(Status::Ok)
    }

    /// fmi2GetBooleanStatus: only fmi2Terminated (true once the body fell) is answered.
    pub fn boolean_status(&self, kind: fmi2StatusKind, value: &mut fmi2Boolean) -> Result<Status, FmiError> {
        if kind != fmi2StatusKind::fmi2Terminated {
            return Err(status_not_available(Function::GetBooleanStatus, kind));
        }
        *value = if self.engine.data.terminated { fmi2True } else { fmi2False };
        Ok(Status::Ok)
    }
}

/// fmi2Discard for a status the FMU does not provide (as the Reference FMUs answer).
pub fn status_not_available(function: Function, kind: fmi2StatusKind) -> FmiError {
    let name = match kind {
        fmi2StatusKind::fmi2DoStepStatus => "fmi2DoStepStatus",
        fmi2StatusKind::fmi2PendingStatus => "fmi2PendingStatus",
        fmi2StatusKind::fmi2LastSuccessfulTime => "fmi2LastSuccessfulTime",
        fmi2StatusKind::fmi2Terminated => "fmi2Terminated",
        _ => "an unknown status kind",
    };
    let why = match kind {
        fmi2StatusKind::fmi2DoStepStatus | fmi2StatusKind::fmi2PendingStatus => {
            "it is only defined after fmi2DoStep returned fmi2Pending, which this FMU never does"
        }
        fmi2StatusKind::fmi2LastSuccessfulTime => "ask fmi2GetRealStatus",
        fmi2StatusKind::fmi2Terminated => "ask fmi2GetBooleanStatus",
        _ => "the standard defines kinds 0 to 3",
    };
    FmiError::StatusNotAvailable(format!("{name} (kind {}) is not provided by {}: {why}", kind.0, function.name()))
}

/// FMI 2.0 around the engine.
pub enum Fmi2 {}

impl Standard for Fmi2 {
    type Status = fmi2Status;
    type Function = Function;
    type Instance<S: Hosted> = Instance<S>;
    type Saved<S: Hosted> = InstanceData<S>;
    const UNUSABLE: fmi2Status = fmi2Status::fmi2Error;
    const FREE_INSTANCE: Function = Function::FreeInstance;
    const STATE_ARGUMENT: &'static str = "FMUstate";
    const SERIALIZED_SIZE: &'static str = "fmi2SerializedFMUstateSize";

    #[inline(always)]
    fn to_c(status: Status) -> fmi2Status {
        match status {
            Status::Ok => fmi2Status::fmi2OK,
            Status::Warning => fmi2Status::fmi2Warning,
            Status::Discard => fmi2Status::fmi2Discard,
            Status::Error => fmi2Status::fmi2Error,
            Status::Fatal => fmi2Status::fmi2Fatal,
        }
    }

    #[inline(always)]
    fn identity<S: Hosted>() -> Identity {
        S::FMI2
    }

    #[inline(always)]
    fn state<S: Hosted>(instance: &Instance<S>) -> State {
        instance.engine.data.state
    }

    fn engine<S: Hosted>(instance: &Instance<S>) -> &Engine<S> {
        &instance.engine
    }

    /// fmi2Discard from fmi2DoStep (the body fell, the integrator gave up) leads to
    /// stepFailed: the instance is consistent at the last successful time. A failed
    /// computation leads to error, which fmi2SetFMUstate, fmi2Reset or fmi2FreeInstance
    /// leave. A refused call leaves the state as it was: FMI 2.0 only says that after
    /// fmi2Error "the simulation cannot be continued", not what a refused argument does.
    fn fail<S: Hosted>(instance: &mut Instance<S>, error: &FmiError) -> Status {
        if error.is_discarded_step() {
            instance.engine.data.state = State::StepFailed;
        } else if error.is_failed_computation() {
            instance.engine.data.state = State::Error;
        }
        error.status()
    }

    fn save<S: Hosted>(instance: &Instance<S>) -> InstanceData<S> {
        instance.engine.snapshot_data()
    }

    fn restore<S: Hosted>(instance: &mut Instance<S>, saved: &InstanceData<S>) -> Result<Status, FmiError> {
        instance.restore(saved)
    }

    fn check_saved<S: Hosted>(saved: &InstanceData<S>) -> Result<(), String> {
        saved.check_consistent()
    }
}

/// Makes `text` safe as a printf format: `%` doubled, NUL (which would cut the message)
/// shown as `\0`.
pub fn escape_for_printf(text: &str) -> CString {
    let escaped = text.replace('%', "%%").replace('\0', "\\0");
    CString::new(escaped).expect("NUL bytes were replaced")
}

/// A logger through FMI 2's `fmi2CallbackLogger`, which is `printf`-like, the message
/// being the format string. The text is passed as the format with every `%` doubled and
/// no variadic arguments, so that importers that run it through `vsnprintf` (C masters)
/// and those that print it as it is after their own formatting (fmpy) show the same text.
pub fn logger(callback: fmi2CallbackLogger, environment: *mut c_void, instance_name: &str, logging_on: bool) -> Logger {
    let callback = callback.map_or(std::ptr::null(), |f| f as *const ());
    Logger::new(callback, send, environment, escape_for_printf(instance_name), logging_on)
}

type Callback = unsafe extern "C" fn(*mut c_void, *const std::os::raw::c_char, fmi2Status, *const std::os::raw::c_char, *const std::os::raw::c_char, ...);

unsafe fn send(callback: *const (), environment: *mut c_void, instance_name: &CStr, status: Status, category: &CStr, message: &str) {
    // SAFETY: `callback` is the importer's fmi2CallbackLogger, cast by `logger`.
    let callback = std::mem::transmute::<*const (), Callback>(callback);
    let text = escape_for_printf(message);
    // SAFETY: all strings are NUL-terminated and outlive the call; no variadic arguments are
    // passed, matching the format string whose `%` are all escaped.
    callback(environment, instance_name.as_ptr(), Fmi2::to_c(status), category.as_ptr(), text.as_ptr());
}

#[cfg(test)]
mod tests {
    use super::super::ffi::fmi2Type;
    use super::super::host::RecordingLog;
    use super::super::instantiate::instantiate_guarded;
    use super::*;
    use crate::engine::guard::{free_instance, guard};

    /// An instance made through fmi2Instantiate, with a recording logger.
    fn instance(log: &RecordingLog) -> *mut c_void {
        let functions = log.callbacks();
        let guid = CString::new(crate::engine::model::GUID).unwrap();
        let c = unsafe { instantiate_guarded(c"unit".as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), std::ptr::null(), &functions, 0, 0) };
        assert!(!c.is_null());
        c
    }

    #[test]
    fn a_panic_in_the_work_is_caught_logged_and_an_error() {
        let log = RecordingLog::default();
        let c = instance(&log);
        let status = unsafe { guard::<Fmi2, Simulation>(c, Function::SetReal, |_| panic!("boom {}", 42)) };
        assert_eq!(status, fmi2Status::fmi2Error);
        let entries: Vec<_> = log.entries().into_iter().map(|e| (e.status, e.message)).collect();
        assert_eq!(entries, vec![(fmi2Status::fmi2Error, "fmi2SetReal: internal error (a panic, caught): boom 42".to_string())]);
        let state = unsafe { (*(c as *mut Instance)).engine.data.state };
        assert_eq!(state, State::Error, "after a panic the instance may be half-updated: error state");
        unsafe { free_instance::<Fmi2>(c) };
    }

    #[test]
    fn status_only_rises_and_refusals_keep_the_state() {
        assert_eq!(Status::Ok.rise(Status::Warning), Status::Warning);
        assert_eq!(Status::Error.rise(Status::Warning), Status::Error);
        let log = RecordingLog::default();
        let c = instance(&log);
        let status = unsafe { guard::<Fmi2, Simulation>(c, Function::SetReal, |_| Err(FmiError::UnknownValueReference { vr: 9 })) };
        assert_eq!(status, fmi2Status::fmi2Error);
        assert_eq!(unsafe { (*(c as *mut Instance)).engine.data.state }, State::Instantiated);
        unsafe { free_instance::<Fmi2>(c) };
    }

    #[test]
    fn a_freed_or_foreign_handle_is_refused_unread() {
        let log = RecordingLog::default();
        let c = instance(&log);
        unsafe { free_instance::<Fmi2>(c) };
        let mut not_an_instance = [0u64; 4];
        let foreign = not_an_instance.as_mut_ptr() as *mut c_void;
        let status = unsafe { guard::<Fmi2, Simulation>(foreign, Function::Reset, |_| Ok(Status::Ok)) };
        assert_eq!(status, fmi2Status::fmi2Error);
        assert_eq!(unsafe { guard::<Fmi2, Simulation>(std::ptr::null_mut(), Function::Reset, |_| Ok(Status::Ok)) }, fmi2Status::fmi2Error);
    }
}
