//! Every one of the 34 FMI 2.0 Co-Simulation functions called, through the exported
//! symbols, in every instance state an importer can reach: instantiated,
//! initializationMode, stepComplete, stepFailed, terminated and error (34 x 6 = 204 cells).
//!
//! The expected legality is written here from the standard (FMI 2.0.4, section 4.2.4,
//! "State Machine of Calling Sequence from Master to Slave", the table of which functions
//! may be called in which state), independently of `src/fmi2/table.rs`, which this test does
//! not import: two readings of the standard that must agree.
//!
//! A legal call succeeds (fmi2OK / fmi2Warning), or gives the documented fmi2Discard (the
//! status kinds that exist only for asynchronous steps), or, for fmi2GetDirectionalDerivative
//! (a capability the model description declares false), a logged fmi2Error that names the
//! missing capability, not the call sequence; output derivatives in the error state left by
//! a failed initialization are a logged fmi2Error saying there is no simulation. An illegal call returns fmi2Error, logs "illegal call sequence" with the
//! function name and the state, and leaves the instance in its state; the instance is
//! freed afterwards in every cell, without a message.

mod robust_common;

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use reflex_stance::fmi2::GUID;
use robust_common::spec::*;
use robust_common::*;
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

/// A fresh instance brought into `state` by the calls an importer would make; the FMU
/// state `early` was taken right after fmi2Instantiate (for the FMU-state functions).
/// Returns the instance, `early`, and the time of the instance.
fn reach(state: St, ankle: bool) -> (Fmu, fmi2FMUstate, f64) {
    let name = format!("matrix {}", state.name());
    let fmu = if ankle { Fmu::ankle(&name) } else { Fmu::new(&name) };
    let early = fmu.get_state();
    let mut time = 0.0;
    match state {
        St::Instantiated => {}
        St::InitializationMode => {
            assert_eq!(fmu.setup(1e-6, None), fmi2Status::fmi2OK);
            assert_eq!(unsafe { fmi2EnterInitializationMode(fmu.c) }, fmi2Status::fmi2OK);
        }
        St::StepComplete | St::Terminated => {
            fmu.initialize();
            assert_eq!(fmu.step(0.0, 0.01), fmi2Status::fmi2OK);
            time = 0.01;
            if state == St::Terminated {
                assert_eq!(unsafe { fmi2Terminate(fmu.c) }, fmi2Status::fmi2OK);
            }
        }
        St::StepFailed => {
            assert!(!ankle, "the ankle actuator has no fall: stepFailed is not reachable");
            // No reflex gains, little tone, leaning 0.45 rad: the body falls within a second.
            for (name, value) in [("kp", 0.0), ("kv", 0.0), ("u", 0.01), ("theta_0", 0.45)] {
                assert_eq!(fmu.set(name, value), fmi2Status::fmi2OK, "{name}");
            }
            fmu.initialize();
            let h = 0.01;
            let mut n = 0;
            loop {
                let status = fmu.step(n as f64 * h, h);
                if status == fmi2Status::fmi2Discard {
                    break;
                }
                assert_eq!(status, fmi2Status::fmi2OK);
                n += 1;
                assert!(n < 500, "kp = 0 did not fall in 5 s");
            }
            time = fmu.last_successful_time();
        }
        St::Error => {
            // l_m0 below the tendon length l_t: accepted as pending (a later call could
            // fix l_t), refused by fmi2ExitInitializationMode, which is an error.
            assert_eq!(fmu.set("l_m0", 0.01), fmi2Status::fmi2OK);
            assert_eq!(fmu.setup(1e-6, None), fmi2Status::fmi2OK);
            assert_eq!(unsafe { fmi2EnterInitializationMode(fmu.c) }, fmi2Status::fmi2OK);
            assert_eq!(unsafe { fmi2ExitInitializationMode(fmu.c) }, fmi2Status::fmi2Error);
        }
    }
    assert_eq!(fmu.state_name(), state.name(), "the test did not reach the state it means to test");
    fmu.clear_log();
    (fmu, early, time)
}

/// A serialized FMU state of this FMU, to hand to fmi2DeSerializeFMUstate.
fn some_blob(ankle: bool) -> Vec<u8> {
    let fmu = if ankle { Fmu::ankle("blob source") } else { Fmu::new("blob source") };
    fmu.snapshot_bytes()
}

