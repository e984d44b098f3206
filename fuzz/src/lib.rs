//! The fuzz properties (see `checks.rs`), as a library for the libFuzzer targets.
pub mod checks;
