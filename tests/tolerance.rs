//! The tolerance an importer passes means what it says: the reference
//! push's theta is within a stated factor of `rtol` of its motion from 1e-2 to 1e-8, and a
//! tolerance the integrator cannot honour is capped with a warning in the FMI log.
//!
//! Before the error weights followed each state's motion (`simulation::error_scales`),
//! they were `1e-3 rtol + rtol |x|`: a CE length of 0.094 l_m0 moving by 3e-4 was held 300
//! times more loosely than the sway, and tolerance 1e-2 gave a peak sway 31 % off
//! (error / (rtol peak): 31, 8.3, 9.2, 1.2 at 1e-2 .. 1e-5).

use reflex_stance::fmi2::ffi::*;
use reflex_model::rhs::THETA;
use reflex_model::{Inputs, Params};
use reflex_sim::simulation::{Simulation, SimulationSettings, LOOSEST_TOLERANCE, TIGHTEST_TOLERANCE};
mod robust_common;
use robust_common::Fmu;

/// The bound of this file: error / peak <= FACTOR * rtol (measured: at most 0.82, at 1e-2).
const FACTOR: f64 = 2.0;

/// theta every 1 ms of the reference push (kp = 50, kv = 10, M_p = 10 N.m on [1, 1.1) s,
/// 10 s), stepped as fmpy steps the FMU.
fn reference_push(rtol: f64) -> Vec<f64> {
    let params = Params { kp: 50.0, kv: 10.0, ..Params::default() };
    let mut sim = Simulation::new(params, SimulationSettings { rtol, ..SimulationSettings::default() }).unwrap();
    let mut theta = vec![sim.state()[THETA]];
    for k in 1..=10_000 {
        let t_start = (k - 1) as f64 * 1e-3;
        let m_p = if (1.0..1.1).contains(&(t_start + 1e-9)) { 10.0 } else { 0.0 };
        sim.set_inputs(Inputs { m_p, ..Inputs::default() }).unwrap();
        sim.advance(k as f64 * 1e-3).unwrap();
        theta.push(sim.state()[THETA]);
    }
    theta
}

fn jitcdde_theta() -> Vec<f64> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/resources/reference/pulse_kp50_kv10.csv")).unwrap();
    let mut lines = text.lines();
    let column = lines.next().unwrap().split(',').position(|c| c == "theta").unwrap();
    lines.map(|l| l.split(',').nth(column).unwrap().parse().unwrap()).collect()
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn peak(theta: &[f64]) -> f64 {
    theta.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
}

#[test]
fn the_error_is_within_twice_the_tolerance_of_the_motion_from_1e_2_to_1e_8() {
    // The reference: our tightest tolerance, itself checked against the independent jitcdde
    // trajectory (accurate to 1.4e-9 of the peak: resources/reference/README.md).
    let reference = reference_push(TIGHTEST_TOLERANCE);
    let motion = peak(&reference);
    let against_jitcdde = max_difference(&reference, &jitcdde_theta()) / motion;
    assert!(against_jitcdde < 2e-9, "the tight run is {against_jitcdde:e} of the peak from jitcdde");
    let mut report = Vec::new();
    for k in 2..=8 {
        let rtol = 10f64.powi(-k);
        let relative = max_difference(&reference_push(rtol), &reference) / motion;
        report.push(format!("rtol {rtol:e}: error {relative:.2e} of the peak ({:.2} rtol)", relative / rtol));
        assert!(relative <= FACTOR * rtol, "{}", report.join("\n"));
    }
    eprintln!("{}", report.join("\n"));
}

/// Peak |theta| of the reference push through the C API at `tolerance`, with the status of
/// fmi2SetupExperiment and the instance (for its log).
fn pushed_through_the_fmu(tolerance: f64) -> (fmi2Status, f64, Fmu) {
    let fmu = Fmu::with_logging("tolerance", true);
    assert_eq!(fmu.set("kp", 50.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.set("kv", 10.0), fmi2Status::fmi2OK);
    let status = fmu.setup(tolerance, None);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
    let mut peak = 0.0f64;
    for k in 0..10_000 {
        let t = k as f64 * 1e-3;
        let m_p = if (1.0..1.1).contains(&(t + 1e-9)) { 10.0 } else { 0.0 };
        assert_eq!(fmu.set("M_p", m_p), fmi2Status::fmi2OK);
        assert_eq!(fmu.step(t, 1e-3), fmi2Status::fmi2OK, "{}", fmu.last_message());
        peak = peak.max(fmu.get("theta").abs());
    }
    (status, peak, fmu)
}

#[test]
fn tolerance_1e_2_gives_the_reference_push_its_peak_sway_within_2_percent() {
    // The call: fmi2SetupExperiment(tolerance = 1e-2) gave 2.145e-3 rad instead of
    // jitcdde's 1.663e-3 (31 % off), silently.
    let expected = peak(&jitcdde_theta());
    let (status, sway, _) = pushed_through_the_fmu(1e-2);
    assert_eq!(status, fmi2Status::fmi2OK);
    assert!((sway - expected).abs() <= 2e-2 * expected, "peak sway {sway:e} rad at tolerance 1e-2, jitcdde {expected:e}");
}

#[test]
fn tolerances_outside_what_is_honoured_are_capped_with_a_warning_that_says_why() {
    for (tolerance, cap, reason) in [(2e-2, LOOSEST_TOLERANCE, "set by the delay"), (1e-13, TIGHTEST_TOLERANCE, "rounding floor")] {
        let (status, sway, fmu) = pushed_through_the_fmu(tolerance);
        assert_eq!(status, fmi2Status::fmi2Warning, "tolerance {tolerance:e}");
        fmu.assert_logged(fmi2Status::fmi2Warning, &["fmi2SetupExperiment: tolerance", reason, &format!("{cap:e}")]);
        let (capped_status, at_cap, _) = pushed_through_the_fmu(cap);
        assert_eq!(capped_status, fmi2Status::fmi2OK, "the bound {cap:e} itself is honoured");
        assert_eq!(sway.to_bits(), at_cap.to_bits(), "tolerance {tolerance:e} runs at {cap:e}");
    }
}
