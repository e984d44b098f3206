//! Every input kept in `fuzz/regressions/TARGET/` (findings of the fuzzers, fixed),
//! replayed through the same property the fuzz target checks (`fuzz/src/checks.rs`), and
//! one explicit test per fixed finding.

#[path = "../fuzz/src/checks.rs"]
mod checks;
mod robust_common;

use reflex_stance::fmi2::ffi::*;
use robust_common::*;
use std::path::Path;

#[test]
fn every_kept_regression_input_passes_its_property() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    let mut replayed = 0;
    for (target, check) in checks::TARGETS {
        let dir = root.join(target);
        let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())).flatten().map(|e| e.path()).collect();
        files.sort();
        for file in files {
            let input = std::fs::read(&file).unwrap();
            if std::panic::catch_unwind(|| check(&input)).is_err() {
                panic!("{} fails again", file.display());
            }
            replayed += 1;
        }
    }
    assert!(replayed >= 3, "only {replayed} regression inputs found");
}

#[test]
fn xml_escape_gives_well_formed_text_for_controls_and_whitespace() {
    use reflex_stance::model_description::xml_escape;
    // Found by fuzzing: control characters went through raw (not well-formed XML), and a
    // raw newline in an attribute reads back as a space.
    assert_eq!(xml_escape("a\tb\nc\rd"), "a&#9;b&#10;c&#13;d");
    assert_eq!(xml_escape("\u{0}\u{1}\u{1F}\u{FFFE}\u{FFFF}"), "\u{FFFD}".repeat(5));
    assert_eq!(xml_escape("<&>\"'"), "&lt;&amp;&gt;&quot;&apos;");
    assert_eq!(xml_escape("ümlaut \u{10FFFF}"), "ümlaut \u{10FFFF}");
    checks::model_description_attributes_are_well_formed();
}
