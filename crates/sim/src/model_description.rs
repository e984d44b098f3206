//! `modelDescription.xml`, generated from the variable table.
//!
//! The GUID is a hash of the document itself (with the GUID left out), so it changes exactly
//! when the interface changes. The committed `modelDescription.xml` at the repository root
//! is this function's output (a test checks it); the FMU package's `build.rs` reads the GUID
//! from that file into `reflex_stance::fmi2::GUID`, which `fmi2Instantiate` checks.

use crate::simulation::DEFAULT_RTOL;
use crate::variables::{Binding, Causality, Variability, Variable, UNITS, VARIABLES};
use reflex_model::InputSet;
use std::fmt::Write;

/// The standard's log categories (FMI 2.0.4, section 2.2.4), for `<LogCategories>` in
/// modelDescription.xml; the FMU's logger uses the same names.
/// `logAll` switches all of them in fmi2SetDebugLogging.
pub const LOG_CATEGORIES: &[(&str, &str)] = &[
    ("logEvents", "State changes of the instance: initialization, parameter changes, steps"),
    ("logStatusWarning", "Calls that returned fmi2Warning"),
    ("logStatusDiscard", "Calls that returned fmi2Discard (the body fell, the integrator gave up)"),
    ("logStatusError", "Calls that returned fmi2Error, with the reason"),
    ("logStatusFatal", "Calls that returned fmi2Fatal"),
    ("logStatusPending", "Calls that returned fmi2Pending (never: steps are synchronous)"),
    ("logAll", "All of the above"),
];

/// Model identifier: name of the shared library inside the FMU and prefix of nothing
/// (the functions are exported with their standard names).
pub const MODEL_IDENTIFIER: &str = "ReflexStance";

const GUID_PLACEHOLDER: &str = "@GUID@";

/// Escapes text for an XML attribute value (or element content). Tab, newline and
/// carriage return become character references, since an XML processor turns them into
/// spaces in an attribute value (XML 1.0, 3.3.3); characters XML 1.0 cannot carry at all
/// (controls other than those three, U+FFFE, U+FFFF) become U+FFFD, so the output is
/// always well-formed (found by fuzzing, `fuzz/regressions/xml_escape`).
pub fn xml_escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for ch in text.chars() {
        match ch {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            '\u{0}'..='\u{1F}' | '\u{FFFE}' | '\u{FFFF}' => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

/// Formats a start value so that it parses back to the same `f64`.
pub(crate) fn format_real(value: f64) -> String {
    let text = format!("{value:?}");
    text
}

/// FNV-1a, 128 bit: a stable content hash with no dependency.
/// The `<Unit>` elements of `<UnitDefinitions>`, from [`UNITS`]: the same syntax in FMI 2.0
/// and 3.0, so both generators write them here.
pub(crate) fn unit_definitions(out: &mut String) {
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
}

fn fnv1a_128(bytes: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013B;
    bytes.iter().fold(OFFSET, |hash, &b| (hash ^ b as u128).wrapping_mul(PRIME))
}

pub(crate) fn guid_of(body: &str) -> String {
    let h = format!("{:032x}", fnv1a_128(body.as_bytes()));
    format!("{{{}-{}-{}-{}-{}}}", &h[0..8], &h[8..12], &h[12..16], &h[16..20], &h[20..32])
}

/// The FMI name of a causality (the same in FMI 2 and 3).
pub fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

/// The FMI name of a variability.
pub fn variability_name(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Discrete => "discrete",
        Variability::Continuous => "continuous",
    }
}

fn scalar_variable<I: InputSet>(out: &mut String, vr: usize, v: &Variable<I>) {
    let _ = write!(
        out,
        "    <!-- {vr} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
        xml_escape(v.name),
        xml_escape(v.description),
        causality_name(v.causality),
        variability_name(v.variability),
    );
    let initial = match v.causality {
        Causality::CalculatedParameter | Causality::Output => Some("calculated"),
        _ => None,
    };
    if let Some(initial) = initial {
        let _ = write!(out, " initial=\"{initial}\"");
    }
    out.push_str(">\n      <Real");
    if !v.unit.is_empty() {
        let _ = write!(out, " unit=\"{}\"", xml_escape(v.unit));
    }
    if !v.display_unit.is_empty() {
        let _ = write!(out, " displayUnit=\"{}\"", xml_escape(v.display_unit));
    }
    if let (Some(start), Binding::Param(_) | Binding::Input(_)) = (v.start(), v.binding) {
        let _ = write!(out, " start=\"{}\"", format_real(start));
    }
    out.push_str("/>\n    </ScalarVariable>\n");
}

/// What tells one FMU's modelDescription.xml from another's: the stance model's
/// ([`STANCE`]) and the ankle actuator's (`crate::ankle::DESCRIPTION`) share the generator.
pub struct Description<I: 'static> {
    pub model_identifier: &'static str,
    /// The `description` attribute.
    pub text: &'static str,
    pub variables: &'static [Variable<I>],
}

