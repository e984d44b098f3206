//! The FMI layer called the way an importer calls it: through the exported `extern "C"`
//! functions (the rlib exposes the same symbols as the cdylib), with a logger callback
//! that records what the FMU says (`reflex_stance::fmi2::host`, whose docs say why a
//! non-variadic Rust function may stand behind C's variadic logger type).

use reflex_stance::fmi2::ffi::*;
mod robust_common;
mod paper;

use robust_common::{vr, Fmu, Log};
use reflex_stance::fmi2::*;
use reflex_stance::fmi2::GUID;
use reflex_sim::variables::VARIABLES;
use std::ffi::{CStr, CString};
use std::ptr::{null, null_mut};

fn cstr(s: &str) -> CString {
    CString::new(s).unwrap()
}


/// fmi2Instantiate with the given arguments; the log must outlive the component.
fn instantiate_raw(
    log: &Log,
    name: Option<&str>,
    fmu_type: fmi2Type,
    guid: Option<&str>,
    resource: Option<&str>,
    logging_on: bool,
) -> fmi2Component {
    let (name, guid, resource) = (name.map(cstr), guid.map(cstr), resource.map(cstr));
    let as_ptr = |s: &Option<CString>| s.as_ref().map_or(null(), |s| s.as_ptr());
    let functions = log.callbacks();
    unsafe {
        fmi2Instantiate(as_ptr(&name), fmu_type, as_ptr(&guid), as_ptr(&resource), &functions, fmi2False, logging_on as fmi2Boolean)
    }
}


fn assert_logged(fmu: &Fmu, status: fmi2Status, needle: &str) {
    let entries = fmu.entries();
    assert!(
        entries.iter().any(|e| e.status == status && e.message.contains(needle)),
        "expected a {status:?} message containing {needle:?}, got {entries:#?}"
    );
}

// ---------------------------------------------------------------------------------------
// fmi2Instantiate
// ---------------------------------------------------------------------------------------

#[test]
fn instantiate_accepts_the_resource_location_forms_importers_write() {
    let directory = |path: &str| Some(std::path::PathBuf::from(path));
    let cases: [(Option<&str>, Option<std::path::PathBuf>); 13] = [
        (Some("file:///tmp/x/resources"), directory("/tmp/x/resources")),
        (Some("file:/tmp/x/resources"), directory("/tmp/x/resources")),
        (Some("file://localhost/tmp/x/resources"), directory("/tmp/x/resources")),
        // URI schemes and host names are case-insensitive (RFC 3986, 3.1 and 3.2.2).
        (Some("FILE:///tmp/x/resources"), directory("/tmp/x/resources")),
        (Some("File://LocalHost/tmp/x/resources/"), directory("/tmp/x/resources/")),
        (Some("file:///tmp/with%20space/r%C3%A9sum%C3%A9"), directory("/tmp/with space/résumé")),
        (Some("file:///"), directory("/")),
        // Older importers pass the directory itself, taken literally.
        (Some("/tmp/x/resources"), directory("/tmp/x/resources")),
        (Some("/tmp/100%/resources"), directory("/tmp/100%/resources")),
        // Locations this FMU could not read from: accepted, since it reads no resources.
        (Some("http://example.org/resources"), None),
        (Some("file://otherhost/share/resources"), None),
        (Some(""), None),
        (None, None),
    ];
    for (location, expected) in cases {
        let log = Log::default();
        let c = instantiate_raw(&log, Some("inst"), fmi2Type::fmi2CoSimulation, Some(GUID), location, true);
        assert!(!c.is_null(), "{location:?} refused: {:?}", log.entries());
        let resource_dir = unsafe { (*(c as *const reflex_stance::fmi2::instance::Instance)).engine.resource_dir.clone() };
        assert_eq!(resource_dir, expected, "{location:?}");
        if location.is_some_and(|l| !l.is_empty()) && expected.is_none() {
            assert!(log.entries().iter().any(|e| e.status == fmi2Status::fmi2Warning && e.message.contains("names no local directory")), "{location:?}: {:?}", log.entries());
        }
        unsafe { fmi2FreeInstance(c) };
    }
}

#[test]
fn instantiate_refuses_only_what_cannot_be_a_resource_location() {
    for (location, reason) in [
        ("relative/resources", "neither a URI (such as file:///abs/path) nor an absolute path"),
        ("resources", "a relative path has no defined base"),
        ("file:relative/resources", "after file: comes a relative one"),
        ("file:///tmp/%zz", "is not two hexadecimal digits"),
        ("file:///tmp/cut%2", "is cut short"),
    ] {
        let log = Log::default();
        let c = instantiate_raw(&log, Some("inst"), fmi2Type::fmi2CoSimulation, Some(GUID), Some(location), false);
        assert!(c.is_null(), "{location} accepted");
        let message = log.entries().first().map(|e| e.text()).unwrap_or_default();
        assert!(message.starts_with(&format!("fmi2Instantiate: fmuResourceLocation '{location}' cannot be a location: ")), "{message}");
        assert!(message.contains(reason), "{location}: {message}");
    }
}

