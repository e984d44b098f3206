//! Every exported FMI 3.0 function called, through the exported symbols, in every state a
//! Co-Simulation importer can reach with this FMU: Instantiated, Initialization Mode, Step
//! Mode and Terminated (Event, Configuration, Reconfiguration and Intermediate Update Mode
//! need capabilities the model description declares false).
//!
//! The expected legality is written here from the standard (FMI 3.0, 2.3 "State Machine and
//! Semantics", the "Allowed Function Calls" of each state, and 4.2 "State Machine for
//! Co-Simulation"), independently of `src/fmi3/table.rs`, which this test does not import.
//! A legal call succeeds, or (for a capability declared false) gives fmi3Error naming it; an
//! illegal call gives fmi3Error and logs "illegal call sequence" with the function and the
//! state. Either fmi3Error moves the instance to Terminated (2.3.1: "If any function called
//! in super state FMU State Setable returns fmi3Error, the FMU enters state Terminated").

use reflex_sim::variables::by_name;
use reflex_stance::fmi3::ffi::*;
use reflex_stance::fmi3::*;
use std::ffi::{CStr, CString};
use std::os::raw::{c_int, c_void};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

#[derive(Default)]
struct Log(Mutex<Vec<(c_int, String)>>);

unsafe extern "C" fn record(env: *mut c_void, status: c_int, _category: fmi3String, message: fmi3String) {
    let log = &*(env as *const Log);
    log.0.lock().unwrap().push((status, CStr::from_ptr(message).to_string_lossy().into_owned()));
}

impl Log {
    fn logged(&self, status: c_int, parts: &[&str]) -> bool {
        self.0.lock().unwrap().iter().any(|(s, m)| *s == status && parts.iter().all(|p| m.contains(p)))
    }
    fn clear(&self) {
        self.0.lock().unwrap().clear()
    }
}

fn vr(name: &str) -> u32 {
    by_name(name).unwrap().value_reference()
}

unsafe fn instantiate(name: &str, log: &Log) -> fmi3Instance {
    let (name, token) = (CString::new(name).unwrap(), CString::new(TOKEN).unwrap());
    fmi3InstantiateCoSimulation(name.as_ptr(), token.as_ptr(), null(), false, false, false, true, null(), 0, log as *const Log as *mut c_void, Some(record), None)
}

unsafe fn state_of(c: fmi3Instance) -> State {
    (*(c as *mut reflex_stance::fmi3::instance::Instance)).state
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum St {
    Instantiated,
    InitializationMode,
    StepMode,
    Terminated,
}

const STATES: [St; 4] = [St::Instantiated, St::InitializationMode, St::StepMode, St::Terminated];

/// The standard's name of each state (what the FMU must log).
fn name(s: St) -> &'static str {
    match s {
        St::Instantiated => "Instantiated",
        St::InitializationMode => "Initialization Mode",
        St::StepMode => "Step Mode",
        St::Terminated => "Terminated",
    }
}

