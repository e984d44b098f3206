//! The FMI 3.0 `modelDescription.xml`, generated from the same variable table as the FMI 2.0
//! one ([`crate::model_description`]): the same names, value references, units,
//! causalities, variabilities and start values, every variable a `Float64`.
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
//!   `maxOutputDerivativeOrder`, `mightReturnEarlyFromDoStep` (the fall); no event mode and
//!   no intermediate update (why: `src/fmi3/mod.rs`). `canInterpolateInputs` has no FMI 3
//!   counterpart (FMI 3.0 has no fmi3SetInputDerivatives): inputs are held over a step.

use crate::model_description::{causality_name, format_real, guid_of, variability_name, xml_escape, MODEL_IDENTIFIER};
use crate::variables::{Binding, Causality, Variable, UNITS, VARIABLES};
use std::fmt::Write;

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
fn type_definitions() -> Vec<(String, &'static str, &'static str)> {
    let mut types: Vec<(String, &str, &str)> = vec![("s".to_string(), "s", "")];
    for v in VARIABLES {
        if let Some(name) = type_name(v.unit, v.display_unit) {
            if !types.iter().any(|(n, _, _)| *n == name) {
                types.push((name, v.unit, v.display_unit));
            }
        }
    }
    types
}

fn float64_variable(out: &mut String, v: &Variable) {
    let vr = v.value_reference();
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

fn document(token: &str) -> String {
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = write!(
        out,
        "<fmiModelDescription\n  fmiVersion=\"3.0\"\n  modelName=\"{MODEL_IDENTIFIER}\"\n  instantiationToken=\"{token}\"\n  \
         description=\"Human stance: inverted pendulum with tibialis anterior and soleus Hill-type muscles and delayed reflex feedback of muscle length, velocity and force (Verdaasdonk et al.)\"\n  \
         version=\"{}\"\n  generationTool=\"reflex-stance {}\"\n  variableNamingConvention=\"flat\">\n\n",
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = write!(
        out,
        "  <CoSimulation\n    modelIdentifier=\"{MODEL_IDENTIFIER}\"\n    canBeInstantiatedOnlyOncePerProcess=\"false\"\n    \
         canGetAndSetFMUState=\"true\"\n    canSerializeFMUState=\"true\"\n    providesDirectionalDerivatives=\"false\"\n    \
         providesAdjointDerivatives=\"false\"\n    canHandleVariableCommunicationStepSize=\"true\"\n    \
         maxOutputDerivativeOrder=\"{}\"\n    providesIntermediateUpdate=\"false\"\n    mightReturnEarlyFromDoStep=\"true\"\n    \
         canReturnEarlyAfterIntermediateUpdate=\"false\"\n    hasEventMode=\"false\"/>\n\n",
        crate::variables::max_output_derivative_order(),
    );
    out.push_str("  <UnitDefinitions>\n");
    for unit in UNITS {
        let _ = write!(out, "    <Unit name=\"{}\">\n      <BaseUnit", xml_escape(unit.name));
        for (name, exp) in [("kg", unit.kg), ("m", unit.m), ("s", unit.s), ("rad", unit.rad)] {
            if exp != 0 {
                let _ = write!(out, " {name}=\"{exp}\"");
            }
        }
        out.push_str("/>\n");
        for (name, factor) in unit.display {
            let _ = writeln!(out, "      <DisplayUnit name=\"{}\" factor=\"{}\"/>", xml_escape(name), format_real(*factor));
        }
        out.push_str("    </Unit>\n");
    }
    out.push_str("  </UnitDefinitions>\n\n  <TypeDefinitions>\n");
    for (name, unit, display) in type_definitions() {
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
    out.push_str(
        "  <DefaultExperiment startTime=\"0.0\" stopTime=\"10.0\" tolerance=\"1e-5\" stepSize=\"0.001\"/>\n\n",
    );
    out.push_str("  <ModelVariables>\n");
    let _ = writeln!(
        out,
        "    <Float64 name=\"time\" valueReference=\"{TIME_VALUE_REFERENCE}\" description=\"Simulation time\" causality=\"independent\" variability=\"continuous\" declaredType=\"s\"/>"
    );
    for v in VARIABLES {
        float64_variable(&mut out, v);
    }
    out.push_str("  </ModelVariables>\n\n  <ModelStructure>\n");
    // Co-simulation outputs are functions of the state only: no direct feedthrough.
    for v in VARIABLES.iter().filter(|v| v.causality == Causality::Output) {
        let _ = writeln!(out, "    <Output valueReference=\"{}\" dependencies=\"\"/>", v.value_reference());
    }
    // In initialization they depend on the parameters: left as "all knowns".
    for v in VARIABLES.iter().filter(|v| matches!(v.causality, Causality::Output | Causality::CalculatedParameter)) {
        let _ = writeln!(out, "    <InitialUnknown valueReference=\"{}\"/>", v.value_reference());
    }
    out.push_str("  </ModelStructure>\n\n</fmiModelDescription>\n");
    out
}

/// The complete FMI 3.0 modelDescription.xml for the current variable table.
pub fn generate() -> String {
    let body = document(TOKEN_PLACEHOLDER);
    document(&guid_of(&body))
}

/// The instantiation token `generate()` writes.
pub fn generated_token() -> String {
    guid_of(&document(TOKEN_PLACEHOLDER))
}