#[test]
fn instantiate_refuses_bad_arguments_with_a_logged_reason() {
    type Case<'a> = (Option<&'a str>, fmi2Type, Option<&'a str>, Option<&'a str>, &'a str);
    let cases: [Case; 5] = [
        (Some("inst"), fmi2Type::fmi2CoSimulation, Some("{00000000-0000-0000-0000-000000000000}"), None, "does not match the GUID of this FMU"),
        (Some("inst"), fmi2Type::fmi2CoSimulation, None, None, "fmuGUID is NULL"),
        (Some("inst"), fmi2Type::fmi2ModelExchange, Some(GUID), None, "Co-Simulation (fmi2CoSimulation = 1) only"),
        (None, fmi2Type::fmi2CoSimulation, Some(GUID), None, "instanceName is NULL or empty"),
        (Some("inst"), fmi2Type::fmi2CoSimulation, Some(GUID), Some("relative/resources"), "fmuResourceLocation 'relative/resources' cannot be a location"),
    ];
    for (name, fmu_type, guid, resource, reason) in cases {
        let log = Log::default();
        let c = instantiate_raw(&log, name, fmu_type, guid, resource, false);
        assert!(c.is_null(), "instantiated despite {reason:?}");
        let entries = log.entries();
        assert!(
            entries.iter().any(|e| e.status == fmi2Status::fmi2Error && e.category == "logStatusError" && e.message.contains(reason)),
            "expected {reason:?} in {entries:#?}"
        );
    }
    // Both GUIDs are named in the mismatch message.
    let log = Log::default();
    let wrong = "{12345678-0000-0000-0000-000000000000}";
    assert!(instantiate_raw(&log, Some("inst"), fmi2Type::fmi2CoSimulation, Some(wrong), None, false).is_null());
    let message = log.entries()[0].message.clone();
    assert!(message.contains(wrong) && message.contains(GUID), "{message}");
    // No callbacks at all: NULL, and nothing to crash on.
    let name = cstr("inst");
    let guid = cstr(GUID);
    let c = unsafe { fmi2Instantiate(name.as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), null(), 0, 0) };
    assert!(c.is_null());
}

#[test]
fn messages_are_escaped_for_printf_and_carry_the_instance_name() {
    let log = Log::default();
    let c = instantiate_raw(&log, Some("inst 100%"), fmi2Type::fmi2CoSimulation, Some("{50% off}"), None, false);
    assert!(c.is_null());
    let entry = log.entries()[0].clone();
    assert_eq!(entry.instance, "inst 100%%");
    assert!(entry.message.contains("{50%% off}"), "{}", entry.message);
    // Every % is part of a %% pair: the message is a safe printf format.
    assert!(entry.message.replace("%%", "").find('%').is_none());
}

#[test]
fn version_and_platform() {
    unsafe {
        assert_eq!(CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(), "default");
    }
}

// ---------------------------------------------------------------------------------------
// Parameters, inputs and outputs before the first step
// ---------------------------------------------------------------------------------------

#[test]
fn start_values_and_initial_outputs_in_initialization_mode() {
    let fmu = Fmu::new("init");
    assert_eq!(fmu.setup(1e-6, Some(10.0)), fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    for variable in VARIABLES {
        if let Some(start) = variable.start() {
            assert_eq!(fmu.get(variable.name), start, "{}", variable.name);
        }
    }
    // The upright equilibrium at u = 0.1 (Verdaasdonk et al., Sect. 2.3): l_ce = 0.093624
    // l_m0, F_se = 840.37 N, and no sway.
    assert_eq!(fmu.get("theta"), 0.0);
    assert_eq!(fmu.get("omega"), 0.0);
    assert!((fmu.get("l_ce_sol") / 0.305 - 0.093624).abs() < 1e-6, "{}", fmu.get("l_ce_sol"));
    assert!((fmu.get("F_sol") - 840.37).abs() < 0.01, "{}", fmu.get("F_sol"));
    assert_eq!(fmu.get("F_sol"), fmu.get("F_ta"), "upright: equal forces");
    assert!(fmu.get("M_mus").abs() < 1e-9);
    // Initialization mode follows the parameters: more co-contraction, more force.
    assert_eq!(fmu.set("u", 0.2), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("u"), 0.2);
    assert!(fmu.get("F_sol") > 840.37 + 100.0);
    // Several values in one call come back in order.
    let vrs = [vr("kp"), vr("kv"), vr("tau")];
    let mut values = [0.0; 3];
    assert_eq!(unsafe { fmi2GetReal(fmu.c, vrs.as_ptr(), 3, values.as_mut_ptr()) }, fmi2Status::fmi2OK);
    assert_eq!(values, [50.0, 10.0, 0.05]);
}

#[test]
fn bad_values_are_refused_with_a_reason_and_leave_the_old_value() {
    let fmu = Fmu::new("bad");
    let refused = |name: &str, value: f64, reason: &str| {
        fmu.clear_log();
        assert_eq!(fmu.set(name, value), fmi2Status::fmi2Error, "{name} = {value} accepted");
        assert_logged(&fmu, fmi2Status::fmi2Error, reason);
        assert!(fmu.last_message().starts_with("fmi2SetReal: "), "{}", fmu.last_message());
    };
    refused("u", f64::NAN, "u = NaN is not a finite number");
    refused("u", 1.5, "0 <= u <= 1");
    refused("u", -0.1, "0 <= u <= 1");
    refused("kp", f64::INFINITY, "kp = inf is not a finite number");
    refused("tau", -0.01, "tau >= 0");
    refused("tau", 2.0, "exceeds the history this instance allocates");
    refused("M_p", f64::NEG_INFINITY, "M_p = -inf is not a finite number");
    refused("theta", 0.1, "theta is an output");
    refused("lambda_re", 0.1, "lambda_re is a calculated parameter");
    fmu.clear_log();
    let unknown = VARIABLES.len() as u32 + 7;
    assert_eq!(unsafe { fmi2SetReal(fmu.c, &unknown, 1, &1.0) }, fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, &format!("unknown value reference {unknown}"));
    // All or nothing: a bad value later in the array leaves the earlier ones unchanged.
    let vrs = [vr("kp"), vr("u")];
    assert_eq!(unsafe { fmi2SetReal(fmu.c, vrs.as_ptr(), 2, [99.0, 7.0].as_ptr()) }, fmi2Status::fmi2Error);
    // NULL arrays with values to read.
    assert_eq!(unsafe { fmi2SetReal(fmu.c, null(), 1, &1.0) }, fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "argument vr[] is NULL");
    assert_eq!(unsafe { fmi2SetReal(fmu.c, null(), 0, null()) }, fmi2Status::fmi2OK, "nvr = 0 needs no arrays");

    // A constraint between two parameters may be met by the next call (importers set
    // start values one at a time): l_m0 = 0.2 with l_t = 0.27 is accepted for now ...
    assert_eq!(fmu.set("l_m0", 0.2), fmi2Status::fmi2OK);
    assert_eq!(fmu.set("l_t", 0.18), fmi2Status::fmi2OK);

    // The instance was not disturbed: every refused value kept the old one.
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("u"), 0.1);
    assert_eq!(fmu.get("kp"), 50.0);
    assert_eq!(fmu.get("tau"), 0.05);
    assert_eq!(fmu.get("M_p"), 0.0);
    assert_eq!(fmu.get("l_m0"), 0.2);
    assert_eq!(fmu.get("l_t"), 0.18);
}

