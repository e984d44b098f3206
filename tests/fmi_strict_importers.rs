//! The reading pattern of strict importers (fmusim, the FMU Compliance Checker): after
//! initialization and at every output point they call fmi2GetReal on every Real variable
//! of modelDescription.xml, and fmusim stops at the first status above fmi2OK. For
//! parameter sets the FMU accepts, a calculated parameter the analysis cannot give (no fold
//! gain at u = 0, an excitation on its clip at u = a_min or u = 1, ...) is answered NaN
//! with fmi2OK and the reason logged under logStatusWarning; every read is fmi2OK.

mod robust_common;

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use reflex_model::Params;
use reflex_sim::model_description::generate;
use robust_common::Fmu;

/// (name, value reference) of every Real variable, read from the modelDescription.xml the
/// build packs (not from the variable table: the importer only knows the XML).
fn real_variables() -> Vec<(String, u32)> {
    let xml = generate();
    let attribute = |element: &str, key: &str| -> String {
        let start = element.find(&format!("{key}=\"")).unwrap_or_else(|| panic!("no {key} in {element}")) + key.len() + 2;
        element[start..].split('"').next().unwrap().to_string()
    };
    let variables: Vec<_> = xml
        .split("<ScalarVariable ")
        .skip(1)
        .filter(|element| element.split("</ScalarVariable>").next().unwrap().contains("<Real"))
        .map(|element| (attribute(element, "name"), attribute(element, "valueReference").parse().unwrap()))
        .collect();
    assert!(variables.len() > 40, "only {} Real variables found", variables.len());
    variables
}

/// The parameter sets of the issue: all accepted by the FMU, some with calculated
/// parameters that do not exist.
fn edge_cases() -> Vec<(&'static str, Vec<(&'static str, f64)>)> {
    let a_min = Params::default().a_min;
    vec![
        ("u = 0", vec![("u", 0.0)]),
        ("u = a_min", vec![("u", a_min)]),
        ("u = 1", vec![("u", 1.0)]),
        ("SC = 1e10", vec![("SC", 1e10)]),
        ("kp = kv = 0", vec![("kp", 0.0), ("kv", 0.0)]),
        ("u = 0, kf = 2e-4", vec![("u", 0.0), ("kf", 2e-4)]),
    ]
}

/// Reads every variable alone, then all in one call; checks that no read is an error,
/// that NaN comes only with fmi2Warning and a logged reason naming the variable, and that
/// the one call answers the same values with the highest status. Returns the names read
/// as NaN.
fn read_everything(fmu: &Fmu, case: &str, when: &str) -> Vec<String> {
    let variables = real_variables();
    let mut unavailable = Vec::new();
    let mut singles = Vec::new();
    for (name, vr) in &variables {
        fmu.clear_log();
        let mut value = 0.0;
        let status = unsafe { fmi2GetReal(fmu.c, vr, 1, &mut value) };
        let entries = fmu.entries();
        assert_eq!(status, fmi2Status::fmi2OK, "{case}, {when}: fmi2GetReal({name}) = {status:?}: {entries:?}");
        if value.is_nan() {
            let reason = entries
                .iter()
                .find(|e| e.status == fmi2Status::fmi2Warning && e.message.contains(name.as_str()) && e.message.contains("NaN"))
                .unwrap_or_else(|| panic!("{case}, {when}: {name} is NaN without a logged reason: {entries:?}"));
            assert!(reason.message.len() > name.len() + 40, "{case}, {when}: reason too short: {}", reason.message);
            unavailable.push(name.clone());
        } else {
            assert!(value.is_finite(), "{case}, {when}: {name} = {value}");
            assert_eq!(status, fmi2Status::fmi2OK, "{case}, {when}: {name} = {value} with {status:?}: {entries:?}");
        }
        singles.push(value);
    }
    let vrs: Vec<u32> = variables.iter().map(|(_, vr)| *vr).collect();
    let mut values = vec![0.0; vrs.len()];
    let status = unsafe { fmi2GetReal(fmu.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) };
    assert_eq!(status, fmi2Status::fmi2OK, "{case}, {when}: all variables in one call");
    for ((name, _), (one, alone)) in variables.iter().zip(values.iter().zip(&singles)) {
        assert!(one.to_bits() == alone.to_bits() || (one.is_nan() && alone.is_nan()), "{case}, {when}: {name} = {one} in one call, {alone} alone");
    }
    unavailable
}

