//! The `--name value` / `--name=value` option parsing shared by the subcommands.

use std::collections::BTreeMap;

/// Parsed `--name value` options and flags.
pub(crate) struct Options {
    pub(crate) values: BTreeMap<String, String>,
    flags: Vec<String>,
}

impl Options {
    pub(crate) fn parse(args: &[String], with_value: &[&str], flags: &[&str], usage: &str) -> Result<Options, String> {
        let mut values = BTreeMap::new();
        let mut found_flags = Vec::new();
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
            if with_value.contains(&name.as_str()) {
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
        Ok(Options { values, flags: found_flags })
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
