//! Shared by the FMI tests (`fmi_calls`, `fmi_call_matrix`, `fmi_state_blob`,
//! `fmi_numerical_faults`, `fuzz_regressions`): an instance made through the exported
//! `fmi2Instantiate` with a logger that records what the FMU says
//! (`reflex_stance::fmi2::host`).

#![allow(dead_code)]

pub mod spec;

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use reflex_stance::fmi2::GUID;
use reflex_sim::variables::by_name;
use std::ffi::CString;
use std::ptr::{null, null_mut};

pub use reflex_stance::fmi2::host::{LogEntry as Entry, RecordingLog as Log};

pub fn vr(name: &str) -> u32 {
    by_name(name).unwrap_or_else(|| panic!("no variable {name}")).value_reference()
}

/// One instance with its log (boxed: its address is the logger's environment). Freed on
/// drop unless [`Fmu::free`] was called.
pub struct Fmu {
    pub c: fmi2Component,
    pub log: Box<Log>,
    freed: bool,
    /// An instance of the ankle actuator (ReflexAnkle.fmu) rather than of the stance model:
    /// its variables are looked up in the actuator's table.
    pub ankle: bool,
}

/// The value reference of the ankle actuator's variable `name`.
pub fn ankle_vr(name: &str) -> u32 {
    reflex_sim::ankle::VARIABLES.iter().position(|v| v.name == name).unwrap_or_else(|| panic!("no ankle variable {name}")) as u32
}

impl Drop for Fmu {
    fn drop(&mut self) {
        if !self.freed {
            unsafe { fmi2FreeInstance(self.c) };
        }
    }
}

impl Fmu {
    pub fn new(name: &str) -> Fmu {
        Fmu::with_logging(name, false)
    }

    /// With `loggingOn` as given (event messages only when it is true).
    pub fn with_logging(name: &str, logging_on: bool) -> Fmu {
        Fmu::of_model(name, logging_on, false)
    }

    /// An instance of ReflexAnkle.fmu (the same library, the ankle's GUID).
    pub fn ankle(name: &str) -> Fmu {
        Fmu::of_model(name, false, true)
    }

    fn of_model(name: &str, logging_on: bool, ankle: bool) -> Fmu {
        let log = Box::new(Log::default());
        let functions = log.callbacks();
        let guid = if ankle { reflex_stance::fmi2::ANKLE_GUID } else { GUID };
        let (name, guid) = (CString::new(name).unwrap(), CString::new(guid).unwrap());
        let c = unsafe {
            fmi2Instantiate(name.as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, fmi2False, logging_on as fmi2Boolean)
        };
        assert!(!c.is_null(), "fmi2Instantiate failed: {:?}", log.entries());
        Fmu { c, log, freed: false, ankle }
    }

    /// fmi2FreeInstance now (it must log nothing).
    pub fn free(mut self) {
        self.clear_log();
        unsafe { fmi2FreeInstance(self.c) };
        self.freed = true;
        assert!(self.entries().is_empty(), "fmi2FreeInstance logged {:?}", self.entries());
    }

    pub fn entries(&self) -> Vec<Entry> {
        self.log.entries()
    }

    pub fn clear_log(&self) {
        self.log.clear();
    }