#[test]
fn an_inconsistent_parameter_set_fails_initialization_and_reset_recovers() {
    let fmu = Fmu::new("inconsistent");
    // l_m0 = 0.25 m breaks l_t < l_m0 (l_t = 0.27 m), which a later l_t could mend: accepted.
    assert_eq!(fmu.set("l_m0", 0.25), fmi2Status::fmi2OK);
    assert_eq!(fmu.setup(1e-6, None), fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    fmu.clear_log();
    assert_eq!(fmu.exit(), fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "fmi2ExitInitializationMode: initialization failed: parameter l_t = 0.27 m is out of range: l_t < l_m0");
    // In the error state values can be read, stepping is illegal.
    assert_eq!(fmu.get("l_m0"), 0.25);
    assert_eq!(fmu.step(0.0, 0.01), fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "fmi2DoStep: illegal call sequence in state error");
    // fmi2Reset: back to instantiated with the start values.
    assert_eq!(unsafe { fmi2Reset(fmu.c) }, fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("l_m0"), 0.305);
}

#[test]
fn integer_boolean_and_string_have_no_variables() {
    let fmu = Fmu::new("types");
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    let vr0: fmi2ValueReference = 0;
    unsafe {
        let (mut i, mut b, mut s): (fmi2Integer, fmi2Boolean, fmi2String) = (0, 0, null());
        assert_eq!(fmi2GetInteger(fmu.c, null(), 0, null_mut()), fmi2Status::fmi2OK);
        assert_eq!(fmi2GetInteger(fmu.c, &vr0, 1, &mut i), fmi2Status::fmi2Error);
        assert_eq!(fmi2GetBoolean(fmu.c, &vr0, 1, &mut b), fmi2Status::fmi2Error);
        assert_eq!(fmi2GetString(fmu.c, &vr0, 1, &mut s), fmi2Status::fmi2Error);
        assert_eq!(fmi2SetInteger(fmu.c, &vr0, 1, &1), fmi2Status::fmi2Error);
        assert_eq!(fmi2SetBoolean(fmu.c, &vr0, 1, &1), fmi2Status::fmi2Error);
        let text = cstr("x");
        assert_eq!(fmi2SetString(fmu.c, &vr0, 1, &text.as_ptr()), fmi2Status::fmi2Error);
        assert_eq!(fmi2SetString(fmu.c, null(), 0, null()), fmi2Status::fmi2OK);
    }
    assert_logged(&fmu, fmi2Status::fmi2Error, "fmi2GetInteger: unknown value reference 0");
    assert_logged(&fmu, fmi2Status::fmi2Error, "fmi2SetString: unknown value reference 0");
}

#[test]
fn calculated_parameters_follow_the_gains_or_fail_alone_with_a_reason() {
    let fmu = Fmu::new("stability");
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    // Rightmost characteristic roots of the paper's linearisation (Newton on
    // det(lambda I - A0 - A1 e^{-lambda tau})) at kv = 10.
    for (kp, (re, im)) in [(50.0, paper::ROOT_KP50_KV10), (1000.0, paper::ROOT_KP1000_KV10)] {
        assert_eq!(fmu.set("kp", kp), fmi2Status::fmi2OK);
        fmu.clear_log();
        match fmu.try_get("lambda_re") {
            (fmi2Status::fmi2OK, lambda_re) if !lambda_re.is_nan() => {
                assert!((lambda_re - re).abs() < 1e-3, "kp = {kp}: lambda_re = {lambda_re}");
                assert!((fmu.get("lambda_im") - im).abs() < 1e-3, "kp = {kp}");
            }
            (status, value) => {
                // The analysis has no answer: NaN with fmi2OK and the reason logged as a
                // warning, and everything else still readable.
                assert!(status == fmi2Status::fmi2OK && value.is_nan(), "got {value} with {status:?}");
                assert_logged(&fmu, fmi2Status::fmi2Warning, "returned as NaN: the stability analysis has no answer");
                assert_eq!(fmu.get("kp"), kp);
                assert!(fmu.get("F_sol") > 0.0);
            }
        }
    }
}

#[test]
fn saturated_reflexes_leave_the_rightmost_root_readable_and_only_kp_min_nan() {
    // Probe: at u = 0 the excitation sits at its floor and the reflexes cannot act, so there
    // is no fold gain; but the body is an inverted pendulum on passive muscles whose
    // rightmost root is real and positive, sqrt((m g l - K_muscles) / I) (the CLI prints
    // 2.5405). The FMU refused lambda_re, lambda_im and K_ankle along with kp_min, and a
    // simulate_fmu asking for lambda_re failed.
    let fmu = Fmu::new("saturated");
    assert_eq!(fmu.set("u", 0.0), fmi2Status::fmi2OK);
    fmu.initialize();
    let p = reflex_model::Params { u: 0.0, ..Default::default() };
    let k_ankle = fmu.get("K_ankle");
    // Gravity dominates: the muscles at the activation floor add almost nothing.
    assert!(k_ankle < 0.0 && (k_ankle - p.gravity_stiffness()).abs() < 1.0, "K_ankle = {k_ankle}");
    let expected = (-k_ankle / p.inertia).sqrt();
    let lambda_re = fmu.get("lambda_re");
    assert!((lambda_re - expected).abs() < 1e-3, "lambda_re = {lambda_re}, expected {expected}");
    assert_eq!(fmu.get("lambda_im"), 0.0);
    fmu.clear_log();
    let (status, kp_min) = fmu.try_get("kp_min");
    assert!(status == fmi2Status::fmi2OK && kp_min.is_nan(), "kp_min = {kp_min} with {status:?}");
    assert_logged(&fmu, fmi2Status::fmi2Warning, "fmi2GetReal: kp_min is returned as NaN");
    assert_logged(&fmu, fmi2Status::fmi2Warning, "no effect");
    // Still readable afterwards, and a gain change recomputes.
    assert_eq!(fmu.get("lambda_re"), lambda_re);
}

#[test]
fn a_tolerance_too_loose_for_the_model_is_capped_with_a_warning() {
    // Probe: fmi2SetupExperiment accepted tolerance = 0.5 (and 1, 10), and 1 s after a
    // 0.01 rad start theta came out -0.043 rad instead of -0.0019: the step-size control
    // no longer controls anything. Such a tolerance is now capped, with a warning.
    let run = |tolerance: f64| {
        let fmu = Fmu::with_logging("loose", true);
        assert_eq!(fmu.set("theta_0", 0.01), fmi2Status::fmi2OK);
        let status = fmu.setup(tolerance, None);
        assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
        assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
        for k in 0..1000 {
            assert_eq!(fmu.step(k as f64 * 1e-3, 1e-3), fmi2Status::fmi2OK);
        }
        (status, fmu.get("theta"), fmu.entries())
    };
    let (status, reference, _) = run(1e-9);
    assert_eq!(status, fmi2Status::fmi2OK);
    for tolerance in [0.5, 1.0, 10.0] {
        let (status, theta, entries) = run(tolerance);
        assert_eq!(status, fmi2Status::fmi2Warning, "tolerance {tolerance}");
        assert!(
            entries.iter().any(|e| e.status == fmi2Status::fmi2Warning && e.message.contains("fmi2SetupExperiment: tolerance")),
            "{entries:#?}"
        );
        assert!((theta - reference).abs() < 0.1 * reference.abs(), "tolerance {tolerance}: theta = {theta}, reference {reference}");
    }
}

#[test]
fn short_delays_are_integrated_and_approach_the_undelayed_model() {
    // Probe: with steps capped at tau, tau = 1e-8 s took 1 GB of history after 0.05 s and
    // tau = 1e-10 s ended in "more than 1000000 steps"; the solver's overlapping steps
    // (longer than the delay) take what the dynamics need. The motion from a lean tends
    // to the undelayed model's as tau -> 0, with a difference of the order of tau.
    let lean_after_half_a_second = |tau: f64| {
        let fmu = Fmu::new("short delay");
        assert_eq!(fmu.setup(1e-8, None), fmi2Status::fmi2OK);
        assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
        assert_eq!(fmu.set("tau", tau), fmi2Status::fmi2OK, "tau = {tau}");
        assert_eq!(fmu.set("theta_0", 0.01), fmi2Status::fmi2OK);
        assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
        for k in 0..500 {
            assert_eq!(fmu.step(k as f64 * 1e-3, 1e-3), fmi2Status::fmi2OK, "tau = {tau}, step {k}");
        }
        fmu.get("theta")
    };
    let undelayed = lean_after_half_a_second(0.0);
    for tau in [1e-10, 1e-8, 1e-6] {
        let theta = lean_after_half_a_second(tau);
        assert!((theta - undelayed).abs() <= 1e-9 + 1e-3 * tau / 1e-6 * undelayed.abs(), "tau = {tau}: theta {theta} vs {undelayed} undelayed");
    }
}

// ---------------------------------------------------------------------------------------
// Call sequences and logging
// ---------------------------------------------------------------------------------------

#[test]
fn illegal_call_sequences_are_refused_and_name_function_and_state() {
    let fmu = Fmu::new("sequence");
    let mut value = 0.0;
    let mut flag: fmi2Boolean = 0;
    let illegal: [(fmi2Status, &str); 8] = unsafe {
        [
            (fmu.step(0.0, 0.01), "fmi2DoStep: illegal call sequence in state instantiated"),
            (fmi2GetReal(fmu.c, &0, 1, &mut value), "fmi2GetReal: illegal call sequence in state instantiated"),
            (fmu.exit(), "fmi2ExitInitializationMode: illegal call sequence in state instantiated"),
            (fmi2Terminate(fmu.c), "fmi2Terminate: illegal call sequence in state instantiated"),
            (fmi2CancelStep(fmu.c), "fmi2CancelStep: illegal call sequence in state instantiated (fmi2DoStep never returns fmi2Pending"),
            (fmi2GetRealStatus(fmu.c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut value), "fmi2GetRealStatus: illegal call sequence in state instantiated"),
            (fmi2GetBooleanStatus(fmu.c, fmi2StatusKind::fmi2Terminated, &mut flag), "fmi2GetBooleanStatus: illegal call sequence in state instantiated"),
            (fmi2GetRealOutputDerivatives(fmu.c, null(), 0, null(), null_mut()), "fmi2GetRealOutputDerivatives: illegal call sequence in state instantiated"),
        ]
    };
    for (status, message) in illegal {
        assert_eq!(status, fmi2Status::fmi2Error, "{message}");
        assert_logged(&fmu, fmi2Status::fmi2Error, message);
    }
    // None of them changed the state: the regular sequence still works.
    assert_eq!(fmu.setup(1e-6, None), fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.setup(1e-6, None), fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "fmi2SetupExperiment: illegal call sequence in state initializationMode");
    assert_eq!(fmu.enter(), fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "fmi2EnterInitializationMode: illegal call sequence in state initializationMode");
    assert_eq!(fmu.get("u"), 0.1);
}

#[test]
fn a_null_component_is_an_error_not_a_crash() {
    let mut value = 0.0;
    let mut state: fmi2FMUstate = null_mut();
    unsafe {
        assert_eq!(fmi2DoStep(null_mut(), 0.0, 0.1, 0), fmi2Status::fmi2Error);
        assert_eq!(fmi2GetReal(null_mut(), &0, 1, &mut value), fmi2Status::fmi2Error);
        assert_eq!(fmi2GetFMUstate(null_mut(), &mut state), fmi2Status::fmi2Error);
        assert_eq!(fmi2SetDebugLogging(null_mut(), 1, 0, null()), fmi2Status::fmi2Error);
        fmi2FreeInstance(null_mut());
    }
    assert!(state.is_null());
}

#[test]
fn unsupported_capabilities_say_so() {
    let fmu = Fmu::new("capabilities");
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    let mut out = 0.0;
    unsafe {
        assert_eq!(fmi2GetDirectionalDerivative(fmu.c, &0, 1, &1, 1, &1.0, &mut out), fmi2Status::fmi2Error);
    }
    assert_logged(&fmu, fmi2Status::fmi2Error, "providesDirectionalDerivative is false");
    assert_eq!(fmu.get("u"), 0.1, "refused calls leave the instance usable");
}

#[test]
fn debug_logging_switches_event_messages_while_errors_are_always_logged() {
    let fmu = Fmu::new("quiet");
    assert_eq!(fmu.set("kp", 60.0), fmi2Status::fmi2OK);
    assert!(fmu.entries().is_empty(), "logging is off: {:?}", fmu.entries());
    assert_eq!(fmu.set("u", 2.0), fmi2Status::fmi2Error);
    assert_eq!(fmu.entries().len(), 1, "errors are logged with logging off");
    assert_eq!(fmu.entries()[0].category, "logStatusError");
    assert_eq!(fmu.entries()[0].instance, "quiet");

    let categories = [cstr("logEvents")];
    let pointers: Vec<fmi2String> = categories.iter().map(|c| c.as_ptr()).collect();
    assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, fmi2True, 1, pointers.as_ptr()) }, fmi2Status::fmi2OK);
    fmu.clear_log();
    assert_eq!(fmu.set("kp", 70.0), fmi2Status::fmi2OK);
    let entries = fmu.entries();
    assert!(entries.iter().any(|e| e.category == "logEvents" && e.status == fmi2Status::fmi2OK && e.message.contains("kp")), "{entries:?}");

    assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, fmi2False, 0, null()) }, fmi2Status::fmi2OK);
    fmu.clear_log();
    assert_eq!(fmu.set("kp", 80.0), fmi2Status::fmi2OK);
    assert!(fmu.entries().is_empty());

    let unknown = [cstr("logNonsense")];
    let pointers: Vec<fmi2String> = unknown.iter().map(|c| c.as_ptr()).collect();
    assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, fmi2True, 1, pointers.as_ptr()) }, fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "unknown log category 'logNonsense'");
    assert_eq!(unsafe { fmi2SetDebugLogging(fmu.c, fmi2True, 1, null()) }, fmi2Status::fmi2Error);

    // loggingOn at fmi2Instantiate turns all categories on.
    let loud = Fmu::with_logging("loud", true);
    assert_eq!(loud.set("kp", 60.0), fmi2Status::fmi2OK);
    assert!(loud.entries().iter().any(|e| e.category == "logEvents"));
}

