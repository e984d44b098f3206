//! Numerical faults through the exported symbols: a push that makes the body fall, gains
//! far outside the physiological range, tau = 0, tau at the allocated maximum, a muscle
//! switching off, a communication step of 1e6 s. In every case the FMU either integrates
//! or returns fmi2Discard with fmi2LastSuccessfulTime at the last good time and a logged
//! reason; no output is ever NaN, no step is endless (the integrator's max_steps bounds
//! the work of one fmi2DoStep), and the status functions answer as the standard says.

mod robust_common;

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use robust_common::*;
use std::time::Instant;

const OUTPUTS: [&str; 9] = ["theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus"];

/// How a run ended.
#[derive(Debug)]
struct Run {
    /// theta after each completed step.
    thetas: Vec<f64>,
    /// Smallest activation of either muscle seen.
    min_activation: f64,
    /// (last successful time, logged reason) of a discarded step.
    discarded: Option<(f64, String)>,
}

/// Reads all outputs, which must be there and finite (also in stepFailed).
fn outputs(fmu: &Fmu) -> [f64; 9] {
    let mut values = [0.0; 9];
    for (value, name) in values.iter_mut().zip(OUTPUTS) {
        let (status, v) = fmu.try_get(name);
        assert_eq!(status, fmi2Status::fmi2OK, "{name} in {}: {:?}", fmu.state_name(), fmu.entries().last());
        assert!(v.is_finite(), "{name} = {v}");
        *value = v;
    }
    values
}

/// Steps of `h` from t = 0 up to `end`, with the moment `push(t)`; checks every status and
/// every output, and what a discard says.
fn run(fmu: &Fmu, h: f64, end: f64, push: impl Fn(f64) -> f64) -> Run {
    let mut run = Run { thetas: Vec::new(), min_activation: f64::INFINITY, discarded: None };
    let steps = (end / h).round() as usize;
    for n in 0..steps {
        let t = n as f64 * h;
        assert_eq!(fmu.set("M_p", push(t)), fmi2Status::fmi2OK);
        fmu.clear_log();
        let status = fmu.step(t, h);
        let values = outputs(fmu);
        match status {
            fmi2Status::fmi2OK => {
                assert_eq!(fmu.last_successful_time(), t + h);
                run.thetas.push(values[0]);
                run.min_activation = run.min_activation.min(values[2]).min(values[3]);
            }
            fmi2Status::fmi2Discard => {
                let time = fmu.last_successful_time();
                assert!(time >= t && time <= t + h, "last successful time {time} outside the step [{t}, {}]", t + h);
                let reason = fmu.entries().iter().find(|e| e.status == fmi2Status::fmi2Discard).map(|e| e.message.clone());
                let reason = reason.unwrap_or_else(|| panic!("fmi2Discard without a reason: {:?}", fmu.entries()));
                assert!(reason.starts_with("fmi2DoStep: step to t = "), "{reason}");
                assert_eq!(fmu.state_name(), "stepFailed");
                // Only a fall sets fmi2Terminated.
                let mut terminated = fmi2False;
                let s = unsafe { fmi2GetBooleanStatus(fmu.c, fmi2StatusKind::fmi2Terminated, &mut terminated) };
                assert_eq!(s, fmi2Status::fmi2OK);
                assert_eq!(terminated == fmi2True, reason.contains("the body fell"), "{reason}");
                assert_eq!(fmu.step(time, h), fmi2Status::fmi2Error, "no step after a discard");
                run.discarded = Some((time, reason));
                break;
            }
            other => panic!("fmi2DoStep at t = {t} returned {other:?}: {:?}", fmu.entries()),
        }
    }
    run
}

fn instance_with(name: &str, params: &[(&str, f64)]) -> Fmu {
    let fmu = Fmu::new(name);
    for &(param, value) in params {
        assert_eq!(fmu.set(param, value), fmi2Status::fmi2OK, "{param} = {value}: {:?}", fmu.entries());
    }
    fmu
}