    /// The state name the instance is in, read from the instance itself (to prove that a
    /// test reached the state it means to test, not to decide what is legal).
    pub fn state_name(&self) -> &'static str {
        if self.ankle {
            return unsafe { (*(self.c as *const reflex_stance::fmi2::instance::Instance<reflex_sim::ankle::AnkleSimulation>)).engine.data.state.name() };
        }
        unsafe { (*(self.c as *const reflex_stance::fmi2::instance::Instance)).engine.data.state.name() }
    }

    /// The value reference of `name` in this instance's model.
    pub fn vr_of(&self, name: &str) -> u32 {
        if self.ankle { ankle_vr(name) } else { vr(name) }
    }

    pub fn set(&self, name: &str, value: f64) -> fmi2Status {
        unsafe { fmi2SetReal(self.c, &self.vr_of(name), 1, &value) }
    }

    pub fn try_get(&self, name: &str) -> (fmi2Status, f64) {
        let mut value = f64::NAN;
        let status = unsafe { fmi2GetReal(self.c, &self.vr_of(name), 1, &mut value) };
        (status, value)
    }

    pub fn get(&self, name: &str) -> f64 {
        let (status, value) = self.try_get(name);
        assert_eq!(status, fmi2Status::fmi2OK, "fmi2GetReal({name}): {:?}", self.entries().last());
        value
    }

    pub fn setup(&self, tolerance: f64, stop_time: Option<f64>) -> fmi2Status {
        let (defined, stop) = stop_time.map_or((fmi2False, 0.0), |t| (fmi2True, t));
        unsafe { fmi2SetupExperiment(self.c, fmi2True, tolerance, 0.0, defined, stop) }
    }

    pub fn enter(&self) -> fmi2Status {
        unsafe { fmi2EnterInitializationMode(self.c) }
    }

    pub fn exit(&self) -> fmi2Status {
        unsafe { fmi2ExitInitializationMode(self.c) }
    }

    /// Setup (tolerance 1e-6, no stop time), enter and exit initialization, all required
    /// to succeed.
    pub fn initialize(&self) {
        self.initialize_until(None);
    }

    /// [`Fmu::initialize`] with a stop time.
    pub fn initialize_until(&self, stop_time: Option<f64>) {
        assert_eq!(self.setup(1e-6, stop_time), fmi2Status::fmi2OK);
        assert_eq!(self.enter(), fmi2Status::fmi2OK);
        assert_eq!(self.exit(), fmi2Status::fmi2OK, "fmi2ExitInitializationMode: {:?}", self.entries());
    }

    /// The last message logged, which must exist.
    pub fn last_message(&self) -> String {
        self.entries().last().map(|e| e.message.clone()).expect("a message was logged")
    }

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, fmi2False) }
    }

    pub fn last_successful_time(&self) -> f64 {
        let mut time = f64::NAN;
        let status = unsafe { fmi2GetRealStatus(self.c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut time) };
        assert_eq!(status, fmi2Status::fmi2OK);
        time
    }

    pub fn get_state(&self) -> fmi2FMUstate {
        let mut state: fmi2FMUstate = null_mut();
        assert_eq!(unsafe { fmi2GetFMUstate(self.c, &mut state) }, fmi2Status::fmi2OK, "{:?}", self.entries());
        assert!(!state.is_null());
        state
    }

    pub fn set_state(&self, state: fmi2FMUstate) -> fmi2Status {
        unsafe { fmi2SetFMUstate(self.c, state) }
    }

    pub fn free_state(&self, mut state: fmi2FMUstate) {
        assert_eq!(unsafe { fmi2FreeFMUstate(self.c, &mut state) }, fmi2Status::fmi2OK);
        assert!(state.is_null());
    }

    pub fn serialize(&self, state: fmi2FMUstate) -> Vec<u8> {
        let mut size = 0usize;
        assert_eq!(unsafe { fmi2SerializedFMUstateSize(self.c, state, &mut size) }, fmi2Status::fmi2OK);
        let mut bytes = vec![0u8; size];
        let status = unsafe { fmi2SerializeFMUstate(self.c, state, bytes.as_mut_ptr() as *mut fmi2Byte, size) };
        assert_eq!(status, fmi2Status::fmi2OK);
        bytes
    }

    /// The current state as bytes (get, serialize, free).
    pub fn snapshot_bytes(&self) -> Vec<u8> {
        let state = self.get_state();
        let bytes = self.serialize(state);
        self.free_state(state);
        bytes
    }

    pub fn deserialize(&self, bytes: &[u8], slot: &mut fmi2FMUstate) -> fmi2Status {
        let ptr = if bytes.is_empty() { null() } else { bytes.as_ptr() as *const fmi2Byte };
        unsafe { fmi2DeSerializeFMUstate(self.c, ptr, bytes.len(), slot) }
    }

    /// Whether a message of `status` containing every needle was logged.
    pub fn logged(&self, status: fmi2Status, needles: &[&str]) -> bool {
        self.entries().iter().any(|e| e.status == status && needles.iter().all(|n| e.message.contains(n)))
    }

    pub fn assert_logged(&self, status: fmi2Status, needles: &[&str]) {
        assert!(self.logged(status, needles), "expected a {status:?} message with {needles:?}, got {:#?}", self.entries());
    }
}

/// The six statuses of the standard (fmi2Status is a Rust enum here, so any value that
/// arrives is one of them by construction; this also rules out fmi2Pending, which a
/// synchronous FMU must never return).
pub fn is_synchronous_status(status: fmi2Status) -> bool {
    matches!(
        status,
        fmi2Status::fmi2OK | fmi2Status::fmi2Warning | fmi2Status::fmi2Discard | fmi2Status::fmi2Error | fmi2Status::fmi2Fatal
    )
}
