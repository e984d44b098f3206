//! The options the subcommands share: the model parameters, declared once in
//! [`PARAMETERS`], become clap options at run time (`--kp X`, `--set NAME=VALUE`), so that
//! `--help` lists each with its unit and default; and the checks of values that clap's
//! parsers do not make (finite numbers, lists without repeats, whole numbers in a range),
//! with the messages the commands have always given.

use super::error::CliError;
use clap::{Arg, ArgAction, ArgMatches, Args, Command, FromArgMatches};
use reflex_model::{show_number, Params};
use reflex_model::{parameter, ParamSpec, PARAMETERS};
use std::marker::PhantomData;

/// Which parameters a command takes as `--NAME X` (all take `--set NAME=VALUE`).
pub(crate) trait Selection {
    /// None: every parameter.
    const NAMES: Option<&'static [&'static str]>;
    /// Whether a parameter may be given more than once (the last one counts).
    const REPEATABLE: bool;
}

/// Every parameter as `--NAME X` (pulse, simulate: the FMU's variables, last one wins).
pub(crate) struct AllParameters;
/// The gains and the drive: `--kp --kv --u --kf --tau` (roots, cycle, cycle-branch).
pub(crate) struct Gains;
/// `--u --kf --tau`: kp and kv are the command's axes (cycle-map).
pub(crate) struct GainsOffAxes;
/// Only `--set` (chart: its --tau, --u, --kf are lists, kp and kv its axes).
pub(crate) struct SetOnly;

impl Selection for AllParameters {
    const NAMES: Option<&'static [&'static str]> = None;
    const REPEATABLE: bool = true;
}
impl Selection for Gains {
    const NAMES: Option<&'static [&'static str]> = Some(&["kp", "kv", "u", "kf", "tau"]);
    const REPEATABLE: bool = false;
}
impl Selection for GainsOffAxes {
    const NAMES: Option<&'static [&'static str]> = Some(&["u", "kf", "tau"]);
    const REPEATABLE: bool = false;
}
impl Selection for SetOnly {
    const NAMES: Option<&'static [&'static str]> = Some(&[]);
    const REPEATABLE: bool = false;
}

/// One parameter value from the command line, `--NAME X` or `--set NAME=X`.
#[derive(Clone, Debug)]
pub(crate) struct Given {
    pub(crate) name: String,
    pub(crate) value: f64,
    pub(crate) by_set: bool,
}

/// The parameter options of a command, in the order they were given.
pub(crate) struct ParameterOptions<S> {
    pub(crate) given: Vec<Given>,
    selection: PhantomData<S>,
}

const SET: &str = "set";

fn selected<S: Selection>() -> impl Iterator<Item = &'static ParamSpec> {
    PARAMETERS.iter().filter(|spec| S::NAMES.is_none_or(|names| names.contains(&spec.name)))
}

/// The help line of a parameter from its declaration: description, unit, default.
fn parameter_help(spec: &ParamSpec) -> String {
    let unit = if spec.unit.is_empty() { String::new() } else { format!(" [{}]", spec.unit) };
    format!("{}{unit} (default {})", spec.description, show_number(spec.default))
}

impl<S: Selection> Args for ParameterOptions<S> {
    fn augment_args(mut command: Command) -> Command {
        for spec in selected::<S>() {
            let action = if S::REPEATABLE { ArgAction::Append } else { ArgAction::Set };
            command = command.arg(
                Arg::new(spec.name)
                    .long(spec.name)
                    .value_name("X")
                    .action(action)
                    .allow_negative_numbers(true)
                    .value_parser(finite_number)
                    .help(parameter_help(spec)),
            );
        }
        command.arg(
            Arg::new(SET)
                .long(SET)
                .value_name("NAME=VALUE")
                .action(ArgAction::Append)
                .value_parser(parse_assignment)
                .help("any model parameter of modelDescription.xml, SI units (repeatable; e.g. --set mass=90 --set l_com=0.95 --set n_legs=1 --set F_max=7000)"),
        )
    }

    fn augment_args_for_update(command: Command) -> Command {
        Self::augment_args(command)
    }
}

impl<S: Selection> FromArgMatches for ParameterOptions<S> {
    fn from_arg_matches(matches: &ArgMatches) -> Result<Self, clap::Error> {
        let mut indexed: Vec<(usize, Given)> = Vec::new();
        for spec in selected::<S>() {
            if let (Some(values), Some(indices)) = (matches.get_many::<f64>(spec.name), matches.indices_of(spec.name)) {
                for (value, index) in values.zip(indices) {
                    indexed.push((index, Given { name: spec.name.to_string(), value: *value, by_set: false }));
                }
            }
        }
        if let (Some(values), Some(indices)) = (matches.get_many::<(String, f64)>(SET), matches.indices_of(SET)) {
            for ((name, value), index) in values.zip(indices) {
                indexed.push((index, Given { name: name.clone(), value: *value, by_set: true }));
            }
        }
        indexed.sort_by_key(|(index, _)| *index);
        Ok(ParameterOptions { given: indexed.into_iter().map(|(_, given)| given).collect(), selection: PhantomData })
    }