// ---------------------------------------------------------------------------------------
// FMU state before the first step (rollback of parameters, serialization, corruption)
// ---------------------------------------------------------------------------------------

#[test]
fn fmu_state_rolls_back_parameters_and_survives_serialization() {
    let fmu = Fmu::new("state");
    assert_eq!(fmu.set("kp", 123.0), fmi2Status::fmi2OK);
    let saved = fmu.get_state();
    assert_eq!(fmu.set("kp", 456.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.set_state(saved), fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("kp"), 123.0);

    // Serialized, restored into a second instance (in another state) that then carries
    // the first one's state, including its place in the state machine.
    let bytes = fmu.serialize(saved);
    assert_eq!(&bytes[..4], b"RSTS");
    let other = Fmu::new("other");
    let mut restored: fmi2FMUstate = null_mut();
    assert_eq!(other.deserialize(&bytes, &mut restored), fmi2Status::fmi2OK);
    assert_eq!(other.set_state(restored), fmi2Status::fmi2OK);
    assert_eq!(other.enter(), fmi2Status::fmi2OK, "the restored state is instantiated");
    assert_eq!(other.get("kp"), 123.0);
    // Serializing the restored state gives the same bytes.
    assert_eq!(other.serialize(restored), bytes);

    // fmi2GetFMUstate into an existing state overwrites it in place.
    let mut reused = restored;
    assert_eq!(unsafe { fmi2GetFMUstate(other.c, &mut reused) }, fmi2Status::fmi2OK);
    assert_eq!(reused, restored);
    other.free_state(restored);
    fmu.free_state(saved);
    // Freeing NULL is allowed.
    let mut none: fmi2FMUstate = null_mut();
    assert_eq!(unsafe { fmi2FreeFMUstate(fmu.c, &mut none) }, fmi2Status::fmi2OK);
}

#[test]
fn corrupted_serialized_states_are_refused_and_change_nothing() {
    let fmu = Fmu::new("corrupt");
    assert_eq!(fmu.set("kp", 321.0), fmi2Status::fmi2OK);
    let state = fmu.get_state();
    let good = fmu.serialize(state);
    let mut cases: Vec<(String, Vec<u8>, &str)> = vec![
        ("empty".into(), vec![], "too few"),
        ("3 bytes".into(), good[..3].to_vec(), "too few"),
        ("wrong magic".into(), [b"XSTS", &good[4..]].concat(), "magic"),
        ("truncated by one byte".into(), good[..good.len() - 1].to_vec(), "length fields"),
        ("truncated by half".into(), good[..good.len() / 2].to_vec(), "length fields"),
        ("one byte appended".into(), [&good[..], &[0u8]].concat(), "length fields"),
    ];
    let mut version = good.clone();
    let next = reflex_stance::engine::state::FORMAT_VERSION + 1;
    version[4..8].copy_from_slice(&next.to_le_bytes());
    cases.push((format!("format version {next}"), version, "format version"));
    // A state of a different FMU: another GUID of the same length, with a valid checksum.
    let mut foreign = good.clone();
    foreign[13] ^= 0x01;
    let body = foreign.len() - 4;
    let crc = reflex_stance::engine::state::crc32(&foreign[..body]);
    foreign[body..].copy_from_slice(&crc.to_le_bytes());
    cases.push(("foreign GUID".into(), foreign, "saved by a different FMU"));
    // Single bit flips all over the blob (after the magic and version, which have their
    // own messages): each is caught by the checksum or a length check.
    for position in (8..good.len()).step_by(good.len() / 40 + 1).chain([good.len() - 1]) {
        for bit in [0, 7] {
            let mut flipped = good.clone();
            flipped[position] ^= 1 << bit;
            cases.push((format!("bit {bit} of byte {position} flipped"), flipped, "refused"));
        }
    }
    let mut slot = fmu.get_state();
    let before = slot;
    for (what, bytes, reason) in &cases {
        fmu.clear_log();
        assert_eq!(fmu.deserialize(bytes, &mut slot), fmi2Status::fmi2Error, "{what} accepted");
        assert_logged(&fmu, fmi2Status::fmi2Error, "fmi2DeSerializeFMUstate: serialized FMU state refused");
        assert_logged(&fmu, fmi2Status::fmi2Error, reason);
        assert_eq!(slot, before, "{what}: the state pointer was replaced");
    }
    // The existing state is intact and the instance still works.
    assert_eq!(fmu.serialize(slot), good);
    assert_eq!(fmu.set("kp", 1.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.set_state(slot), fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("kp"), 321.0);
    // A buffer too small for fmi2SerializeFMUstate.
    let mut small = vec![0u8; good.len() - 1];
    let status = unsafe { fmi2SerializeFMUstate(fmu.c, slot, small.as_mut_ptr() as *mut fmi2Byte, small.len()) };
    assert_eq!(status, fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "too small");
    fmu.free_state(slot);
    fmu.free_state(state);
}

// ---------------------------------------------------------------------------------------
// Stepping (needs the DDE integrator)
// ---------------------------------------------------------------------------------------

/// Runs `steps` communication steps of `h` from 0 with a 10 N.m push on [0.1, 0.2) s;
/// returns theta after each step, as bits (for exact comparisons).
fn pulse_run(fmu: &Fmu, h: f64, steps: usize) -> Vec<u64> {
    let mut thetas = Vec::with_capacity(steps);
    for n in 0..steps {
        let t = n as f64 * h;
        let push = if (0.1..0.2).contains(&(t + 1e-12)) { 10.0 } else { 0.0 };
        assert_eq!(fmu.set("M_p", push), fmi2Status::fmi2OK);
        assert_eq!(fmu.step(t, h), fmi2Status::fmi2OK, "step at t = {t}: {:?}", fmu.entries());
        thetas.push(fmu.get("theta").to_bits());
    }
    thetas
}

#[test]
fn lifecycle_a_push_sways_the_body_and_it_returns_upright() {
    let fmu = Fmu::new("lifecycle");
    fmu.initialize_until(Some(3.0));
    let thetas: Vec<f64> = pulse_run(&fmu, 0.01, 300).into_iter().map(f64::from_bits).collect();
    let peak = thetas.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    // The push gives an angular impulse of 1 N.m.s, omega = 1 / 121.6 = 8.2e-3 rad/s; a
    // damped oscillator with lambda = -1.46 +- 4.54j peaks near omega / 4.54 * e^{-1.46 * 0.28}
    // = 1.2e-3 rad (more, since the push lasts 0.1 s): the right order of magnitude.
    assert!(thetas.iter().all(|t| t.is_finite()));
    assert!(peak > 0.5e-3 && peak < 4e-3, "peak {peak}");
    // Rightmost roots -1.4559 ± 4.5393j: after 2.8 s the sway is down by e^{-4.1} ≈ 0.017.
    assert!(thetas[299].abs() < 0.1 * peak, "theta(3 s) = {}, peak {peak}", thetas[299]);
    let mut time = 0.0;
    assert_eq!(unsafe { fmi2GetRealStatus(fmu.c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut time) }, fmi2Status::fmi2OK);
    assert_eq!(time, 299.0 * 0.01 + 0.01);
    assert_eq!(unsafe { fmi2Terminate(fmu.c) }, fmi2Status::fmi2OK);
    assert_eq!(fmu.step(3.0, 0.01), fmi2Status::fmi2Error, "no step after fmi2Terminate");
    assert_eq!(fmu.get("theta").to_bits(), thetas[299].to_bits(), "values readable after fmi2Terminate");
}

#[test]
fn do_step_accepts_jitter_and_refuses_real_mismatches() {
    let fmu = Fmu::new("jitter");
    fmu.initialize_until(Some(1.0));
    assert_eq!(fmu.step(0.0, 0.1), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.09999999999999998, 0.1), fmi2Status::fmi2OK, "{:?}", fmu.entries());
    fmu.clear_log();
    assert_eq!(fmu.step(0.25, 0.1), fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "currentCommunicationPoint = 0.25 s does not match the time of the FMU, 0.19999999999999998 s");
    for bad_step in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert_eq!(fmu.step(0.19999999999999998, bad_step), fmi2Status::fmi2Error, "h = {bad_step}");
    }
    assert_logged(&fmu, fmi2Status::fmi2Error, "communication step size -0.1 s is not a positive finite number");
    assert_eq!(fmu.step(0.19999999999999998, 0.9), fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "past the stop time 1 s");
    // None of the refusals moved the FMU.
    assert_eq!(fmu.step(0.2, 0.8), fmi2Status::fmi2OK, "{:?}", fmu.entries());
}