#[derive(Clone, Copy, Debug)]
enum Legal {
    Succeeds,
    /// fmi3Error naming a capability this FMU declares false.
    NotProvided(&'static str),
}

const TYPED: [&str; 26] = [
    "fmi3GetFloat32", "fmi3GetFloat64", "fmi3GetInt8", "fmi3GetUInt8", "fmi3GetInt16", "fmi3GetUInt16", "fmi3GetInt32",
    "fmi3GetUInt32", "fmi3GetInt64", "fmi3GetUInt64", "fmi3GetBoolean", "fmi3GetString", "fmi3GetBinary",
    "fmi3SetFloat32", "fmi3SetFloat64", "fmi3SetInt8", "fmi3SetUInt8", "fmi3SetInt16", "fmi3SetUInt16", "fmi3SetInt32",
    "fmi3SetUInt32", "fmi3SetInt64", "fmi3SetUInt64", "fmi3SetBoolean", "fmi3SetString", "fmi3SetBinary",
];

const STATE_FUNCTIONS: [&str; 6] = [
    "fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize", "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
];

const CLOCKS: [&str; 10] = [
    "fmi3GetClock", "fmi3SetClock", "fmi3GetIntervalDecimal", "fmi3GetIntervalFraction", "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction", "fmi3SetIntervalDecimal", "fmi3SetIntervalFraction", "fmi3SetShiftDecimal", "fmi3SetShiftFraction",
];

const OTHER_INTERFACES: [&str; 11] = [
    "fmi3EnterContinuousTimeMode", "fmi3CompletedIntegratorStep", "fmi3SetTime", "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives", "fmi3GetEventIndicators", "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates", "fmi3GetNumberOfEventIndicators", "fmi3GetNumberOfContinuousStates",
    "fmi3ActivateModelPartition",
];

const REST: [&str; 21] = [
    "fmi3GetVersion", "fmi3SetDebugLogging", "fmi3InstantiateModelExchange", "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution", "fmi3FreeInstance", "fmi3EnterInitializationMode", "fmi3ExitInitializationMode",
    "fmi3EnterEventMode", "fmi3Terminate", "fmi3Reset", "fmi3GetNumberOfVariableDependencies", "fmi3GetVariableDependencies",
    "fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative", "fmi3EnterConfigurationMode", "fmi3ExitConfigurationMode",
    "fmi3EvaluateDiscreteStates", "fmi3UpdateDiscreteStates", "fmi3EnterStepMode", "fmi3GetOutputDerivatives",
];

fn all_functions() -> Vec<&'static str> {
    let mut all: Vec<&str> = REST.to_vec();
    all.extend(TYPED);
    all.extend(STATE_FUNCTIONS);
    all.extend(CLOCKS);
    all.extend(OTHER_INTERFACES);
    all.push("fmi3DoStep");
    all
}

/// The standard's table for the four reachable states.
fn expected(f: &str, s: St) -> Option<Legal> {
    use Legal::*;
    use St::*;
    // Without an instance, or common to the whole FMU State Setable super state.
    if matches!(f, "fmi3GetVersion" | "fmi3InstantiateCoSimulation" | "fmi3FreeInstance" | "fmi3SetDebugLogging" | "fmi3Reset")
        || STATE_FUNCTIONS.contains(&f)
    {
        return Some(Succeeds);
    }
    if matches!(f, "fmi3InstantiateModelExchange" | "fmi3InstantiateScheduledExecution") {
        return Some(NotProvided("Co-Simulation only"));
    }
    if f.starts_with("fmi3Get") && TYPED.contains(&f) {
        return Some(Succeeds); // start values in Instantiated, values in every later state
    }
    if f.starts_with("fmi3Set") && TYPED.contains(&f) {
        return (s != Terminated).then_some(Succeeds);
    }
    if OTHER_INTERFACES.contains(&f) {
        return None; // Continuous-Time and Clock Activation Mode are not Co-Simulation states
    }
    let no_clocks = Some(NotProvided("no clocks"));
    match (f, s) {
        ("fmi3EnterInitializationMode", Instantiated) => Some(Succeeds),
        ("fmi3ExitInitializationMode", InitializationMode) => Some(Succeeds),
        ("fmi3EnterConfigurationMode", Instantiated | StepMode) => Some(NotProvided("no structural parameters")),
        ("fmi3GetNumberOfVariableDependencies" | "fmi3GetVariableDependencies", _) => Some(NotProvided("providesPerElementDependencies is false")),
        ("fmi3GetDirectionalDerivative", InitializationMode | StepMode | Terminated) => Some(NotProvided("providesDirectionalDerivatives is false")),
        ("fmi3GetAdjointDerivative", InitializationMode | StepMode | Terminated) => Some(NotProvided("providesAdjointDerivatives is false")),
        ("fmi3GetIntervalDecimal" | "fmi3GetIntervalFraction" | "fmi3GetShiftDecimal" | "fmi3GetShiftFraction", InitializationMode) => no_clocks,
        ("fmi3EnterEventMode", StepMode) => Some(NotProvided("hasEventMode is false")),
        ("fmi3EvaluateDiscreteStates", StepMode) => Some(NotProvided("providesEvaluateDiscreteStates is false")),
        ("fmi3Terminate" | "fmi3DoStep", StepMode) => Some(Succeeds),
        ("fmi3GetOutputDerivatives", StepMode | Terminated) => Some(Succeeds),
        _ => None,
    }
}

