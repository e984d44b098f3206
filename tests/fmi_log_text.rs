//! What the FMU logs is for people: sentences with units, never a Rust debug dump such as
//! `fmi2SetupExperiment: Experiment { start_time: 0.0, stop_time: None, tolerance: None }`
//! or `fmi2SetReal: ["u"] = [0.0]`. A typical session with all categories logged, plus the
//! usual mistakes and failures, and every message checked.

mod robust_common;

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use reflex_stance::fmi2::GUID;
use robust_common::{vr, Entry, Fmu};
use std::ffi::CString;
use std::ptr::null_mut;

/// Traces of Rust's `{:?}` formatting, each with why it is one.
fn debug_dump_traces(text: &str) -> Vec<&'static str> {
    let without_guid = text.replace(GUID, "GUID");
    let mut found = Vec::new();
    for (pattern, what) in [
        ("{", "a brace (struct dump)"),
        ("}", "a brace (struct dump)"),
        ("Some(", "an Option"),
        ("None", "an Option"),
        ("Ok(", "a Result"),
        ("Err(", "a Result"),
        ("[\"", "a Vec of strings"),
        ("\"]", "a Vec of strings"),
        ("\\\"", "an escaped quote"),
    ] {
        if without_guid.contains(pattern) {
            found.push(what);
        }
    }
    // Debug writes 1.0 where Display writes 1: a digit, ".0" and no digit after it.
    let bytes = without_guid.as_bytes();
    let debug_float = (0..bytes.len().saturating_sub(2)).any(|i| {
        bytes[i].is_ascii_digit() && bytes[i + 1] == b'.' && bytes[i + 2] == b'0' && !bytes.get(i + 3).is_some_and(u8::is_ascii_digit)
    });
    if debug_float {
        found.push("a float written by Debug (x.0)");
    }
    found
}

fn check(entries: &[Entry]) {
    let bad: Vec<String> = entries
        .iter()
        .filter_map(|e| {
            let text = e.text();
            let traces = debug_dump_traces(&text);
            (!traces.is_empty()).then(|| format!("{traces:?}: {text}"))
        })
        .collect();
    assert!(bad.is_empty(), "messages that are not for people:\n{}", bad.join("\n"));
}

#[test]
fn the_pattern_catches_the_dumps_of_the_issue() {
    assert!(!debug_dump_traces("fmi2SetupExperiment: Experiment { start_time: 0.0, stop_time: None, tolerance: None }").is_empty());
    assert!(!debug_dump_traces("fmi2SetReal: [\"u\"] = [0.0]").is_empty());
    assert!(!debug_dump_traces("fmi2SetReal: u = 1.0").is_empty());
    assert!(debug_dump_traces("fmi2SetReal: u = 0.15, kp = 50 1/m at t = 10.05 s").is_empty());
}