#[test]
fn after_initialization_only_tunable_parameters_and_inputs_can_be_set() {
    let fmu = Fmu::new("tunable");
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 0.1), fmi2Status::fmi2OK);
    assert_eq!(fmu.set("tau", 0.06), fmi2Status::fmi2Error);
    assert_logged(&fmu, fmi2Status::fmi2Error, "tau is a fixed parameter");
    assert_eq!(fmu.set("mass", 90.0), fmi2Status::fmi2Error);
    assert_eq!(fmu.set("kp", 80.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.set("u", 1.2), fmi2Status::fmi2Error);
    assert_eq!(fmu.set("M_p", f64::NAN), fmi2Status::fmi2Error);
    assert_eq!((fmu.get("tau"), fmu.get("mass"), fmu.get("kp"), fmu.get("u"), fmu.get("M_p")), (0.05, 80.0, 80.0, 0.1, 0.0));
    assert_eq!(fmu.step(0.1, 0.1), fmi2Status::fmi2OK, "the refusals left the instance steppable");
}

#[test]
fn a_fall_is_a_discard_with_the_time_of_the_fall() {
    let fmu = Fmu::new("fall");
    // Almost no muscle force against gravity, leaning 0.45 rad: it falls within tenths of a
    // second (theta_fall = 0.5 rad).
    for (name, value) in [("u", 0.01), ("kp", 0.0), ("kv", 0.0), ("theta_0", 0.45)] {
        assert_eq!(fmu.set(name, value), fmi2Status::fmi2OK, "{name}");
    }
    fmu.initialize();
    let h = 0.01;
    let mut n = 0;
    let status = loop {
        let status = fmu.step(n as f64 * h, h);
        if status != fmi2Status::fmi2OK || n > 200 {
            break status;
        }
        n += 1;
    };
    assert_eq!(status, fmi2Status::fmi2Discard, "{:?}", fmu.entries());
    assert_logged(&fmu, fmi2Status::fmi2Discard, "the body fell");
    let (mut time, mut terminated) = (f64::NAN, fmi2False);
    unsafe {
        assert_eq!(fmi2GetRealStatus(fmu.c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut time), fmi2Status::fmi2OK);
        assert_eq!(fmi2GetBooleanStatus(fmu.c, fmi2StatusKind::fmi2Terminated, &mut terminated), fmi2Status::fmi2OK);
    }
    assert_eq!(terminated, fmi2True);
    assert!(time > n as f64 * h && time <= (n + 1) as f64 * h, "fell at {time} within step {n}");
    let theta = fmu.get("theta");
    assert!(theta.is_finite() && theta >= 0.5 - 1e-6, "theta = {theta} at the fall");
    assert_eq!(fmu.step(time, h), fmi2Status::fmi2Error, "stepFailed: no further step");
    assert_eq!(unsafe { fmi2Terminate(fmu.c) }, fmi2Status::fmi2OK);
}

