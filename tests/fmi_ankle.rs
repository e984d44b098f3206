//! ReflexAnkle.fmu through the exported symbols (the same library as ReflexStance.fmu,
//! instantiated with the ankle's GUID): instances and FMU states of the two models are told
//! apart, bad input is refused with the reason logged, the moment is a direct feedthrough of
//! the angle, states continue bit for bit across serialization, and instances in parallel
//! threads give the single-threaded results.

mod robust_common;

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use robust_common::*;
use std::ptr::null_mut;

/// Drives `fmu` from step `k0` to `k1` (1 ms) with theta(t) = 0.01 sin(5 t) as Taylor
/// polynomials (value, first and second derivative at each point); returns M_mus after each.
fn drive(fmu: &Fmu, k0: usize, k1: usize) -> Vec<f64> {
    let h = 1e-3;
    let (theta, omega) = (ankle_vr("theta"), ankle_vr("omega"));
    (k0..k1)
        .map(|k| {
            let t = k as f64 * h;
            let (s, c) = (5.0 * t).sin_cos();
            unsafe {
                assert_eq!(fmi2SetReal(fmu.c, [theta, omega].as_ptr(), 2, [0.01 * s, 0.05 * c].as_ptr()), fmi2Status::fmi2OK);
                let status = fmi2SetRealInputDerivatives(fmu.c, [theta, omega, theta].as_ptr(), 3, [1, 1, 2].as_ptr(), [0.05 * c, -0.25 * s, -0.25 * s].as_ptr());
                assert_eq!(status, fmi2Status::fmi2OK, "{:?}", fmu.entries());
            }
            assert_eq!(fmu.step(t, h), fmi2Status::fmi2OK, "{:?}", fmu.entries());
            fmu.get("M_mus")
        })
        .collect()
}

fn started(name: &str, kp: f64) -> Fmu {
    let fmu = Fmu::ankle(name);
    assert_eq!(fmu.set("kp", kp), fmi2Status::fmi2OK);
    fmu.initialize();
    fmu
}

#[test]
fn instances_and_states_of_the_two_models_are_told_apart() {
    let (ankle, stance) = (started("ankle", 50.0), Fmu::new("stance"));
    stance.initialize();
    assert_eq!(ankle.state_name(), "stepComplete");
    let ankle_state = ankle.get_state();
    let stance_state = stance.get_state();
    // Each refuses the other's state (a different layout), saying why, and is unharmed.
    assert_eq!(stance.set_state(ankle_state), fmi2Status::fmi2Error);
    stance.assert_logged(fmi2Status::fmi2Error, &["fmi2SetFMUstate", "an FMU state of the other model this library hosts"]);
    assert_eq!(ankle.set_state(stance_state), fmi2Status::fmi2Error);
    ankle.assert_logged(fmi2Status::fmi2Error, &["fmi2SetFMUstate", "an FMU state of the other model this library hosts"]);
    // Serialized: the GUID in the blob says which FMU it belongs to.
    let bytes = ankle.serialize(ankle_state);
    let mut slot = null_mut();
    assert_eq!(stance.deserialize(&bytes, &mut slot), fmi2Status::fmi2Error);
    stance.assert_logged(fmi2Status::fmi2Error, &["different FMU", ANKLE_GUID]);
    assert!(slot.is_null());
    ankle.free_state(ankle_state);
    stance.free_state(stance_state);
    assert_eq!(ankle.step(0.0, 1e-3), fmi2Status::fmi2OK);
    assert_eq!(stance.step(0.0, 1e-3), fmi2Status::fmi2OK);
    // The stance's variables are not the ankle's: vr of the stance's M_p is the ankle's
    // theta, and a vr beyond the ankle's table is unknown.
    let beyond = reflex_sim::ankle::VARIABLES.len() as u32;
    let mut value = 0.0;
    assert_eq!(unsafe { fmi2GetReal(ankle.c, &beyond, 1, &mut value) }, fmi2Status::fmi2Error);
    ankle.assert_logged(fmi2Status::fmi2Error, &["value reference"]);
}

#[test]
fn bad_input_is_refused_with_the_reason_and_changes_nothing() {
    let fmu = started("bad", 50.0);
    assert_eq!(fmu.set("theta", f64::NAN), fmi2Status::fmi2Error);
    fmu.assert_logged(fmi2Status::fmi2Error, &["theta", "not a finite number"]);
    let theta = ankle_vr("theta");
    let status = unsafe { fmi2SetRealInputDerivatives(fmu.c, &theta, 1, &3, &1.0) };
    assert_eq!(status, fmi2Status::fmi2Error);
    fmu.assert_logged(fmi2Status::fmi2Error, &["theta", "order 3"]);
    let m = ankle_vr("M_mus");
    let status = unsafe { fmi2SetRealInputDerivatives(fmu.c, &m, 1, &1, &1.0) };
    assert_eq!(status, fmi2Status::fmi2Error);
    fmu.assert_logged(fmi2Status::fmi2Error, &["M_mus", "not an input"]);
    assert_eq!(fmu.set("tau", 0.06), fmi2Status::fmi2Error);
    fmu.assert_logged(fmi2Status::fmi2Error, &["tau"]);
    // Nothing changed: upright, at rest, the moment exactly zero.
    assert_eq!(fmu.state_name(), "stepComplete");
    assert_eq!(fmu.step(0.0, 0.1), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("M_mus"), 0.0);
}