/// Calls `function` on the instance with valid arguments; returns the status. FMU states
/// made by the call are freed.
fn call(function: &str, fmu: &Fmu, early: fmi2FMUstate, time: f64, blob: &[u8]) -> fmi2Status {
    let c = fmu.c;
    let kp = fmu.vr_of("kp");
    // An input to set, a continuous input to give a derivative: the stance model's M_p and
    // M_ext, the ankle actuator's theta.
    let m_p = fmu.vr_of(if fmu.ankle { "theta" } else { "M_p" });
    let continuous_input = fmu.vr_of(if fmu.ankle { "theta" } else { "M_ext" });
    unsafe {
        match function {
            "fmi2GetTypesPlatform" => {
                assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(), "default");
                fmi2Status::fmi2OK
            }
            "fmi2GetVersion" => {
                assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
                fmi2Status::fmi2OK
            }
            "fmi2SetDebugLogging" => {
                let category = CString::new("logStatusError").unwrap();
                fmi2SetDebugLogging(c, fmi2True, 1, &category.as_ptr())
            }
            "fmi2Instantiate" => {
                // A second instance beside the first: legal in any state of the first.
                let log = Log::default();
                let functions = log.callbacks();
                let guid = if fmu.ankle { ANKLE_GUID } else { GUID };
                let (name, guid) = (CString::new("second").unwrap(), CString::new(guid).unwrap());
                let other = fmi2Instantiate(name.as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, 0, 0);
                let status = if other.is_null() { fmi2Status::fmi2Error } else { fmi2Status::fmi2OK };
                fmi2FreeInstance(other);
                status
            }
            "fmi2FreeInstance" => {
                // Checked by the caller (freeing must log nothing); here a second
                // instance is freed in this state of the first.
                fmi2Status::fmi2OK
            }
            "fmi2SetupExperiment" => fmi2SetupExperiment(c, fmi2True, 1e-6, 0.0, fmi2True, 10.0),
            "fmi2EnterInitializationMode" => fmi2EnterInitializationMode(c),
            "fmi2ExitInitializationMode" => fmi2ExitInitializationMode(c),
            "fmi2Terminate" => fmi2Terminate(c),
            "fmi2Reset" => fmi2Reset(c),
            "fmi2GetReal" => {
                let mut value = f64::NAN;
                let status = fmi2GetReal(c, &kp, 1, &mut value);
                if status == fmi2Status::fmi2OK {
                    assert!(value.is_finite());
                }
                status
            }
            // There are no integer, boolean or string variables: the valid call asks for none.
            "fmi2GetInteger" => fmi2GetInteger(c, null(), 0, null_mut()),
            "fmi2GetBoolean" => fmi2GetBoolean(c, null(), 0, null_mut()),
            "fmi2GetString" => fmi2GetString(c, null(), 0, null_mut()),
            "fmi2SetReal" => fmi2SetReal(c, &m_p, 1, &0.0),
            "fmi2SetInteger" => fmi2SetInteger(c, null(), 0, null()),
            "fmi2SetBoolean" => fmi2SetBoolean(c, null(), 0, null()),
            "fmi2SetString" => fmi2SetString(c, null(), 0, null()),
            "fmi2GetFMUstate" => {
                let mut state: fmi2FMUstate = null_mut();
                let status = fmi2GetFMUstate(c, &mut state);
                if !state.is_null() {
                    fmi2FreeFMUstate(c, &mut state);
                }
                status
            }
            "fmi2SetFMUstate" => fmi2SetFMUstate(c, early),
            "fmi2FreeFMUstate" => {
                let source = if fmu.ankle { Fmu::ankle("state source") } else { Fmu::new("state source") };
                let mut state = source.get_state();
                // A state from another instance of the same FMU is fine to free here:
                // states belong to the FMU, not to one instance.
                fmi2FreeFMUstate(c, &mut state)
            }
            "fmi2SerializedFMUstateSize" => {
                let mut size = 0usize;
                let status = fmi2SerializedFMUstateSize(c, early, &mut size);
                if status == fmi2Status::fmi2OK {
                    assert!(size > 0);
                }
                status
            }
            "fmi2SerializeFMUstate" => {
                let mut size = 0usize;
                assert_eq!(fmi2SerializedFMUstateSize(c, early, &mut size), fmi2Status::fmi2OK);
                let mut bytes = vec![0u8; size];
                fmi2SerializeFMUstate(c, early, bytes.as_mut_ptr() as *mut fmi2Byte, size)
            }
            "fmi2DeSerializeFMUstate" => {
                let mut state: fmi2FMUstate = null_mut();
                let status = fmi2DeSerializeFMUstate(c, blob.as_ptr() as *const fmi2Byte, blob.len(), &mut state);
                if !state.is_null() {
                    fmi2FreeFMUstate(c, &mut state);
                }
                status
            }
            "fmi2GetDirectionalDerivative" => {
                let (theta, seed) = (fmu.vr_of(if fmu.ankle { "M_mus" } else { "theta" }), 1.0);
                let mut out = f64::NAN;
                fmi2GetDirectionalDerivative(c, &theta, 1, &m_p, 1, &seed, &mut out)
            }
            "fmi2SetRealInputDerivatives" => fmi2SetRealInputDerivatives(c, &continuous_input, 1, &1, &0.5),
            "fmi2GetRealOutputDerivatives" if fmu.ankle => {
                let mut out = f64::NAN;
                let status = fmi2GetRealOutputDerivatives(c, &fmu.vr_of("M_mus"), 1, &1, &mut out);
                if status == fmi2Status::fmi2OK {
                    assert!(out.is_finite());
                }
                status
            }
            "fmi2GetRealOutputDerivatives" => {
                // theta' is omega: both read in the same state must agree.
                let (theta, omega) = (vr("theta"), vr("omega"));
                let mut out = f64::NAN;
                let status = fmi2GetRealOutputDerivatives(c, &theta, 1, &1, &mut out);
                if status == fmi2Status::fmi2OK {
                    let mut value = f64::NAN;
                    assert_eq!(fmi2GetReal(c, &omega, 1, &mut value), fmi2Status::fmi2OK);
                    assert_eq!(out, value, "d theta/dt = omega");
                }
                status
            }
            "fmi2DoStep" => fmi2DoStep(c, time, 0.01, fmi2False),
            "fmi2CancelStep" => fmi2CancelStep(c),
            "fmi2GetStatus" => {
                let mut value = fmi2Status::fmi2OK;
                fmi2GetStatus(c, fmi2StatusKind::fmi2DoStepStatus, &mut value)
            }
            "fmi2GetRealStatus" => {
                let mut value = f64::NAN;
                let status = fmi2GetRealStatus(c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut value);
                if status == fmi2Status::fmi2OK {
                    assert_eq!(value, time, "fmi2LastSuccessfulTime");
                }
                status
            }
            "fmi2GetIntegerStatus" => {
                let mut value = 0;
                fmi2GetIntegerStatus(c, fmi2StatusKind::fmi2PendingStatus, &mut value)
            }
            "fmi2GetBooleanStatus" => {
                let mut value = fmi2False;
                fmi2GetBooleanStatus(c, fmi2StatusKind::fmi2Terminated, &mut value)
            }
            "fmi2GetStringStatus" => {
                let mut value: fmi2String = null();
                fmi2GetStringStatus(c, fmi2StatusKind::fmi2PendingStatus, &mut value)
            }
            other => panic!("unknown function {other}"),
        }
    }
}

