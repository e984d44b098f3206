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
    let (status, reference, _) = pushed(1e-14);
    assert_eq!(status, fmi2Status::fmi2OK);
    for tolerance in [1e-15, 1e-20, 1e-300] {
        let (status, theta, fmu) = pushed(tolerance);
        assert_eq!(status, fmi2Status::fmi2Warning, "tolerance {tolerance:e}");
        fmu.assert_logged(fmi2Status::fmi2Warning, &["fmi2SetupExperiment: tolerance", "1e-14"]);
        assert_eq!(theta.to_bits(), reference.to_bits(), "tolerance {tolerance:e}: run at 1e-14");
    }
}
