//! The FMU through its C API on calls beyond the happy path (second beyond-paper probe):
//! each test is a case the probe found wrong, with the reason it failed before the fix.

use reflex_stance::fmi2::ffi::*;
mod robust_common;
use robust_common::Fmu;

/// theta after a 5 N.m push of 0.1 s and 0.1 s more, at `tolerance`, with the status of
/// fmi2SetupExperiment and the log.
fn pushed(tolerance: f64) -> (fmi2Status, f64, Fmu) {
    let fmu = Fmu::with_logging("tolerance", true);
    let status = fmu.setup(tolerance, None);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
    assert_eq!(fmu.set("M_p", 5.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.0, 0.1), fmi2Status::fmi2OK, "{}", fmu.last_message());
    assert_eq!(fmu.set("M_p", 0.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.1, 0.1), fmi2Status::fmi2OK, "{}", fmu.last_message());
    let theta = fmu.get("theta");
    (status, theta, fmu)
}

#[test]
fn a_tolerance_below_what_doubles_resolve_is_raised_with_a_warning() {
    // Probe: tolerance 1e-20 took 0.5 s of CPU for 0.2 s simulated (the error estimate
    // cannot fall below rounding, so the steps shrink towards nothing: `simulate --rtol
    // 1e-20` made 6.5e6 steps per simulated second, 109 s for the 10 s experiment), and
    // 1e-300 ended the first step with fmi2Discard.
    // The bound itself is measured (crates/sim/src/simulation.rs, TIGHTEST_TOLERANCE): 1e-12.
    let (status, reference, _) = pushed(1e-12);
    assert_eq!(status, fmi2Status::fmi2OK);
    for tolerance in [1e-13, 1e-15, 1e-20, 1e-300] {
        let (status, theta, fmu) = pushed(tolerance);
        assert_eq!(status, fmi2Status::fmi2Warning, "tolerance {tolerance:e}");
        fmu.assert_logged(fmi2Status::fmi2Warning, &["fmi2SetupExperiment: tolerance", "1e-12"]);
        assert_eq!(theta.to_bits(), reference.to_bits(), "tolerance {tolerance:e}: run at 1e-12");
    }
}

#[test]
fn a_step_below_the_resolution_of_the_time_says_so_and_changes_nothing() {
    // Probe: at startTime = 1e15 s a 1 ms step was refused as "communication step size
    // 0.001 s is not a positive finite number" (it is both): 1e15 + 1e-3 rounds to 1e15.
    let fmu = Fmu::with_logging("resolution", true);
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 1.0), fmi2Status::fmi2OK);
    let before = fmu.snapshot_bytes();
    assert_eq!(fmu.step(1.0, 1e-20), fmi2Status::fmi2Error);
    let message = fmu.last_message();
    assert!(message.contains("below the resolution of the time 1e0 s") && message.contains("1e-20"), "{message}");
    assert!(!message.contains("not a positive finite number"), "{message}");
    assert_eq!(fmu.snapshot_bytes(), before, "the refused step changed the state");
    assert_eq!(fmu.step(1.0, 1e-3), fmi2Status::fmi2OK, "{}", fmu.last_message());
}

#[test]
fn the_saturated_kp_min_message_says_no_fold_gain_once() {
    // Probe: "kp_min is unavailable: there is no fold gain: the reflexes have no effect at
    // the equilibrium (...); there is no fold gain (lambda_re, ...)".
    let fmu = Fmu::with_logging("saturated", true);
    assert_eq!(fmu.set("kf", 2e-4), fmi2Status::fmi2OK);
    fmu.initialize();
    let (status, kp_min) = fmu.try_get("kp_min");
    assert!(status == fmi2Status::fmi2OK && kp_min.is_nan(), "kp_min = {kp_min} with {status:?}");
    let message = fmu.last_message();
    assert_eq!(message.matches("no fold gain").count(), 1, "{message}");
    assert!(message.contains("kp_min") && message.contains("the excitation is clipped"), "{message}");
}

#[test]
fn huge_values_are_written_in_exponent_form_in_the_messages() {
    // Probe: fmi2SetReal(u = 1e308) was refused with "parameter u = 1000...000 (309
    // digits) is out of range", and kp_min at kf = 1e308 named kf the same way.
    let fmu = Fmu::with_logging("huge", true);
    assert_eq!(fmu.set("u", 1e308), fmi2Status::fmi2Error);
    let message = fmu.last_message();
    assert!(message.contains("u = 1e308 is out of range") && message.len() < 200, "{message}");
    assert_eq!(fmu.set("tau", 1e300), fmi2Status::fmi2Error);
    let message = fmu.last_message();
    assert!(message.contains("tau = 1e300 s") && message.len() < 200, "{message}");
    assert_eq!(fmu.set("kf", 1e308), fmi2Status::fmi2OK);
    fmu.initialize();
    assert_eq!(fmu.try_get("kp_min").0, fmi2Status::fmi2OK);
    let message = fmu.last_message();
    assert!(message.contains("kf = 1e308 1/N") && message.len() < 300, "{message}");
}