    fn update_from_arg_matches(&mut self, matches: &ArgMatches) -> Result<(), clap::Error> {
        *self = Self::from_arg_matches(matches)?;
        Ok(())
    }
}

impl<S> ParameterOptions<S> {
    /// The value given as `--NAME X` (not by `--set`).
    pub(crate) fn option(&self, name: &str) -> Option<f64> {
        self.given.iter().rev().find(|g| !g.by_set && g.name == name).map(|g| g.value)
    }

    /// Applies the values to `params`: the `--set` assignments, then the `--NAME X` options.
    /// A name given twice by `--set`, or also as its own option (e.g. `--kp` with
    /// `--set kp=...`), is an error rather than a silent choice.
    pub(crate) fn apply(&self, params: &mut Params) -> Result<(), CliError> {
        let mut seen: Vec<&str> = Vec::new();
        for assignment in self.given.iter().filter(|g| g.by_set) {
            let name = assignment.name.as_str();
            if seen.contains(&name) {
                return Err(CliError::usage(format!("--set {name} given twice")));
            }
            if self.option(name).is_some() {
                return Err(CliError::usage(format!("{name} given both as --{name} and as --set {name}=...")));
            }
            *parameter_slot(params, name)? = assignment.value;
            seen.push(name);
        }
        for option in self.given.iter().filter(|g| !g.by_set) {
            *parameter_slot(params, &option.name)? = option.value;
        }
        Ok(())
    }

    /// Refuses `--set NAME=...` for the parameters the command sweeps itself (`what` says
    /// how): the value would be overwritten without a word.
    pub(crate) fn refuse_assignments_to(&self, swept: &[&str], what: &str) -> Result<(), CliError> {
        match self.given.iter().find(|g| g.by_set && swept.contains(&g.name.as_str())) {
            Some(g) => Err(CliError::usage(format!("--set {}=...: {what}", g.name))),
            None => Ok(()),
        }
    }
}

/// A finite number (the value parser of the parameter options).
pub(crate) fn finite_number(text: &str) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|_| format!("`{text}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("`{text}` is not a finite number"));
    }
    Ok(v)
}

/// A finite number, or an error naming the option.
pub(crate) fn parse_number(name: &str, text: &str) -> Result<f64, String> {
    finite_number(text).map_err(|e| format!("{name}: {e}"))
}

/// A comma-separated list of finite numbers without repeats.
pub(crate) fn list(name: &str, text: Option<&str>) -> Result<Option<Vec<f64>>, CliError> {
    text.map(|v| -> Result<Vec<f64>, String> {
        let items: Result<Vec<f64>, String> = v.split(',').map(|s| parse_number(name, s.trim())).collect();
        let items = items?;
        if items.is_empty() {
            return Err(format!("{name}: empty list"));
        }
        // A repeated value charted the same curves twice (and listed a saturated
        // combination twice in the error).
        if let Some(repeated) = items.iter().enumerate().find_map(|(i, v)| items[..i].contains(v).then_some(*v)) {
            return Err(format!("{name}: {} is listed twice", show_number(repeated)));
        }
        Ok(items)
    })
    .transpose()
    .map_err(CliError::Usage)
}

/// Two increasing numbers `A,B`.
pub(crate) fn range(name: &str, text: Option<&str>) -> Result<Option<(f64, f64)>, CliError> {
    match list(name, text)? {
        None => Ok(None),
        Some(v) if v.len() == 2 && v[1] > v[0] => Ok(Some((v[0], v[1]))),
        Some(_) => Err(CliError::usage(format!("{name} takes two increasing numbers A,B"))),
    }
}

/// `NAME=VALUE` with a finite VALUE.
pub(crate) fn parse_assignment(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text.split_once('=').ok_or_else(|| format!("--set expects NAME=VALUE, got `{text}`"))?;
    let name = name.trim().to_string();
    let value = parse_number(&format!("--set {name}"), value.trim())?;
    Ok((name, value))
}

/// The field of `params` behind the parameter `name` ([`PARAMETERS`]).
pub(crate) fn parameter_slot<'a>(params: &'a mut Params, name: &str) -> Result<&'a mut f64, CliError> {
    match parameter(name) {
        Some(spec) => Ok((spec.field)(params)),
        None => {
            let names: Vec<&str> = PARAMETERS.iter().map(|spec| spec.name).collect();
            Err(CliError::usage(format!("`{name}` is not a parameter of the model; parameters: {}", names.join(", "))))
        }
    }
}

/// Every model parameter by its modelDescription name, for JSON output that says exactly
/// which model it describes.
pub(crate) fn parameter_map(params: &Params) -> serde_json::Map<String, serde_json::Value> {
    PARAMETERS.iter().map(|spec| (spec.name.to_string(), serde_json::json!((spec.value)(params)))).collect()
}

/// The parameters that differ from the defaults, as `name = value` (for text headers).
pub(crate) fn non_default_parameters(params: &Params, shown_already: &[&str]) -> String {
    let changed: Vec<String> = PARAMETERS
        .iter()
        .filter(|spec| !shown_already.contains(&spec.name) && (spec.value)(params) != spec.default)
        .map(|spec| format!("{} = {}", spec.name, show_number((spec.value)(params))))
        .collect();
    changed.join(", ")
}