#[test]
fn state_restored_mid_run_continues_bit_identically_also_in_another_instance() {
    let h = 0.01;
    let reference = Fmu::new("reference");
    reference.initialize();
    let full = pulse_run(&reference, h, 100);

    let fmu = Fmu::new("rollback");
    fmu.initialize();
    let first = pulse_run(&fmu, h, 50);
    assert_eq!(first, full[..50]);
    let saved = fmu.get_state();
    let bytes = fmu.serialize(saved);
    // Go on, then roll back and go on again.
    for n in 50..80 {
        assert_eq!(fmu.step(n as f64 * h, h), fmi2Status::fmi2OK, "step {n} before the rollback");
    }
    assert_eq!(fmu.set_state(saved), fmi2Status::fmi2OK);
    let continued: Vec<u64> = (50..100)
        .map(|n| {
            let t = n as f64 * h;
            assert_eq!(fmu.set("M_p", 0.0), fmi2Status::fmi2OK);
            assert_eq!(fmu.step(t, h), fmi2Status::fmi2OK);
            fmu.get("theta").to_bits()
        })
        .collect();
    assert_eq!(continued, full[50..], "rolled-back run differs");

    // A fresh instance restored from the bytes continues identically too.
    let fresh = Fmu::new("fresh");
    let mut restored: fmi2FMUstate = null_mut();
    assert_eq!(fresh.deserialize(&bytes, &mut restored), fmi2Status::fmi2OK);
    assert_eq!(fresh.set_state(restored), fmi2Status::fmi2OK);
    let continued: Vec<u64> = (50..100)
        .map(|n| {
            assert_eq!(fresh.step(n as f64 * h, h), fmi2Status::fmi2OK);
            fresh.get("theta").to_bits()
        })
        .collect();
    assert_eq!(continued, full[50..], "deserialized run differs");
    fresh.free_state(restored);
    fmu.free_state(saved);
}