#[test]
fn every_function_in_every_reachable_state_follows_the_standard() {
    let cells = matrix(false);
    assert_eq!(cells, 34 * 6);
}

/// The same matrix on ReflexAnkle.fmu (the same library's second model), in the
/// five states an actuator reaches (it has no fall, so no stepFailed).
#[test]
fn the_ankle_actuator_follows_the_standard_in_every_state_it_reaches() {
    let cells = matrix(true);
    assert_eq!(cells, 34 * 5);
}

/// Runs every cell of one model's matrix; returns the number of cells.
fn matrix(ankle: bool) -> usize {
    let blob = some_blob(ankle);
    let mut cells = 0;
    let (mut legal_cells, mut illegal_cells) = (0, 0);
    let mut failures = Vec::new();
    for state in STATES.into_iter().filter(|&s| !(ankle && s == St::StepFailed)) {
        for function in FUNCTIONS {
            cells += 1;
            let (fmu, early, time) = reach(state, ankle);
            let status = call(function, &fmu, early, time, &blob);
            assert!(is_synchronous_status(status));
            let entries = fmu.entries();
            let cell = format!("{function} in {}", state.name());
            match expected(function, state) {
                Some(outcome) => {
                    legal_cells += 1;
                    let illegal_logged = entries.iter().any(|e| e.message.contains("illegal call sequence"));
                    let ok = match outcome {
                        Legal::Succeeds => status <= fmi2Status::fmi2Warning,
                        Legal::Discard => {
                            status == fmi2Status::fmi2Discard && fmu.logged(fmi2Status::fmi2Discard, &[function, "not provided"])
                        }
                        Legal::NotProvided(capability) => {
                            status == fmi2Status::fmi2Error && fmu.logged(fmi2Status::fmi2Error, &[function, capability])
                        }
                        Legal::Unavailable(reason) => {
                            status == fmi2Status::fmi2Error && fmu.logged(fmi2Status::fmi2Error, &[function, reason])
                        }
                    };
                    if !ok || illegal_logged {
                        failures.push(format!("{cell}: legal ({outcome:?}) but returned {status:?}, log {entries:?}"));
                    }
                }
                None => {
                    illegal_cells += 1;
                    let needle = format!("{function}: illegal call sequence in state {}", state.name());
                    let logged = fmu.logged(fmi2Status::fmi2Error, &[&needle]);
                    if status != fmi2Status::fmi2Error || !logged {
                        failures.push(format!("{cell}: illegal but returned {status:?}, log {entries:?}"));
                    } else if fmu.state_name() != state.name() {
                        failures.push(format!("{cell}: an illegal call moved the instance to {}", fmu.state_name()));
                    }
                }
            }
            // A caught illegal call or a legal one: the instance can still go on
            // (values readable where the standard allows) and is freed without a word.
            fmu.free_state(early);
            fmu.free();
        }
    }
    assert!(failures.is_empty(), "{} of {cells} cells wrong:\n{}", failures.len(), failures.join("\n"));
    eprintln!("call matrix (ankle: {ankle}): {cells} cells ({legal_cells} legal, {illegal_cells} illegal), all as the standard says");
    cells
}

