//! The `--name value` / `--name=value` option parsing shared by the subcommands.

use reflex_model::Params;
use reflex_model::{parameter, PARAMETERS};
use std::collections::BTreeMap;

/// Parsed `--name value` options and flags.
pub(crate) struct Options {
    pub(crate) values: BTreeMap<String, String>,
    flags: Vec<String>,
    /// `--set NAME=VALUE` assignments in the order given (the one repeatable option).
    assignments: Vec<String>,
}

/// The help line for `--set`, the same for every command that takes it.
pub(crate) const SET_USAGE: &str = "  --set NAME=VALUE   any model parameter of modelDescription.xml, SI units (repeatable;
                     e.g. --set mass=90 --set l_com=0.95 --set n_legs=1 --set F_max=7000)";

impl Options {
    pub(crate) fn parse(args: &[String], with_value: &[&str], flags: &[&str], usage: &str) -> Result<Options, String> {
        let mut values = BTreeMap::new();
        let mut found_flags = Vec::new();
        let mut assignments = Vec::new();
        let mut i = 0;
        while i < args.len() {
            let arg = &args[i];
            if arg == "-h" || arg == "--help" {
                return Err(usage.to_string());
            }
            let (name, inline) = match arg.split_once('=') {
                Some((n, v)) if n.starts_with('-') => (n.to_string(), Some(v.to_string())),
                _ => (arg.clone(), None),
            };
            if name == "--set" && with_value.contains(&"--set") {
                let value = match inline {
                    Some(v) => v,
                    None => {
                        i += 1;
                        args.get(i).cloned().ok_or_else(|| format!("option --set needs NAME=VALUE\n\n{usage}"))?
                    }
                };
                assignments.push(value);
            } else if with_value.contains(&name.as_str()) {
                let value = match inline {
                    Some(v) => v,
                    None => {
                        i += 1;
                        args.get(i).cloned().ok_or_else(|| format!("option {name} needs a value\n\n{usage}"))?
                    }
                };
                if values.insert(name.clone(), value).is_some() {
                    return Err(format!("option {name} given twice"));
                }
            } else if flags.contains(&name.as_str()) && inline.is_none() {
                found_flags.push(name);
            } else {
                return Err(format!("unknown option `{arg}`\n\n{usage}"));
            }
            i += 1;
        }
        Ok(Options { values, flags: found_flags, assignments })
    }

    /// Applies the `--set` assignments to `params`; a name given twice, or also given as its
    /// own option (e.g. `--kp` with `--set kp=...`), is an error rather than a silent choice.
    pub(crate) fn apply_assignments(&self, params: &mut Params, own_options: &[&str]) -> Result<(), String> {
        let mut seen: Vec<String> = Vec::new();
        for assignment in &self.assignments {
            let (name, value) = parse_assignment(assignment)?;
            if seen.contains(&name) {
                return Err(format!("--set {name} given twice"));
            }
            if own_options.iter().any(|o| o.trim_start_matches('-') == name && self.values.contains_key(*o)) {
                return Err(format!("{name} given both as --{name} and as --set {name}=..."));
            }
            *parameter_slot(params, &name)? = value;
            seen.push(name);
        }
        Ok(())
    }

    /// Refuses `--set NAME=...` for the parameters the command sweeps itself (`what` says
    /// how): the value would be overwritten without a word.
    pub(crate) fn refuse_assignments_to(&self, swept: &[&str], what: &str) -> Result<(), String> {
        for assignment in &self.assignments {
            let (name, _) = parse_assignment(assignment)?;
            if swept.contains(&name.as_str()) {
                return Err(format!("--set {name}=...: {what}"));
            }
        }
        Ok(())
    }

    pub(crate) fn flag(&self, name: &str) -> bool {
        self.flags.iter().any(|f| f == name)
    }

    pub(crate) fn number(&self, name: &str) -> Result<Option<f64>, String> {
        self.values.get(name).map(|v| parse_number(name, v)).transpose()
    }