#[test]
fn a_session_with_debug_logging_logs_sentences_with_units() {
    let fmu = Fmu::with_logging("session", true);
    let categories = [CString::new("logAll").unwrap()];
    let pointers: Vec<fmi2String> = categories.iter().map(|c| c.as_ptr()).collect();
    unsafe {
        assert_eq!(fmi2SetDebugLogging(fmu.c, fmi2True, pointers.len(), pointers.as_ptr()), fmi2Status::fmi2OK);
        assert_eq!(fmi2SetDebugLogging(fmu.c, fmi2True, 0, std::ptr::null()), fmi2Status::fmi2OK);
    }
    let unknown = CString::new("logNothing").unwrap();
    assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, fmi2True, 1, &unknown.as_ptr()) }, fmi2Status::fmi2Error);
    // Parameters, one and several in one call, and a refused one.
    assert_eq!(fmu.set("u", 0.15), fmi2Status::fmi2OK);
    let (vrs, values) = ([vr("kp"), vr("kv"), vr("tau")], [50.0, 10.0, 0.04]);
    assert_eq!(unsafe { fmi2SetReal(fmu.c, vrs.as_ptr(), 3, values.as_ptr()) }, fmi2Status::fmi2OK);
    assert_eq!(fmu.set("u", 2.0), fmi2Status::fmi2Error);
    assert_eq!(fmu.set("kp", f64::NAN), fmi2Status::fmi2Error);
    assert_eq!(fmu.set("tau", 5.0), fmi2Status::fmi2Error);
    // fmi2SetupExperiment without and with tolerance and stop time; a wrong one.
    assert_eq!(unsafe { fmi2SetupExperiment(fmu.c, fmi2False, 0.0, 0.0, fmi2False, 0.0) }, fmi2Status::fmi2OK);
    assert_eq!(unsafe { fmi2SetupExperiment(fmu.c, fmi2True, -1.0, 0.0, fmi2False, 0.0) }, fmi2Status::fmi2Error);
    assert_eq!(unsafe { fmi2SetupExperiment(fmu.c, fmi2True, 1e-6, 0.0, fmi2True, 0.5) }, fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.0, 0.01), fmi2Status::fmi2Error, "illegal before initialization");
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    let _ = fmu.get("F_sol");
    assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
    // Steps with inputs and their derivatives, outputs and their derivatives.
    assert_eq!(fmu.set("M_p", 1.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.0, 0.01), fmi2Status::fmi2OK);
    let (order, derivative) = (1, 0.5);
    assert_eq!(unsafe { fmi2SetRealInputDerivatives(fmu.c, &vr("M_ext"), 1, &order, &derivative) }, fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.01, 0.01), fmi2Status::fmi2OK);
    let mut value = 0.0;
    assert_eq!(unsafe { fmi2GetRealOutputDerivatives(fmu.c, &vr("theta"), 1, &order, &mut value) }, fmi2Status::fmi2OK);
    assert_eq!(unsafe { fmi2GetRealOutputDerivatives(fmu.c, &vr("theta"), 1, &3, &mut value) }, fmi2Status::fmi2Error);
    assert_eq!(fmu.set("kp", 60.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.set("l_m0", 0.3), fmi2Status::fmi2Error, "fixed after initialization");
    let _ = fmu.get("lambda_re");
    assert_eq!(fmu.set("u", 0.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.try_get("kp_min").0, fmi2Status::fmi2OK);
    assert_eq!(fmu.set("u", 0.15), fmi2Status::fmi2OK);
    assert_eq!(unsafe { fmi2GetReal(fmu.c, &9999, 1, &mut value) }, fmi2Status::fmi2Error);
    // Wrong communication points, past the stop time, too small.
    assert_eq!(fmu.step(0.5, 0.01), fmi2Status::fmi2Error);
    assert_eq!(fmu.step(0.02, 1.0), fmi2Status::fmi2Error);
    assert_eq!(fmu.step(0.02, -1.0), fmi2Status::fmi2Error);
    // FMU states: get, serialize, restore, a damaged blob.
    let state = fmu.get_state();
    let bytes = fmu.serialize(state);
    assert_eq!(fmu.step(0.02, 0.01), fmi2Status::fmi2OK);
    assert_eq!(fmu.set_state(state), fmi2Status::fmi2OK);
    let mut slot: fmi2FMUstate = null_mut();
    let mut damaged = bytes.clone();
    damaged[bytes.len() / 2] ^= 0xff;
    assert_eq!(fmu.deserialize(&damaged, &mut slot), fmi2Status::fmi2Error);
    assert_eq!(fmu.deserialize(&bytes[..10], &mut slot), fmi2Status::fmi2Error);
    fmu.free_state(state);
    // Statuses the FMU does not provide, unsupported functions.
    let mut status = fmi2Status::fmi2OK;
    assert_eq!(unsafe { fmi2GetStatus(fmu.c, fmi2StatusKind::fmi2DoStepStatus, &mut status) }, fmi2Status::fmi2Discard);
    assert_eq!(unsafe { fmi2CancelStep(fmu.c) }, fmi2Status::fmi2Error);
    // A fall, then terminate, reset, a failed initialization.
    assert_eq!(fmu.set("M_p", 1e5), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.02, 0.45), fmi2Status::fmi2Discard, "{:?}", fmu.entries().last());
    assert_eq!(unsafe { fmi2Terminate(fmu.c) }, fmi2Status::fmi2OK, "{:?}", fmu.entries().last());
    assert_eq!(unsafe { fmi2Reset(fmu.c) }, fmi2Status::fmi2OK);
    assert_eq!(fmu.set("l_m0", 0.25), fmi2Status::fmi2OK, "{:?}", fmu.entries().last());
    assert_eq!(unsafe { fmi2SetupExperiment(fmu.c, fmi2True, 0.5, 0.0, fmi2False, 0.0) }, fmi2Status::fmi2Warning);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.exit(), fmi2Status::fmi2Error);
    let entries = fmu.entries();
    if std::env::var_os("PRINT_LOG").is_some() {
        entries.iter().for_each(|e| eprintln!("{:?} [{}] {}", e.status, e.category, e.text()));
    }
    assert!(entries.len() > 30, "only {} messages: {entries:#?}", entries.len());
    check(&entries);
    // The messages of the issue, as sentences with units.
    let texts: Vec<String> = entries.iter().map(Entry::text).collect();
    let has = |needle: &str| texts.iter().any(|t| t.contains(needle));
    assert!(has("fmi2SetupExperiment: start time 0 s, no stop time, default tolerance"), "{texts:#?}");
    assert!(has("fmi2SetupExperiment: start time 0 s, stop time 0.5 s, relative tolerance 1e-6"), "{texts:#?}");
    assert!(has("fmi2SetReal: kp = 50 1/m, kv = 10 s/m, tau = 0.04 s"), "{texts:#?}");
    fmu.clear_log();
    assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, fmi2False, 0, std::ptr::null()) }, fmi2Status::fmi2OK);
    check(&fmu.entries());
}

#[test]
fn refused_instantiations_and_odd_names_log_sentences() {
    let log = robust_common::Log::default();
    let functions = log.callbacks();
    let name = CString::new("odd \"name\"\nwith a newline").unwrap();
    let guid = CString::new(GUID).unwrap();
    for (guid, location) in [
        (CString::new("{00000000-0000-0000-0000-000000000000}").unwrap(), CString::new("").unwrap()),
        (guid.clone(), CString::new("relative/path").unwrap()),
        (guid.clone(), CString::new("http://example.org/r").unwrap()),
        (guid.clone(), CString::new("file:///tmp").unwrap()),
    ] {
        let c = unsafe { fmi2Instantiate(name.as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), location.as_ptr(), &functions, fmi2False, fmi2True) };
        if !c.is_null() {
            unsafe { fmi2FreeInstance(c) };
        }
    }
    let entries = log.entries();
    assert!(entries.len() >= 4, "{entries:#?}");
    // Only the wrong GUID itself may carry braces.
    let scrubbed: Vec<Entry> = entries
        .into_iter()
        .map(|mut e| {
            e.message = e.message.replace("{00000000-0000-0000-0000-000000000000}", "GUID");
            e
        })
        .collect();
    check(&scrubbed);
    assert!(scrubbed.iter().all(|e| !e.message.contains('\n')), "a newline breaks the log's lines: {scrubbed:#?}");
}
