//! The texts of log messages: importer text quoted safely, and values with their units.
//! Below every other module of the engine (errors, FMU states and the logger all quote such
//! text), so it depends on none of them.

use reflex_model::show_number;
use reflex_sim::variables::Variable;

/// Text from the importer (a name, a location) as it may be quoted in a message: control
/// characters, which would break the log's lines, shown as escapes.
pub fn printable(text: &str) -> String {
    text.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}

/// "kp = 50 1/m, kv = 10 s/m" for the values of a set call (unknown value references left
/// out: the call is refused for them before this is written).
pub fn assignments<I>(variables: &[Variable<I>], vrs: &[u32], values: &[f64]) -> String {
    let assigned: Vec<String> = vrs
        .iter()
        .zip(values)
        .filter_map(|(&vr, &value)| {
            let variable = variables.get(vr as usize)?;
            let unit = if variable.unit.is_empty() { String::new() } else { format!(" {}", variable.unit) };
            Some(format!("{} = {}{unit}", variable.name, show_number(value)))
        })
        .collect();
    if assigned.is_empty() { "nothing set".to_string() } else { assigned.join(", ") }
}

/// The unit of the `order`-th time derivative of a quantity in `unit`: N.m/s, (rad/s)/s2.
pub fn per_second_to_the(unit: &str, order: usize) -> String {
    let per = if order == 1 { "s".to_string() } else { format!("s{order}") };
    match unit {
        "" => format!("1/{per}"),
        u if u.contains('/') => format!("({u})/{per}"),
        u => format!("{u}/{per}"),
    }
}

/// The experiment an importer set up, as a sentence; `default_tolerance` is the one used
/// when none is given.
pub fn describe_experiment(start_time: f64, stop_time: Option<f64>, tolerance: Option<f64>, default_tolerance: f64) -> String {
    let stop = stop_time.map_or_else(|| "no stop time".to_string(), |t| format!("stop time {} s", show_number(t)));
    let tolerance = tolerance
        .map_or_else(|| format!("default tolerance ({})", show_number(default_tolerance)), |t| format!("relative tolerance {}", show_number(t)));
    format!("start time {} s, {stop}, {tolerance}", show_number(start_time))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivative_units() {
        assert_eq!(per_second_to_the("N.m", 1), "N.m/s");
        assert_eq!(per_second_to_the("rad/s", 2), "(rad/s)/s2");
        assert_eq!(per_second_to_the("", 3), "1/s3");
    }

    #[test]
    fn control_characters_are_escaped() {
        assert_eq!(printable("a\nb\u{0}"), "a\\nb\\u{0}");
    }
}