#[test]
fn a_large_push_makes_the_body_fall_and_is_a_discard_at_the_time_of_the_fall() {
    let fmu = instance_with("push", &[]);
    fmu.initialize();
    let run = run(&fmu, 0.01, 5.0, |t| if t < 0.5 { 400.0 } else { 0.0 });
    let (time, reason) = run.discarded.expect("a 400 N.m push for 0.5 s topples the body");
    assert!(reason.contains("the body fell"), "{reason}");
    assert!(time > 0.05 && time < 5.0);
    let theta = fmu.get("theta");
    assert!((0.5..0.6).contains(&theta), "theta at the fall {theta} (theta_fall = 0.5 rad)");
    // The status functions in stepFailed: fmi2GetStatus has no asynchronous step to
    // report (fmi2Discard, as the standard allows for a status that is not available),
    // fmi2CancelStep is illegal (only in stepInProgress), fmi2Terminate is legal.
    let mut status = fmi2Status::fmi2OK;
    unsafe {
        assert_eq!(fmi2GetStatus(fmu.c, fmi2StatusKind::fmi2DoStepStatus, &mut status), fmi2Status::fmi2Discard);
        assert_eq!(fmi2CancelStep(fmu.c), fmi2Status::fmi2Error);
        fmu.assert_logged(fmi2Status::fmi2Error, &["fmi2CancelStep: illegal call sequence in state stepFailed"]);
        assert_eq!(fmi2Terminate(fmu.c), fmi2Status::fmi2OK);
    }
    outputs(&fmu);
}

#[test]
fn gains_far_outside_the_physiological_range_integrate_or_discard_with_a_reason() {
    for (name, value) in [("kp", 1e6), ("kv", -1e3), ("kf", 1e-2), ("kp", -1e6), ("kv", 1e5)] {
        let fmu = instance_with(&format!("{name} = {value}"), &[(name, value)]);
        assert_eq!(fmu.setup(1e-6, None), fmi2Status::fmi2OK);
        assert_eq!(unsafe { fmi2EnterInitializationMode(fmu.c) }, fmi2Status::fmi2OK);
        let status = unsafe { fmi2ExitInitializationMode(fmu.c) };
        if status != fmi2Status::fmi2OK {
            // No upright equilibrium for these gains: an error with the reason.
            assert_eq!(status, fmi2Status::fmi2Error);
            fmu.assert_logged(fmi2Status::fmi2Error, &["fmi2ExitInitializationMode: initialization failed"]);
            eprintln!("{name} = {value}: {}", fmu.entries().last().unwrap().message);
            continue;
        }
        let start = Instant::now();
        let run = run(&fmu, 0.01, 3.0, |t| if (0.1..0.2).contains(&t) { 10.0 } else { 0.0 });
        eprintln!(
            "{name} = {value}: {} steps OK, {:?} ({:.2} s wall)",
            run.thetas.len(),
            run.discarded.as_ref().map(|(t, r)| (t, &r[..r.len().min(120)])),
            start.elapsed().as_secs_f64()
        );
    }
    // The same gains set mid-run (they are tunable) from a standing body.
    for (name, value) in [("kp", 1e6), ("kv", -1e3), ("kf", 1e-2)] {
        let fmu = instance_with(&format!("{name} = {value} mid-run"), &[]);
        fmu.initialize();
        assert_eq!(fmu.step(0.0, 0.5), fmi2Status::fmi2OK);
        let status = fmu.set(name, value);
        assert!(status == fmi2Status::fmi2OK || fmu.logged(fmi2Status::fmi2Error, &[name]), "{status:?} {:?}", fmu.entries());
        for n in 0..100 {
            let t = 0.5 + n as f64 * 0.01;
            let status = fmu.step(fmu.last_successful_time(), 0.01);
            outputs(&fmu);
            if status != fmi2Status::fmi2OK {
                assert_eq!(status, fmi2Status::fmi2Discard, "at {t}: {:?}", fmu.entries());
                break;
            }
        }
    }
}

