//! The committed modelDescription.xml is exactly what the variable table generates, and the
//! table is consistent with itself and the model's defaults.

use reflex_model::Params;
use reflex_sim::model_description::{generate, generated_guid};
use reflex_stance::fmi2::GUID;
use reflex_sim::variables::{by_name, Causality, Variability, UNITS, VARIABLES};

#[test]
fn committed_model_description_is_the_generated_one() {
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription.xml")).unwrap();
    assert!(
        committed == generate(),
        "modelDescription.xml is stale: run `cargo run --release -- model-description > modelDescription.xml`"
    );
    assert_eq!(GUID, generated_guid(), "build.rs read a GUID that the table does not generate");
}

#[test]
fn every_variable_is_declared_once_with_a_known_unit() {
    for (i, v) in VARIABLES.iter().enumerate() {
        assert_eq!(v.value_reference() as usize, i, "{} is declared twice", v.name);
        assert!(v.unit.is_empty() || UNITS.iter().any(|u| u.name == v.unit), "{}: unknown unit {}", v.name, v.unit);
        if !v.display_unit.is_empty() {
            let unit = UNITS.iter().find(|u| u.name == v.unit).unwrap();
            assert!(unit.display.iter().any(|(d, _)| *d == v.display_unit), "{}: display unit", v.name);
        }
        assert!(!v.description.is_empty(), "{} has no description", v.name);
    }
}

#[test]
fn the_issue_names_the_interface() {
    for name in ["u", "kp", "kv", "kf"] {
        let v = by_name(name).unwrap();
        assert_eq!((v.causality, v.variability), (Causality::Parameter, Variability::Tunable), "{name}");
    }
    for (name, unit) in [("kp", "1/m"), ("kv", "s/m"), ("kf", "1/N"), ("tau", "s"), ("theta_0", "rad"), ("omega_0", "rad/s")] {
        assert_eq!(by_name(name).unwrap().unit, unit, "{name}");
    }
    for name in ["SC", "n_legs", "a_min", "mass", "inertia", "l_com", "g", "r", "l_m0", "l_t", "F_max", "tau_ac", "tau_da"] {
        assert_eq!(by_name(name).unwrap().causality, Causality::Parameter, "{name}");
    }
    for (name, unit) in [("M_p", "N.m"), ("du_ta", ""), ("du_sol", "")] {
        let v = by_name(name).unwrap();
        assert_eq!((v.causality, v.unit), (Causality::Input, unit), "{name}");
    }
    for (name, unit) in [("theta", "rad"), ("omega", "rad/s"), ("a_ta", ""), ("a_sol", ""), ("l_ce_ta", "m"), ("l_ce_sol", "m"), ("F_ta", "N"), ("F_sol", "N"), ("M_mus", "N.m")] {
        let v = by_name(name).unwrap();
        assert_eq!((v.causality, v.unit), (Causality::Output, unit), "{name}");
    }
    assert_eq!(by_name("theta").unwrap().display_unit, "deg");
    let p = Params::default();
    for (name, value) in [("u", 0.1), ("kp", 50.0), ("kv", 10.0), ("kf", 0.0), ("tau", 0.05), ("SC", 1000.0), ("n_legs", 2.0)] {
        assert_eq!(by_name(name).unwrap().start(), Some(value), "{name}");
    }
    assert_eq!(by_name("F_max").unwrap().start(), Some(p.f_max));
}

#[test]
fn derivative_support_is_declared_from_the_table() {
    use reflex_sim::variables::{can_interpolate_inputs, max_output_derivative_order};
    for v in VARIABLES {
        match v.causality {
            // A discrete variable is constant between communication points (FMI 2.0.4,
            // 2.2.7), so an input that follows derivatives must be continuous.
            Causality::Input => match v.variability {
                Variability::Continuous => assert_eq!(v.derivative_order, 2, "{}", v.name),
                Variability::Discrete => assert_eq!(v.derivative_order, 0, "{}", v.name),
                other => panic!("input {} is {other:?}", v.name),
            },
            // maxOutputDerivativeOrder is one number for all outputs: each must provide it.
            Causality::Output => assert_eq!(v.derivative_order, max_output_derivative_order(), "{}", v.name),
            _ => assert_eq!(v.derivative_order, 0, "{}", v.name),
        }
    }
    assert!(can_interpolate_inputs());
    assert_eq!(max_output_derivative_order(), 2);
    let xml = generate();
    assert!(xml.contains("canInterpolateInputs=\"true\""), "{xml}");
    assert!(xml.contains("maxOutputDerivativeOrder=\"2\""), "{xml}");
    // M_p is held (a push is a table of steps); the continuous inputs take derivatives.
    let variability = |name: &str| by_name(name).unwrap().variability;
    assert_eq!(variability("M_p"), Variability::Discrete);
    for name in ["M_ext", "du_ta", "du_sol"] {
        assert_eq!((by_name(name).unwrap().causality, variability(name)), (Causality::Input, Variability::Continuous), "{name}");
    }
}

