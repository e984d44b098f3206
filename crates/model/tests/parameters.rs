//! The one parameter table: what is derived from it agrees with it, and docs/parameters.md
//! is its current rendering.

use reflex_model::{parameter, ParamError, Params, Range, PARAMETERS};

/// The defaults, written again from the paper (Verdaasdonk et al., Table 1 and Sect. 2-3;
/// n_legs = 2, SC = 1000 and a_min = 1e-5 are the readings of /work/shared/MODEL-NOTES.md
/// that reproduce its numbers) and from the FMU's documented start values (theta_0,
/// omega_0, theta_fall), independently of the declaration.
const PAPER_DEFAULTS: &[(&str, f64)] = &[
    ("u", 0.1), ("kp", 50.0), ("kv", 10.0), ("kf", 0.0), ("tau", 0.05), ("SC", 1000.0), ("n_legs", 2.0),
    ("a_min", 1e-5), ("theta_0", 0.0), ("omega_0", 0.0), ("theta_fall", 0.5), ("mass", 80.0), ("inertia", 121.6),
    ("l_com", 1.0), ("g", 9.81), ("r", 0.04), ("l_m0", 0.305), ("l_t", 0.27), ("l_ce0", 0.1), ("l_cesh", 0.03),
    ("F_max", 8792.0), ("mv_er", 0.5), ("mv_vm", 2.0), ("mv_sh", 0.2), ("mv_shl", 0.5), ("mv_ml", 1.3),
    ("se_sh", 4.4), ("se_xm", 0.043), ("tau_ac", 0.01133), ("tau_da", 0.03158),
];

#[test]
fn defaults_are_the_papers_and_valid() {
    assert_eq!(PAPER_DEFAULTS.len(), PARAMETERS.len(), "a parameter was added or removed: write its default here too");
    let params = Params::default();
    for &(name, value) in PAPER_DEFAULTS {
        let spec = parameter(name).unwrap_or_else(|| panic!("{name} is not declared"));
        assert_eq!(spec.default, value, "{name}: declared default");
        assert_eq!((spec.value)(&params), value, "{name}: Params::default()");
        assert!(spec.range.contains(value), "{name} default {value} outside {:?}", spec.range);
    }
    params.validate().expect("the defaults are valid");
}

#[test]
fn every_field_is_declared_once() {
    // Each declaration writes its own field: setting one through `field` changes exactly it.
    let mut names: Vec<&str> = PARAMETERS.iter().map(|spec| spec.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), PARAMETERS.len(), "a name is declared twice");
    for spec in PARAMETERS {
        let mut params = Params::default();
        *(spec.field)(&mut params) += 1.0;
        for other in PARAMETERS {
            let changed = (other.value)(&params) != other.default;
            assert_eq!(changed, other.name == spec.name, "setting {} changed {}", spec.name, other.name);
        }
    }
    // Params has exactly the declared fields: its serialized form (the FMU state's) holds
    // one f64 per declaration, in the order the fields are declared.
    let encoded = serde_value_count(&Params::default());
    assert_eq!(encoded, PARAMETERS.len(), "Params has fields without a declaration (or the reverse)");
}

/// The number of f64 values `value` serializes to (a serializer that counts them).
fn serde_value_count<T: serde::Serialize>(value: &T) -> usize {
    let json = serde_json::to_value(value).expect("serializes");
    json.as_object().expect("a struct").values().filter(|v| v.is_number()).count()
}

#[test]
fn validation_refuses_each_bound_of_each_declared_range() {
    for spec in PARAMETERS {
        let probes: Vec<f64> = match spec.range {
            Range::Any => vec![],
            Range::AtLeast(min) => vec![min - 1e-9 * min.abs().max(1.0)],
            Range::Above(min) => vec![min],
            Range::Between { min, min_inclusive, max, max_inclusive } => {
                let below = if min_inclusive { min - 1e-9 * min.abs().max(1.0) } else { min };
                let above = if max_inclusive { max + 1e-9 * max.abs().max(1.0) } else { max };
                vec![below, above]
            }
        };
        for value in probes {
            let mut params = Params::default();
            *(spec.field)(&mut params) = value;
            match params.validate() {
                Err(ParamError::OutOfRange { name, expected, .. }) => {
                    assert_eq!(name, spec.name);
                    assert!(expected.contains(spec.name), "{expected}");
                }
                other => panic!("{} = {value}: expected out of range, got {other:?}", spec.name),
            }
        }
        let mut params = Params::default();
        *(spec.field)(&mut params) = f64::NAN;
        assert!(matches!(params.validate(), Err(ParamError::NotFinite { name, .. }) if name == spec.name));
    }
}

#[test]
fn ranges_read_as_people_write_them() {
    assert_eq!(parameter("u").unwrap().range.describe("u", ""), "0 <= u <= 1");
    assert_eq!(parameter("tau").unwrap().range.describe("tau", "s"), "tau >= 0 s");
    assert_eq!(parameter("theta_fall").unwrap().range.describe("theta_fall", "rad"), "0 < theta_fall <= pi/2 rad");
    assert!(parameter("kp").unwrap().range.contains(-1e300));
    assert!(parameter("nonexistent").is_none());
}

#[test]
fn docs_parameters_md_is_the_generated_table() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/parameters.md");
    let generated = reflex_model::params::markdown_table();
    if std::env::var_os("REFLEXSTANCE_BLESS").is_some() {
        std::fs::write(path, &generated).unwrap();
    }
    let committed = std::fs::read_to_string(path).unwrap_or_default();
    assert!(
        committed == generated,
        "docs/parameters.md differs from the table: run `cargo run --release -- parameters > docs/parameters.md`"
    );
}
