//! The FMI 3.0 `modelDescription.xml`, generated from the same variable table as the FMI 2.0
//! one ([`crate::model_description`]): the same names, value references, units,
//! causalities, variabilities and start values, every variable a `Float64`. One generator
//! for both FMUs of the library ([`Description3`]: the stance model, [`STANCE`], and the
//! ankle actuator, [`ANKLE`], committed as `modelDescription-ReflexAnkle-fmi3.xml`).
//!
//! What FMI 3.0 adds or words differently:
//! * the `instantiationToken` takes the place of the GUID: a hash of the document (with the
//!   token left out), so it changes exactly when the interface does; the committed
//!   `modelDescription-fmi3.xml` is this module's output (tests/model_description.rs) and the
//!   FMU package's build.rs reads the token from it;
//! * the independent variable `time` (s) is declared, at [`TIME_VALUE_REFERENCE`], outside
//!   the table's range (its value references are the rows' positions);
//! * the `<CoSimulation>` capabilities (FMI 3.0, 4.3.1): variable communication steps,
//!   FMU state get/set and serialization, output derivatives up to
//!   `maxOutputDerivativeOrder`, `mightReturnEarlyFromDoStep` (the stance model's fall;
//!   false for the ankle actuator, which cannot fall); no event mode and
//!   no intermediate update (why: `src/fmi3/mod.rs`). `canInterpolateInputs` has no FMI 3
//!   counterpart (FMI 3.0 has no fmi3SetInputDerivatives): inputs are held over a step.

use crate::model_description::{causality_name, default_experiment, format_real, guid_of, unit_definitions, variability_name, xml_escape, Description};
use crate::variables::{Binding, Causality, Variable};
use reflex_model::{InputSet, Inputs, JointInputs};
use std::fmt::Write;

/// What tells one FMI 3 description from another: the FMI 2 [`Description`] (identifier,
/// text, variable table), and whether fmi3DoStep may return early (only a model that can
/// end a run before the step's end, the stance model's fall, says so).
pub struct Description3<I: 'static> {
    pub base: &'static Description<I>,
    /// `mightReturnEarlyFromDoStep`.
    pub might_return_early: bool,
}

/// The stance FMU's (ReflexStance.fmu, `modelDescription-fmi3.xml`).
pub const STANCE: Description3<Inputs> = Description3 { base: &crate::model_description::STANCE, might_return_early: true };

/// The ankle actuator's (ReflexAnkle.fmu, `modelDescription-ReflexAnkle-fmi3.xml`): it has no
/// fall, so every step ends where it was asked to.
pub const ANKLE: Description3<JointInputs> = Description3 { base: &crate::ankle::DESCRIPTION, might_return_early: false };

/// Value reference of the independent variable `time`: far past the table's rows, which
/// are appended one by one (a test keeps the table below it).
pub const TIME_VALUE_REFERENCE: u32 = 1_000_000;

/// The standard's log categories as FMI 3.0 names them (2.4.5; there is no fmi3Pending).
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "State changes of the instance: initialization, parameter changes, steps, the fall"),
    ("logStatusWarning", "Calls that returned fmi3Warning"),
    ("logStatusDiscard", "Calls that returned fmi3Discard (never: a failed step is an fmi3Error)"),
    ("logStatusError", "Calls that returned fmi3Error, with the reason"),
    ("logStatusFatal", "Calls that returned fmi3Fatal"),
    ("logAll", "All of the above"),
];

const TOKEN_PLACEHOLDER: &str = "@TOKEN@";

/// The `<Float64Type>` that carries a unit and display unit, or None for a dimensionless
/// variable. FMI 3.0 allows `unit` on the variable itself too; declared types are used
/// because importers read them (the Reference FMUs do the same) and at least one, rust-fmi
/// 0.8, reads units only there.
pub fn type_name(unit: &str, display_unit: &str) -> Option<String> {
    match (unit, display_unit) {
        ("", _) => None,
        (unit, "") => Some(unit.to_string()),
        (unit, display) => Some(format!("{unit} shown in {display}")),
    }
}

/// The declared types: one per (unit, display unit) pair in use, in order of first use.
fn type_definitions<I>(variables: &'static [Variable<I>]) -> Vec<(String, &'static str, &'static str)> {
    let mut types: Vec<(String, &str, &str)> = vec![("s".to_string(), "s", "")];
    for v in variables {
        if let Some(name) = type_name(v.unit, v.display_unit) {
            if !types.iter().any(|(n, _, _)| *n == name) {
                types.push((name, v.unit, v.display_unit));
            }
        }
    }
    types
}