/// A fresh instance in state `s`, the FMU state `early` taken right after instantiation,
/// and the instance's time.
unsafe fn reach(s: St, log: &Log) -> (fmi3Instance, fmi3FMUState, f64) {
    let c = instantiate(&format!("matrix {}", name(s)), log);
    assert!(!c.is_null());
    let mut early = null_mut();
    assert_eq!(fmi3GetFMUState(c, &mut early), fmi3Status::fmi3OK);
    let mut time = 0.0;
    if s != St::Instantiated {
        assert_eq!(fmi3EnterInitializationMode(c, true, 1e-6, 0.0, false, 0.0), fmi3Status::fmi3OK);
    }
    if matches!(s, St::StepMode | St::Terminated) {
        assert_eq!(fmi3ExitInitializationMode(c), fmi3Status::fmi3OK);
        let (mut e, mut t, mut r, mut last) = (false, false, false, 0.0);
        assert_eq!(fmi3DoStep(c, 0.0, 0.01, false, &mut e, &mut t, &mut r, &mut last), fmi3Status::fmi3OK);
        time = last;
    }
    if s == St::Terminated {
        assert_eq!(fmi3Terminate(c), fmi3Status::fmi3OK);
    }
    log.clear();
    (c, early, time)
}

unsafe fn call(f: &str, c: fmi3Instance, early: fmi3FMUState, time: f64, blob: &[u8], log: &Log) -> fmi3Status {
    let (kp, m_p, theta) = (vr("kp"), vr("M_p"), vr("theta"));
    let env = log as *const Log as *mut c_void;
    let name = CString::new("second").unwrap();
    let token = CString::new(TOKEN).unwrap();
    let null_if = |i: fmi3Instance| if i.is_null() { fmi3Status::fmi3Error } else { fmi3Status::fmi3OK };
    let mut f64s = [0.0f64; 4];
    let mut u64s = [0u64; 4];
    let mut sizes = [0usize; 4];
    let mut qualifiers = [0 as c_int; 4];
    let mut flags = [false; 6];
    match f {
        "fmi3GetVersion" => {
            assert_eq!(CStr::from_ptr(fmi3GetVersion()).to_str().unwrap(), "3.0");
            fmi3Status::fmi3OK
        }
        "fmi3SetDebugLogging" => {
            let category = CString::new("logStatusError").unwrap();
            fmi3SetDebugLogging(c, true, 1, &category.as_ptr())
        }
        "fmi3InstantiateModelExchange" => null_if(fmi3InstantiateModelExchange(name.as_ptr(), token.as_ptr(), null(), false, false, env, Some(record))),
        "fmi3InstantiateScheduledExecution" => null_if(fmi3InstantiateScheduledExecution(name.as_ptr(), token.as_ptr(), null(), false, false, env, Some(record), null(), null(), null())),
        "fmi3InstantiateCoSimulation" | "fmi3FreeInstance" => {
            let other = Log::default();
            let second = instantiate("second", &other);
            let status = null_if(second);
            fmi3FreeInstance(second);
            status
        }
        "fmi3EnterInitializationMode" => fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0),
        "fmi3ExitInitializationMode" => fmi3ExitInitializationMode(c),
        "fmi3EnterEventMode" => fmi3EnterEventMode(c),
        "fmi3Terminate" => fmi3Terminate(c),
        "fmi3Reset" => fmi3Reset(c),
        "fmi3GetFloat64" => fmi3GetFloat64(c, &kp, 1, f64s.as_mut_ptr(), 1),
        "fmi3SetFloat64" => fmi3SetFloat64(c, &m_p, 1, [0.0].as_ptr(), 1),
        "fmi3GetFloat32" => fmi3GetFloat32(c, null(), 0, null_mut(), 0),
        "fmi3GetInt8" => fmi3GetInt8(c, null(), 0, null_mut(), 0),
        "fmi3GetUInt8" => fmi3GetUInt8(c, null(), 0, null_mut(), 0),
        "fmi3GetInt16" => fmi3GetInt16(c, null(), 0, null_mut(), 0),
        "fmi3GetUInt16" => fmi3GetUInt16(c, null(), 0, null_mut(), 0),
        "fmi3GetInt32" => fmi3GetInt32(c, null(), 0, null_mut(), 0),
        "fmi3GetUInt32" => fmi3GetUInt32(c, null(), 0, null_mut(), 0),
        "fmi3GetInt64" => fmi3GetInt64(c, null(), 0, null_mut(), 0),
        "fmi3GetUInt64" => fmi3GetUInt64(c, null(), 0, null_mut(), 0),
        "fmi3GetBoolean" => fmi3GetBoolean(c, null(), 0, null_mut(), 0),
        "fmi3GetString" => fmi3GetString(c, null(), 0, null_mut(), 0),
        "fmi3GetBinary" => fmi3GetBinary(c, null(), 0, null_mut(), null_mut(), 0),
        "fmi3SetFloat32" => fmi3SetFloat32(c, null(), 0, null(), 0),
        "fmi3SetInt8" => fmi3SetInt8(c, null(), 0, null(), 0),
        "fmi3SetUInt8" => fmi3SetUInt8(c, null(), 0, null(), 0),
        "fmi3SetInt16" => fmi3SetInt16(c, null(), 0, null(), 0),
        "fmi3SetUInt16" => fmi3SetUInt16(c, null(), 0, null(), 0),
        "fmi3SetInt32" => fmi3SetInt32(c, null(), 0, null(), 0),
        "fmi3SetUInt32" => fmi3SetUInt32(c, null(), 0, null(), 0),
        "fmi3SetInt64" => fmi3SetInt64(c, null(), 0, null(), 0),
        "fmi3SetUInt64" => fmi3SetUInt64(c, null(), 0, null(), 0),
        "fmi3SetBoolean" => fmi3SetBoolean(c, null(), 0, null(), 0),
        "fmi3SetString" => fmi3SetString(c, null(), 0, null(), 0),
        "fmi3SetBinary" => fmi3SetBinary(c, null(), 0, null(), null(), 0),
        "fmi3GetClock" => fmi3GetClock(c, &kp, 1, flags.as_mut_ptr()),
        "fmi3SetClock" => fmi3SetClock(c, &kp, 1, flags.as_ptr()),
        "fmi3GetIntervalDecimal" => fmi3GetIntervalDecimal(c, &kp, 1, f64s.as_mut_ptr(), qualifiers.as_mut_ptr()),
        "fmi3GetIntervalFraction" => fmi3GetIntervalFraction(c, &kp, 1, u64s.as_mut_ptr(), u64s.as_mut_ptr(), qualifiers.as_mut_ptr()),
        "fmi3GetShiftDecimal" => fmi3GetShiftDecimal(c, &kp, 1, f64s.as_mut_ptr()),
        "fmi3GetShiftFraction" => fmi3GetShiftFraction(c, &kp, 1, u64s.as_mut_ptr(), u64s.as_mut_ptr()),
        "fmi3SetIntervalDecimal" => fmi3SetIntervalDecimal(c, &kp, 1, f64s.as_ptr()),
        "fmi3SetIntervalFraction" => fmi3SetIntervalFraction(c, &kp, 1, u64s.as_ptr(), u64s.as_ptr()),
        "fmi3SetShiftDecimal" => fmi3SetShiftDecimal(c, &kp, 1, f64s.as_ptr()),
        "fmi3SetShiftFraction" => fmi3SetShiftFraction(c, &kp, 1, u64s.as_ptr(), u64s.as_ptr()),
        "fmi3GetNumberOfVariableDependencies" => fmi3GetNumberOfVariableDependencies(c, theta, sizes.as_mut_ptr()),
        "fmi3GetVariableDependencies" => fmi3GetVariableDependencies(c, theta, sizes.as_mut_ptr(), null_mut(), null_mut(), null_mut(), 0),
        "fmi3GetFMUState" => {
            let mut s = null_mut();
            let status = fmi3GetFMUState(c, &mut s);
            if !s.is_null() {
                assert_eq!(fmi3FreeFMUState(c, &mut s), fmi3Status::fmi3OK);
            }
            status
        }
        "fmi3SetFMUState" => fmi3SetFMUState(c, early),
        "fmi3FreeFMUState" => {
            let mut none: fmi3FMUState = null_mut();
            fmi3FreeFMUState(c, &mut none)
        }
        "fmi3SerializedFMUStateSize" => fmi3SerializedFMUStateSize(c, early, sizes.as_mut_ptr()),
        "fmi3SerializeFMUState" => {
            let mut buffer = vec![0u8; 1 << 20];
            fmi3SerializeFMUState(c, early, buffer.as_mut_ptr(), buffer.len())
        }
        "fmi3DeserializeFMUState" => {
            let mut s = null_mut();
            let status = fmi3DeserializeFMUState(c, blob.as_ptr(), blob.len(), &mut s);
            if !s.is_null() {
                let mut s2 = s;
                let _ = fmi3FreeFMUState(c, &mut s2);
            }
            status
        }
        "fmi3GetDirectionalDerivative" => fmi3GetDirectionalDerivative(c, &theta, 1, &m_p, 1, [1.0].as_ptr(), 1, f64s.as_mut_ptr(), 1),
        "fmi3GetAdjointDerivative" => fmi3GetAdjointDerivative(c, &theta, 1, &m_p, 1, [1.0].as_ptr(), 1, f64s.as_mut_ptr(), 1),
        "fmi3EnterConfigurationMode" => fmi3EnterConfigurationMode(c),
        "fmi3ExitConfigurationMode" => fmi3ExitConfigurationMode(c),
        "fmi3EvaluateDiscreteStates" => fmi3EvaluateDiscreteStates(c),
        "fmi3UpdateDiscreteStates" => {
            let [a, b, d, e, g, _] = &mut flags;
            fmi3UpdateDiscreteStates(c, a, b, d, e, g, f64s.as_mut_ptr())
        }
        "fmi3EnterStepMode" => fmi3EnterStepMode(c),
        "fmi3GetOutputDerivatives" => fmi3GetOutputDerivatives(c, &theta, 1, &1, f64s.as_mut_ptr(), 1),
        "fmi3DoStep" => {
            let [a, b, d, _, _, _] = &mut flags;
            fmi3DoStep(c, time, 0.01, false, a, b, d, f64s.as_mut_ptr())
        }
        "fmi3EnterContinuousTimeMode" => fmi3EnterContinuousTimeMode(c),
        "fmi3CompletedIntegratorStep" => {
            let [a, b, _, _, _, _] = &mut flags;
            fmi3CompletedIntegratorStep(c, false, a, b)
        }
        "fmi3SetTime" => fmi3SetTime(c, 0.0),
        "fmi3SetContinuousStates" => fmi3SetContinuousStates(c, f64s.as_ptr(), 0),
        "fmi3GetContinuousStateDerivatives" => fmi3GetContinuousStateDerivatives(c, f64s.as_mut_ptr(), 0),
        "fmi3GetEventIndicators" => fmi3GetEventIndicators(c, f64s.as_mut_ptr(), 0),
        "fmi3GetContinuousStates" => fmi3GetContinuousStates(c, f64s.as_mut_ptr(), 0),
        "fmi3GetNominalsOfContinuousStates" => fmi3GetNominalsOfContinuousStates(c, f64s.as_mut_ptr(), 0),
        "fmi3GetNumberOfEventIndicators" => fmi3GetNumberOfEventIndicators(c, sizes.as_mut_ptr()),
        "fmi3GetNumberOfContinuousStates" => fmi3GetNumberOfContinuousStates(c, sizes.as_mut_ptr()),
        "fmi3ActivateModelPartition" => fmi3ActivateModelPartition(c, kp, 0.0),
        other => panic!("unknown function {other}"),
    }
}