#[test]
fn instances_in_parallel_threads_give_bit_identical_results() {
    let sequential = {
        let fmu = Fmu::new("sequential");
        fmu.initialize();
        pulse_run(&fmu, 0.01, 60)
    };
    let parallel: Vec<Vec<u64>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..8)
            .map(|k| {
                scope.spawn(move || {
                    let fmu = Fmu::new(&format!("thread {k}"));
                    fmu.initialize();
                    pulse_run(&fmu, 0.01, 60)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (k, run) in parallel.iter().enumerate() {
        assert_eq!(run, &sequential, "thread {k}");
    }
}

#[test]
fn status_queries_and_cancel_step_follow_the_standard() {
    let fmu = Fmu::new("status");
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 0.05), fmi2Status::fmi2OK);
    let (mut status, mut real, mut int, mut flag, mut text) = (fmi2Status::fmi2OK, f64::NAN, 0, fmi2True, null());
    unsafe {
        assert_eq!(fmi2GetRealStatus(fmu.c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut real), fmi2Status::fmi2OK);
        assert_eq!(real, 0.05);
        assert_eq!(fmi2GetBooleanStatus(fmu.c, fmi2StatusKind::fmi2Terminated, &mut flag), fmi2Status::fmi2OK);
        assert_eq!(flag, fmi2False, "standing, not fallen");
        // Kinds that only exist for asynchronous steps: fmi2Discard with the reason.
        assert_eq!(fmi2GetStatus(fmu.c, fmi2StatusKind::fmi2DoStepStatus, &mut status), fmi2Status::fmi2Discard);
        assert_eq!(fmi2GetIntegerStatus(fmu.c, fmi2StatusKind::fmi2PendingStatus, &mut int), fmi2Status::fmi2Discard);
        assert_eq!(fmi2GetStringStatus(fmu.c, fmi2StatusKind::fmi2PendingStatus, &mut text), fmi2Status::fmi2Discard);
        assert_eq!(fmi2GetRealStatus(fmu.c, fmi2StatusKind(7), &mut real), fmi2Status::fmi2Discard);
        assert_eq!(fmi2GetRealStatus(fmu.c, fmi2StatusKind::fmi2LastSuccessfulTime, null_mut()), fmi2Status::fmi2Error);
        assert_eq!(fmi2CancelStep(fmu.c), fmi2Status::fmi2Error);
    }
    assert_logged(&fmu, fmi2Status::fmi2Discard, "fmi2DoStepStatus (kind 0) is not provided by fmi2GetStatus");
    assert_logged(&fmu, fmi2Status::fmi2Discard, "an unknown status kind (kind 7)");
    assert_logged(&fmu, fmi2Status::fmi2Error, "argument value is NULL");
    assert_logged(&fmu, fmi2Status::fmi2Error, "fmi2CancelStep: illegal call sequence in state stepComplete (fmi2DoStep never returns fmi2Pending");
    assert!(text.is_null());
    // None of this disturbed the run.
    assert_eq!(fmu.step(0.05, 0.05), fmi2Status::fmi2OK);
}
