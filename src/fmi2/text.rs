//! Text from the importer quoted in messages. Below every other module of the FMI layer
//! (errors, FMU states and the logger all quote such text), so it depends on none of them.

/// Text from the importer (a name, a location) as it may be quoted in a message: control
/// characters, which would break the log's lines, shown as escapes.
pub fn printable(text: &str) -> String {
    text.chars().map(|c| if c.is_control() { c.escape_default().to_string() } else { c.to_string() }).collect()
}