#[test]
fn every_function_in_every_reachable_state_follows_the_standard() {
    let functions = all_functions();
    assert_eq!(functions.len(), reflex_stance::fmi3::Function::ALL.len(), "a function exported but not in this test, or the reverse");
    let blob = unsafe {
        let log = Log::default();
        let c = instantiate("blob source", &log);
        let mut s = null_mut();
        fmi3GetFMUState(c, &mut s);
        let mut size = 0;
        fmi3SerializedFMUStateSize(c, s, &mut size);
        let mut bytes = vec![0u8; size];
        assert_eq!(fmi3SerializeFMUState(c, s, bytes.as_mut_ptr(), size), fmi3Status::fmi3OK);
        fmi3FreeFMUState(c, &mut s);
        fmi3FreeInstance(c);
        bytes
    };
    let (mut cells, mut legal, mut failures) = (0, 0, Vec::new());
    for s in STATES {
        for &f in &functions {
            cells += 1;
            let log = Log::default();
            unsafe {
                let (c, mut early, time) = reach(s, &log);
                let status = call(f, c, early, time, &blob, &log);
                let cell = format!("{f} in {}", name(s));
                let entries = log.0.lock().unwrap().clone();
                match expected(f, s) {
                    Some(outcome) => {
                        legal += 1;
                        let ok = match outcome {
                            Legal::Succeeds => status <= fmi3Status::fmi3Warning,
                            Legal::NotProvided(what) => status == fmi3Status::fmi3Error && log.logged(3, &[f, what]),
                        };
                        if !ok || entries.iter().any(|(_, m)| m.contains("illegal call")) {
                            failures.push(format!("{cell}: legal ({outcome:?}) but {status:?}, log {entries:?}"));
                        }
                    }
                    None => {
                        let needle = format!("{f}: illegal call sequence in state {}", name(s));
                        if status != fmi3Status::fmi3Error || !log.logged(3, &[&needle]) {
                            failures.push(format!("{cell}: illegal but {status:?}, log {entries:?}"));
                        } else if state_of(c) != State::Terminated {
                            failures.push(format!("{cell}: fmi3Error left the instance in {}", state_of(c)));
                        }
                    }
                }
                // Every cell ends as an importer would: the instance freed (legal in any state).
                let _ = fmi3FreeFMUState(c, &mut early);
                fmi3FreeInstance(c);
            }
        }
    }
    assert!(failures.is_empty(), "{} of {cells} cells wrong:\n{}", failures.len(), failures.join("\n"));
    eprintln!("FMI 3 call matrix: {cells} cells ({legal} legal), all as the standard says");
}

