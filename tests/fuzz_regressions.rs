//! Every input kept in `fuzz/regressions/TARGET/` (findings of the fuzzers, fixed),
//! replayed through the same property the fuzz target checks (`fuzz/src/checks.rs`), and
//! one explicit test per fixed finding.

#[path = "../fuzz/src/checks.rs"]
mod checks;
mod robust_common;

use reflex_stance::fmi2::ffi::*;
use robust_common::*;
use std::path::Path;

#[test]
fn every_kept_regression_input_passes_its_property() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    let mut replayed = 0;
    for (target, check) in checks::TARGETS {
        let dir = root.join(target);
        let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())).flatten().map(|e| e.path()).collect();
        files.sort();
        for file in files {
            let input = std::fs::read(&file).unwrap();
            if std::panic::catch_unwind(|| check(&input)).is_err() {
                panic!("{} fails again", file.display());
            }
            replayed += 1;
        }
    }
    assert!(replayed >= 6, "only {replayed} regression inputs found");
}

#[test]
fn xml_escape_gives_well_formed_text_for_controls_and_whitespace() {
    use reflex_sim::model_description::xml_escape;
    // Found by fuzzing: control characters went through raw (not well-formed XML), and a
    // raw newline in an attribute reads back as a space.
    assert_eq!(xml_escape("a\tb\nc\rd"), "a&#9;b&#10;c&#13;d");
    assert_eq!(xml_escape("\u{0}\u{1}\u{1F}\u{FFFE}\u{FFFF}"), "\u{FFFD}".repeat(5));
    assert_eq!(xml_escape("<&>\"'"), "&lt;&amp;&gt;&quot;&apos;");
    assert_eq!(xml_escape("ümlaut \u{10FFFF}"), "ümlaut \u{10FFFF}");
    checks::model_description_attributes_are_well_formed();
}

#[test]
fn a_checksummed_state_with_a_nan_solver_time_is_refused() {
    // Found by fuzzing fmi2DeSerializeFMUstate behind a valid frame: such a state was
    // accepted, and the next fmi2DoStep handed NaN to fmi2LastSuccessfulTime.
    let fmu = Fmu::new("nan time");
    fmu.initialize();
    let good = fmu.snapshot_bytes();
    let before = fmu.snapshot_bytes();
    let mut data = reflex_stance::engine::state::decode_for::<reflex_stance::engine::InstanceData>(&good, reflex_stance::fmi2::GUID).unwrap();
    assert!(data.check_consistent().is_ok());
    // The solver time is the first field of the solver; find its 8 bytes (0.0) in the
    // payload after the simulation's parameters by re-encoding with a marker value.
    let header = 12 + reflex_stance::fmi2::GUID.len() + 8;
    let payload = &good[header..good.len() - 4];
    let marker = 0.0f64.to_le_bytes();
    let mut rejected = 0;
    for at in 0..payload.len() - 8 {
        if payload[at..at + 8] != marker {
            continue;
        }
        let mut changed = payload.to_vec();
        changed[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        let Ok(decoded) = reflex_stance::engine::state::decode_for::<reflex_stance::engine::InstanceData>(&checks::framed(&changed), reflex_stance::fmi2::GUID) else { continue };
        let mut slot = std::ptr::null_mut();
        let status = fmu.deserialize(&checks::framed(&changed), &mut slot);
        if decoded.check_consistent().is_err() {
            assert_eq!(status, fmi2Status::fmi2Error);
            assert!(slot.is_null());
            rejected += 1;
        } else {
            // Accepted: then it must behave after a step (the property of the fuzz target).
            fmu.free_state(slot);
            checks::deserialize_state(&[&[0u8][..], &changed].concat());
        }
    }
    assert!(fmu.logged(fmi2Status::fmi2Error, &["its solver time or state is not finite"]), "{:?}", fmu.entries());
    assert!(rejected > 0);
    assert_eq!(fmu.snapshot_bytes(), before, "refusals changed the instance");
    data.time = f64::NAN;
    assert!(data.check_consistent().is_err());
}

#[test]
fn a_checksummed_state_in_a_state_the_fmu_never_enters_is_refused() {
    // Found by libFuzzer: a state whose state machine says "fatal" was accepted; restored,
    // it left an instance on which even fmi2FreeFMUstate was an illegal call.
    let fmu = Fmu::new("fatal");
    let good = fmu.snapshot_bytes();
    let before = fmu.snapshot_bytes();
    let data = reflex_stance::engine::state::decode_for::<reflex_stance::engine::InstanceData>(&good, reflex_stance::fmi2::GUID).unwrap();
    // The state machine state is the first field of the payload (a postcard varint):
    // 0 = instantiated, ... 3 = stepInProgress, 5 = stepCanceled, 8 = fatal.
    assert_eq!(data.state.name(), "instantiated");
    let header = 12 + reflex_stance::fmi2::GUID.len() + 8;
    let payload = &good[header..good.len() - 4];
    assert_eq!(payload[0], 0);
    for (variant, name) in [(3u8, "stepInProgress"), (5, "stepCanceled"), (8, "fatal")] {
        let mut changed = payload.to_vec();
        changed[0] = variant;
        let blob = checks::framed(&changed);
        assert_eq!(reflex_stance::engine::state::decode_for::<reflex_stance::engine::InstanceData>(&blob, reflex_stance::fmi2::GUID).unwrap().state.name(), name);
        let mut slot = std::ptr::null_mut();
        fmu.clear_log();
        assert_eq!(fmu.deserialize(&blob, &mut slot), fmi2Status::fmi2Error, "{name} accepted");
        assert!(slot.is_null());
        fmu.assert_logged(fmi2Status::fmi2Error, &[&format!("its instance state {name} is one this FMU never enters")]);
    }
    // The reachable ones still restore.
    for variant in [1u8, 2, 4, 6, 7] {
        let mut changed = payload.to_vec();
        changed[0] = variant;
        let mut slot = std::ptr::null_mut();
        assert_eq!(fmu.deserialize(&checks::framed(&changed), &mut slot), fmi2Status::fmi2OK, "variant {variant}");
        fmu.free_state(slot);
    }
    assert_eq!(fmu.snapshot_bytes(), before);
}