#[test]
fn a_null_component_is_refused_by_every_function_that_takes_one() {
    // The standard does not allow it; the FMU must not crash on it (nothing to log to).
    unsafe {
        let c = null_mut();
        let mut state: fmi2FMUstate = null_mut();
        let (mut real, mut size, mut status, mut int, mut flag, mut text) = (0.0, 0usize, fmi2Status::fmi2OK, 0, 0, null());
        let results = [
            fmi2SetDebugLogging(c, 1, 0, null()),
            fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0),
            fmi2EnterInitializationMode(c),
            fmi2ExitInitializationMode(c),
            fmi2Terminate(c),
            fmi2Reset(c),
            fmi2GetReal(c, null(), 0, null_mut()),
            fmi2GetInteger(c, null(), 0, null_mut()),
            fmi2GetBoolean(c, null(), 0, null_mut()),
            fmi2GetString(c, null(), 0, null_mut()),
            fmi2SetReal(c, null(), 0, null()),
            fmi2SetInteger(c, null(), 0, null()),
            fmi2SetBoolean(c, null(), 0, null()),
            fmi2SetString(c, null(), 0, null()),
            fmi2GetFMUstate(c, &mut state),
            fmi2SetFMUstate(c, null_mut()),
            fmi2FreeFMUstate(c, &mut state),
            fmi2SerializedFMUstateSize(c, null_mut(), &mut size),
            fmi2SerializeFMUstate(c, null_mut(), null_mut(), 0),
            fmi2DeSerializeFMUstate(c, null(), 0, &mut state),
            fmi2GetDirectionalDerivative(c, null(), 0, null(), 0, null(), null_mut()),
            fmi2SetRealInputDerivatives(c, null(), 0, null(), null()),
            fmi2GetRealOutputDerivatives(c, null(), 0, null(), null_mut()),
            fmi2DoStep(c, 0.0, 0.1, 0),
            fmi2CancelStep(c),
            fmi2GetStatus(c, fmi2StatusKind::fmi2DoStepStatus, &mut status),
            fmi2GetRealStatus(c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut real),
            fmi2GetIntegerStatus(c, fmi2StatusKind::fmi2PendingStatus, &mut int),
            fmi2GetBooleanStatus(c, fmi2StatusKind::fmi2Terminated, &mut flag),
            fmi2GetStringStatus(c, fmi2StatusKind::fmi2PendingStatus, &mut text),
        ];
        fmi2FreeInstance(c);
        // 30 functions take a component and return a status (fmi2FreeInstance is void;
        // fmi2Instantiate, fmi2GetTypesPlatform and fmi2GetVersion take none).
        assert_eq!(results.len(), 30);
        assert!(results.iter().all(|&s| s == fmi2Status::fmi2Error), "{results:?}");
        assert!(state.is_null());
    }
}