#[test]
fn every_real_variable_reads_without_error_for_the_edge_parameter_sets() {
    let calculated = ["lambda_re", "lambda_im", "kp_min", "K_ankle"];
    let mut any_unavailable = false;
    for (case, values) in edge_cases() {
        let fmu = Fmu::with_logging(case, true);
        for &(name, value) in &values {
            assert_eq!(fmu.set(name, value), fmi2Status::fmi2OK, "{case}: {name} = {value} refused");
        }
        assert_eq!(fmu.setup(1e-6, None), fmi2Status::fmi2OK);
        assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
        let in_initialization = read_everything(&fmu, case, "in initialization mode");
        assert_eq!(fmu.exit(), fmi2Status::fmi2OK, "{case}: {:?}", fmu.entries());
        let after_initialization = read_everything(&fmu, case, "after initialization");
        assert_eq!(fmu.step(0.0, 0.01), fmi2Status::fmi2OK, "{case}: {:?}", fmu.entries());
        let after_step = read_everything(&fmu, case, "after a step");
        assert_eq!(in_initialization, after_initialization, "{case}");
        assert_eq!(after_initialization, after_step, "{case}");
        assert!(after_step.iter().all(|name| calculated.contains(&name.as_str())), "{case}: only calculated parameters may be NaN: {after_step:?}");
        any_unavailable |= !after_step.is_empty();
    }
    assert!(any_unavailable, "no edge case had an unavailable calculated parameter: the test tests nothing");
}

/// The reason is about the case at hand: at u = a_min the lower clip, at u = 1 the upper
/// one, neither quoting the other's numbers; at u = 0 there is no fold gain, but the
/// rightmost root and the stiffness exist.
#[test]
fn each_unavailable_value_is_explained_for_its_own_case() {
    let a_min = Params::default().a_min;
    let warning_about = |fmu: &Fmu, name: &str| -> String {
        fmu.clear_log();
        let (status, value) = fmu.try_get(name);
        assert!(value.is_nan() && status == fmi2Status::fmi2OK, "{name} = {value} with {status:?}");
        fmu.entries().into_iter().find(|e| e.status == fmi2Status::fmi2Warning).map(|e| e.text()).expect("a warning")
    };
    let fmu = Fmu::with_logging("lower clip", true);
    assert_eq!(fmu.set("u", a_min), fmi2Status::fmi2OK);
    fmu.initialize();
    let message = warning_about(&fmu, "lambda_re");
    assert!(message.contains("lower clip a_min = 1e-5") && message.contains("u = 1e-5"), "{message}");
    assert!(!message.contains("u = 1,") && !message.contains("upper"), "{message}");
    let fmu = Fmu::with_logging("upper clip", true);
    assert_eq!(fmu.set("u", 1.0), fmi2Status::fmi2OK);
    fmu.initialize();
    let message = warning_about(&fmu, "K_ankle");
    assert!(message.contains("upper clip 1") && message.contains("u = 1"), "{message}");
    assert!(!message.contains("a_min"), "{message}");
    let fmu = Fmu::with_logging("saturated", true);
    assert_eq!(fmu.set("u", 0.0), fmi2Status::fmi2OK);
    fmu.initialize();
    let message = warning_about(&fmu, "kp_min");
    assert!(message.contains("no fold gain") && message.contains("u = 0"), "{message}");
    assert!(fmu.get("lambda_re") > 0.0 && fmu.get("K_ankle") < 0.0);
}

/// Not even with logging off is a NaN handed back without a word: the first read of an
/// unavailable value per parameter set is explained; later ones follow logStatusWarning.
#[test]
fn the_first_unavailable_read_is_explained_even_with_logging_off() {
    let fmu = Fmu::with_logging("quiet", false);
    assert_eq!(fmu.set("u", 0.0), fmi2Status::fmi2OK);
    fmu.initialize();
    fmu.clear_log();
    assert_eq!(fmu.try_get("kp_min").0, fmi2Status::fmi2OK);
    let entries = fmu.entries();
    assert_eq!(entries.len(), 1, "{entries:?}");
    assert!(entries[0].message.contains("kp_min") && entries[0].category == "logStatusWarning", "{entries:?}");
    fmu.clear_log();
    assert_eq!(fmu.try_get("kp_min").0, fmi2Status::fmi2OK);
    assert!(fmu.entries().is_empty(), "repeated: {:?}", fmu.entries());
    // A new parameter set without a fold gain is explained again.
    assert_eq!(fmu.set("u", 5e-6), fmi2Status::fmi2OK);
    assert_eq!(fmu.try_get("kp_min").0, fmi2Status::fmi2OK);
    assert_eq!(fmu.entries().len(), 1, "{:?}", fmu.entries());
}

/// The calls that are wrong stay errors.
#[test]
fn wrong_calls_are_still_errors_next_to_unavailable_values() {
    let fmu = Fmu::with_logging("wrong", true);
    assert_eq!(fmu.set("u", 0.0), fmi2Status::fmi2OK);
    fmu.initialize();
    let kp_min = robust_common::vr("kp_min");
    let vrs = [kp_min, 10_000];
    let mut values = [0.0; 2];
    assert_eq!(unsafe { fmi2GetReal(fmu.c, vrs.as_ptr(), 2, values.as_mut_ptr()) }, fmi2Status::fmi2Error);
    assert_eq!(fmu.set("kp_min", 1.0), fmi2Status::fmi2Error);
    assert_eq!(unsafe { fmi2GetReal(fmu.c, &kp_min, 1, std::ptr::null_mut()) }, fmi2Status::fmi2Error);
}