fn float64_variable<I: InputSet>(out: &mut String, vr: usize, v: &Variable<I>) {
    let _ = write!(
        out,
        "    <Float64 name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
        xml_escape(v.name),
        xml_escape(v.description),
        causality_name(v.causality),
        variability_name(v.variability),
    );
    if matches!(v.causality, Causality::CalculatedParameter | Causality::Output) {
        out.push_str(" initial=\"calculated\"");
    }
    if let Some(name) = type_name(v.unit, v.display_unit) {
        let _ = write!(out, " declaredType=\"{}\"", xml_escape(&name));
    }
    if let (Some(start), Binding::Param(_) | Binding::Input(_)) = (v.start(), v.binding) {
        let _ = write!(out, " start=\"{}\"", format_real(start));
    }
    out.push_str("/>\n");
}

fn document<I: InputSet>(description: &Description3<I>, token: &str) -> String {
    let model_identifier = description.base.model_identifier;
    let variables = description.base.variables;
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = write!(
        out,
        "<fmiModelDescription\n  fmiVersion=\"3.0\"\n  modelName=\"{model_identifier}\"\n  instantiationToken=\"{token}\"\n  \
         description=\"{}\"\n  \
         version=\"{}\"\n  generationTool=\"reflex-stance {}\"\n  variableNamingConvention=\"flat\">\n\n",
        xml_escape(description.base.text),
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = write!(
        out,
        "  <CoSimulation\n    modelIdentifier=\"{model_identifier}\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    \
         canGetAndSetFMUState=\"true\"\n    canSerializeFMUState=\"true\"\n    providesDirectionalDerivatives=\"false\"\n    \
         providesAdjointDerivatives=\"false\"\n    canHandleVariableCommunicationStepSize=\"true\"\n    \
         maxOutputDerivativeOrder=\"{}\"\n    providesIntermediateUpdate=\"false\"\n    mightReturnEarlyFromDoStep=\"{}\"\n    \
         canReturnEarlyAfterIntermediateUpdate=\"false\"\n    hasEventMode=\"false\"/>\n\n",
        crate::variables::max_output_derivative_order_of(variables),
        description.might_return_early,
    );
    out.push_str("  <UnitDefinitions>\n");
    unit_definitions(&mut out);
    out.push_str("  </UnitDefinitions>\n\n  <TypeDefinitions>\n");
    for (name, unit, display) in type_definitions(variables) {
        let _ = write!(out, "    <Float64Type name=\"{}\" unit=\"{}\"", xml_escape(&name), xml_escape(unit));
        if !display.is_empty() {
            let _ = write!(out, " displayUnit=\"{}\"", xml_escape(display));
        }
        out.push_str("/>\n");
    }
    out.push_str("  </TypeDefinitions>\n\n  <LogCategories>\n");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(out, "    <Category name=\"{}\" description=\"{}\"/>", xml_escape(name), xml_escape(description));
    }
    out.push_str("  </LogCategories>\n\n");
    default_experiment(&mut out);
    out.push_str("  <ModelVariables>\n");
    let _ = writeln!(
        out,
        "    <Float64 name=\"time\" valueReference=\"{TIME_VALUE_REFERENCE}\" description=\"Simulation time\" causality=\"independent\" variability=\"continuous\" declaredType=\"s\"/>"
    );
    for (vr, v) in variables.iter().enumerate() {
        float64_variable(&mut out, vr, v);
    }
    out.push_str("  </ModelVariables>\n\n  <ModelStructure>\n");
    // Co-simulation outputs are functions of the state, and of the inputs each row names
    // (the ankle actuator's forces depend on the joint angle at once; FMI 3 names them by
    // value reference): the stance model's have no direct feedthrough.
    let vr_of = |name: &str| variables.iter().position(|v| v.name == name).expect("a dependency is a variable of the table");
    for (vr, v) in variables.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output) {
        let dependencies: Vec<String> = v.depends_on.iter().map(|name| vr_of(name).to_string()).collect();
        let _ = writeln!(out, "    <Output valueReference=\"{vr}\" dependencies=\"{}\"/>", dependencies.join(" "));
    }
    // In initialization they depend on the parameters: left as "all knowns".
    for (vr, _) in variables.iter().enumerate().filter(|(_, v)| matches!(v.causality, Causality::Output | Causality::CalculatedParameter)) {
        let _ = writeln!(out, "    <InitialUnknown valueReference=\"{vr}\"/>");
    }
    out.push_str("  </ModelStructure>\n\n</fmiModelDescription>\n");
    out
}

/// The complete FMI 3.0 modelDescription.xml of the stance model.
pub fn generate() -> String {
    generate_for(&STANCE)
}

/// The instantiation token `generate()` writes.
pub fn generated_token() -> String {
    token_for(&STANCE)
}

/// The complete FMI 3.0 modelDescription.xml of any FMU of this workspace.
pub fn generate_for<I: InputSet>(description: &Description3<I>) -> String {
    document(description, &token_for(description))
}

/// The instantiation token [`generate_for`] writes.
pub fn token_for<I: InputSet>(description: &Description3<I>) -> String {
    guid_of(&document(description, TOKEN_PLACEHOLDER))
}