#[test]
fn tau_zero_integrates_as_the_limit_of_small_delays() {
    // tau = 0 is an ODE; its trajectory must be the limit of tau -> 0 (compared with
    // tau = 1e-4 s, whose difference is O(tau)), not a special case that goes wrong.
    let push = |t: f64| if (0.1..0.2).contains(&t) { 10.0 } else { 0.0 };
    let zero = instance_with("tau 0", &[("tau", 0.0)]);
    zero.initialize();
    let small = instance_with("tau 1e-4", &[("tau", 1e-4)]);
    small.initialize();
    let (a, b) = (run(&zero, 0.01, 2.0, push), run(&small, 0.01, 2.0, push));
    assert!(a.discarded.is_none() && b.discarded.is_none(), "{:?} {:?}", a.discarded, b.discarded);
    let peak = a.thetas.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    let difference = a.thetas.iter().zip(&b.thetas).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(peak > 1e-4, "the push moved the body: peak {peak}");
    assert!(difference < 0.02 * peak, "tau = 0 vs 1e-4: max difference {difference}, peak {peak}");
}

#[test]
fn tau_at_the_allocated_maximum_runs_past_one_delay_and_beyond_is_refused() {
    let fmu = instance_with("tau 1", &[("tau", 1.0)]);
    fmu.initialize();
    let run = run(&fmu, 0.01, 4.0, |t| if (0.1..0.2).contains(&t) { 10.0 } else { 0.0 });
    // With a 1 s reflex delay the upright posture is unstable: it may fall, but only after
    // the delayed reflex has acted (the history of a whole delay was used).
    let reached = run.discarded.as_ref().map_or(4.0, |(t, _)| *t);
    assert!(reached > 1.5, "stopped at {reached}: {:?}", run.discarded);
    eprintln!("tau = 1 s: {} steps, {:?}", run.thetas.len(), run.discarded);
    let over = Fmu::new("tau over");
    assert_eq!(over.set("tau", 1.0 + 1e-9), fmi2Status::fmi2Error);
    over.assert_logged(fmi2Status::fmi2Error, &["exceeds the history this instance allocates (1 s)"]);
}

#[test]
fn muscles_switching_off_beyond_the_hopf_curve_never_give_nan() {
    // kp = 1000, kv = 10: far beyond the Hopf curve; the oscillation grows until the
    // activations hit their floor (a muscle switches off) and the body falls.
    let fmu = instance_with("clonus", &[("kp", 1000.0), ("kv", 10.0)]);
    fmu.initialize();
    let start = Instant::now();
    let run = run(&fmu, 0.01, 20.0, |t| if (0.1..0.2).contains(&t) { 10.0 } else { 0.0 });
    let a_min = fmu.get("a_min");
    assert!(run.min_activation < 10.0 * a_min, "no muscle switched off: min activation {}", run.min_activation);
    eprintln!(
        "clonus: {} steps OK, min activation {:.2e}, {:?}, {:.2} s wall",
        run.thetas.len(),
        run.min_activation,
        run.discarded,
        start.elapsed().as_secs_f64()
    );
}

#[test]
fn a_communication_step_of_a_million_seconds_returns_with_a_clear_status() {
    let fmu = Fmu::new("huge step");
    fmu.initialize();
    let start = Instant::now();
    let status = fmu.step(0.0, 1e6);
    let wall = start.elapsed();
    let time = fmu.last_successful_time();
    outputs(&fmu);
    match status {
        fmi2Status::fmi2OK => assert_eq!(time, 1e6),
        fmi2Status::fmi2Discard => {
            assert!(time > 0.0 && time < 1e6);
            fmu.assert_logged(fmi2Status::fmi2Discard, &["fmi2DoStep: step to t = 1000000 s discarded at t = ", "steps without reaching"]);
            let mut terminated = fmi2True;
            unsafe { fmi2GetBooleanStatus(fmu.c, fmi2StatusKind::fmi2Terminated, &mut terminated) };
            assert_eq!(terminated, fmi2False, "not a fall: the master may roll back and take smaller steps");
        }
        other => panic!("{other:?}: {:?}", fmu.entries()),
    }
    eprintln!("doStep(0, 1e6): {status:?}, last successful time {time} s, {:.2} s wall", wall.as_secs_f64());
}