#[test]
fn committed_fmi3_model_description_is_the_generated_one() {
    use reflex_sim::model_description3::{generate, generated_token, TIME_VALUE_REFERENCE};
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription-fmi3.xml")).unwrap();
    assert!(
        committed == generate(),
        "modelDescription-fmi3.xml is stale: run `cargo run --release -- model-description-fmi3 > modelDescription-fmi3.xml`"
    );
    assert_eq!(reflex_stance::fmi3::TOKEN, generated_token(), "build.rs read a token that the table does not generate");
    assert_ne!(reflex_stance::fmi3::TOKEN, GUID, "a state blob of one interface must not restore into the other");
    // time's value reference stays clear of the rows' (their positions).
    assert!((VARIABLES.len() as u32) < TIME_VALUE_REFERENCE);
    // Every row, with the same facts as in the FMI 2 description, and nothing but Float64.
    for v in VARIABLES {
        let vr = v.value_reference();
        let line = committed.lines().find(|l| l.contains(&format!("name=\"{}\" valueReference=\"{vr}\"", v.name))).unwrap_or_else(|| panic!("{} missing", v.name));
        assert!(line.trim_start().starts_with("<Float64 "), "{line}");
        // The unit comes with the declared type, which must say the table's unit.
        match reflex_sim::model_description3::type_name(v.unit, v.display_unit) {
            Some(name) => {
                assert!(line.contains(&format!("declaredType=\"{name}\"")), "{line}");
                let display = if v.display_unit.is_empty() { String::new() } else { format!(" displayUnit=\"{}\"", v.display_unit) };
                let declared = format!("<Float64Type name=\"{name}\" unit=\"{}\"{display}/>", v.unit);
                assert!(committed.contains(&declared), "{declared} missing");
            }
            None => assert!(!line.contains("declaredType") && !line.contains("unit="), "{line}"),
        }
        if let (Some(start), reflex_sim::variables::Binding::Param(_) | reflex_sim::variables::Binding::Input(_)) = (v.start(), v.binding) {
            let text = line.split("start=\"").nth(1).and_then(|r| r.split('"').next()).unwrap();
            assert_eq!(text.parse::<f64>().unwrap().to_bits(), start.to_bits(), "{}", v.name);
        }
    }
}

#[test]
fn committed_ankle_model_description_is_the_generated_one() {
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription-ReflexAnkle.xml")).unwrap();
    assert!(
        committed == reflex_sim::model_description::generate_for(&reflex_sim::ankle::DESCRIPTION),
        "modelDescription-ReflexAnkle.xml is stale: run `cargo run --release -- model-description --ankle > modelDescription-ReflexAnkle.xml`"
    );
    assert_eq!(reflex_stance::fmi2::ANKLE_GUID, reflex_sim::model_description::guid_for(&reflex_sim::ankle::DESCRIPTION));
    assert_ne!(reflex_stance::fmi2::ANKLE_GUID, reflex_stance::fmi2::GUID);
}

#[test]
fn committed_ankle_fmi3_model_description_is_the_generated_one() {
    use reflex_sim::model_description3::{generate_for, token_for, ANKLE};
    let committed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/modelDescription-ReflexAnkle-fmi3.xml")).unwrap();
    assert!(
        committed == generate_for(&ANKLE),
        "modelDescription-ReflexAnkle-fmi3.xml is stale: run `cargo run --release -- model-description-fmi3 --ankle > modelDescription-ReflexAnkle-fmi3.xml`"
    );
    assert_eq!(reflex_stance::fmi3::ANKLE_TOKEN, token_for(&ANKLE), "build.rs read a token that the ankle table does not generate");
    // Four different identities: a blob of any of the four (model, interface) pairs is refused by the others.
    let ids = [reflex_stance::fmi3::ANKLE_TOKEN, reflex_stance::fmi3::TOKEN, reflex_stance::fmi2::ANKLE_GUID, GUID];
    for (i, a) in ids.iter().enumerate() {
        assert!(ids[i + 1..].iter().all(|b| a != b), "{a} repeats");
    }
    // The ankle's forces depend at once on theta, by value reference (FMI 3), the rest on nothing.
    let table = reflex_sim::ankle::VARIABLES;
    let theta = table.iter().position(|v| v.name == "theta").unwrap();
    for (vr, v) in table.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output) {
        let expected = if ["M_mus", "F_ta", "F_sol"].contains(&v.name) { theta.to_string() } else { String::new() };
        assert!(committed.contains(&format!("<Output valueReference=\"{vr}\" dependencies=\"{expected}\"/>")), "{}", v.name);
    }
    // No fall: it never returns early; the stance model may.
    assert!(committed.contains("mightReturnEarlyFromDoStep=\"false\""));
    assert!(reflex_sim::model_description3::generate().contains("mightReturnEarlyFromDoStep=\"true\""));
}
