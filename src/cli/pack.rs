//! `pack` and `pulse`.

pub fn run_pack(_args: &[String]) -> Result<(), String> {
    Err("`pack` is not implemented yet".into())
}

pub fn run_pulse(_args: &[String]) -> Result<(), String> {
    Err("`pulse` is not implemented yet".into())
}
