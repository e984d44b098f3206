//! The one parameter table: what is derived from it agrees with it, and docs/parameters.md
//! is its current rendering.

use reflex_model::{parameter, ParamError, Params, Range, PARAMETERS};

#[test]
fn defaults_are_the_declared_ones_and_valid() {
    let params = Params::default();
    for spec in PARAMETERS {
        assert_eq!((spec.value)(&params), spec.default, "{}", spec.name);
        assert!(spec.range.contains(spec.default), "{} default {} outside {:?}", spec.name, spec.default, spec.range);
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
    // The serialized form of Params (FMU states) has exactly the declared fields.
    let json = serde_json_like_field_count();
    assert_eq!(json, PARAMETERS.len());
}

fn serde_json_like_field_count() -> usize {
    // Debug lists every field as `name: value`.
    format!("{:?}", Params::default()).matches(": ").count()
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