#[test]
fn the_moment_follows_an_angle_set_at_the_same_point() {
    let fmu = started("feedthrough", 50.0);
    assert_eq!(fmu.step(0.0, 0.01), fmi2Status::fmi2OK);
    let (f_sol, m0) = (fmu.get("F_sol"), fmu.get("M_mus"));
    assert_eq!(m0, 0.0);
    assert_eq!(fmu.set("theta", 0.01), fmi2Status::fmi2OK);
    // Stretched by r theta = 0.4 mm, the soleus tendon pulls harder at once; the CE has not
    // moved yet (its state is the same), so the moment is the tendons' alone.
    assert!(fmu.get("F_sol") > f_sol + 100.0);
    let m = fmu.get("M_mus");
    assert!(m < -20.0, "{m}");
    let mut dm = 0.0;
    assert_eq!(unsafe { fmi2GetRealOutputDerivatives(fmu.c, &ankle_vr("M_mus"), 1, &1, &mut dm) }, fmi2Status::fmi2OK);
    assert!(dm.is_finite());
}

#[test]
fn a_serialized_state_continues_bit_for_bit_in_another_instance() {
    let first = started("first", 50.0);
    drive(&first, 0, 120);
    let bytes = first.snapshot_bytes();
    let straight = drive(&first, 120, 200);
    let second = started("second", 50.0);
    let mut slot = null_mut();
    assert_eq!(second.deserialize(&bytes, &mut slot), fmi2Status::fmi2OK, "{:?}", second.entries());
    assert_eq!(second.set_state(slot), fmi2Status::fmi2OK);
    second.free_state(slot);
    // Bit for bit: the reflexes after the restore read the input pieces received before the
    // snapshot (tau = 50 ms reaches back across it), so those are in the blob.
    assert_eq!(drive(&second, 120, 200), straight);
    assert!(straight.iter().any(|&m| m != 0.0));
}

#[test]
fn instances_in_parallel_threads_give_the_single_threaded_results() {
    let gains = [20.0, 50.0, 80.0, 110.0];
    let alone: Vec<Vec<f64>> = gains.iter().map(|&kp| drive(&started("alone", kp), 0, 300)).collect();
    let threads: Vec<_> = gains.iter().map(|&kp| std::thread::spawn(move || drive(&started("thread", kp), 0, 300))).collect();
    for (thread, expected) in threads.into_iter().zip(&alone) {
        assert_eq!(&thread.join().unwrap(), expected);
    }
    assert_ne!(alone[0], alone[3], "the gains matter");
}

#[test]
fn every_truncation_and_bit_flip_of_an_ankle_blob_is_refused_with_its_reason() {
    // As tests/fmi_state_blob.rs does for the stance model: the CRC-32 catches every single
    // bit flip, the length fields every truncation; each is refused, logged, and leaves the
    // slot empty. A blob with its input history (past the delay).
    let source = started("source", 50.0);
    drive(&source, 0, 120);
    let blob = source.snapshot_bytes();
    let target = started("target", 50.0);
    let refused = |bytes: &[u8]| {
        target.clear_log();
        let mut slot = null_mut();
        let status = target.deserialize(bytes, &mut slot);
        status == fmi2Status::fmi2Error && slot.is_null() && target.logged(fmi2Status::fmi2Error, &["fmi2DeSerializeFMUstate", "refused"])
    };
    let truncations = (0..blob.len()).filter(|&n| !refused(&blob[..n])).count();
    assert_eq!(truncations, 0, "of {} truncations", blob.len());
    let mut flipped = blob.clone();
    let mut accepted = 0;
    // Every bit of the header and checksum, and a fixed stride through the payload.
    let bits: Vec<usize> = (0..8 * 64).chain((8 * 64..8 * blob.len()).step_by(97)).filter(|&b| b < 8 * blob.len()).collect();
    for &bit in &bits {
        flipped[bit / 8] ^= 1 << (bit % 8);
        accepted += usize::from(!refused(&flipped));
        flipped[bit / 8] ^= 1 << (bit % 8);
    }
    assert_eq!(accepted, 0, "of {} bit flips", bits.len());
    // Unharmed: the intact blob still restores.
    let mut slot = null_mut();
    assert_eq!(target.deserialize(&blob, &mut slot), fmi2Status::fmi2OK);
    target.free_state(slot);
    eprintln!("ankle blob of {} bytes: {} truncations and {} bit flips refused", blob.len(), blob.len(), bits.len());
}