/// The stance FMU's.
pub const STANCE: Description<reflex_model::Inputs> = Description {
    model_identifier: MODEL_IDENTIFIER,
    text: "Human stance: inverted pendulum with tibialis anterior and soleus Hill-type muscles and delayed reflex feedback of muscle length, velocity and force (Verdaasdonk et al.)",
    variables: VARIABLES,
};

fn document(guid: &str) -> String {
    document_of(&STANCE, guid)
}

fn document_of<I: InputSet>(description: &Description<I>, guid: &str) -> String {
    let model_identifier = description.model_identifier;
    let variables = description.variables;
    let mut out = String::new();
    out.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = write!(
        out,
        "<fmiModelDescription\n  fmiVersion=\"2.0\"\n  modelName=\"{model_identifier}\"\n  guid=\"{guid}\"\n  \
         description=\"{}\"\n  \
         version=\"{}\"\n  generationTool=\"reflex-stance {}\"\n  variableNamingConvention=\"flat\"\n  numberOfEventIndicators=\"0\">\n\n",
        xml_escape(description.text),
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION"),
    );
    let _ = write!(
        out,
        "  <CoSimulation\n    modelIdentifier=\"{model_identifier}\"\n    canHandleVariableCommunicationStepSize=\"true\"\n    \
         canBeInstantiatedOnlyOncePerProcess=\"false\"\n    canNotUseMemoryManagementFunctions=\"true\"\n    \
         canGetAndSetFMUstate=\"true\"\n    canSerializeFMUstate=\"true\"\n    providesDirectionalDerivative=\"false\"\n    \
         canInterpolateInputs=\"{}\"\n    maxOutputDerivativeOrder=\"{}\"/>\n\n",
        crate::variables::can_interpolate_inputs_of(variables),
        crate::variables::max_output_derivative_order_of(variables),
    );
    out.push_str("  <UnitDefinitions>\n");
    unit_definitions(&mut out);
    out.push_str("  </UnitDefinitions>\n\n  <LogCategories>\n");
    for (name, description) in LOG_CATEGORIES {
        let _ = writeln!(out, "    <Category name=\"{}\" description=\"{}\"/>", xml_escape(name), xml_escape(description));
    }
    out.push_str("  </LogCategories>\n\n");
    default_experiment(&mut out);
    out.push_str("  <ModelVariables>\n");
    for (vr, v) in variables.iter().enumerate() {
        scalar_variable(&mut out, vr, v);
    }
    out.push_str("  </ModelVariables>\n\n  <ModelStructure>\n    <Outputs>\n");
    // Co-simulation outputs are functions of the state, and of the inputs each row names
    // (the ankle actuator's forces depend on the joint angle at once): the stance model's
    // have no direct feedthrough.
    let index_of = |name: &str| variables.iter().position(|v| v.name == name).expect("a dependency is a variable of the table") + 1;
    for (vr, v) in variables.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output) {
        let dependencies: Vec<String> = v.depends_on.iter().map(|name| index_of(name).to_string()).collect();
        let _ = writeln!(out, "      <Unknown index=\"{}\" dependencies=\"{}\"/>", vr + 1, dependencies.join(" "));
    }
    out.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    // In initialization they depend on the parameters: left as "all knowns".
    for (vr, _) in variables
        .iter()
        .enumerate()
        .filter(|(_, v)| matches!(v.causality, Causality::Output | Causality::CalculatedParameter))
    {
        let _ = writeln!(out, "      <Unknown index=\"{}\"/>", vr + 1);
    }
    out.push_str("    </InitialUnknowns>\n  </ModelStructure>\n\n</fmiModelDescription>\n");
    out
}

/// The complete modelDescription.xml for the current variable table.
pub fn generate() -> String {
    let body = document(GUID_PLACEHOLDER);
    document(&guid_of(&body))
}

/// The GUID `generate()` writes.
pub fn generated_guid() -> String {
    guid_of(&document(GUID_PLACEHOLDER))
}

/// The complete modelDescription.xml of any FMU of this workspace.
pub fn generate_for<I: InputSet>(description: &Description<I>) -> String {
    document_of(description, &guid_for(description))
}

/// The GUID [`generate_for`] writes.
pub fn guid_for<I: InputSet>(description: &Description<I>) -> String {
    guid_of(&document_of(description, GUID_PLACEHOLDER))
}

/// The `<DefaultExperiment>` element of both model descriptions: the tolerance is the one an
/// instance uses when the importer gives none ([`DEFAULT_RTOL`]), written from the constant.
pub(crate) fn default_experiment(out: &mut String) {
    let _ = writeln!(out, "  <DefaultExperiment startTime=\"0.0\" stopTime=\"10.0\" tolerance=\"{DEFAULT_RTOL:e}\" stepSize=\"0.001\"/>\n");
}