    pub(crate) fn list(&self, name: &str) -> Result<Option<Vec<f64>>, String> {
        self.values
            .get(name)
            .map(|v| {
                let items: Result<Vec<f64>, String> = v.split(',').map(|s| parse_number(name, s.trim())).collect();
                let items = items?;
                if items.is_empty() {
                    return Err(format!("{name}: empty list"));
                }
                // A repeated value charted the same curves twice (and listed a saturated
                // combination twice in the error).
                if let Some(repeated) = items.iter().enumerate().find_map(|(i, v)| items[..i].contains(v).then_some(*v)) {
                    return Err(format!("{name}: {} is listed twice", show(repeated)));
                }
                Ok(items)
            })
            .transpose()
    }

    /// A whole number in `min..=max`, or `default` when absent.
    pub(crate) fn count(&self, name: &str, default: usize, min: usize, max: usize) -> Result<usize, String> {
        match self.values.get(name) {
            None => Ok(default),
            Some(v) => {
                let n: usize = v.parse().map_err(|_| format!("{name}: `{v}` is not a whole number"))?;
                if n < min || n > max {
                    return Err(format!("{name} = {n} must be between {min} and {max}"));
                }
                Ok(n)
            }
        }
    }

    pub(crate) fn range(&self, name: &str) -> Result<Option<(f64, f64)>, String> {
        match self.list(name)? {
            None => Ok(None),
            Some(v) if v.len() == 2 && v[1] > v[0] => Ok(Some((v[0], v[1]))),
            Some(_) => Err(format!("{name} takes two increasing numbers A,B")),
        }
    }
}

/// A finite number, or an error naming the option.
pub(crate) fn parse_number(name: &str, text: &str) -> Result<f64, String> {
    let v: f64 = text.parse().map_err(|_| format!("{name}: `{text}` is not a number"))?;
    if !v.is_finite() {
        return Err(format!("{name}: `{text}` is not a finite number"));
    }
    Ok(v)
}

/// `NAME=VALUE` with a finite VALUE.
pub(crate) fn parse_assignment(text: &str) -> Result<(String, f64), String> {
    let (name, value) = text.split_once('=').ok_or_else(|| format!("--set expects NAME=VALUE, got `{text}`"))?;
    let name = name.trim().to_string();
    let value = parse_number(&format!("--set {name}"), value.trim())?;
    Ok((name, value))
}

/// The field of `params` behind the parameter `name` ([`PARAMETERS`]).
pub(crate) fn parameter_slot<'a>(params: &'a mut Params, name: &str) -> Result<&'a mut f64, String> {
    match parameter(name) {
        Some(spec) => Ok((spec.field)(params)),
        None => {
            let names: Vec<&str> = PARAMETERS.iter().map(|spec| spec.name).collect();
            Err(format!("`{name}` is not a parameter of the model; parameters: {}", names.join(", ")))
        }
    }
}

/// Every model parameter by its modelDescription name, for JSON output that says exactly
/// which model it describes.
pub(crate) fn parameter_map(params: &Params) -> serde_json::Map<String, serde_json::Value> {
    PARAMETERS.iter().map(|spec| (spec.name.to_string(), serde_json::json!((spec.value)(params)))).collect()
}

/// A parameter value for text: as written when ordinary, in exponent form when very large
/// or small (`{}` writes 1e-300 with 300 digits).
pub(crate) fn show(value: f64) -> String {
    reflex_model::show_number(value)
}

/// The parameters that differ from the defaults, as `name = value` (for text headers).
pub(crate) fn non_default_parameters(params: &Params, shown_already: &[&str]) -> String {
    let changed: Vec<String> = PARAMETERS
        .iter()
        .filter(|spec| !shown_already.contains(&spec.name) && (spec.value)(params) != spec.default)
        .map(|spec| format!("{} = {}", spec.name, show((spec.value)(params))))
        .collect();
    changed.join(", ")
}