#[test]
fn a_null_instance_is_refused_and_free_ignores_it() {
    unsafe {
        fmi3FreeInstance(null_mut());
        let mut f = 0.0;
        assert_eq!(fmi3GetFloat64(null_mut(), &0, 1, &mut f, 1), fmi3Status::fmi3Error);
        let (mut a, mut b, mut d) = (false, false, false);
        assert_eq!(fmi3DoStep(null_mut(), 0.0, 0.1, false, &mut a, &mut b, &mut d, &mut f), fmi3Status::fmi3Error);
        // An FMI 2 component is not an FMI 3 instance: refused by the tag, not misread.
        let log = reflex_stance::fmi2::host::RecordingLog::default();
        let functions = log.callbacks();
        let guid = CString::new(reflex_stance::fmi2::GUID).unwrap();
        let c2 = reflex_stance::fmi2::fmi2Instantiate(c"x".as_ptr(), reflex_stance::fmi2::ffi::fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, 0, 0);
        assert_eq!(fmi3GetFloat64(c2, &0, 1, &mut f, 1), fmi3Status::fmi3Error);
        reflex_stance::fmi2::fmi2FreeInstance(c2);
        // Nor is an FMI 2 ankle component; and an FMI 3 ankle instance is no FMI 2 component.
        let guid = CString::new(reflex_stance::fmi2::ANKLE_GUID).unwrap();
        let c2 = reflex_stance::fmi2::fmi2Instantiate(c"x".as_ptr(), reflex_stance::fmi2::ffi::fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, 0, 0);
        assert!(!c2.is_null());
        assert_eq!(fmi3GetFloat64(c2, &0, 1, &mut f, 1), fmi3Status::fmi3Error);
        assert_eq!(fmi3DoStep(c2, 0.0, 0.1, false, &mut a, &mut b, &mut d, &mut f), fmi3Status::fmi3Error);
        reflex_stance::fmi2::fmi2FreeInstance(c2);
        let token = CString::new(ANKLE_TOKEN).unwrap();
        let c3 = fmi3InstantiateCoSimulation(c"x".as_ptr(), token.as_ptr(), null(), false, false, false, false, null(), 0, null_mut(), None, None);
        assert!(!c3.is_null());
        let mut r = 0.0;
        assert_eq!(reflex_stance::fmi2::fmi2GetReal(c3, &0, 1, &mut r), reflex_stance::fmi2::ffi::fmi2Status::fmi2Error);
        assert_eq!(fmi3GetFloat64(c3, &0, 1, &mut f, 1), fmi3Status::fmi3OK, "the ankle's value reference 0 is a parameter");
        fmi3FreeInstance(c3);
    }
}
